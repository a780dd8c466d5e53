//! The five figures, drawn from a [`PlotRecorder`]'s history with plotters' bitmap backend.

use std::error::Error;
use std::path::Path;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::font;
use super::recorder::{AgentHistory, PlotRecorder, EDGE_ERROR, EDGE_LEDGER};
use super::PlotError;

/// Pixel size of `paths.png`.
pub const PATHS_SIZE: (u32, u32) = (900, 800);
/// Pixel size of every other figure.
pub const FIGURE_SIZE: (u32, u32) = (1000, 750);
/// The files `PlotRecorder` writes, in order.
pub const FIGURE_FILES: [&str; 5] = [
    "paths.png",
    "coordinates.png",
    "consensus_error.png",
    "joints.png",
    "energy.png",
];

type DrawResult = Result<(), Box<dyn Error>>;
type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

const FONT: &str = "sans-serif";
const TITLE_PX: u32 = 26;
const PANEL_TITLE_PX: u32 = 20;
const DESC_PX: u32 = 18;
const LABEL_PX: u32 = 15;
/// Width kept right of a time panel for its legend (px).
const LEGEND_W: u32 = 130;

/// Tableau-10: agent i is drawn in colour i in every figure (blue, red first like the paper).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

const COORD_NAMES: [&str; 3] = ["x", "y", "z"];

/// Draws figure `index` of [`FIGURE_FILES`] into the file at `into` (a partial file that the
/// caller renames to `target`, the name errors give).
pub(crate) fn draw(
    rec: &PlotRecorder,
    index: usize,
    into: &Path,
    target: &Path,
) -> Result<(), PlotError> {
    font::ensure_registered()?;
    let figures: [fn(&PlotRecorder, &Path) -> DrawResult; 5] =
        [paths, coordinates, consensus_error, joints, energy];
    figures[index](rec, into).map_err(|e| PlotError::Draw {
        path: target.to_path_buf(),
        reason: e.to_string(),
    })
}

fn title(rec: &PlotRecorder, what: &str) -> String {
    if rec.scenario.is_empty() {
        what.to_owned()
    } else {
        format!("{}: {what}", rec.scenario)
    }
}

/// A curve of a time panel.
struct Line {
    label: String,
    color: RGBColor,
    points: Vec<(f64, f64)>,
}

/// Smallest and largest finite value, padded; a flat or empty series still gets a range.
fn padded_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.06 * span
    } else if lo != 0.0 {
        0.1 * lo.abs()
    } else {
        1.0
    };
    (lo - pad)..(hi + pad)
}

fn end_time(lines: &[Line]) -> f64 {
    let t = lines
        .iter()
        .filter_map(|l| l.points.last().map(|p| p.0))
        .fold(0.0, f64::max);
    if t > 0.0 {
        t
    } else {
        1.0
    }
}

/// One panel of curves over time. `refs` are labelled horizontal reference lines.
fn time_panel<Y>(
    area: &Area<'_>,
    panel_title: &str,
    y_desc: &str,
    y: Y,
    lines: &[Line],
    refs: &[(f64, &str)],
) -> DrawResult
where
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let t_end = end_time(lines);
    let mut chart = ChartBuilder::on(area)
        .caption(panel_title, (FONT, PANEL_TITLE_PX))
        .margin(12)
        // Room for the legend right of the axes, where it hides no curve.
        .margin_right(LEGEND_W + 12)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_end, y)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(y_desc)
        .axis_desc_style((FONT, DESC_PX))
        .label_style((FONT, LABEL_PX))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let grey = RGBColor(110, 110, 110);
    for &(value, _) in refs {
        chart.draw_series(DashedLineSeries::new(
            [(0.0, value), (t_end, value)],
            8,
            6,
            grey.stroke_width(1),
        ))?;
    }
    for line in lines {
        chart.draw_series(LineSeries::new(
            line.points.iter().copied(),
            line.color.stroke_width(2),
        ))?;
    }

    // The legend, right of the axes: curves first, then the dashed reference lines.
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    let (bx, by) = area.get_base_pixel();
    let (x0, mut y) = (xs.end + 14 - bx, ys.start + 4 - by);
    for line in lines {
        let style = line.color.stroke_width(2);
        area.draw(&PathElement::new(
            vec![(x0, y + 8), (x0 + 22, y + 8)],
            style,
        ))?;
        area.draw(&Text::new(
            line.label.as_str(),
            (x0 + 28, y),
            (FONT, LABEL_PX),
        ))?;
        y += 22;
    }
    for &(_, label) in refs {
        let style = grey.stroke_width(1);
        area.draw(&PathElement::new(vec![(x0, y + 8), (x0 + 8, y + 8)], style))?;
        area.draw(&PathElement::new(
            vec![(x0 + 14, y + 8), (x0 + 22, y + 8)],
            style,
        ))?;
        area.draw(&Text::new(label, (x0 + 28, y), (FONT, LABEL_PX)))?;
        y += 22;
    }
    Ok(())
}

fn linear_panel(area: &Area<'_>, panel_title: &str, y_desc: &str, lines: &[Line]) -> DrawResult {
    let y = padded_range(lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)));
    time_panel(area, panel_title, y_desc, y, lines, &[])
}

/// End-effector paths in the plane with the arm outlines at start (faded) and end (Fig. 4a,b).
fn paths(rec: &PlotRecorder, path: &Path) -> DrawResult {
    let root = BitMapBackend::new(path, PATHS_SIZE).into_drawing_area();
    root.fill(&WHITE)?;

    let planar = |a: &AgentHistory| a.l >= 2;
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for a in rec.agents.iter().filter(|a| planar(a)) {
        for (x, y) in a.series.pair(a.z_col(0), a.z_col(1)) {
            xs.push(x);
            ys.push(y);
        }
        for p in a.first_outline.iter().chain(&a.last_outline) {
            xs.push(p[0]);
            ys.push(p[1]);
        }
    }
    // Equal scale on both axes, so arm links keep their lengths: widen the shorter span to the
    // plotting area's aspect (pixels left after margins, labels and caption).
    let (plot_w, plot_h) = (
        PATHS_SIZE.0 as f64 - 40.0 - 80.0,
        PATHS_SIZE.1 as f64 - 40.0 - 50.0 - 45.0,
    );
    let xr = padded_range(xs.iter().copied());
    let yr = padded_range(ys.iter().copied());
    let scale = ((xr.end - xr.start) / plot_w).max((yr.end - yr.start) / plot_h);
    let (cx, cy) = ((xr.start + xr.end) / 2.0, (yr.start + yr.end) / 2.0);
    let (hx, hy) = (scale * plot_w / 2.0, scale * plot_h / 2.0);

    let mut chart = ChartBuilder::on(&root)
        .caption(title(rec, "end-effector paths"), (FONT, TITLE_PX))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((cx - hx)..(cx + hx), (cy - hy)..(cy + hy))?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .axis_desc_style((FONT, DESC_PX))
        .label_style((FONT, LABEL_PX))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;

    for (i, a) in rec.agents.iter().enumerate().filter(|(_, a)| planar(a)) {
        let c = color(i);
        for (outline, alpha) in [(&a.first_outline, 0.3), (&a.last_outline, 1.0)] {
            let style = c.mix(alpha).stroke_width(4);
            chart.draw_series(LineSeries::new(outline.iter().map(|p| (p[0], p[1])), style))?;
            chart.draw_series(
                outline
                    .iter()
                    .map(|p| Circle::new((p[0], p[1]), 5, c.mix(alpha).filled())),
            )?;
        }
        let style = c.stroke_width(2);
        let label = format!("{} ({})", a.name, a.method);
        chart
            .draw_series(LineSeries::new(
                a.series.pair(a.z_col(0), a.z_col(1)),
                style,
            ))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        // Start: hollow ring; end: filled dot.
        let mut points = a.series.pair(a.z_col(0), a.z_col(1));
        if let Some(first) = points.next() {
            let last = points.last().unwrap_or(first);
            chart.draw_series([
                Circle::new(first, 7, c.stroke_width(2)),
                Circle::new(last, 4, c.filled()),
            ])?;
        }
    }
    let grey = RGBColor(90, 90, 90);
    for (label, alpha) in [("arm at t = 0 (faded)", 0.3), ("arm at end", 1.0)] {
        let style = grey.mix(alpha).stroke_width(4);
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, LABEL_PX))
        .draw()?;
    root.present()?;
    Ok(())
}

/// The cooperative coordinates over time, one panel per component (Fig. 4c, 5c).
fn coordinates(rec: &PlotRecorder, path: &Path) -> DrawResult {
    let root = BitMapBackend::new(path, FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(&title(rec, "end-effector coordinates"), (FONT, TITLE_PX))?;
    let components = rec
        .agents
        .iter()
        .map(|a| a.l)
        .max()
        .unwrap_or(0)
        .clamp(1, 3);
    let panels = root.split_evenly((components, 1));
    for (k, panel) in panels.iter().enumerate() {
        let lines: Vec<Line> = rec
            .agents
            .iter()
            .enumerate()
            .filter(|(_, a)| k < a.l)
            .map(|(i, a)| Line {
                label: a.name.clone(),
                color: color(i),
                points: a.series.column(a.z_col(k)).collect(),
            })
            .collect();
        let name = COORD_NAMES[k];
        linear_panel(
            panel,
            &format!("{name} coordinate"),
            &format!("{name} (m)"),
            &lines,
        )?;
    }
    root.present()?;
    Ok(())
}

/// Per-edge formation error |z_a - z_b + z*_ab| on a log scale, with the 1 cm and 1 mm marks.
fn consensus_error(rec: &PlotRecorder, path: &Path) -> DrawResult {
    const REFS: [(f64, &str); 2] = [(1e-2, "1 cm"), (1e-3, "1 mm")];
    let root = BitMapBackend::new(path, FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let (hi, lo) = rec
        .edges
        .iter()
        .flat_map(|e| e.series.column(EDGE_ERROR))
        .map(|(_, v)| v)
        .filter(|&v| v > 0.0)
        .fold((REFS[0].0 * 2.0, REFS[1].0 * 0.5), |(hi, lo), v| {
            (hi.max(v), lo.min(v))
        });
    // Exact zeros (and anything far below the peak) sit on the floor of the axis.
    let lo = lo.max(hi * 1e-12);
    let (lo, hi) = (lo / 1.5, hi * 1.5);
    let lines: Vec<Line> = rec
        .edges
        .iter()
        .enumerate()
        .map(|(k, e)| Line {
            label: e.label.clone(),
            color: color(k + 4),
            points: e
                .series
                .column(EDGE_ERROR)
                .map(|(t, v)| (t, v.max(lo)))
                .collect(),
        })
        .collect();
    time_panel(
        &root,
        &title(rec, "consensus error per edge"),
        "|z_a − z_b + z*_ab| (m)",
        (lo..hi).log_scale(),
        &lines,
        &REFS,
    )?;
    root.present()?;
    Ok(())
}

/// Joint coordinates over time, one panel per agent (Fig. 5d).
fn joints(rec: &PlotRecorder, path: &Path) -> DrawResult {
    let root = BitMapBackend::new(path, FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(&title(rec, "joint coordinates"), (FONT, TITLE_PX))?;
    let panels = root.split_evenly((rec.agents.len().max(1), 1));
    for (a, panel) in rec.agents.iter().zip(panels.iter()) {
        let lines: Vec<Line> = (0..a.n)
            .map(|j| Line {
                label: format!("q{}", j + 1),
                color: color(j + 2),
                points: a.series.column(a.q_col(j)).collect(),
            })
            .collect();
        let unit = if a.model.contains("arm") {
            "q (rad)"
        } else {
            "q (m, rad)"
        };
        linear_panel(panel, &format!("{} ({})", a.name, a.model), unit, &lines)?;
    }
    root.present()?;
    Ok(())
}

/// Closed-loop storage per agent and the channel ledger per edge.
fn energy(rec: &PlotRecorder, path: &Path) -> DrawResult {
    let root = BitMapBackend::new(path, FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(&title(rec, "energy"), (FONT, TITLE_PX))?;
    let panels = root.split_evenly((2, 1));
    let storage: Vec<Line> = rec
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| Line {
            label: a.name.clone(),
            color: color(i),
            points: a.series.column(a.storage_col()).collect(),
        })
        .collect();
    linear_panel(
        &panels[0],
        "closed-loop storage per agent (H_d for IDA-PBC, U for r-PBC)",
        "storage (J)",
        &storage,
    )?;
    let ledger: Vec<Line> = rec
        .edges
        .iter()
        .enumerate()
        .map(|(k, e)| Line {
            label: e.label.clone(),
            color: color(k + 4),
            points: e.series.column(EDGE_LEDGER).collect(),
        })
        .collect();
    linear_panel(
        &panels[1],
        "channel energy ledger per edge",
        "E_ch (J)",
        &ledger,
    )?;
    root.present()?;
    Ok(())
}
