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
