//! Analysis of a cooperative network's graph: undirected and connected ([`Graph::components`]),
//! the weighted Laplacian spectrum ([`Graph::spectrum`], faer's dense symmetric eigen-solver), and
//! formation feasibility ([`Graph::formation`]: the offsets z*_ij sum to zero around every cycle).
//!
//! The graph is built once from a scenario (not on the real-time path); everything here may
//! allocate.
//!
//! Weights: the Laplacian of the paper's network uses the edge gains A_ij. With per-dimension
//! (diagonal) gains the network decouples into one Laplacian per dimension; the caller chooses the
//! scalar weight of an edge (the runtime uses the mean of A_ij's diagonal, trace(A_ij)/l, which is
//! exact when all dimensions carry the same gain).

mod components;
mod formation;
mod spectrum;

pub use formation::{CycleResidual, FormationCheck, LeaderResidual};
pub use spectrum::{Spectrum, DENSE_SPECTRUM_MAX_NODES};

/// One undirected edge `{a, b}` with scalar weight `w_ab > 0` and formation offset z*_ab (m):
/// at rest `z_a - z_b + z*_ab = 0` (paper eq. 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraphEdge {
    pub a: usize,
    pub b: usize,
    pub weight: f64,
    pub z_star: [f64; 2],
}

/// Why a list of edges is not an undirected weighted graph.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraphError {
    #[error("a graph needs at least one node")]
    Empty,
    #[error("edge {edge}: node {node} does not exist (the graph has {n} nodes)")]
    NodeOutOfRange { edge: usize, node: usize, n: usize },
    #[error("edge {edge}: a self-loop on node {node}")]
    SelfLoop { edge: usize, node: usize },
    #[error("edge {edge} ({a} - {b}) repeats edge {first}: an undirected graph has one edge per pair (b - a is the same edge as a - b)")]
    Duplicate {
        edge: usize,
        first: usize,
        a: usize,
        b: usize,
    },
    #[error("edge {edge}: weight {weight} must be finite and > 0")]
    BadWeight { edge: usize, weight: f64 },
    #[error("edge {edge}: offset z* = {z_star:?} must be finite")]
    BadOffset { edge: usize, z_star: [f64; 2] },
    #[error(
        "the dense spectrum of {n} nodes is too large (limit {limit}: O(n^3) time, 8 n^2 bytes)"
    )]
    TooLarge { n: usize, limit: usize },
    #[error("the eigen-solver did not converge")]
    NoConvergence,
}

/// A checked undirected weighted graph on nodes `0..n`.
#[derive(Clone, Debug)]
pub struct Graph {
    n: usize,
    edges: Vec<GraphEdge>,
    /// Compressed adjacency: neighbours of `v` are `adjacency[offsets[v]..offsets[v + 1]]` as
    /// `(neighbour, edge index)`.
    offsets: Vec<usize>,
    adjacency: Vec<(usize, usize)>,
}

impl Graph {
    /// Checks the edges: nodes in range, no self-loops, at most one edge per unordered pair,
    /// weights finite and positive, offsets finite.
    pub fn new(n: usize, edges: Vec<GraphEdge>) -> Result<Self, GraphError> {
        if n == 0 {
            return Err(GraphError::Empty);
        }
        for (k, e) in edges.iter().enumerate() {
            for node in [e.a, e.b] {
                if node >= n {
                    return Err(GraphError::NodeOutOfRange { edge: k, node, n });
                }
            }
            if e.a == e.b {
                return Err(GraphError::SelfLoop { edge: k, node: e.a });
            }
            if !(e.weight.is_finite() && e.weight > 0.0) {
                return Err(GraphError::BadWeight {
                    edge: k,
                    weight: e.weight,
                });
            }
            if e.z_star.iter().any(|v| !v.is_finite()) {
                return Err(GraphError::BadOffset {
                    edge: k,
                    z_star: e.z_star,
                });
            }
        }
        let mut pairs: Vec<(usize, usize, usize)> = edges
            .iter()
            .enumerate()
            .map(|(k, e)| (e.a.min(e.b), e.a.max(e.b), k))
            .collect();
        pairs.sort_unstable();
        for w in pairs.windows(2) {
            if w[0].0 == w[1].0 && w[0].1 == w[1].1 {
                let (first, edge) = (w[0].2.min(w[1].2), w[0].2.max(w[1].2));
                return Err(GraphError::Duplicate {
                    edge,
                    first,
                    a: edges[edge].a,
                    b: edges[edge].b,
                });
            }
        }
        let mut degree = vec![0usize; n + 1];
        for e in &edges {
            degree[e.a] += 1;
            degree[e.b] += 1;
        }
        let mut offsets = vec![0usize; n + 1];
        for v in 0..n {
            offsets[v + 1] = offsets[v] + degree[v];
        }
        let mut fill = offsets.clone();
        let mut adjacency = vec![(0, 0); 2 * edges.len()];
        for (k, e) in edges.iter().enumerate() {
            adjacency[fill[e.a]] = (e.b, k);
            fill[e.a] += 1;
            adjacency[fill[e.b]] = (e.a, k);
            fill[e.b] += 1;
        }
        Ok(Self {
            n,
            edges,
            offsets,
            adjacency,
        })
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.n
    }

    pub fn edges(&self) -> &[GraphEdge] {
        &self.edges
    }

    /// `(neighbour, edge index)` of every edge at `v`.
    pub fn neighbours(&self, v: usize) -> &[(usize, usize)] {
        &self.adjacency[self.offsets[v]..self.offsets[v + 1]]
    }
}

#[cfg(test)]
mod tests;
