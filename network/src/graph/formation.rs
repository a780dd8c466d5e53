//! Formation feasibility (paper Problem 1, eq. 5): a rest point with `z_a - z_b + z*_ab = 0` on
//! every edge exists iff the oriented offsets sum to zero around every cycle. With a spanning tree
//! (breadth-first from node 0 of each component) the tree edges fix relative targets `x_v`
//! (`x_b = x_a + z*_ab`); each non-tree edge closes one fundamental cycle whose residual is
//! `x_a - x_b + z*_ab`. Leaders (references z*_i, eqs 24 and 30) must agree with the same `x`
//! up to one common translation per component.

use super::Graph;

/// The cycle with the largest residual.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleResidual {
    /// The nodes around the cycle, in order, starting at the non-tree edge's `a`.
    pub nodes: Vec<usize>,
    /// The non-tree edge that closes the cycle.
    pub closing_edge: usize,
    /// Sum of the oriented offsets around the cycle (m).
    pub residual: [f64; 2],
}

/// The leader whose reference disagrees most with the formation.
#[derive(Clone, Debug, PartialEq)]
pub struct LeaderResidual {
    pub leader: usize,
    /// The leader it is compared with (the first leader of its component).
    pub reference_leader: usize,
    /// `(z*_l - z*_r) - (x_l - x_r)` (m): zero when both references fit the formation.
    pub residual: [f64; 2],
}

/// Result of [`Graph::formation`].
#[derive(Clone, Debug, PartialEq)]
pub struct FormationCheck {
    /// Number of fundamental cycles (edges - nodes + components).
    pub cycles: usize,
    /// The fundamental cycle with the largest residual norm, if there is a cycle.
    pub worst_cycle: Option<CycleResidual>,
    /// The leader with the largest mismatch, if a component has two or more leaders.
    pub worst_leader: Option<LeaderResidual>,
    /// Largest |z*_ab| of the graph (m), the scale of the tolerance.
    pub offset_scale_m: f64,
}

fn norm(v: [f64; 2]) -> f64 {
    v[0].hypot(v[1])
}

impl CycleResidual {
    pub fn norm_m(&self) -> f64 {
        norm(self.residual)
    }
}

impl LeaderResidual {
    pub fn norm_m(&self) -> f64 {
        norm(self.residual)
    }
}

impl FormationCheck {
    /// Relative tolerance on a residual: rounding of offsets written with 17 digits, summed over
    /// thousands of edges, stays many orders below it.
    pub const RELATIVE_TOLERANCE: f64 = 1e-9;

    /// The largest residual allowed: `1e-9 * max(1 m, largest |z*|)`.
    pub fn tolerance_m(&self) -> f64 {
        Self::RELATIVE_TOLERANCE * self.offset_scale_m.max(1.0)
    }

    pub fn cycles_consistent(&self) -> bool {
        self.worst_cycle
            .as_ref()
            .is_none_or(|c| c.norm_m() <= self.tolerance_m())
    }

    pub fn leaders_consistent(&self) -> bool {
        self.worst_leader
            .as_ref()
            .is_none_or(|l| l.norm_m() <= self.tolerance_m())
    }

    pub fn is_consistent(&self) -> bool {
        self.cycles_consistent() && self.leaders_consistent()
    }
}

impl Graph {
    /// Checks the offsets around every fundamental cycle and the leaders' references
    /// (`leaders`: `(node, z*_i)`).
    pub fn formation(&self, leaders: &[(usize, [f64; 2])]) -> FormationCheck {
        let n = self.n;
        let mut parent: Vec<Option<(usize, usize)>> = vec![None; n];
        let mut depth = vec![0usize; n];
        let mut x = vec![[0.0f64; 2]; n];
        let mut root = vec![usize::MAX; n];
        let mut tree_edge = vec![false; self.edges.len()];
        let mut queue = std::collections::VecDeque::new();
        let mut components = 0;
        for start in 0..n {
            if root[start] != usize::MAX {
                continue;
            }
            components += 1;
            root[start] = start;
            queue.push_back(start);
            while let Some(v) = queue.pop_front() {
                for &(w, k) in self.neighbours(v) {
                    if root[w] != usize::MAX {
                        continue;
                    }
                    let e = &self.edges[k];
                    // x_b = x_a + z*_ab along the edge's orientation.
                    let sign = if e.a == v { 1.0 } else { -1.0 };
                    x[w] = [x[v][0] + sign * e.z_star[0], x[v][1] + sign * e.z_star[1]];
                    root[w] = root[v];
                    parent[w] = Some((v, k));
                    depth[w] = depth[v] + 1;
                    tree_edge[k] = true;
                    queue.push_back(w);
                }
            }
        }
        let mut worst: Option<(usize, [f64; 2])> = None;
        for (k, e) in self.edges.iter().enumerate() {
            if tree_edge[k] {
                continue;
            }
            let r = [
                x[e.a][0] - x[e.b][0] + e.z_star[0],
                x[e.a][1] - x[e.b][1] + e.z_star[1],
            ];
            if worst.is_none_or(|(_, w)| norm(r) > norm(w)) {
                worst = Some((k, r));
            }
        }
        let worst_cycle = worst.map(|(k, residual)| CycleResidual {
            nodes: self.tree_cycle(k, &parent, &depth),
            closing_edge: k,
            residual,
        });
        let mut first_leader: Vec<Option<(usize, [f64; 2])>> = vec![None; n];
        let mut worst_leader: Option<LeaderResidual> = None;
        for &(l, z) in leaders {
            let r = root[l];
            match first_leader[r] {
                None => first_leader[r] = Some((l, z)),
                Some((f, zf)) => {
                    let residual = [
                        (z[0] - zf[0]) - (x[l][0] - x[f][0]),
                        (z[1] - zf[1]) - (x[l][1] - x[f][1]),
                    ];
                    if worst_leader
                        .as_ref()
                        .is_none_or(|w| norm(residual) > w.norm_m())
                    {
                        worst_leader = Some(LeaderResidual {
                            leader: l,
                            reference_leader: f,
                            residual,
                        });
                    }
                }
            }
        }
        FormationCheck {
            cycles: self.edges.len() + components - n,
            worst_cycle,
            worst_leader,
            offset_scale_m: self
                .edges
                .iter()
                .map(|e| norm(e.z_star))
                .fold(0.0, f64::max),
        }
    }

    /// The nodes of the fundamental cycle of non-tree edge `k`: `a`, up the tree to the lowest
    /// common ancestor, down to `b`.
    fn tree_cycle(
        &self,
        k: usize,
        parent: &[Option<(usize, usize)>],
        depth: &[usize],
    ) -> Vec<usize> {
        let (mut u, mut v) = (self.edges[k].a, self.edges[k].b);
        let (mut up, mut down) = (vec![u], vec![v]);
        let step = |w: usize| parent[w].map_or(w, |(p, _)| p);
        while depth[u] > depth[v] {
            u = step(u);
            up.push(u);
        }
        while depth[v] > depth[u] {
            v = step(v);
            down.push(v);
        }
        while u != v {
            u = step(u);
            v = step(v);
            up.push(u);
            down.push(v);
        }
        down.pop(); // the common ancestor is already the last of `up`
        up.extend(down.into_iter().rev());
        up
    }
}
