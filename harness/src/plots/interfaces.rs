//! Interface curves of the solid on [−1, 1]² with equal axes, one colour per group (a
//! time, a level, a parameter value).

use plotters::prelude::*;

use super::PALETTE;

/// Size of the square charts in pixels.
pub const SQUARE: (u32, u32) = (560, 560);

/// (label, polylines) of one group of interface curves drawn in one colour.
pub type CurveGroup = (String, Vec<Vec<(f64, f64)>>);

/// Interface curves on [−1, 1]² with equal axes; one colour per labelled group.
pub fn interface_chart(title: &str, groups: &[CurveGroup]) -> Result<String, String> {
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
