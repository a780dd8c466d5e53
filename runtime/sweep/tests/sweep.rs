//! Sweeps end to end: a run of a sweep is `coop sim` of the same scenario to the bit, draws are
//! seeded and independent of the thread count, a bad value names the sweep file, the run and
//! the parameter, a diverging run is a row and the sweep goes on, the CSV reads back exactly and
//! the figures are drawn.

use std::path::{Path, PathBuf};

use coop_engine::summary::Summary;
use coop_engine::SimOptions;
use coop_sweep::{Column, Status, SweepError, SweepSpec};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Two point masses under IDA-PBC, a fast run (1 s at 100 Hz).
const POINT_MASSES: &str = r#"
method = "ida-pbc"
duration_s = 1.0
seed = 4

[control]
period_s = 0.01

[[agents]]
name = "p"
model = "point-mass"
q0 = [0.0, 0.0]
ida_pbc = { kv = [2.0, 2.0] }

[[agents]]
name = "q"
model = "point-mass"
q0 = [0.3, 0.1]
ida_pbc = { kv = [2.0, 2.0] }

[[edges]]
a = "p"
b = "q"
gain = [4.0, 4.0]
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[allow(clippy::result_large_err)]
fn sweep(dir: &Path, text: &str) -> Result<coop_sweep::SweepResult, SweepError> {
    let spec = SweepSpec::load(&write(dir, "sweep.toml", text))?;
    coop_sweep::run(&spec, Some(2), &|_, _| {})
}

fn without_wall_time(mut s: Summary) -> Summary {
    s.wall_time_s = 0.0;
    s
}

#[test]
fn a_sweep_run_is_coop_sim_of_the_same_file_to_the_bit() {
    let dir = tempfile::tempdir().unwrap();
    let s2 = repo().join("scenarios/paper-s2-rpbc-two-arms.toml");
    let s3 = repo().join("scenarios/paper-s3-delay-loss-rpbc.toml");
    // The value the files already have, and no parameter at all: the document round trip
    // (TOML -> table -> TOML -> loader) must leave every number as it was.
    let text = format!(
        "base = [{:?}, {:?}]\n[[parameter]]\npath = \"duration_s\"\nvalues = [1.5]\n",
        s2.display().to_string(),
        s3.display().to_string()
    );
    let result = sweep(dir.path(), &text).unwrap();
    for (run, outcome) in result.runs.iter().zip(&result.outcomes) {
        let path = if run.plan.base == 0 { &s2 } else { &s3 };
        let file = coop_scenario::load(path).unwrap();
        let direct = coop_engine::run(
            &file,
            &SimOptions {
                duration_s: Some(1.5),
                ..Default::default()
            },
            &mut [],
        )
        .unwrap();
        let swept = outcome.summary.clone().expect("the run finished");
        assert_eq!(
            without_wall_time(swept),
            without_wall_time(direct),
            "{}",
            path.display()
        );
    }
    // The table holds the summary's numbers unchanged.
    let t = &result.table;
    let err = t.column("error_final_m").unwrap().as_f64().unwrap();
    for (i, o) in result.outcomes.iter().enumerate() {
        let s = o.summary.as_ref().unwrap();
        assert_eq!(err[i].to_bits(), s.edges[0].error_final_m.to_bits());
    }
}

#[test]
fn random_draws_are_seeded_and_do_not_depend_on_threads() {
    let dir = tempfile::tempdir().unwrap();
    let base = write(dir.path(), "pm.toml", POINT_MASSES);
    let text = format!(
        "base = {:?}\ndraws = \"random\"\nruns = 6\nseed = 11\n\
         [[parameter]]\npath = \"seed\"\nintegers = [0, 1000000]\n\
         [[parameter]]\npath = \"agents[*].ida_pbc.kv\"\nvalues = [[1.0, 1.0], [3.0, 3.0]]\n\
         [[parameter]]\npath = \"network.link.loss.p\"\nrange = [0.0, 0.3]\n\
         [[parameter]]\npath = \"network.link.loss.kind\"\nvalues = [\"bernoulli\"]\n",
        base.display().to_string()
    );
    let spec = SweepSpec::load(&write(dir.path(), "sweep.toml", &text)).unwrap();
    let one = coop_sweep::run(&spec, Some(1), &|_, _| {}).unwrap();
    let two = coop_sweep::run(&spec, Some(2), &|_, _| {}).unwrap();
    // As CSV: every number in its round-trip form, NaN as an empty cell (NaN != NaN).
    let strip = |t: &coop_sweep::Table| {
        let mut t = t.clone();
        t.columns.retain(|(n, _)| n != "wall_time_s");
        let mut csv = Vec::new();
        t.write_csv(&mut csv).unwrap();
        String::from_utf8(csv).unwrap()
    };
    assert_eq!(strip(&one.table), strip(&two.table));
    assert_eq!(one.table.rows(), 6);
    // Different seeds draw different values; the draws stay in their ranges.
    let seeds = match one.table.column("seed").unwrap() {
        Column::Int(v) => v.clone(),
        other => panic!("seed column {other:?}"),
    };
    assert!(seeds.windows(2).any(|w| w[0] != w[1]), "{seeds:?}");
    let p = one
        .table
        .column("network.link.loss.p")
        .unwrap()
        .as_f64()
        .unwrap();
    assert!(p.iter().all(|&x| (0.0..0.3).contains(&x)), "{p:?}");
    let lost = one.table.column("packets_lost").unwrap().as_f64().unwrap();
    assert!(
        lost.iter().any(|&n| n > 0.0),
        "loss drawn but nothing lost: {lost:?}"
    );
    // Each drawn run equals a direct run of the scenario with its values written in.
    let r = &one.runs[3];
    let mut doc = coop_sweep::ScenarioDocument::open(&base).unwrap().0;
    for (param, v) in spec.parameters.iter().zip(&r.plan.values) {
        param.path.set(&mut doc.value, v).unwrap();
    }
    let direct = coop_engine::run(&doc.load().unwrap(), &SimOptions::default(), &mut []).unwrap();
    assert_eq!(
        without_wall_time(one.outcomes[3].summary.clone().unwrap()),
        without_wall_time(direct)
    );
}

#[test]
fn a_bad_value_names_the_sweep_file_the_run_and_the_parameter() {
    let dir = tempfile::tempdir().unwrap();
    let base = write(dir.path(), "pm.toml", POINT_MASSES);
    let text = format!(
        "base = {:?}\n[[parameter]]\npath = \"agents[*].ida_pbc.kv\"\nvalues = [[1.0, 1.0], [2.0, -1.0]]\n",
        base.display().to_string()
    );
    let err = sweep(dir.path(), &text).unwrap_err();
    let shown = err.to_string();
    match &err {
        SweepError::Run {
            sweep,
            run,
            parameter,
            ..
        } => {
            assert!(sweep.ends_with("sweep.toml"), "{shown}");
            assert_eq!(*run, 1, "{shown}");
            assert_eq!(
                parameter.as_deref(),
                Some("agents[*].ida_pbc.kv"),
                "{shown}"
            );
        }
        other => panic!("expected a run error, got {other:?}"),
    }
    assert!(shown.contains("agents[0].ida_pbc.kv"), "{shown}");
    assert!(shown.contains("positive definite"), "{shown}");

    // A misspelt path is the loader's unknown field, named by its path.
    let text = format!(
        "base = {:?}\n[[parameter]]\npath = \"agents[0].ida_pbc.kvv\"\nvalues = [[1.0, 1.0]]\n",
        base.display().to_string()
    );
    let shown = sweep(dir.path(), &text).unwrap_err().to_string();
    assert!(shown.contains("run 0"), "{shown}");
    assert!(shown.contains("agents[0].ida_pbc"), "{shown}");
    assert!(shown.contains("unknown field `kvv`"), "{shown}");

    // The sweep file's own errors give its line.
    let shown = sweep(dir.path(), "base = \"pm.toml\"\ndraws = \"sobol\"\n")
        .unwrap_err()
        .to_string();
    assert!(shown.contains("sweep.toml:2: draws"), "{shown}");
}

#[test]
fn a_diverging_run_is_recorded_and_the_sweep_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let base = write(dir.path(), "pm.toml", POINT_MASSES);
    // A gain of 1e7 at 100 Hz puts the explicit integration far outside its stability region.
    let text = format!(
        "base = {:?}\n[[parameter]]\npath = \"edges[0].gain\"\nvalues = [[4.0, 4.0], [1.0e7, 1.0e7], [8.0, 8.0]]\n\
         [[parameter]]\npath = \"duration_s\"\nvalues = [5.0]\n",
        base.display().to_string()
    );
    let result = sweep(dir.path(), &text).unwrap();
    let status: Vec<Status> = result.outcomes.iter().map(|o| o.status).collect();
    assert_eq!(
        status,
        [Status::Converged, Status::Diverged, Status::Converged],
        "{:?}",
        result.outcomes
    );
    let msg = result.outcomes[1].error.as_deref().unwrap_or("");
    // It stops at its input bound (or, without one, at a non-finite input).
    assert!(
        msg.contains("beyond its bound") || msg.contains("non-finite"),
        "{msg}"
    );
    let t = result
        .table
        .column("t_below_1cm_s")
        .unwrap()
        .as_f64()
        .unwrap();
    assert!(
        t[0].is_finite() && t[1].is_nan() && t[2].is_finite(),
        "{t:?}"
    );
}

#[test]
fn the_csv_reads_back_to_the_bit_and_figures_are_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let base = write(dir.path(), "pm.toml", POINT_MASSES);
    let text = format!(
        "name = \"gain\"\nbase = {:?}\n\
         [[parameter]]\npath = \"edges[0].gain\"\nvalues = [[2.0, 2.0], [4.0, 4.0]]\n\
         [[parameter]]\npath = \"agents[0].q0\"\nvalues = [[0.0, 0.0], [0.1, -0.2]]\n\
         [[parameter]]\npath = \"control.period_s\"\nfrom = 0.005\nto = 0.02\ncount = 3\n\
         [[plot]]\nx = \"control.period_s\"\ny = \"error_final_m\"\nlog_y = true\n",
        base.display().to_string()
    );
    let spec = SweepSpec::load(&write(dir.path(), "sweep.toml", &text)).unwrap();
    let result = coop_sweep::run(&spec, None, &|_, _| {}).unwrap();
    assert_eq!(result.table.rows(), 12);
    let csv = dir.path().join("runs.csv");
    result.table.save_csv(&csv).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "path_length_m.q").unwrap();
    let want = result
        .table
        .column("path_length_m.q")
        .unwrap()
        .as_f64()
        .unwrap();
    // Parameter values that are arrays are quoted TOML in one cell; count fields naively only
    // up to the first quoted cell by reading the numeric column from the right.
    let from_right = header.len() - col;
    for (row, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let got: f64 = cells[cells.len() - from_right].parse().unwrap();
        assert_eq!(got.to_bits(), want[row].to_bits(), "row {row}: {line}");
    }
    let figure = coop_sweep::plot::draw(&result.table, &spec.plots[0], "gain", dir.path()).unwrap();
    let bytes = std::fs::read(&figure).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"), "{}", figure.display());
    assert!(
        bytes.len() > 10_000,
        "a near-empty figure: {} bytes",
        bytes.len()
    );
}
