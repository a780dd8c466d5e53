//! The weighted Laplacian `L = D - W` and its spectrum. For a connected graph `0 = lambda_1 <
//! lambda_2 <= ... <= lambda_max`; lambda_2 (the algebraic connectivity) bounds the slowest
//! consensus mode, lambda_max the fastest (and, with the sample period, the stiffness).

use super::{Graph, GraphError};
use faer::Mat;

/// Largest graph whose dense spectrum [`Graph::spectrum`] computes (O(n^3) time, 8 n^2 bytes:
/// 2000 nodes are 32 MB and a few seconds).
pub const DENSE_SPECTRUM_MAX_NODES: usize = 2000;

/// All eigenvalues of the weighted Laplacian, ascending.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    pub eigenvalues: Vec<f64>,
}

impl Spectrum {
    /// The algebraic connectivity lambda_2 (0 for a single node or a disconnected graph, up to
    /// rounding).
    pub fn lambda_2(&self) -> f64 {
        self.eigenvalues.get(1).copied().unwrap_or(0.0)
    }
    pub fn lambda_max(&self) -> f64 {
        self.eigenvalues.last().copied().unwrap_or(0.0)
    }
}

impl Graph {
    /// The dense weighted Laplacian: `L_ii = sum_j w_ij`, `L_ij = -w_ij`.
    pub fn laplacian(&self) -> Mat<f64> {
        let mut l = Mat::<f64>::zeros(self.n, self.n);
        for e in &self.edges {
            l[(e.a, e.a)] += e.weight;
            l[(e.b, e.b)] += e.weight;
            l[(e.a, e.b)] -= e.weight;
            l[(e.b, e.a)] -= e.weight;
        }
        l
    }

    /// The Laplacian's eigenvalues by faer's dense self-adjoint eigen-solver; refuses graphs
    /// above [`DENSE_SPECTRUM_MAX_NODES`].
    pub fn spectrum(&self) -> Result<Spectrum, GraphError> {
        if self.n > DENSE_SPECTRUM_MAX_NODES {
            return Err(GraphError::TooLarge {
                n: self.n,
                limit: DENSE_SPECTRUM_MAX_NODES,
            });
        }
        let mut eigenvalues = self
            .laplacian()
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .map_err(|_| GraphError::NoConvergence)?;
        eigenvalues.sort_by(f64::total_cmp);
        Ok(Spectrum { eigenvalues })
    }
}
