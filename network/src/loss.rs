//! Packet loss models, drawn from the link's seeded generator.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Whether each packet is lost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LossModel {
    /// Lossless.
    None,
    /// Independent loss with probability `p`.
    Bernoulli { p: f64 },
}

impl LossModel {
    /// Draw: `true` drops the packet.
    pub fn drop(&mut self, rng: &mut ChaCha8Rng) -> bool {
        match self {
            LossModel::None => false,
            LossModel::Bernoulli { p } => rng.random::<f64>() < *p,
        }
    }
}
