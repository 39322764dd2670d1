//! The two log–log plots of a convergence suite:
//!
//! * error against h, one line per error column and group, with the theoretical slopes of
//!   `meta.expected_slopes` as dashed lines anchored at the finest point — a rate that is
//!   off shows as a line that is not parallel to its reference;
//! * error against CPU time (the sum of the time columns): accuracy against cost on one
//!   chart, which is what decides between two discretisations or solvers.
//!
//! Non-positive or non-finite values cannot be placed on a log axis and are skipped; a
//! suite with no drawable point still gets a (labelled, empty) chart.

use std::io;
use std::path::Path;

use plotters::prelude::*;

use super::{save, PlotFile, PALETTE, SIZE};
use crate::conventions::median_time;
use crate::convergence::groups;
use crate::results::{num, Row, SuiteResult};

#[derive(Debug, Clone, Copy)]
enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
}

const MARKERS: [Marker; 4] = [
    Marker::Circle,
    Marker::Triangle,
    Marker::Square,
    Marker::Cross,
];

#[derive(Debug, Clone)]
struct Line {
    label: String,
    color: RGBColor,
    /// `None` draws a dashed line without markers (reference slopes).
    marker: Option<Marker>,
    points: Vec<(f64, f64)>,
}

fn drawable(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
}

/// The series of a suite as (label, colour, marker, rows) for each group × error column.
fn series_rows(result: &SuiteResult) -> Vec<(String, usize, usize, String, Vec<&Row>)> {
    let errors = result.error_columns();
    let gs = groups(result);
    let mut out = Vec::new();
    for (gi, g) in gs.iter().enumerate() {
        for (ci, err) in errors.iter().enumerate() {
            let label = match &g.name {
                Some(name) => format!("{err} ({name})"),
                None => err.clone(),
            };
            // Colour by error column; with a single error column, by group instead.
            let colour = if errors.len() > 1 { ci } else { gi };
            out.push((label, colour, gi, err.clone(), g.rows.clone()));
        }
    }
    out
}

/// The log–log plot of every error column against `meta.h_column`, with reference slopes.
/// `None` if the suite has no h column or no error columns.
pub fn error_vs_h_svg(result: &SuiteResult) -> Option<String> {
    let h = result.h_column()?;
    let errors = result.error_columns();
    if errors.is_empty() {
        return None;
    }
    let mut lines = Vec::new();
    let mut ref_lines = Vec::new();
    for (label, colour, gi, err, rows) in series_rows(result) {
        let points: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| Some((num(r, &h)?, num(r, &err)?)))
            .filter(drawable)
            .collect();
        lines.push(Line {
            label,
            color: PALETTE[colour % PALETTE.len()],
            marker: Some(MARKERS[gi % MARKERS.len()]),
            points,
        });
    }
    // Reference slopes, anchored at the finest point of their series: per group where
    // `expected_slopes` has `<err>_<group>`, else `<err>` once, on the first group with data.
    let gs = groups(result);
    for (ci, err) in errors.iter().enumerate() {
        let mut generic_done = false;
        for (gi, g) in gs.iter().enumerate() {
            let specific = g
                .name
                .as_ref()
                .and_then(|name| result.expected_slope(&format!("{err}_{name}")));
            let slope = match specific {
                Some(s) => s,
                None if generic_done => continue,
                None => match result.expected_slope(err) {
                    Some(s) => s,
                    None => continue,
                },
            };
            let series = &lines[gi * errors.len() + ci];
            if series.points.is_empty() {
                continue;
            }
            let (hf, ef) = series
                .points
                .iter()
                .copied()
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .expect("non-empty");
            let hc = series.points.iter().map(|p| p.0).fold(hf, f64::max);
            if hc <= hf {
                continue; // a single level: no direction to draw a slope along
            }
            generic_done |= specific.is_none();
            let color = if errors.len() > 1 {
                PALETTE[ci % PALETTE.len()]
            } else if specific.is_some() {
                series.color
            } else {
                BLACK
            };
            let mut label = format!("{h}^{}", slope_text(slope));
            let what: Vec<&str> = [
                (errors.len() > 1).then_some(err.as_str()),
                specific.and(g.name.as_deref()),
            ]
            .into_iter()
            .flatten()
            .collect();
            if !what.is_empty() {
                label = format!("{label} ({})", what.join(", "));
            }
            ref_lines.push(Line {
                label,
                color,
                marker: None,
                points: vec![(hc, ef * (hc / hf).powf(slope)), (hf, ef)],
            });
        }
    }
    lines.extend(ref_lines);
    let title = format!("{}: error against {h}", result.title());
    // plotters fails only on a bad backend state; such a plot is left out, not fatal.
    render(&title, &h, "error", &lines, SeriesLabelPosition::UpperLeft).ok()
}

/// The log–log plot of every error column against the CPU time of the row (the sum of the
/// time columns present in it). `None` if the suite has no h column, no error columns or no
/// time columns.
pub fn error_vs_time_svg(result: &SuiteResult) -> Option<String> {
    result.h_column()?;
    let times = result.time_columns();
    if times.is_empty() || result.error_columns().is_empty() {
        return None;
    }
    let cpu = |r: &Row| -> Option<f64> {
        let ts: Vec<f64> = times.iter().filter_map(|t| median_time(r, t)).collect();
        (!ts.is_empty()).then(|| ts.iter().sum())
    };
    let lines: Vec<Line> = series_rows(result)
        .into_iter()
        .map(|(label, colour, gi, err, rows)| Line {
            label,
            color: PALETTE[colour % PALETTE.len()],
            marker: Some(MARKERS[gi % MARKERS.len()]),
            points: rows
                .iter()
                .filter_map(|r| Some((cpu(r)?, num(r, &err)?)))
                .filter(drawable)
                .collect(),
        })
        .collect();
    let x_label = format!("CPU time [s] ({})", times.join(" + "));
    let title = format!("{}: accuracy against cost", result.title());
    render(
        &title,
        &x_label,
        "error",
        &lines,
        SeriesLabelPosition::UpperRight,
    )
    .ok()
}

/// Writes `<stem>-error-h.svg` and `<stem>-error-time.svg` (those that apply) into `dir`.
pub fn convergence_plots(
    result: &SuiteResult,
    dir: &Path,
    stem: &str,
) -> io::Result<Vec<PlotFile>> {
    let mut out = Vec::new();
    let h = result.h_column().unwrap_or_default();
    save(
        dir,
        format!("{stem}-error-h.svg"),
        error_vs_h_svg(result),
        format!("{}: error against {h}", result.title()),
        &mut out,
    )?;
    save(
        dir,
        format!("{stem}-error-time.svg"),
        error_vs_time_svg(result),
        format!("{}: error against CPU time", result.title()),
        &mut out,
    )?;
    Ok(out)
}

/// A log–log chart of measured series (e.g. time against the number of unknowns), with a
/// dashed reference line x^s for each of `slopes`, anchored at the smallest x of all series
/// (at the median y there, so the lines pass through the data). `None` if plotters fails.
pub fn time_vs_n_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    slopes: &[f64],
) -> Option<String> {
    let mut lines: Vec<Line> = series
        .iter()
        .enumerate()
        .map(|(i, (label, pts))| Line {
            label: label.clone(),
            color: PALETTE[i % PALETTE.len()],
            marker: Some(MARKERS[(i / PALETTE.len()) % MARKERS.len()]),
            points: pts.iter().copied().filter(drawable).collect(),
        })
        .collect();
    let all: Vec<(f64, f64)> = lines.iter().flat_map(|l| l.points.clone()).collect();
    let x0 = all.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let x1 = all.iter().map(|p| p.0).fold(0.0, f64::max);
    if x1 > x0 {
        let mut at_x0: Vec<f64> = all.iter().filter(|p| p.0 == x0).map(|p| p.1).collect();
        at_x0.sort_by(|a, b| a.total_cmp(b));
        let y0 = at_x0[at_x0.len() / 2];
        for &s in slopes {
            lines.push(Line {
                label: format!("N^{}", slope_text(s)),
                color: BLACK,
                marker: None,
                points: vec![(x0, y0), (x1, y0 * (x1 / x0).powf(s))],
            });
        }
    }
    render(
        title,
        x_label,
        y_label,
        &lines,
        SeriesLabelPosition::UpperLeft,
    )
    .ok()
}

fn slope_text(s: f64) -> String {
    if s.fract() == 0.0 {
        format!("{}", s as i64)
    } else {
        format!("{s}")
    }
}

/// A log axis range around positive values, padded by a factor so markers are not on the
/// frame; a single value gets a decade around it.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (0.1, 1.0);
    }
    if hi / lo < 1.5 {
        (lo / 3.0, hi * 3.0)
    } else {
        (lo / 1.4, hi * 1.4)
    }
}

/// Tick labels on a log axis: only at 1, 2 and 5 times a power of ten (`1e-4`, `2e-4`,
/// `0.05`, `1`, `20`), so that labels never crowd; the other grid lines stay unlabelled.
fn tick(v: f64) -> String {
    if v <= 0.0 || !v.is_finite() {
        return String::new();
    }
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    let (m, e) = if (m - 10.0).abs() < 1e-6 {
        (1.0, e + 1.0)
    } else {
        (m, e)
    };
    if (m - m.round()).abs() > 1e-6 || ![1.0, 2.0, 5.0].contains(&m.round()) {
        return String::new();
    }
    let v = m.round() * 10f64.powf(e);
    if (-2.0..=3.0).contains(&e) {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{}e{}", m.round(), e)
    }
}

fn render(
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line],
    legend: SeriesLabelPosition,
) -> Result<String, String> {
    let all: Vec<(f64, f64)> = lines
        .iter()
        .flat_map(|l| l.points.iter().copied())
        .collect();
    let (x0, x1) = log_range(all.iter().map(|p| p.0));
    let (y0, y1) = log_range(all.iter().map(|p| p.1));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .bold_line_style(RGBColor(225, 225, 225))
            .max_light_lines(0)
            .draw()
            .map_err(|e| e.to_string())?;
        if all.is_empty() {
            let style = ("sans-serif", 16).into_font().color(&RED);
            root.draw(&Text::new(
                "no drawable data (missing, zero or NaN values)",
                (SIZE.0 as i32 / 2 - 170, SIZE.1 as i32 / 2),
                style,
            ))
            .map_err(|e| e.to_string())?;
        }
        let mut any_label = false;
        for line in lines.iter().filter(|l| !l.points.is_empty()) {
            let color = line.color;
            any_label = true;
            match line.marker {
                None => {
                    chart
                        .draw_series(DashedLineSeries::new(
                            line.points.iter().copied(),
                            8,
                            5,
                            color.stroke_width(1),
                        ))
                        .map_err(|e| e.to_string())?
                        .label(line.label.clone())
                        .legend(move |(x, y)| {
                            EmptyElement::at((x, y))
                                + PathElement::new(vec![(0, 0), (8, 0)], color.stroke_width(1))
                                + PathElement::new(vec![(12, 0), (20, 0)], color.stroke_width(1))
                        });
                }
                Some(marker) => {
                    let series = chart
                        .draw_series(LineSeries::new(
                            line.points.iter().copied(),
                            color.stroke_width(2),
                        ))
                        .map_err(|e| e.to_string())?
                        .label(line.label.clone());
                    let stroke = color.stroke_width(2);
                    let fill = color.filled();
                    let bar = move |(x, y): (i32, i32)| {
                        EmptyElement::at((x, y)) + PathElement::new(vec![(0, 0), (20, 0)], stroke)
                    };
                    match marker {
                        Marker::Circle => {
                            series.legend(move |p| bar(p) + Circle::new((10, 0), 4, fill));
                        }
                        Marker::Triangle => {
                            series.legend(move |p| bar(p) + TriangleMarker::new((10, 0), 5, fill));
                        }
                        Marker::Square => {
                            series
                                .legend(move |p| bar(p) + Rectangle::new([(6, -4), (14, 4)], fill));
                        }
                        Marker::Cross => {
                            series.legend(move |p| bar(p) + Cross::new((10, 0), 4, stroke));
                        }
                    }
                    draw_markers(&mut chart, &line.points, marker, color)?;
                }
            }
        }
        if any_label {
            chart
                .configure_series_labels()
                .position(legend)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn draw_markers<DB, CT>(
    chart: &mut ChartContext<'_, DB, CT>,
    points: &[(f64, f64)],
    marker: Marker,
    color: RGBColor,
) -> Result<(), String>
where
    DB: DrawingBackend,
    CT: CoordTranslate<From = (f64, f64)>,
{
    let style = color.filled();
    let r = match marker {
        Marker::Circle => chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 4, style)))
            .map(|_| ()),
        Marker::Triangle => chart
            .draw_series(points.iter().map(|&p| TriangleMarker::new(p, 5, style)))
            .map(|_| ()),
        Marker::Square => chart
            .draw_series(
                points
                    .iter()
                    .map(|&p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], style)),
            )
            .map(|_| ()),
        Marker::Cross => chart
            .draw_series(
                points
                    .iter()
                    .map(|&p| Cross::new(p, 4, color.stroke_width(2))),
            )
            .map(|_| ()),
    };
    r.map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn suite(rows: Vec<serde_json::Value>) -> SuiteResult {
        let mut r = SuiteResult::new("mms");
        r.meta = json!({
            "title": "MMS Stokes", "key_columns": ["mesh", "level"],
            "error_columns": ["u_l2", "p_l2"], "time_columns": ["assemble_s", "solve_s"],
            "h_column": "h", "group_column": "mesh",
            "expected_slopes": {"u_l2": 3, "p_l2": 2}
        })
        .as_object()
        .unwrap()
        .clone();
        r.rows = rows
            .into_iter()
            .map(|v| v.as_object().unwrap().clone())
            .collect();
        r
    }

    #[test]
    fn plots_contain_svg_and_labels() {
        let rows = (2..6)
            .map(|l| {
                let h = 0.5f64.powi(l);
                json!({"mesh": "uniform", "level": l, "h": h, "u_l2": h.powi(3), "p_l2": h * h,
                       "assemble_s": 1e-3 * 4f64.powi(l), "solve_s": 2e-3 * 4f64.powi(l)})
            })
            .collect();
        let r = suite(rows);
        let a = error_vs_h_svg(&r).unwrap();
        assert!(a.contains("<svg") && a.contains("u_l2 (uniform)") && a.contains("h^3 (u_l2)"));
        let b = error_vs_time_svg(&r).unwrap();
        assert!(b.contains("<svg") && b.contains("CPU time"));
    }

    #[test]
    fn per_group_reference_slopes() {
        let mut r = SuiteResult::new("theta-order");
        r.meta = json!({
            "key_columns": ["scheme", "dt"], "error_columns": ["u_l2"], "h_column": "dt",
            "group_column": "scheme", "expected_slopes": {"u_l2_be": 1, "u_l2_cn": 2}
        })
        .as_object()
        .unwrap()
        .clone();
        for (s, p) in [("be", 1), ("cn", 2)] {
            for k in 0..4 {
                let dt = 0.1 / 2f64.powi(k);
                let row = json!({"scheme": s, "dt": dt, "u_l2": dt.powi(p)});
                r.rows.push(row.as_object().unwrap().clone());
            }
        }
        let svg = error_vs_h_svg(&r).unwrap();
        assert!(
            svg.contains("dt^1 (be)") && svg.contains("dt^2 (cn)"),
            "{svg}"
        );
    }

    #[test]
    fn robust_to_single_row_nan_zero_and_missing() {
        let r = suite(vec![
            json!({"mesh": "uniform", "level": 2, "h": 0.25, "u_l2": 1e-3}),
        ]);
        assert!(error_vs_h_svg(&r).unwrap().contains("<svg"));
        // No time in the row at all: an empty, labelled chart.
        assert!(error_vs_time_svg(&r).unwrap().contains("no drawable data"));
        let r = suite(vec![
            json!({"mesh": "uniform", "level": 2, "h": 0.25, "u_l2": 0.0, "p_l2": null}),
            json!({"mesh": "uniform", "level": 3, "h": 0.125, "u_l2": -1.0}),
            json!({"mesh": "uniform", "level": 4, "h": "x"}),
        ]);
        assert!(error_vs_h_svg(&r).unwrap().contains("<svg"));
        let mut r = suite(vec![]);
        r.meta.remove("h_column");
        assert!(error_vs_h_svg(&r).is_none());
    }

    #[test]
    fn ticks() {
        assert_eq!(tick(0.001), "1e-3");
        assert_eq!(tick(0.002), "2e-3");
        assert_eq!(tick(0.003), "");
        assert_eq!(tick(0.05), "0.05");
        assert_eq!(tick(0.1), "0.1");
        assert_eq!(tick(0.09999999999), "0.1");
        assert_eq!(tick(1e-7), "1e-7");
        assert_eq!(tick(200.0), "200");
    }
}
