//! # coop-network
//!
//! Everything between two agents: the scattering transformation (paper eqs 25-26), transport
//! with delay and loss, passive reconstruction of missing waves, and the channel energy ledger.
