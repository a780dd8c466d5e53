//! Delay models of a directed link: the delay `T(t_send)` a packet gets (s).

/// The delay applied to a packet sent at `t_send` (s).
#[derive(Clone, Debug, PartialEq)]
pub enum DelayModel {
    /// `T = delay_s` always.
    Constant { delay_s: f64 },
}

impl DelayModel {
    /// A constant delay (s).
    pub fn constant(delay_s: f64) -> Self {
        DelayModel::Constant { delay_s }
    }

    /// `T(t_send_s)`; called once per sent packet, with non-decreasing send times.
    pub fn delay_at(&mut self, _t_send_s: f64) -> f64 {
        match self {
            DelayModel::Constant { delay_s } => *delay_s,
        }
    }

    /// The last delay handed out (or the initial one).
    pub fn last_delay_s(&self) -> f64 {
        match self {
            DelayModel::Constant { delay_s } => *delay_s,
        }
    }
}
