//! [`PlotRecorder`]: a [`RunObserver`] that keeps a decimated history of a run in memory and
//! draws the figures into a directory when the run finishes.

use std::path::{Path, PathBuf};

use coop_output::AtomicFile;

use super::figures;
use super::history::Series;
use super::{PlotError, FIGURE_FILES};
use coop_engine::observe::{AgentSample, EdgeSample, RunMeta, RunObserver};

/// Sim time between kept samples (s): 10 ms resolves the paper's transients (about 1 s).
pub const PLOT_INTERVAL_S: f64 = 0.01;

/// Duration assumed when the hint is not a positive finite number (s).
const DEFAULT_DURATION_S: f64 = 10.0;
/// Longest duration preallocated for; longer runs halve their resolution in place (s).
const MAX_PREALLOCATED_S: f64 = 3600.0;
/// Outline points preallocated per agent (base, joints, tip of a 3-link arm fit easily).
const OUTLINE_POINTS: usize = 16;

/// What is kept of one agent. Row layout: z (l values), q (n values), storage (J).
#[derive(Debug)]
pub(crate) struct AgentHistory {
    pub name: String,
    pub model: String,
    pub method: String,
    pub n: usize,
    pub l: usize,
    pub series: Series,
    pub first_outline: Vec<[f64; 2]>,
    pub last_outline: Vec<[f64; 2]>,
    pub seen: bool,
}

impl AgentHistory {
    pub(crate) fn z_col(&self, k: usize) -> usize {
        k
    }
    pub(crate) fn q_col(&self, j: usize) -> usize {
        self.l + j
    }
    pub(crate) fn storage_col(&self) -> usize {
        self.l + self.n
    }
}

/// What is kept of one edge. Row layout: error (m), ledger (J).
#[derive(Debug)]
pub(crate) struct EdgeHistory {
    pub label: String,
    pub series: Series,
}

pub(crate) const EDGE_ERROR: usize = 0;
pub(crate) const EDGE_LEDGER: usize = 1;

/// Draws `paths.png`, `coordinates.png`, `consensus_error.png`, `joints.png` and `energy.png`
/// into its directory on `finish`. Each figure is drawn into a partial file beside its target
/// and renamed into place when whole (an existing figure is never left half drawn);
/// [`PlotRecorder::prepare`] creates those files up front, to learn before a run that the
/// directory cannot be written.
pub struct PlotRecorder {
    dir: PathBuf,
    outputs: Vec<AtomicFile>,
    rows: usize,
    pub(crate) scenario: String,
    pub(crate) agents: Vec<AgentHistory>,
    pub(crate) edges: Vec<EdgeHistory>,
    error: Option<PlotError>,
}

impl PlotRecorder {
    /// Plots into `dir` (created on finish). `expected_duration_s` sizes the history up front;
    /// it is a hint: a longer run still plots, at a coarser resolution.
    pub fn new(dir: impl AsRef<Path>, expected_duration_s: f64) -> Self {
        let duration = if expected_duration_s.is_finite() && expected_duration_s > 0.0 {
            expected_duration_s.min(MAX_PREALLOCATED_S)
        } else {
            DEFAULT_DURATION_S
        };
        Self {
            dir: dir.as_ref().to_path_buf(),
            outputs: Vec::new(),
            rows: (duration / PLOT_INTERVAL_S).ceil() as usize + 2,
            scenario: String::new(),
            agents: Vec::new(),
            edges: Vec::new(),
            error: None,
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Creates the directory and a partial file for every figure: fails now if they cannot be
    /// written. `write_figures` does this itself when it was not done.
    pub fn prepare(&mut self) -> Result<(), PlotError> {
        if !self.outputs.is_empty() {
            return Ok(());
        }
        std::fs::create_dir_all(&self.dir).map_err(|source| PlotError::CreateDir {
            path: self.dir.clone(),
            source,
        })?;
        let outputs = FIGURE_FILES
            .iter()
            .map(|name| AtomicFile::create(self.dir.join(name)))
            .collect::<Result<Vec<_>, _>>()?;
        self.outputs = outputs;
        Ok(())
    }

    /// Draws every figure; returns the files written. A figure that fails does not stop the
    /// others; the error names every figure not written.
    pub fn write_figures(&mut self) -> Result<Vec<PathBuf>, PlotError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        for a in &mut self.agents {
            a.series.close();
        }
        for e in &mut self.edges {
            e.series.close();
        }
        self.prepare()?;
        let mut written = Vec::with_capacity(FIGURE_FILES.len());
        let mut failed = Vec::new();
        let outputs = std::mem::take(&mut self.outputs);
        for (index, out) in outputs.into_iter().enumerate() {
            let target = out.path().to_path_buf();
            // The encoder writes by path: into the partial file, which commit then renames.
            match figures::draw(self, index, out.temp_path(), &target) {
                Ok(()) => match out.commit() {
                    Ok(()) => written.push(target),
                    Err(e) => failed.push(PlotError::Output(e)),
                },
                Err(e) => failed.push(e),
            }
        }
        match failed.len() {
            0 => Ok(written),
            1 => Err(failed.pop().expect("one error")),
            _ => Err(PlotError::Several(failed)),
        }
    }

    fn fail(&mut self, e: PlotError) {
        self.error.get_or_insert(e);
    }
}

impl RunObserver for PlotRecorder {
    fn start(&mut self, meta: &RunMeta) -> Result<(), coop_engine::observe::ObserverError> {
        self.scenario = meta.scenario.clone();
        self.agents = meta
            .agents
            .iter()
            .map(|a| AgentHistory {
                name: a.name.clone(),
                model: a.model.clone(),
                method: a.method.clone(),
                n: a.n,
                l: a.l,
                series: Series::new(a.l + a.n + 1, PLOT_INTERVAL_S, self.rows),
                first_outline: Vec::with_capacity(OUTLINE_POINTS),
                last_outline: Vec::with_capacity(OUTLINE_POINTS),
                seen: false,
            })
            .collect();
        let name = |i: usize| {
            meta.agents.get(i).map(|a| a.name.as_str()).ok_or_else(|| {
                PlotError::BadMeta(format!(
                    "edge names agent index {i}, but the run has {} agents",
                    meta.agents.len()
                ))
            })
        };
        self.edges = Vec::with_capacity(meta.edges.len());
        for e in &meta.edges {
            let label = format!("{}–{}", name(e.a)?, name(e.b)?);
            self.edges.push(EdgeHistory {
                label,
                series: Series::new(2, PLOT_INTERVAL_S, self.rows),
            });
        }
        Ok(())
    }

    fn agent(&mut self, index: usize, s: &AgentSample<'_>) {
        let Some(a) = self.agents.get_mut(index) else {
            let count = self.agents.len();
            self.fail(PlotError::UnknownChannel {
                kind: "agent",
                index,
                count,
            });
            return;
        };
        let (l, n) = (a.l, a.n);
        a.series.offer(s.t_s, |row| {
            let (z, rest) = row.split_at_mut(l);
            let (q, storage) = rest.split_at_mut(n);
            copy_padded(z, s.z);
            copy_padded(q, s.q);
            storage[0] = s.storage_j;
        });
        if !a.seen {
            a.first_outline.extend_from_slice(s.outline);
            a.seen = true;
        }
        a.last_outline.clear();
        a.last_outline.extend_from_slice(s.outline);
    }

    fn edge(&mut self, index: usize, s: &EdgeSample<'_>) {
        let Some(e) = self.edges.get_mut(index) else {
            let count = self.edges.len();
            self.fail(PlotError::UnknownChannel {
                kind: "edge",
                index,
                count,
            });
            return;
        };
        e.series.offer(s.t_s, |row| {
            row[EDGE_ERROR] = s.error_m;
            row[EDGE_LEDGER] = s.ledger_j;
        });
    }

    fn finish(&mut self) -> Result<(), coop_engine::observe::ObserverError> {
        self.write_figures()?;
        Ok(())
    }
}

/// Copies what fits; a short sample leaves NaN (not plotted) rather than stale values.
fn copy_padded(dst: &mut [f64], src: &[f64]) {
    for (k, d) in dst.iter_mut().enumerate() {
        *d = src.get(k).copied().unwrap_or(f64::NAN);
    }
}
