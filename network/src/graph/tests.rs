use super::*;
use std::f64::consts::PI;

fn edge(a: usize, b: usize, weight: f64) -> GraphEdge {
    GraphEdge {
        a,
        b,
        weight,
        z_star: [0.0, 0.0],
    }
}

fn assert_spectrum(got: &Spectrum, mut want: Vec<f64>) {
    want.sort_by(f64::total_cmp);
    assert_eq!(got.eigenvalues.len(), want.len());
    for (g, w) in got.eigenvalues.iter().zip(&want) {
        assert!((g - w).abs() < 1e-10, "got {g}, want {w}");
    }
}

#[test]
fn path_spectrum_is_the_closed_form() {
    // P_n with weight w: lambda_k = 2 w (1 - cos(pi k / n)), k = 0..n-1.
    let (n, w) = (9, 1.5);
    let g = Graph::new(n, (0..n - 1).map(|i| edge(i, i + 1, w)).collect()).unwrap();
    let want = (0..n)
        .map(|k| 2.0 * w * (1.0 - (PI * k as f64 / n as f64).cos()))
        .collect();
    assert_spectrum(&g.spectrum().unwrap(), want);
}

#[test]
fn ring_spectrum_is_the_closed_form() {
    // C_n: lambda_k = 2 w (1 - cos(2 pi k / n)).
    let (n, w) = (12, 0.7);
    let g = Graph::new(n, (0..n).map(|i| edge(i, (i + 1) % n, w)).collect()).unwrap();
    let want: Vec<f64> = (0..n)
        .map(|k| 2.0 * w * (1.0 - (2.0 * PI * k as f64 / n as f64).cos()))
        .collect();
    let s = g.spectrum().unwrap();
    assert_spectrum(&s, want);
    assert!((s.lambda_2() - 2.0 * w * (1.0 - (2.0 * PI / n as f64).cos())).abs() < 1e-12);
    assert!((s.lambda_max() - 4.0 * w).abs() < 1e-12);
}

#[test]
fn complete_graph_spectrum_is_zero_and_n_w() {
    let (n, w) = (7, 2.0);
    let mut edges = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            edges.push(edge(b, a, w)); // either orientation is the same undirected edge
        }
    }
    let g = Graph::new(n, edges).unwrap();
    let mut want = vec![n as f64 * w; n];
    want[0] = 0.0;
    assert_spectrum(&g.spectrum().unwrap(), want);
}

#[test]
fn disconnected_graph_reports_its_components() {
    let g = Graph::new(5, vec![edge(0, 1, 1.0), edge(3, 4, 1.0), edge(1, 2, 1.0)]).unwrap();
    assert!(!g.is_connected());
    assert_eq!(g.components(), vec![vec![0, 1, 2], vec![3, 4]]);
    // Two zero eigenvalues: lambda_2 = 0.
    assert!(g.spectrum().unwrap().lambda_2().abs() < 1e-12);
}

#[test]
fn reversed_duplicate_and_bad_edges_are_refused() {
    assert!(matches!(
        Graph::new(3, vec![edge(0, 1, 1.0), edge(1, 0, 1.0)]),
        Err(GraphError::Duplicate {
            edge: 1,
            first: 0,
            ..
        })
    ));
    assert!(matches!(
        Graph::new(3, vec![edge(0, 0, 1.0)]),
        Err(GraphError::SelfLoop { .. })
    ));
    assert!(matches!(
        Graph::new(3, vec![edge(0, 3, 1.0)]),
        Err(GraphError::NodeOutOfRange { node: 3, .. })
    ));
    assert!(matches!(
        Graph::new(3, vec![edge(0, 1, 0.0)]),
        Err(GraphError::BadWeight { .. })
    ));
    assert!(matches!(Graph::new(0, vec![]), Err(GraphError::Empty)));
}

fn offset(a: usize, b: usize, z: [f64; 2]) -> GraphEdge {
    GraphEdge {
        a,
        b,
        weight: 1.0,
        z_star: z,
    }
}

#[test]
fn consistent_triangle_passes() {
    // Targets x0 = 0, x1 = (1, 0), x2 = (0, 1); z*_ab = x_b - x_a.
    let g = Graph::new(
        3,
        vec![
            offset(0, 1, [1.0, 0.0]),
            offset(1, 2, [-1.0, 1.0]),
            offset(2, 0, [0.0, -1.0]),
        ],
    )
    .unwrap();
    let f = g.formation(&[(0, [5.0, 5.0]), (2, [5.0, 6.0])]);
    assert_eq!(f.cycles, 1);
    assert!(f.worst_cycle.as_ref().unwrap().norm_m() < 1e-15);
    assert!(f.is_consistent(), "{f:?}");
}

#[test]
fn inconsistent_triangle_reports_its_cycle_and_residual() {
    let g = Graph::new(
        4,
        vec![
            offset(0, 1, [1.0, 0.0]),
            offset(1, 2, [-1.0, 1.0]),
            offset(0, 2, [0.0, 1.5]), // should be (0, 1): residual (0, 0.5) around 0-1-2
            offset(2, 3, [3.0, 0.0]),
        ],
    )
    .unwrap();
    let f = g.formation(&[]);
    assert!(!f.is_consistent());
    let c = f.worst_cycle.unwrap();
    let mut nodes = c.nodes.clone();
    nodes.sort_unstable();
    assert_eq!(nodes, vec![0, 1, 2]);
    assert_eq!(c.nodes.len(), 3);
    assert!((c.norm_m() - 0.5).abs() < 1e-12, "{c:?}");
}

#[test]
fn leaders_must_agree_with_the_formation() {
    let g = Graph::new(2, vec![offset(0, 1, [1.0, 0.0])]).unwrap();
    assert!(g
        .formation(&[(0, [0.0, 0.0]), (1, [1.0, 0.0])])
        .is_consistent());
    let f = g.formation(&[(0, [0.0, 0.0]), (1, [2.0, 0.0])]);
    assert!(!f.leaders_consistent());
    assert!((f.worst_leader.unwrap().norm_m() - 1.0).abs() < 1e-12);
}

#[test]
fn large_ring_of_rounded_circle_offsets_is_consistent() {
    // A circle formation written with 17 significant digits, 10 000 edges: rounding stays far
    // below the tolerance.
    let n = 10_000;
    let p = |i: usize| {
        let t = 2.0 * PI * i as f64 / n as f64;
        [3.0 * t.cos(), 3.0 * t.sin()]
    };
    let edges = (0..n)
        .map(|i| {
            let (a, b) = (p(i), p((i + 1) % n));
            let z = [b[0] - a[0], b[1] - a[1]];
            offset(
                i,
                (i + 1) % n,
                [
                    format!("{:.17e}", z[0]).parse().unwrap(),
                    format!("{:.17e}", z[1]).parse().unwrap(),
                ],
            )
        })
        .collect();
    let f = Graph::new(n, edges).unwrap().formation(&[]);
    assert!(f.is_consistent(), "{f:?}");
    assert_eq!(f.worst_cycle.unwrap().nodes.len(), n);
}
