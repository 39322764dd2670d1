//! Quantities against time on linear axes: several curves on one chart (the solid area of
//! the cylinder-shear runs), or two quantities stacked (C_D and C_L).

use plotters::prelude::*;

use super::{PALETTE, SIZE};

/// (label, points) of one curve.
pub type Curve = (String, Vec<(f64, f64)>);

/// A linear-axes line chart.
pub fn line_chart(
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

/// Two quantities against t, one above the other, each `(name, values)` on its own axis,
/// captioned `<name> against t (<what>)` (e.g. C_D and C_L of the unsteady DFG suite,
/// `what` = `level 2`). `None` without samples or when the lengths differ.
pub fn two_histories_svg(
    t: &[f64],
    top: (&str, &[f64]),
    bottom: (&str, &[f64]),
    what: &str,
) -> Option<String> {
    let (top_name, cd) = top;
    let (bottom_name, cl) = bottom;
    if t.is_empty() || t.len() != cd.len() || t.len() != cl.len() {
        return None;
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (SIZE.0, SIZE.1 + 120)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let (top, bottom) = root.split_vertically((SIZE.1 + 120) / 2);
        let (t0, t1) = (t[0], *t.last()?);
        for (area, values, name, colour) in [
            (&top, cd, top_name, PALETTE[0]),
            (&bottom, cl, bottom_name, PALETTE[3]),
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
                .caption(format!("{name} against t ({what})"), ("sans-serif", 16))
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
