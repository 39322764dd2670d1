//! Interface curves of the solid on [−1, 1]² with equal axes, one colour per group (a
//! time, a level, a parameter value); the legend in its own column right of the square,
//! parameter groups (`G=4`) in numeric order.

use plotters::prelude::*;

use super::{draw_legend, legend_width, numeric_label_order, LegendEntry, LegendKind, PALETTE};

/// Size of the square charts in pixels.
pub const SQUARE: (u32, u32) = (560, 560);

/// Polylines as JSON, `[{"closed": …, "points": [[x, y], …]}, …]`: how the interface
/// snapshots are stored (a scene's `<scene>-interfaces.json`, `meta.interfaces` of the
/// area table and the two-particle suites).
pub fn polylines_json(lines: &[eulerfsi::solid::interface::Polyline]) -> serde_json::Value {
    serde_json::Value::Array(
        lines
            .iter()
            .map(|l| {
                serde_json::json!({
                    "closed": l.closed,
                    "points": l.points.iter().map(|p| serde_json::json!([p[0], p[1]])).collect::<Vec<_>>(),
                })
            })
            .collect(),
    )
}

/// (label, polylines) of one group of interface curves drawn in one colour.
pub type CurveGroup = (String, Vec<Vec<(f64, f64)>>);

/// Interface curves on [−1, 1]² with equal axes; one colour per labelled group.
pub fn interface_chart(title: &str, groups: &[CurveGroup]) -> Result<String, String> {
    let mut groups = groups.to_vec();
    numeric_label_order(&mut groups);
    let entries: Vec<LegendEntry> = groups
        .iter()
        .enumerate()
        .map(|(k, (label, _))| LegendEntry {
            label: label.clone(),
            color: PALETTE[k % PALETTE.len()],
            kind: LegendKind::Line(None),
        })
        .collect();
    let legend_w = legend_width(&entries);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (SQUARE.0 + legend_w, SQUARE.1)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (square, legend_area) = root.split_horizontally(SQUARE.0);
        let mut chart = ChartBuilder::on(&square)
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
            .x_label_formatter(&|v| super::linear_tick_label(*v, 0.2))
            .y_label_formatter(&|v| super::linear_tick_label(*v, 0.2))
            .label_style(("sans-serif", 12))
            .bold_line_style(RGBColor(230, 230, 230))
            .max_light_lines(0)
            .draw()
            .map_err(|e| e.to_string())?;
        for (k, (_, lines)) in groups.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            for line in lines {
                chart
                    .draw_series(LineSeries::new(line.iter().copied(), color.stroke_width(2)))
                    .map_err(|e| e.to_string())?;
            }
        }
        draw_legend(&legend_area, &entries, 48)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_legend_in_numeric_order() {
        let circle = |r: f64| -> Vec<(f64, f64)> {
            (0..40)
                .map(|k| {
                    let a = k as f64 / 39.0 * std::f64::consts::TAU;
                    (r * a.cos(), r * a.sin())
                })
                .collect()
        };
        let groups: Vec<CurveGroup> = [("G=1", 0.3), ("G=10", 0.5), ("G=4", 0.4)]
            .iter()
            .map(|(l, r)| (l.to_string(), vec![circle(*r)]))
            .collect();
        let svg = interface_chart("sweep", &groups).unwrap();
        let (a, b, c) = (
            svg.find("\nG=1\n").unwrap(),
            svg.find("\nG=4\n").unwrap(),
            svg.find("\nG=10\n").unwrap(),
        );
        assert!(a < b && b < c, "legend order G=1, G=4, G=10");
    }
}
