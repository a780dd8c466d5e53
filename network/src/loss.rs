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
    /// Gilbert–Elliott two-state burst loss: per packet, first the state moves (good -> bad with
    /// `p_good_to_bad`, bad -> good with `p_bad_to_good`), then the packet is lost with the
    /// state's loss probability.
    GilbertElliott {
        p_good_to_bad: f64,
        p_bad_to_good: f64,
        loss_good: f64,
        loss_bad: f64,
        /// Current state (starts good).
        bad: bool,
    },
}

impl LossModel {
    /// A Gilbert–Elliott model in the good state.
    pub fn gilbert_elliott(
        p_good_to_bad: f64,
        p_bad_to_good: f64,
        loss_good: f64,
        loss_bad: f64,
    ) -> Self {
        LossModel::GilbertElliott {
            p_good_to_bad,
            p_bad_to_good,
            loss_good,
            loss_bad,
            bad: false,
        }
    }

    /// Draw: `true` drops the packet.
    pub fn drop(&mut self, rng: &mut ChaCha8Rng) -> bool {
        match self {
            LossModel::None => false,
            LossModel::Bernoulli { p } => rng.random::<f64>() < *p,
            LossModel::GilbertElliott {
                p_good_to_bad,
                p_bad_to_good,
                loss_good,
                loss_bad,
                bad,
            } => {
                let flip = if *bad { *p_bad_to_good } else { *p_good_to_bad };
                if rng.random::<f64>() < flip {
                    *bad = !*bad;
                }
                rng.random::<f64>() < if *bad { *loss_bad } else { *loss_good }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn rates_match_their_parameters() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 200_000;
        let mut b = LossModel::Bernoulli { p: 0.05 };
        let lost = (0..n).filter(|_| b.drop(&mut rng)).count() as f64 / n as f64;
        assert!((lost - 0.05).abs() < 0.003, "{lost}");
        // Stationary bad fraction p_gb / (p_gb + p_bg) = 0.2; loss = 0.8*0.01 + 0.2*0.5 = 0.108.
        let mut ge = LossModel::gilbert_elliott(0.05, 0.2, 0.01, 0.5);
        let mut bursts = 0;
        let mut prev = false;
        let mut lost = 0;
        for _ in 0..n {
            let l = ge.drop(&mut rng);
            lost += l as usize;
            bursts += (l && !prev) as usize;
            prev = l;
        }
        let rate = lost as f64 / n as f64;
        assert!((rate - 0.108).abs() < 0.01, "{rate}");
        // Bursty: fewer loss runs than independent losses at the same rate would give.
        assert!((bursts as f64) < 0.8 * rate * (1.0 - rate) * n as f64);
    }
}
