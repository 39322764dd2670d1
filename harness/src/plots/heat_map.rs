//! A scalar field on a regular grid as a heat map with a colour bar (the velocity
//! magnitude around the DFG cylinder).

use plotters::prelude::*;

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

/// The heat map of a non-negative field on the regular grid `x` × `y` with `nx` × `ny`
/// points, `values` row-major with y outer (NaN: outside the domain, drawn white), captioned
/// `<name> (<what>, max …)`. `None` for a grid of the wrong size or a field that is zero.
pub fn magnitude_svg(
    name: &str,
    what: &str,
    x: &[f64],
    y: &[f64],
    (nx, ny): (usize, usize),
    values: &[f64],
) -> Option<String> {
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
                format!("{name} ({what}, max {vmax:.3})"),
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

/// One panel of a [`category_map_svg`]: values on a grid of categories, `nx` × `ny` with
/// `values` and `marks` row-major, y outer.
#[derive(Debug, Clone, PartialEq)]
pub struct CategoryPanel {
    pub title: String,
    pub x_labels: Vec<String>,
    pub y_labels: Vec<String>,
    /// In [0, 1]; exactly 1: the top category (drawn in its own colour); None: no data.
    pub values: Vec<Option<f64>>,
    /// A short text in each cell (empty: none).
    pub marks: Vec<String>,
}

/// The colour of a [`CategoryPanel`] value: the colour map below 1, a distinct light green
/// at exactly 1 (the stability map's "ran to T").
fn category_colour(v: f64) -> RGBColor {
    if v >= 1.0 {
        RGBColor(170, 230, 160)
    } else {
        colour_map(0.9 * v)
    }
}

/// Panels of categorical heat maps side by side (`columns` per row of panels) with one
/// colour bar from 0 to 1 labelled `bar_low`, `bar_mid` (at ½) and `bar_top` (the colour of
/// exactly 1). `None` when there is no panel or a panel's sizes do not match.
pub fn category_map_svg(
    title: &str,
    (x_name, y_name): (&str, &str),
    panels: &[CategoryPanel],
    columns: usize,
    (bar_low, bar_mid, bar_top): (&str, &str, &str),
) -> Option<String> {
    if panels.is_empty() || columns == 0 {
        return None;
    }
    for p in panels {
        let n = p.x_labels.len() * p.y_labels.len();
        if n == 0 || p.values.len() != n || p.marks.len() != n {
            return None;
        }
    }
    let columns = columns.min(panels.len());
    let rows = panels.len().div_ceil(columns);
    let (panel_w, panel_h) = (330u32, 270u32);
    let (width, height) = (panel_w * columns as u32 + 110, panel_h * rows as u32 + 40);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let root = root.titled(title, ("sans-serif", 16)).ok()?;
        let (main, bar) = root.split_horizontally(width - 110);
        let areas = main.split_evenly((rows, columns));
        for (p, area) in panels.iter().zip(&areas) {
            let (nx, ny) = (p.x_labels.len(), p.y_labels.len());
            let (xl, yl) = (p.x_labels.clone(), p.y_labels.clone());
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, ("sans-serif", 13))
                .margin(6)
                .x_label_area_size(34)
                .y_label_area_size(48)
                .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
                .ok()?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(nx * 2 + 1)
                .y_labels(ny * 2 + 1)
                .x_label_formatter(&|v: &f64| {
                    let i = (v - 0.5).round();
                    if (v - 0.5 - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < xl.len() {
                        xl[i as usize].clone()
                    } else {
                        String::new()
                    }
                })
                .y_label_formatter(&|v: &f64| {
                    let i = (v - 0.5).round();
                    if (v - 0.5 - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < yl.len() {
                        yl[i as usize].clone()
                    } else {
                        String::new()
                    }
                })
                .x_desc(x_name)
                .y_desc(y_name)
                .label_style(("sans-serif", 11))
                .axis_desc_style(("sans-serif", 12))
                .draw()
                .ok()?;
            chart
                .draw_series((0..ny).flat_map(|j| {
                    (0..nx).filter_map(move |i| {
                        p.values[j * nx + i].map(|v| {
                            Rectangle::new(
                                [(i as f64, j as f64), (i as f64 + 1.0, j as f64 + 1.0)],
                                category_colour(v).filled(),
                            )
                        })
                    })
                }))
                .ok()?;
            chart
                .draw_series((0..ny).flat_map(|j| {
                    (0..nx).map(move |i| {
                        Rectangle::new(
                            [(i as f64, j as f64), (i as f64 + 1.0, j as f64 + 1.0)],
                            BLACK.mix(0.3).stroke_width(1),
                        )
                    })
                }))
                .ok()?;
            chart
                .draw_series((0..ny).flat_map(|j| {
                    (0..nx).filter_map(move |i| {
                        let m = &p.marks[j * nx + i];
                        let light = p.values[j * nx + i].is_some_and(|v| v < 0.45);
                        (!m.is_empty()).then(|| {
                            Text::new(
                                m.clone(),
                                (i as f64 + 0.5, j as f64 + 0.5),
                                ("sans-serif", 10)
                                    .into_font()
                                    .color(if light { &WHITE } else { &BLACK })
                                    .pos(plotters::style::text_anchor::Pos::new(
                                        plotters::style::text_anchor::HPos::Center,
                                        plotters::style::text_anchor::VPos::Center,
                                    )),
                            )
                        })
                    })
                }))
                .ok()?;
        }
        // colour bar: 0 … 1 below the top category, which has its own box
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(60)
            .margin_right(70)
            .y_label_area_size(0)
            .build_cartesian_2d(0.0..1.0, 0.0..1.12)
            .ok()?;
        let steps = 64;
        cb.draw_series((0..steps).map(|k| {
            let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                category_colour(0.5 * (a + b)).filled(),
            )
        }))
        .ok()?;
        cb.draw_series(std::iter::once(Rectangle::new(
            [(0.0, 1.04), (1.0, 1.12)],
            category_colour(1.0).filled(),
        )))
        .ok()?;
        let label = |text: &str, y: f64| {
            Text::new(text.to_string(), (1.15, y), ("sans-serif", 11).into_font())
        };
        cb.draw_series([
            label(bar_low, 0.0),
            label(bar_mid, 0.5),
            label(bar_top, 1.08),
        ])
        .ok()?;
        root.present().ok()?;
    }
    Some(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_category_map_draws_its_panels_labels_and_bar() {
        let panel = CategoryPanel {
            title: "thesis, level 3".into(),
            x_labels: vec!["0.1".into(), "0.2".into()],
            y_labels: vec!["0.5".into()],
            values: vec![Some(1.0), Some(0.25)],
            marks: vec![String::new(), "area".into()],
        };
        let svg = category_map_svg(
            "map",
            ("Δt", "v_wall"),
            &[panel.clone(), panel.clone()],
            2,
            ("t = 0", "T/2", "ran to T"),
        )
        .unwrap();
        for text in ["thesis, level 3", "ran to T", "area", "0.2", "v_wall"] {
            assert!(svg.contains(text), "{text}");
        }
        let bad = CategoryPanel {
            values: vec![Some(1.0)],
            ..panel
        };
        assert!(category_map_svg("map", ("x", "y"), &[bad], 1, ("", "", "")).is_none());
        assert!(category_map_svg("map", ("x", "y"), &[], 1, ("", "", "")).is_none());
    }
}
