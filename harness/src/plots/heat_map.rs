//! A scalar field on a regular grid as a heat map with a titled colour bar (the velocity
//! magnitude around the DFG cylinder), axes labelled, an obstacle drawn as its exact circle.
//!
//! The field is shown in [`BANDS`] colour bands (as a filled contour plot): neighbouring
//! samples of a row in the same band become one rectangle, which keeps a finely sampled
//! field a small SVG.

use plotters::prelude::*;

/// Colour bands of the map (and of the colour bar).
pub const BANDS: usize = 24;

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

/// The band of `v / vmax` (0 … BANDS − 1).
fn band(v: f64, vmax: f64) -> usize {
    ((v / vmax * BANDS as f64).floor().max(0.0) as usize).min(BANDS - 1)
}

/// The colour of band `b`: the map at the band's middle.
fn band_colour(b: usize) -> RGBColor {
    colour_map((b as f64 + 0.5) / BANDS as f64)
}

/// Runs of equal band in one row: (first, last, band), NaN samples left out.
fn runs(row: &[f64], vmax: f64) -> Vec<(usize, usize, usize)> {
    let mut out: Vec<(usize, usize, usize)> = Vec::new();
    for (i, v) in row.iter().enumerate() {
        if !v.is_finite() {
            continue;
        }
        let b = band(*v, vmax);
        match out.last_mut() {
            Some(last) if last.2 == b && last.1 + 1 == i => last.1 = i,
            _ => out.push((i, i, b)),
        }
    }
    out
}

/// What a heat map shows: the field's name (title of the colour bar, e.g. `|u_h|`), a
/// caption, the axis names, and obstacles as (centre, radius) circles drawn exactly.
#[derive(Debug, Clone)]
pub struct HeatMap<'a> {
    pub name: &'a str,
    pub caption: String,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub circles: Vec<([f64; 2], f64)>,
}

/// The heat map of a non-negative field on the regular grid `x` × `y` with `nx` × `ny`
/// points, `values` row-major with y outer (NaN: outside the domain, drawn white). `None`
/// for a grid of the wrong size or a field that is zero.
pub fn magnitude_svg(
    map: &HeatMap,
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
    let width = 820u32;
    let bar_w = 110u32;
    let height = ((width - bar_w - 70) as f64 * (y[1] - y[0]) / (x[1] - x[0])) as u32 + 110;
    let mut svg = String::new();
    let mut circles_px = Vec::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        let (main, bar) = root.split_horizontally(width - bar_w);
        let mut chart = ChartBuilder::on(&main)
            .caption(
                format!("{}, max {vmax:.3}", map.caption),
                ("sans-serif", 16),
            )
            .margin(8)
            .x_label_area_size(44)
            .y_label_area_size(58)
            .build_cartesian_2d(x[0]..x[1], y[0]..y[1])
            .ok()?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(map.x_label)
            .y_desc(map.y_label)
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .ok()?;
        chart
            .draw_series((0..ny).flat_map(|j| {
                runs(&values[j * nx..(j + 1) * nx], vmax)
                    .into_iter()
                    .map(move |(i0, i1, b)| {
                        let cy = y[0] + j as f64 * dy;
                        // sample i covers [x_i − dx/2, x_i + dx/2], clipped to the domain
                        let xa = (x[0] + (i0 as f64 - 0.5) * dx).max(x[0]);
                        let xb = (x[0] + (i1 as f64 + 0.5) * dx).min(x[1]);
                        Rectangle::new(
                            [
                                (xa, (cy - 0.5 * dy).max(y[0])),
                                (xb, (cy + 0.5 * dy).min(y[1])),
                            ],
                            band_colour(b).filled(),
                        )
                    })
            }))
            .ok()?;
        let (px, py) = chart.plotting_area().get_pixel_range();
        let sx = (px.end - px.start) as f64 / (x[1] - x[0]);
        let sy = (py.end - py.start) as f64 / (y[1] - y[0]);
        for &([cx, cy], r) in &map.circles {
            circles_px.push((
                px.start as f64 + (cx - x[0]) * sx,
                py.end as f64 - (cy - y[0]) * sy,
                r * sx,
                r * sy,
            ));
        }
        // colour bar, in the same bands, titled with the field's name
        let mut cb = ChartBuilder::on(&bar)
            .caption(map.name, ("sans-serif", 14))
            .margin_top(14)
            .margin_bottom(52)
            .margin_right(50)
            .margin_left(8)
            .y_label_area_size(0)
            .right_y_label_area_size(40)
            .build_cartesian_2d(0.0..1.0, 0.0..vmax)
            .ok()?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style(("sans-serif", 11))
            .draw()
            .ok()?;
        cb.draw_series((0..BANDS).map(|k| {
            let (a, b) = (k as f64 / BANDS as f64, (k + 1) as f64 / BANDS as f64);
            Rectangle::new([(0.0, a * vmax), (1.0, b * vmax)], band_colour(k).filled())
        }))
        .ok()?;
        root.present().ok()?;
    }
    // the obstacles as exact ellipses in pixels (plotters would round the radius)
    for (cx, cy, rx, ry) in circles_px {
        let e = format!(
            "<ellipse cx=\"{cx:.2}\" cy=\"{cy:.2}\" rx=\"{rx:.2}\" ry=\"{ry:.2}\" fill=\"#FFFFFF\" \
             stroke=\"#505050\" stroke-width=\"1.2\"/>\n"
        );
        let i = svg.rfind("</svg>").unwrap_or(svg.len());
        svg.insert_str(i, &e);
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
    fn runs_merge_equal_bands_and_skip_nan() {
        let row = [0.0, 0.01, 0.5, 0.51, f64::NAN, 0.52, 1.0];
        assert_eq!(
            runs(&row, 1.0),
            vec![(0, 1, 0), (2, 3, 12), (5, 5, 12), (6, 6, 23)]
        );
    }

    #[test]
    fn labelled_axes_colour_bar_title_and_circle() {
        let (nx, ny) = (71, 41);
        let mut v = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = (0.7 * i as f64 / 70.0, 0.41 * j as f64 / 40.0);
                let r = ((x - 0.2f64).powi(2) + (y - 0.2f64).powi(2)).sqrt();
                v.push(if r < 0.05 { f64::NAN } else { y * (0.41 - y) });
            }
        }
        let map = HeatMap {
            name: "|u_h|",
            caption: "velocity".into(),
            x_label: "x",
            y_label: "y",
            circles: vec![([0.2, 0.2], 0.05)],
        };
        let svg = magnitude_svg(&map, &[0.0, 0.7], &[0.0, 0.41], (nx, ny), &v).unwrap();
        assert!(svg.contains("\n|u_h|\n"), "colour bar title");
        assert!(
            svg.contains("\nx\n") && svg.contains("\ny\n"),
            "axis labels"
        );
        assert_eq!(svg.matches("<ellipse").count(), 1);
        // merged runs: far fewer rectangles than samples
        assert!(svg.matches("<rect").count() < nx * ny / 4);
    }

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
