//! Figures of a run as PNG files, like the paper's Figures 4 and 5 ([`PlotRecorder`]).
//!
//! Text is drawn with DejaVu Sans bundled from crates.io (`dejavu`) through plotters' `ab_glyph`
//! backend: no system fonts, fontconfig or freetype needed.

mod figures;
mod font;

/// Registers the bundled font for plotters' "sans-serif" family (idempotent); every figure of
/// coop, including `coop bench --plot`, draws text with it.
pub fn ensure_font() -> Result<(), PlotError> {
    font::ensure_registered()
}
mod history;
mod recorder;

use std::path::PathBuf;

pub use figures::{FIGURE_FILES, FIGURE_SIZE, PATHS_SIZE};
pub use recorder::{PlotRecorder, PLOT_INTERVAL_S};

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot create plot directory {path}: {source}")]
    CreateDir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("plotting: bad run metadata: {0}")]
    BadMeta(String),
    #[error("plotting: sample for {kind} index {index}, but the run has {count}")]
    UnknownChannel {
        kind: &'static str,
        index: usize,
        count: usize,
    },
    #[error("plotting: the bundled font is unusable: {0}")]
    Font(String),
    #[error("drawing {path}: {reason}")]
    Draw { path: PathBuf, reason: String },
    #[error(transparent)]
    Output(#[from] coop_output::OutputError),
    #[error("{}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))]
    Several(Vec<PlotError>),
}
