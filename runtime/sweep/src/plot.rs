//! Figures of a sweep: any report against any numeric parameter, one colour per base scenario
//! (e.g. IDA-PBC and r-PBC), every run a point and the median over the runs sharing an x value a
//! line. Runs without a finite value (never below 1 cm, a diverged run) are counted in the legend.
//! Drawn with plotters and coop-plot's bundled font, like `coop sim --plot`.

use std::error::Error;
use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use crate::spec::PlotSpec;
use crate::table::{Column, Table};
use crate::SweepError;

/// Pixel size of a sweep figure.
pub const SWEEP_FIGURE_SIZE: (u32, u32) = (1000, 700);

const FONT: &str = "sans-serif";
/// Tableau-10, as coop-plot: base 0 blue, base 1 red.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// One base's points and the count of runs without a finite value.
struct Group {
    name: String,
    points: Vec<(f64, f64)>,
    missing: usize,
}

/// Draws `spec.y` against `spec.x` from `table` into `dir/spec.file`.
pub fn draw(
    table: &Table,
    spec: &PlotSpec,
    title: &str,
    dir: &Path,
) -> Result<PathBuf, SweepError> {
    let path = dir.join(&spec.file);
    let fail = |reason: String| SweepError::Plot {
        path: path.clone(),
        reason,
    };
    let numeric = |name: &str| -> Result<Vec<f64>, SweepError> {
        table
            .column(name)
            .ok_or_else(|| fail(format!("the table has no column {name:?}")))?
            .as_f64()
            .ok_or_else(|| fail(format!("{name:?} is not numeric")))
    };
    let xs = numeric(&spec.x)?;
    let ys = numeric(&spec.y)?;
    let bases = match table.column("base") {
        Some(Column::Text(b)) => b.clone(),
        _ => vec![String::new(); xs.len()],
    };
    let mut groups: Vec<Group> = Vec::new();
    for ((x, y), base) in xs.iter().zip(&ys).zip(&bases) {
        let i = match groups.iter().position(|g| g.name == *base) {
            Some(i) => i,
            None => {
                groups.push(Group {
                    name: base.clone(),
                    points: Vec::new(),
                    missing: 0,
                });
                groups.len() - 1
            }
        };
        let usable = x.is_finite() && y.is_finite() && (!spec.log_y || *y > 0.0);
        if usable {
            groups[i].points.push((*x, *y));
        } else {
            groups[i].missing += 1;
        }
    }
    coop_plot::ensure_font().map_err(|e| fail(e.to_string()))?;
    let x_range = padded(
        groups.iter().flat_map(|g| g.points.iter().map(|p| p.0)),
        false,
    );
    let y_range = padded(
        groups.iter().flat_map(|g| g.points.iter().map(|p| p.1)),
        spec.log_y,
    );
    let result = if spec.log_y {
        chart(&path, title, spec, &groups, x_range, y_range.log_scale())
    } else {
        chart(&path, title, spec, &groups, x_range, y_range)
    };
    result.map_err(|e| fail(e.to_string()))?;
    Ok(path)
}

fn chart<Y>(
    path: &Path,
    title: &str,
    spec: &PlotSpec,
    groups: &[Group],
    x: std::ops::Range<f64>,
    y: Y,
) -> Result<(), Box<dyn Error>>
where
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let root = BitMapBackend::new(path, SWEEP_FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(spec.x.as_str())
        .y_desc(spec.y.as_str())
        .axis_desc_style((FONT, 18))
        .label_style((FONT, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for (k, g) in groups.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(
                g.points
                    .iter()
                    .map(|&p| Circle::new(p, 3, color.mix(0.45).filled())),
            )?
            .label(if g.missing > 0 {
                format!("{} ({} without a value)", g.name, g.missing)
            } else {
                g.name.clone()
            })
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
        chart.draw_series(LineSeries::new(medians(&g.points), color.stroke_width(2)))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font((FONT, 15))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    root.present()?;
    Ok(())
}

/// The median y of each distinct x, in x order.
fn medians(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut out = Vec::new();
    let mut start = 0;
    while start < sorted.len() {
        let x = sorted[start].0;
        let end = start + sorted[start..].iter().take_while(|p| p.0 == x).count();
        let ys = &sorted[start..end];
        let n = ys.len();
        let median = if n % 2 == 1 {
            ys[n / 2].1
        } else {
            0.5 * (ys[n / 2 - 1].1 + ys[n / 2].1)
        };
        out.push((x, median));
        start = end;
    }
    // A random draw has (almost) no repeated x: the "median line" would zig-zag through every
    // point, so draw it only when x values repeat.
    if out.len() * 2 > points.len() {
        out.clear();
    }
    out
}

/// Smallest to largest value, padded; a log axis pads by a factor.
fn padded(values: impl Iterator<Item = f64>, log: bool) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return if log { 0.1..1.0 } else { 0.0..1.0 };
    }
    if log {
        return (lo / 1.5)..(hi * 1.5);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_per_repeated_x() {
        let m = medians(&[
            (1.0, 3.0),
            (0.0, 1.0),
            (1.0, 1.0),
            (0.0, 2.0),
            (1.0, 2.0),
            (0.0, 9.0),
        ]);
        assert_eq!(m, vec![(0.0, 2.0), (1.0, 2.0)]);
        assert!(medians(&[(0.0, 1.0), (1.0, 2.0)]).is_empty());
    }
}
