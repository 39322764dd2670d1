//! The two SVG plots of a convergence suite, drawn with plotters' SVG backend.
//!
//! * error against h (log–log), one line per error column and group, with the theoretical
//!   slopes of `meta.expected_slopes` as dashed lines anchored at the finest point — a rate
//!   that is off shows as a line that is not parallel to its reference;
//! * error against CPU time (the sum of the time columns, log–log): accuracy against cost on
//!   one chart, which is what decides between two discretisations or solvers.
//!
//! Text is left to the SVG viewer (`<text>` elements, no font is embedded or measured), so
//! no font library is needed. Non-positive or non-finite values cannot be placed on a log
//! axis and are skipped; a suite with no drawable point still gets a (labelled, empty) chart.

use std::io;
use std::path::Path;

use plotters::prelude::*;

use crate::conventions::median_time;
use crate::convergence::groups;
use crate::results::{num, Row, SuiteResult};

/// Size of every plot in pixels: readable embedded in a Markdown page.
pub const SIZE: (u32, u32) = (640, 480);

/// Colours (the matplotlib "tab10" set): distinct, and readable when printed.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// One SVG file written by [`write_plots`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlotFile {
    /// File name inside the directory given to [`write_plots`].
    pub file_name: String,
    /// Alt text / caption.
    pub caption: String,
}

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
pub fn write_plots(result: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
    let mut out = Vec::new();
    let h = result.h_column().unwrap_or_default();
    let plots = [
        (
            "error-h",
            error_vs_h_svg(result),
            format!("{}: error against {h}", result.title()),
        ),
        (
            "error-time",
            error_vs_time_svg(result),
            format!("{}: error against CPU time", result.title()),
        ),
    ];
    let extra = [
        (
            "forces",
            force_history_svg(result),
            format!("{}: C_D and C_L against time", result.title()),
        ),
        (
            "velocity",
            velocity_magnitude_svg(result),
            format!("{}: velocity magnitude around the cylinder", result.title()),
        ),
    ];
    for (suffix, svg, caption) in plots.into_iter().chain(extra) {
        if let Some(svg) = svg {
            let file_name = format!("{stem}-{suffix}.svg");
            std::fs::write(dir.join(&file_name), svg)?;
            out.push(PlotFile { file_name, caption });
        }
    }
    // the elastic-particle suites' own figures (areas over time, interfaces)
    out.extend(crate::particle_plots::write_particle_plots(
        result, dir, stem,
    )?);
    Ok(out)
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

fn f64_array(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
        .unwrap_or_default()
}

/// C_D (top) and C_L (bottom) against t from `meta.series = {level, t: [..], cd: [..],
/// cl: [..]}` (the unsteady DFG suite). `None` without a series.
pub fn force_history_svg(result: &SuiteResult) -> Option<String> {
    let s = result.meta.get("series")?;
    let t = f64_array(&s["t"]);
    let cd = f64_array(&s["cd"]);
    let cl = f64_array(&s["cl"]);
    if t.is_empty() || t.len() != cd.len() || t.len() != cl.len() {
        return None;
    }
    let level = s["level"].as_u64().unwrap_or(0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (SIZE.0, SIZE.1 + 120)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let (top, bottom) = root.split_vertically((SIZE.1 + 120) / 2);
        let (t0, t1) = (t[0], *t.last()?);
        for (area, values, name, colour) in [
            (&top, &cd, "C_D", PALETTE[0]),
            (&bottom, &cl, "C_L", PALETTE[3]),
        ] {
            let finite = values.iter().copied().filter(|v| v.is_finite());
            let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
            if !lo.is_finite() {
                return None;
            }
            let pad = 0.05 * (hi - lo).max(1e-12);
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{name} against t (level {level})"),
                    ("sans-serif", 16),
                )
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(60)
                .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
                .ok()?;
            chart
                .configure_mesh()
                .x_desc("t")
                .y_desc(name)
                .label_style(("sans-serif", 12))
                .bold_line_style(RGBColor(225, 225, 225))
                .max_light_lines(0)
                .draw()
                .ok()?;
            chart
                .draw_series(LineSeries::new(
                    t.iter().copied().zip(values.iter().copied()),
                    colour.stroke_width(1),
                ))
                .ok()?;
        }
        root.present().ok()?;
    }
    Some(svg)
}

/// A colour map from 0 (dark blue) over green to 1 (yellow) ("viridis"-like, 5 stops).
fn colour_map(v: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = v * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The heat map of |u| from `meta.velocity_magnitude = {level, x: [x0, x1], y: [y0, y1],
/// nx, ny, values: [row-major, y outer]}` (NaN or null: outside the fluid, drawn white).
pub fn velocity_magnitude_svg(result: &SuiteResult) -> Option<String> {
    let v = result.meta.get("velocity_magnitude")?;
    let (x, y) = (f64_array(&v["x"]), f64_array(&v["y"]));
    let (nx, ny) = (v["nx"].as_u64()? as usize, v["ny"].as_u64()? as usize);
    let values = f64_array(&v["values"]);
    if x.len() != 2 || y.len() != 2 || nx < 2 || ny < 2 || values.len() != nx * ny {
        return None;
    }
    let vmax = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    if vmax <= 0.0 {
        return None;
    }
    let (x, y) = ([x[0], x[1]], [y[0], y[1]]);
    let (dx, dy) = (
        (x[1] - x[0]) / (nx - 1) as f64,
        (y[1] - y[0]) / (ny - 1) as f64,
    );
    let width = 760u32;
    let height = ((width - 140) as f64 * (y[1] - y[0]) / (x[1] - x[0])) as u32 + 90;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let (main, bar) = root.split_horizontally(width - 70);
        let mut chart = ChartBuilder::on(&main)
            .caption(
                format!(
                    "|u| (level {}, max {:.3})",
                    v["level"].as_u64().unwrap_or(0),
                    vmax
                ),
                ("sans-serif", 16),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(44)
            .build_cartesian_2d(x[0]..x[1], y[0]..y[1])
            .ok()?;
        chart
            .configure_mesh()
            .disable_mesh()
            .label_style(("sans-serif", 12))
            .draw()
            .ok()?;
        chart
            .draw_series((0..ny).flat_map(|j| {
                let values = &values;
                (0..nx).filter_map(move |i| {
                    let val = values[j * nx + i];
                    val.is_finite().then(|| {
                        let (cx, cy) = (x[0] + i as f64 * dx, y[0] + j as f64 * dy);
                        Rectangle::new(
                            [
                                (cx - 0.5 * dx, cy - 0.5 * dy),
                                (cx + 0.5 * dx, cy + 0.5 * dy),
                            ],
                            colour_map(val / vmax).filled(),
                        )
                    })
                })
            }))
            .ok()?;
        // colour bar
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(34)
            .margin_bottom(38)
            .margin_right(30)
            .y_label_area_size(0)
            .right_y_label_area_size(34)
            .build_cartesian_2d(0.0..1.0, 0.0..vmax)
            .ok()?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style(("sans-serif", 11))
            .draw()
            .ok()?;
        let steps = 64;
        cb.draw_series((0..steps).map(|k| {
            let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
            Rectangle::new(
                [(0.0, a * vmax), (1.0, b * vmax)],
                colour_map(0.5 * (a + b)).filled(),
            )
        }))
        .ok()?;
        root.present().ok()?;
    }
    Some(svg)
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
