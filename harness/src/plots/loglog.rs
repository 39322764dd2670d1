//! The two log–log plots of a convergence suite:
//!
//! * error against h, one line per error column and group, with the theoretical slopes of
//!   `meta.expected_slopes` as grey dashed lines beneath the data, a third of a decade below
//!   the finest point and labelled at their coarse end — a rate that is off shows as a line
//!   that is not parallel to its reference; percentages (`*_pct`) and absolute errors on
//!   separate charts of one figure;
//! * error against one measured time of the row (`wall_s`, else `total_s`; never a sum: the
//!   time columns overlap), named on the axis: accuracy against cost on one chart, which is
//!   what decides between two discretisations or solvers.
//!
//! Legends stand in their own column right of the charts, never over the data; every
//! series has its own (colour, marker) pair; log axes are labelled at every decade (and at
//! 2 and 5 times it on short ranges), with the other multiples as light grid lines.
//!
//! Non-positive or non-finite values cannot be placed on a log axis and are skipped; a
//! suite with no drawable point still gets a (labelled, empty) chart.

use std::io;
use std::path::Path;

use plotters::prelude::*;

use super::{
    draw_legend, draw_marker, legend_width, log_tick_label, log_ticks, save, series_style,
    LegendEntry, LegendKind, Marker, PlotFile, MARKERS, PALETTE, REFERENCE_GREY,
};
use crate::conventions::median_time;
use crate::convergence::groups;
use crate::results::{num, Row, SuiteResult};

/// One series of a chart; `marker: None` is a reference slope (grey, dashed, beneath the
/// data).
#[derive(Debug, Clone)]
struct Line {
    label: String,
    color: RGBColor,
    marker: Option<Marker>,
    points: Vec<(f64, f64)>,
}

/// The lines of one log–log chart and its y label.
#[derive(Debug, Clone)]
struct Panel {
    y_label: String,
    lines: Vec<Line>,
}

fn drawable(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
}

/// Whether an error column is a percentage (`*_pct`): those and absolute errors are never
/// put on one axis.
fn is_percent(column: &str) -> bool {
    column.ends_with("_pct")
}

/// The error columns split by unit: (y label, columns), percentages apart from absolute
/// errors, one entry when all share a unit.
fn error_panels(errors: &[String]) -> Vec<(String, Vec<String>)> {
    let (pct, abs): (Vec<String>, Vec<String>) =
        errors.iter().cloned().partition(|e| is_percent(e));
    match (pct.is_empty(), abs.is_empty()) {
        (false, false) => vec![
            ("error [%]".to_string(), pct),
            ("error (absolute)".to_string(), abs),
        ],
        (false, true) => vec![("error [%]".to_string(), pct)],
        _ => vec![("error".to_string(), abs)],
    }
}

/// The series of `errors` as (label, colour, marker, column, rows), one per group × error
/// column. With up to ten columns and seven groups the colour names the column and the
/// marker the group (one group: the marker follows the column too); beyond, every series
/// gets its own (colour, marker) pair of [`series_style`]. No two series look alike.
fn series_rows<'a>(
    result: &'a SuiteResult,
    errors: &[String],
) -> Vec<(String, RGBColor, Marker, String, Vec<&'a Row>)> {
    let gs = groups(result);
    let semantic = errors.len() <= PALETTE.len() && gs.len() <= MARKERS.len();
    let mut out = Vec::new();
    for (gi, g) in gs.iter().enumerate() {
        for (ci, err) in errors.iter().enumerate() {
            let label = match &g.name {
                Some(name) => format!("{err} ({name})"),
                None => err.clone(),
            };
            let (color, marker) = if !semantic {
                series_style(gi * errors.len() + ci)
            } else if errors.len() == 1 {
                (PALETTE[gi], MARKERS[gi])
            } else if gs.len() == 1 {
                (PALETTE[ci], MARKERS[ci % MARKERS.len()])
            } else {
                (PALETTE[ci], MARKERS[gi])
            };
            out.push((label, color, marker, err.clone(), g.rows.clone()));
        }
    }
    out
}

/// The log–log plot of every error column against `meta.h_column`, with reference slopes;
/// percentages and absolute errors on separate charts stacked in one figure. `None` if the
/// suite has no h column or no error columns.
pub fn error_vs_h_svg(result: &SuiteResult) -> Option<String> {
    let h = result.h_column()?;
    let all_errors = result.error_columns();
    if all_errors.is_empty() {
        return None;
    }
    let mut panels = Vec::new();
    for (y_label, errors) in error_panels(&all_errors) {
        let mut lines = Vec::new();
        for (label, color, marker, err, rows) in series_rows(result, &errors) {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter_map(|r| Some((num(r, &h)?, num(r, &err)?)))
                .filter(drawable)
                .collect();
            lines.push(Line {
                label,
                color,
                marker: Some(marker),
                points,
            });
        }
        let refs = reference_slopes(result, &h, &errors, &lines);
        // references first: drawn beneath the data, listed after it in the legend
        let mut all = refs;
        all.extend(lines);
        panels.push(Panel {
            y_label,
            lines: all,
        });
    }
    let title = format!("{}: error against {h}", result.title());
    // plotters fails only on a bad backend state; such a plot is left out, not fatal.
    render(&title, &h, &panels).ok()
}

/// Reference slopes, anchored at the finest point of their series: per group where
/// `expected_slopes` has `<err>_<group>`, else `<err>` once, on the first group with data.
fn reference_slopes(result: &SuiteResult, h: &str, errors: &[String], lines: &[Line]) -> Vec<Line> {
    let gs = groups(result);
    let mut out = Vec::new();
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
            // a third of a decade below the finest point, so that it does not hide the data
            let shift = 10f64.powf(-1.0 / 3.0);
            out.push(Line {
                label,
                color: REFERENCE_GREY,
                marker: None,
                points: vec![(hc, shift * ef * (hc / hf).powf(slope)), (hf, shift * ef)],
            });
        }
    }
    out
}

/// The one measured time an error-against-cost chart is drawn against, with what it
/// measures: `wall_s` (the whole run of the row) where the suite has it, else `total_s`
/// (the whole level), else the suite's only time column. Never a sum: the time columns of
/// a row overlap (`wall_s` contains assembly, factorisation and solves). `None` for several
/// partial times and no whole one (the level-set suite times its parts apart: no one of
/// them is the cost of every error).
pub fn cost_column(result: &SuiteResult) -> Option<(String, &'static str)> {
    let times = result.time_columns();
    let present = |c: &str| result.rows.iter().any(|r| r.contains_key(c));
    for (c, what) in [
        ("wall_s", "wall-clock time of the whole run"),
        ("total_s", "wall-clock time of the whole level"),
    ] {
        if present(c) {
            return Some((c.to_string(), what));
        }
    }
    match times.as_slice() {
        [only] if present(only) => Some((only.clone(), "measured time")),
        _ => None,
    }
}

/// The log–log plot of every error column against one measured time of the row
/// ([`cost_column`]), named on the axis. `None` if the suite has no h column, no error
/// columns or no such time.
pub fn error_vs_time_svg(result: &SuiteResult) -> Option<String> {
    result.h_column()?;
    let all_errors = result.error_columns();
    if result.time_columns().is_empty() || all_errors.is_empty() {
        return None;
    }
    let (column, what) = cost_column(result)?;
    let panels: Vec<Panel> = error_panels(&all_errors)
        .into_iter()
        .map(|(y_label, errors)| Panel {
            y_label,
            lines: series_rows(result, &errors)
                .into_iter()
                .map(|(label, color, marker, err, rows)| Line {
                    label,
                    color,
                    marker: Some(marker),
                    points: rows
                        .iter()
                        .filter_map(|r| Some((median_time(r, &column)?, num(r, &err)?)))
                        .filter(drawable)
                        .collect(),
                })
                .collect(),
        })
        .collect();
    let x_label = format!("{column} [s]: {what}");
    let title = format!("{}: accuracy against cost", result.title());
    render(&title, &x_label, &panels).ok()
}

/// A log–log chart of named series of (cost, error) points, each with its own colour and
/// marker (accuracy against cost of methods that are not a convergence family, e.g. the
/// reinitialisations). Non-positive or non-finite points are skipped.
pub fn cost_chart_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Option<String> {
    let lines: Vec<Line> = series
        .iter()
        .enumerate()
        .map(|(i, (label, points))| Line {
            label: label.clone(),
            color: PALETTE[i % PALETTE.len()],
            marker: Some(MARKERS[i % MARKERS.len()]),
            points: points.iter().copied().filter(drawable).collect(),
        })
        .collect();
    let panel = Panel {
        y_label: y_label.to_string(),
        lines,
    };
    render(title, x_label, &[panel]).ok()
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
    let time = cost_column(result).map_or("CPU time".to_string(), |(c, _)| format!("`{c}`"));
    save(
        dir,
        format!("{stem}-error-time.svg"),
        error_vs_time_svg(result),
        format!("{}: error against {time}", result.title()),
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
                color: REFERENCE_GREY,
                marker: None,
                points: vec![(x0, y0), (x1, y0 * (x1 / x0).powf(s))],
            });
        }
    }
    let panel = Panel {
        y_label: y_label.to_string(),
        lines,
    };
    render(title, x_label, &[panel]).ok()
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

/// Width of the chart part of a figure; the legend gets its own column to the right.
const CHART_WIDTH: u32 = 600;
/// Height of one chart of a figure.
const PANEL_HEIGHT: u32 = 440;

/// The legend entries of `lines`, data first, then the references.
fn legend_entries(lines: &[Line]) -> Vec<LegendEntry> {
    let drawn = lines.iter().filter(|l| !l.points.is_empty());
    let (refs, data): (Vec<&Line>, Vec<&Line>) = drawn.partition(|l| l.marker.is_none());
    data.into_iter()
        .chain(refs)
        .map(|l| LegendEntry {
            label: l.label.clone(),
            color: l.color,
            kind: match l.marker {
                Some(m) => LegendKind::Line(Some(m)),
                None => LegendKind::Dashed,
            },
        })
        .collect()
}

fn render(title: &str, x_label: &str, panels: &[Panel]) -> Result<String, String> {
    let entries: Vec<Vec<LegendEntry>> = panels.iter().map(|p| legend_entries(&p.lines)).collect();
    let legend_w = entries
        .iter()
        .map(|e| legend_width(e))
        .max()
        .unwrap_or(0)
        .max(60);
    let title_h = 36;
    let n = panels.len().max(1) as u32;
    let size = (CHART_WIDTH + legend_w, title_h + n * PANEL_HEIGHT);
    // one x range for all panels, so that they line up
    let (x0, x1) = log_range(
        panels
            .iter()
            .flat_map(|p| p.lines.iter().flat_map(|l| l.points.iter().map(|q| q.0))),
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (head, body) = root.split_vertically(title_h);
        head.titled(title, ("sans-serif", 18))
            .map_err(|e| e.to_string())?;
        let areas = body.split_evenly((panels.len().max(1), 1));
        for ((panel, area), entries) in panels.iter().zip(&areas).zip(&entries) {
            let (chart_area, legend_area) = area.split_horizontally(CHART_WIDTH);
            let (y0, y1) = log_range(
                panel
                    .lines
                    .iter()
                    .flat_map(|l| l.points.iter().map(|q| q.1)),
            );
            let (xm, xl) = log_ticks(x0, x1);
            let (ym, yl) = log_ticks(y0, y1);
            let mut chart = ChartBuilder::on(&chart_area)
                .margin(12)
                .x_label_area_size(48)
                .y_label_area_size(64)
                .build_cartesian_2d(
                    (x0..x1)
                        .log_scale()
                        .with_key_points(xm)
                        .with_light_points(xl),
                    (y0..y1)
                        .log_scale()
                        .with_key_points(ym)
                        .with_light_points(yl),
                )
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(panel.y_label.as_str())
                .x_label_formatter(&|v| log_tick_label(*v))
                .y_label_formatter(&|v| log_tick_label(*v))
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 15))
                .bold_line_style(RGBColor(215, 215, 215))
                .light_line_style(RGBColor(242, 242, 242))
                .max_light_lines(9)
                .draw()
                .map_err(|e| e.to_string())?;
            if panel.lines.iter().all(|l| l.points.is_empty()) {
                let style = ("sans-serif", 16).into_font().color(&RED);
                chart_area
                    .draw(&Text::new(
                        "no drawable data (missing, zero or NaN values)",
                        (CHART_WIDTH as i32 / 2 - 170, PANEL_HEIGHT as i32 / 2),
                        style,
                    ))
                    .map_err(|e| e.to_string())?;
            }
            // references beneath the data, labelled at their coarse end
            for line in panel.lines.iter().filter(|l| l.marker.is_none()) {
                chart
                    .draw_series(DashedLineSeries::new(
                        line.points.iter().copied(),
                        8,
                        5,
                        line.color.stroke_width(1),
                    ))
                    .map_err(|e| e.to_string())?;
                if let Some(&p) = line.points.iter().max_by(|a, b| a.0.total_cmp(&b.0)) {
                    let (px, py) = chart.backend_coord(&p);
                    let short = line.label.split(' ').next().unwrap_or("");
                    root.draw(&Text::new(
                        short.to_string(),
                        (px + 4, py + 2),
                        ("sans-serif", 11).into_font().color(&REFERENCE_GREY),
                    ))
                    .map_err(|e| e.to_string())?;
                }
            }
            for line in panel.lines.iter().filter(|l| l.marker.is_some()) {
                chart
                    .draw_series(LineSeries::new(
                        line.points.iter().copied(),
                        line.color.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?;
            }
            for line in &panel.lines {
                if let Some(m) = line.marker {
                    for p in &line.points {
                        draw_marker(&root, chart.backend_coord(p), m, line.color, 4)?;
                    }
                }
            }
            draw_legend(&legend_area, entries, 24)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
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
                       "assemble_s": 1e-3 * 4f64.powi(l), "solve_s": 2e-3 * 4f64.powi(l),
                       "total_s": 4e-3 * 4f64.powi(l)})
            })
            .collect();
        let r = suite(rows);
        let a = error_vs_h_svg(&r).unwrap();
        assert!(a.contains("<svg") && a.contains("u_l2 (uniform)") && a.contains("h^3 (u_l2)"));
        let b = error_vs_time_svg(&r).unwrap();
        assert!(b.contains("<svg") && b.contains("total_s [s]"));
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
        // Two partial times and no whole one: no cost to draw against.
        assert!(error_vs_time_svg(&r).is_none());
        let mut one = r.clone();
        one.meta.insert("time_columns".into(), json!(["wall_s"]));
        // the time column declared but not in the row: no chart either
        assert!(error_vs_time_svg(&one).is_none());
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

    /// The x value of every marker circle, by colour, in an SVG written by plotters.
    fn circles(svg: &str) -> Vec<(f64, String)> {
        svg.lines()
            .filter(|l| l.contains("<circle"))
            .filter_map(|l| {
                let attr = |name: &str| {
                    let k = l.find(&format!("{name}=\""))? + name.len() + 2;
                    Some(l[k..].split('"').next()?.to_string())
                };
                Some((attr("cx")?.parse().ok()?, attr("fill")?))
            })
            .collect()
    }

    /// (x, text) of every `<text>` element of an SVG written by plotters.
    fn texts(svg: &str) -> Vec<(f64, String)> {
        let mut out = Vec::new();
        let mut rest = svg;
        while let Some(i) = rest.find("<text") {
            let tail = &rest[i..];
            let x = tail
                .split("x=\"")
                .nth(1)
                .and_then(|t| t.split('"').next())
                .and_then(|t| t.parse().ok())
                .unwrap_or(f64::NAN);
            let body_start = tail.find('>').unwrap() + 1;
            let body_end = tail.find("</text>").unwrap();
            out.push((x, tail[body_start..body_end].trim().to_string()));
            rest = &tail[body_end..];
        }
        out
    }

    #[test]
    fn error_against_time_uses_wall_time_alone() {
        let mut r = SuiteResult::new("area-table");
        r.meta = json!({
            "key_columns": ["level"], "error_columns": ["err_pct"], "h_column": "h",
            "time_columns": ["wall_s", "assemble_s", "factor_s", "solve_s"]
        })
        .as_object()
        .unwrap()
        .clone();
        // wall 10 s contains the other three; their sum with wall would be 20 s
        for (l, wall) in [(3, 1.0), (4, 10.0)] {
            let row = json!({"level": l, "h": 0.5f64.powi(l), "err_pct": 0.1 / l as f64,
                "wall_s": wall, "assemble_s": 0.2 * wall, "factor_s": 0.5 * wall,
                "solve_s": 0.3 * wall});
            r.rows.push(row.as_object().unwrap().clone());
        }
        assert_eq!(cost_column(&r).map(|c| c.0), Some("wall_s".to_string()));
        let svg = error_vs_time_svg(&r).unwrap();
        assert!(svg.contains("wall_s [s]"), "the axis names the time");
        assert!(!svg.contains("assemble_s"), "no sum of overlapping times");
        // the two points are one decade apart on x, as the wall times are (10 s / 1 s);
        // with the sums (2 s, 20 s) too, so check the axis range instead: its first
        // labelled decade is 1, which a sum (starting at 2 s) would have left out
        // the data's two markers (the legend's is right of the chart)
        let xs: Vec<f64> = circles(&svg)
            .iter()
            .map(|c| c.0)
            .filter(|x| *x < CHART_WIDTH as f64)
            .collect();
        assert_eq!(xs.len(), 2);
        let labels: Vec<String> = texts(&svg).into_iter().map(|t| t.1).collect();
        assert!(
            labels.contains(&"1".to_string()) && labels.contains(&"10".to_string()),
            "{labels:?}"
        );
    }

    #[test]
    fn many_series_percent_apart_from_absolute_legend_outside() {
        let mut r = SuiteResult::new("levelset-area");
        let mut errors = vec!["err_t0_pct".to_string()];
        for m in ["none", "brute_force", "implicit", "clipping", "supg", "sd"] {
            errors.push(format!("rot_{m}_area_err_pct"));
            errors.push(format!("rot_{m}_centroid_err"));
        }
        r.meta = json!({"key_columns": ["level"], "error_columns": errors, "h_column": "h",
                        "time_columns": ["area_s"]})
        .as_object()
        .unwrap()
        .clone();
        for l in 3..7 {
            let mut row = json!({"level": l, "h": 2.0 * 0.5f64.powi(l), "area_s": 1e-3 * l as f64});
            for (k, e) in errors.iter().enumerate() {
                row[e] = json!(10f64.powi(-(k as i32 % 5)) / l as f64);
            }
            r.rows.push(row.as_object().unwrap().clone());
        }
        let svg = error_vs_h_svg(&r).unwrap();
        assert!(svg.contains("error [%]") && svg.contains("error (absolute)"));
        // 13 series: their (colour, marker) pairs are all different
        let series = series_rows(&r, &errors);
        for i in 0..series.len() {
            for j in 0..i {
                assert!(
                    (series[i].1, series[i].2) != (series[j].1, series[j].2),
                    "{} and {} look alike",
                    series[i].0,
                    series[j].0
                );
            }
        }
        // every legend label is to the right of the charts, none over the data
        let t = texts(&svg);
        for e in &errors {
            let (x, _) = t
                .iter()
                .find(|(_, s)| s == e)
                .unwrap_or_else(|| panic!("{e} not in legend"));
            assert!(*x > CHART_WIDTH as f64, "{e} at x = {x}");
        }
    }

    #[test]
    fn reference_slopes_are_grey_dashed_and_labelled() {
        let rows = (2..6)
            .map(|l| {
                let h = 0.5f64.powi(l);
                json!({"mesh": "uniform", "level": l, "h": h, "u_l2": h.powi(3), "p_l2": h * h})
            })
            .collect();
        let svg = error_vs_h_svg(&suite(rows)).unwrap();
        let grey = "#6E6E6E";
        assert!(
            svg.contains(&format!("stroke=\"{grey}\""))
                || svg.contains(&format!("stroke=\"{}\"", grey.to_lowercase())),
            "{svg}"
        );
        assert!(svg.contains("h^3 (u_l2)") && svg.contains("h^2 (p_l2)"));
        // drawn before (beneath) the first data line
        let first_ref = svg.find(&format!("stroke=\"{grey}\"")).unwrap();
        let first_data = svg.find("stroke=\"#1F77B4\"").unwrap();
        assert!(first_ref < first_data);
        // the MMS h axis: every label once
        let labels: Vec<String> = texts(&svg).into_iter().map(|t| t.1).collect();
        for t in ["0.1", "0.05", "0.2"] {
            assert!(
                labels.iter().filter(|l| *l == t).count() == 1,
                "{t} not once: {labels:?}"
            );
        }
    }
}
