//! Quantities against time on linear axes: several curves on one chart (the solid area of
//! the cylinder-shear runs), or two quantities stacked (C_D and C_L) with their published
//! intervals. Legends stand in their own column to the right of the chart, never over the
//! data; reference values are grey and dashed, beneath the curves.

use plotters::prelude::*;

use super::{
    append_polyline, draw_legend, legend_width, linear_step, linear_tick_label, LegendEntry,
    LegendKind, PALETTE, REFERENCE_GREY, SIZE,
};

/// (label, points) of one curve.
pub type Curve = (String, Vec<(f64, f64)>);

/// The y range of `values` (and `extra` values that must show), padded by 5 %.
fn padded_range(values: impl Iterator<Item = f64>, extra: &[f64]) -> (f64, f64) {
    let (mut lo, mut hi) = values
        .chain(extra.iter().copied())
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    } else if hi <= lo {
        (lo, hi) = (lo - 1.0, hi + 1.0);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// A linear-axes line chart; `reference` is a value drawn as a grey dashed line beneath
/// the curves.
pub fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
    reference: Option<(f64, &str)>,
) -> Result<String, String> {
    let pts = || curves.iter().flat_map(|c| c.1.iter());
    let (mut x0, mut x1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    if x0.partial_cmp(&x1) != Some(std::cmp::Ordering::Less) {
        (x0, x1) = (0.0, 1.0);
    }
    let extra: Vec<f64> = reference.iter().map(|r| r.0).collect();
    let (y0, y1) = padded_range(pts().map(|p| p.1), &extra);
    let mut entries: Vec<LegendEntry> = curves
        .iter()
        .enumerate()
        .map(|(k, (label, _))| LegendEntry {
            label: label.clone(),
            color: PALETTE[k % PALETTE.len()],
            kind: LegendKind::Line(None),
        })
        .collect();
    if let Some((_, label)) = reference {
        entries.push(LegendEntry {
            label: label.to_string(),
            color: REFERENCE_GREY,
            kind: LegendKind::Dashed,
        });
    }
    let legend_w = legend_width(&entries);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (SIZE.0 + legend_w, SIZE.1)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (chart_area, legend_area) = root.split_horizontally(SIZE.0);
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        let (xs, ys) = (linear_step(x0, x1, 10), linear_step(y0, y1, 10));
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_labels(10)
            .y_labels(10)
            .x_label_formatter(&|v| linear_tick_label(*v, xs))
            .y_label_formatter(&|v| linear_tick_label(*v, ys))
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .bold_line_style(RGBColor(225, 225, 225))
            .max_light_lines(0)
            .draw()
            .map_err(|e| e.to_string())?;
        if let Some((r, _)) = reference {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x0, r), (x1, r)],
                    8,
                    5,
                    REFERENCE_GREY.stroke_width(1),
                ))
                .map_err(|e| e.to_string())?;
        }
        for (k, (_, points)) in curves.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    points.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
        }
        draw_legend(&legend_area, &entries, 48)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// What one panel of [`two_histories_svg`] shows besides its curve: published intervals
/// as bands and reference values as dashed lines, each with its legend label.
#[derive(Debug, Clone, Default)]
pub struct PanelMarks {
    pub bands: Vec<(f64, f64, String)>,
    pub values: Vec<(f64, String)>,
}

/// Two quantities against t, one above the other, each `(name, values, marks)` on its own
/// axis, captioned `<name> against t (<what>)` (e.g. C_D and C_L of the unsteady DFG suite,
/// `what` = `level 2, Δt = 0.0025, every step`). Every sample is drawn, at sub-pixel
/// precision (plotters rounds to whole pixels, which turns a dense curve into stairs).
/// `None` without samples or when the lengths differ.
pub fn two_histories_svg(
    t: &[f64],
    top: (&str, &[f64], &PanelMarks),
    bottom: (&str, &[f64], &PanelMarks),
    what: &str,
) -> Option<String> {
    if t.is_empty() || t.len() != top.1.len() || t.len() != bottom.1.len() {
        return None;
    }
    let (t0, t1) = (t[0], *t.last()?);
    if t1 <= t0 {
        return None;
    }
    let colours = [PALETTE[0], PALETTE[3]];
    let entries: Vec<Vec<LegendEntry>> = [top, bottom]
        .iter()
        .zip(colours)
        .map(|((name, _, marks), colour)| {
            let mut e = vec![LegendEntry {
                label: name.to_string(),
                color: colour,
                kind: LegendKind::Line(None),
            }];
            for (_, _, label) in &marks.bands {
                e.push(LegendEntry {
                    label: label.clone(),
                    color: PALETTE[2],
                    kind: LegendKind::Band,
                });
            }
            for (_, label) in &marks.values {
                e.push(LegendEntry {
                    label: label.clone(),
                    color: REFERENCE_GREY,
                    kind: LegendKind::Dashed,
                });
            }
            e
        })
        .collect();
    let legend_w = entries.iter().map(|e| legend_width(e)).max().unwrap_or(60);
    let height = SIZE.1 + 160;
    let mut curves_px: Vec<(Vec<(f64, f64)>, RGBColor)> = Vec::new();
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (SIZE.0 + legend_w, height)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let (upper, lower) = root.split_vertically(height / 2);
        for ((area, (name, values, marks)), (colour, entries)) in [(&upper, top), (&lower, bottom)]
            .into_iter()
            .zip(colours.into_iter().zip(&entries))
        {
            let (chart_area, legend_area) = area.split_horizontally(SIZE.0);
            let extra: Vec<f64> = marks
                .bands
                .iter()
                .flat_map(|b| [b.0, b.1])
                .chain(marks.values.iter().map(|v| v.0))
                .collect();
            let (lo, hi) = padded_range(values.iter().copied(), &extra);
            let mut chart = ChartBuilder::on(&chart_area)
                .caption(format!("{name} against t ({what})"), ("sans-serif", 15))
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(60)
                .build_cartesian_2d(t0..t1, lo..hi)
                .ok()?;
            let (xs, ys) = (linear_step(t0, t1, 10), linear_step(lo, hi, 10));
            chart
                .configure_mesh()
                .x_desc("t")
                .y_desc(name)
                .x_labels(10)
                .y_labels(10)
                .x_label_formatter(&|v| linear_tick_label(*v, xs))
                .y_label_formatter(&|v| linear_tick_label(*v, ys))
                .label_style(("sans-serif", 12))
                .bold_line_style(RGBColor(225, 225, 225))
                .max_light_lines(0)
                .draw()
                .ok()?;
            for (a, b, _) in &marks.bands {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(t0, *a), (t1, *b)],
                        PALETTE[2].mix(0.25).filled(),
                    )))
                    .ok()?;
            }
            for (v, _) in &marks.values {
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(t0, *v), (t1, *v)],
                        8,
                        5,
                        REFERENCE_GREY.stroke_width(1),
                    ))
                    .ok()?;
            }
            // the pixel map of the plotting area, for the sub-pixel polyline
            let (px, py) = chart.plotting_area().get_pixel_range();
            let (x_of, y_of) = (
                |x: f64| px.start as f64 + (x - t0) / (t1 - t0) * (px.end - px.start) as f64,
                |y: f64| py.end as f64 - (y - lo) / (hi - lo) * (py.end - py.start) as f64,
            );
            curves_px.push((
                t.iter()
                    .zip(values.iter())
                    .map(|(&x, &y)| (x_of(x), y_of(y)))
                    .collect(),
                colour,
            ));
            draw_legend(&legend_area, entries, 40).ok()?;
        }
        root.present().ok()?;
    }
    for (pts, colour) in curves_px {
        append_polyline(&mut svg, &pts, colour, 1.3);
    }
    Some(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_negative_zero_tick_and_legend_beside_the_chart() {
        let curves = vec![
            ("a".to_string(), vec![(0.0, 0.15), (12.0, 0.14)]),
            ("b".to_string(), vec![(0.0, -0.3), (12.0, -0.18)]),
        ];
        let svg = line_chart("t", "t", "%", &curves, Some((0.0, "exact"))).unwrap();
        assert!(
            !svg.contains("-0.0<") && !svg.contains("\n-0.0\n") && !svg.contains("-0.00\n"),
            "{svg}"
        );
        // legend labels sit right of the chart area
        let at = svg.find("\nexact\n").expect("reference in the legend");
        let open = &svg[svg[..at].rfind("<text").unwrap()..at];
        let x: f64 = open
            .split("x=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(x > SIZE.0 as f64, "{x}");
    }

    #[test]
    fn histories_draw_every_sample_with_bands() {
        let t: Vec<f64> = (0..500).map(|k| 0.01 * k as f64).collect();
        let cd: Vec<f64> = t.iter().map(|t| 3.2 + 0.02 * t.sin()).collect();
        let cl: Vec<f64> = t.iter().map(|t| (6.0 * t).sin()).collect();
        let marks = PanelMarks {
            bands: vec![(0.99, 1.01, "interval".into())],
            values: vec![(0.9866, "converged 0.9866".into())],
        };
        let svg = two_histories_svg(
            &t,
            ("C_D", &cd, &PanelMarks::default()),
            ("C_L", &cl, &marks),
            "level 2, Δt = 0.01",
        )
        .unwrap();
        assert!(svg.contains("Δt = 0.01") && svg.contains("converged 0.9866"));
        // the sub-pixel curves (plotters writes its own lines as polylines too)
        let lines: Vec<&str> = svg
            .lines()
            .filter(|l| l.starts_with("<polyline") && l.contains("stroke-linejoin"))
            .collect();
        assert_eq!(lines.len(), 2);
        for l in lines {
            let n = l
                .split("points=\"")
                .nth(1)
                .unwrap()
                .split_whitespace()
                .count();
            assert_eq!(n, 500, "every sample");
        }
    }
}
