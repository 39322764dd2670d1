//! The figures of the elastic-particle suites (issue #4), after the thesis' Figs. 13–21 and
//! 26–29: solid area and % area loss against time per level, the interface at t = 0, 2, 12
//! per level, the overlay of the levels at maximum stretch (t = 2), and the parameter sweeps
//! overlaid at t = 2.
//!
//! The data come from the suite's `meta.series` (rows `[t, area, area_err_pct, …]` keyed
//! `<formulation>-L<level>` or by sweep value) and `meta.interfaces` (`{key: {"t": [{closed,
//! points}]}}`), so a report can be redrawn from the stored JSON alone.

use std::io;
use std::path::Path;

use plotters::prelude::*;
use serde_json::Value;

use crate::plots::{PlotFile, PALETTE};
use crate::results::SuiteResult;

const SIZE: (u32, u32) = (640, 480);
const SQUARE: (u32, u32) = (560, 560);

/// (label, points) of one curve.
type Curve = (String, Vec<(f64, f64)>);

/// (label, polylines) of one group of interface curves drawn in one colour.
type CurveGroup = (String, Vec<Vec<(f64, f64)>>);

/// Column `col` of every series in `meta.series` against its time column.
fn series_curves(result: &SuiteResult, col: usize) -> Vec<Curve> {
    let Some(Value::Object(series)) = result.meta.get("series") else {
        return Vec::new();
    };
    series
        .iter()
        .map(|(key, rows)| {
            let points = rows
                .as_array()
                .map(|rows| {
                    rows.iter()
                        .filter_map(|r| Some((r.get(0)?.as_f64()?, r.get(col)?.as_f64()?)))
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .collect()
                })
                .unwrap_or_default();
            (key.clone(), points)
        })
        .collect()
}

/// The interface polylines stored for `key` at time `t` (as text, e.g. "2.0").
fn interface(result: &SuiteResult, key: &str, t: &str) -> Vec<Vec<(f64, f64)>> {
    let Some(lines) = result
        .meta
        .get("interfaces")
        .and_then(|i| i.get(key))
        .and_then(|k| k.get(t))
        .and_then(Value::as_array)
    else {
        return Vec::new();
    };
    lines
        .iter()
        .filter_map(|l| {
            let closed = l["closed"].as_bool().unwrap_or(false);
            let mut pts: Vec<(f64, f64)> = l["points"]
                .as_array()?
                .iter()
                .filter_map(|p| Some((p.get(0)?.as_f64()?, p.get(1)?.as_f64()?)))
                .collect();
            if closed {
                if let Some(&first) = pts.first() {
                    pts.push(first);
                }
            }
            Some(pts)
        })
        .collect()
}

fn interface_keys(result: &SuiteResult) -> Vec<String> {
    match result.meta.get("interfaces") {
        Some(Value::Object(m)) => m.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

/// A linear-axes line chart.
fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
    reference: Option<(f64, &str)>,
) -> Result<String, String> {
    let pts = curves.iter().flat_map(|c| c.1.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if let Some((r, _)) = reference {
        y0 = y0.min(r);
        y1 = y1.max(r);
    }
    if x0.partial_cmp(&x1) != Some(std::cmp::Ordering::Less) {
        (x0, x1) = (0.0, 1.0);
    }
    if y0.partial_cmp(&y1) != Some(std::cmp::Ordering::Less) {
        let c = if y0.is_finite() { y0 } else { 0.0 };
        (y0, y1) = (c - 1.0, c + 1.0);
    }
    let pad = 0.05 * (y1 - y0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .bold_line_style(RGBColor(225, 225, 225))
            .max_light_lines(0)
            .draw()
            .map_err(|e| e.to_string())?;
        if let Some((r, label)) = reference {
            let grey = RGBColor(90, 90, 90);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x0, r), (x1, r)],
                    8,
                    5,
                    grey.stroke_width(1),
                ))
                .map_err(|e| e.to_string())?
                .label(label.to_string())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey));
        }
        for (k, (label, points)) in curves.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    points.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Interface curves on [−1, 1]² with equal axes; one colour per labelled group.
fn interface_chart(title: &str, groups: &[CurveGroup]) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SQUARE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(-1.0f64..1.0, -1.0f64..1.0)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("x")
            .y_desc("y")
            .label_style(("sans-serif", 12))
            .bold_line_style(RGBColor(230, 230, 230))
            .max_light_lines(0)
            .draw()
            .map_err(|e| e.to_string())?;
        for (k, (label, lines)) in groups.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            for (i, line) in lines.iter().enumerate() {
                let s = chart
                    .draw_series(LineSeries::new(line.iter().copied(), color.stroke_width(2)))
                    .map_err(|e| e.to_string())?;
                if i == 0 {
                    s.label(label.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn save(
    dir: &Path,
    name: String,
    svg: Result<String, String>,
    caption: String,
    out: &mut Vec<PlotFile>,
) -> io::Result<()> {
    if let Ok(svg) = svg {
        std::fs::write(dir.join(&name), svg)?;
        out.push(PlotFile {
            file_name: name,
            caption,
        });
    }
    Ok(())
}

/// The figures of `area-table` (and of the sweeps, `shear-sweeps`).
pub fn write_particle_plots(
    result: &SuiteResult,
    dir: &Path,
    stem: &str,
) -> io::Result<Vec<PlotFile>> {
    let mut out = Vec::new();
    let exact = std::f64::consts::PI * 0.25;
    match result.suite.as_str() {
        "area-table" => {
            save(
                dir,
                format!("{stem}-area.svg"),
                line_chart(
                    "Solid area against time (thesis Fig. 26)",
                    "t",
                    "area",
                    &series_curves(result, 1),
                    Some((exact, "π/4")),
                ),
                "Solid area against time per formulation and level".into(),
                &mut out,
            )?;
            save(
                dir,
                format!("{stem}-area-loss.svg"),
                line_chart(
                    "Area change against time, % (thesis Fig. 27)",
                    "t",
                    "(A − π/4)/(π/4) [%]",
                    &series_curves(result, 2),
                    Some((0.0, "exact")),
                ),
                "Area change in % against time".into(),
                &mut out,
            )?;
            let keys = interface_keys(result);
            for key in &keys {
                let groups: Vec<CurveGroup> = ["0.0", "2.0", "12.0"]
                    .iter()
                    .map(|t| (format!("t = {t}"), interface(result, key, t)))
                    .filter(|(_, l)| !l.is_empty())
                    .collect();
                save(
                    dir,
                    format!("{stem}-interface-{key}.svg"),
                    interface_chart(&format!("Interface, {key}"), &groups),
                    format!("Interface at t = 0, 2, 12: {key}"),
                    &mut out,
                )?;
            }
            // overlay of the levels at t = 2, per formulation
            let mut formulations: Vec<&str> =
                keys.iter().filter_map(|k| k.split("-L").next()).collect();
            formulations.dedup();
            for f in formulations {
                let groups: Vec<CurveGroup> = keys
                    .iter()
                    .filter(|k| k.starts_with(&format!("{f}-L")))
                    .map(|k| (k.clone(), interface(result, k, "2.0")))
                    .filter(|(_, l)| !l.is_empty())
                    .collect();
                save(
                    dir,
                    format!("{stem}-levels-t2-{f}.svg"),
                    interface_chart(&format!("Interface at t = 2, levels ({f})"), &groups),
                    format!("Interface at maximum stretch, all levels, {f}"),
                    &mut out,
                )?;
            }
        }
        "shear-sweeps" => {
            let keys = interface_keys(result);
            for param in ["nu", "G"] {
                let groups: Vec<CurveGroup> = keys
                    .iter()
                    .filter(|k| k.starts_with(&format!("{param}=")))
                    .map(|k| (k.clone(), interface(result, k, "2.0")))
                    .filter(|(_, l)| !l.is_empty())
                    .collect();
                let fig = if param == "nu" { 28 } else { 29 };
                save(
                    dir,
                    format!("{stem}-{param}.svg"),
                    interface_chart(
                        &format!("Interface at t = 2 for {param} (thesis Fig. {fig})"),
                        &groups,
                    ),
                    format!("Interfaces at maximum stretch for the {param} sweep"),
                    &mut out,
                )?;
            }
        }
        _ => {}
    }
    Ok(out)
}

/// Table 4.1 side by side: per formulation and level, our area and error at t = 0, 2, 12
/// beside the thesis', the shape at maximum stretch and at the end, and the cost of the run
/// (accuracy beside speed).
pub fn area_table_markdown(result: &SuiteResult) -> String {
    let f = |row: &crate::results::Row, k: &str, digits: usize| -> String {
        match row.get(k).and_then(Value::as_f64) {
            Some(v) if v.is_finite() => format!("{v:.digits$}"),
            _ => "—".into(),
        }
    };
    let mut md = String::from(
        "| formulation | level | NDOF | NEL | A(0) | err % (thesis) | A(2) | err % (thesis) | A(12) | err % (thesis) | Taylor D(2) | max \\|r − 0.5\\|(12) / h | wall s | Newton/step | factorisations | factor s | failure |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for row in &result.rows {
        let text = |k: &str| {
            row.get(k).map_or(String::new(), |v| match v {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            })
        };
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} ({}) | {} | {} ({}) | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} |\n",
            text("formulation"),
            text("level"),
            text("ndof"),
            text("nel"),
            f(row, "area_t0", 4),
            f(row, "err_t0_pct", 3),
            f(row, "thesis_err_t0_pct", 2),
            f(row, "area_t2", 4),
            f(row, "err_t2_pct", 3),
            f(row, "thesis_err_t2_pct", 2),
            f(row, "area_t12", 4),
            f(row, "err_t12_pct", 3),
            f(row, "thesis_err_t12_pct", 2),
            f(row, "taylor_d_t2", 3),
            f(row, "radius_dev_t12_over_h", 3),
            f(row, "wall_s", 1),
            f(row, "newton_per_step", 2),
            text("factorisations"),
            f(row, "factor_s", 1),
            crate::format::escape(&text("failure")),
        ));
    }
    md.push('\n');
    md
}
