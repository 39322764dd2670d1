//! The SVG figures of the report, drawn with plotters' SVG backend, one module per kind of
//! chart; none of them knows a suite (the suites pick their figures and hand over the data):
//!
//! * [`loglog`]: error against h and against one measured time, with reference slopes;
//! * [`lines`]: quantities against time on linear axes (areas, forces);
//! * [`interfaces`]: interface curves on equal axes;
//! * [`heat_map`]: a scalar field on a regular grid.
//!
//! Text is left to the SVG viewer (`<text>` elements, no font is embedded or measured), so
//! no font library is needed.

use std::io;
use std::path::Path;

use plotters::prelude::*;

pub mod heat_map;
pub mod interfaces;
pub mod lines;
pub mod loglog;

/// Size of every plot in pixels: readable embedded in a Markdown page.
pub const SIZE: (u32, u32) = (640, 480);

/// Colours (the matplotlib "tab10" set): distinct, and readable when printed.
pub const PALETTE: [RGBColor; 10] = [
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

/// One SVG file written into the report's plot directory.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotFile {
    /// File name inside the directory given to [`write_plots`].
    pub file_name: String,
    /// Alt text / caption.
    pub caption: String,
}

/// Writes `svg` to `dir/name` and lists it in `out`, if the chart could be drawn (a chart
/// that plotters could not draw is left out of the report, not fatal).
pub fn save(
    dir: &Path,
    name: String,
    svg: Option<String>,
    caption: String,
    out: &mut Vec<PlotFile>,
) -> io::Result<()> {
    if let Some(svg) = svg {
        std::fs::write(dir.join(&name), svg)?;
        out.push(PlotFile {
            file_name: name,
            caption,
        });
    }
    Ok(())
}

/// Point markers; seven kinds, so that with the ten colours of [`PALETTE`] the pair
/// (colour, marker) of [`series_style`] differs for the first 70 series (7 and 10 are
/// coprime).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
    Diamond,
    Cross,
    InvertedTriangle,
    Plus,
}

pub const MARKERS: [Marker; 7] = [
    Marker::Circle,
    Marker::Triangle,
    Marker::Square,
    Marker::Diamond,
    Marker::Cross,
    Marker::InvertedTriangle,
    Marker::Plus,
];

/// Colour and marker of series `k`: colour `k mod 10`, marker `k mod 7`, so that two series
/// among the first 70 never share both (Chinese remainder theorem).
pub fn series_style(k: usize) -> (RGBColor, Marker) {
    (PALETTE[k % PALETTE.len()], MARKERS[k % MARKERS.len()])
}

/// The grey of reference lines (slopes, published values): beneath the data, never one of
/// the data's colours.
pub const REFERENCE_GREY: RGBColor = RGBColor(110, 110, 110);

/// A marker of radius about `r` pixels centred at `(x, y)` (pixels of `area`).
pub fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    (x, y): (i32, i32),
    marker: Marker,
    color: RGBColor,
    r: i32,
) -> Result<(), String> {
    let fill = color.filled();
    let stroke = color.stroke_width(2);
    let poly = |pts: Vec<(i32, i32)>| Polygon::new(pts, fill);
    let res = match marker {
        Marker::Circle => area.draw(&Circle::new((x, y), r, fill)),
        Marker::Square => area.draw(&Rectangle::new([(x - r, y - r), (x + r, y + r)], fill)),
        Marker::Triangle => area.draw(&poly(vec![
            (x, y - r - 1),
            (x - r - 1, y + r),
            (x + r + 1, y + r),
        ])),
        Marker::InvertedTriangle => area.draw(&poly(vec![
            (x, y + r + 1),
            (x - r - 1, y - r),
            (x + r + 1, y - r),
        ])),
        Marker::Diamond => area.draw(&poly(vec![
            (x, y - r - 1),
            (x + r + 1, y),
            (x, y + r + 1),
            (x - r - 1, y),
        ])),
        Marker::Cross => area
            .draw(&PathElement::new(
                vec![(x - r, y - r), (x + r, y + r)],
                stroke,
            ))
            .and_then(|_| {
                area.draw(&PathElement::new(
                    vec![(x - r, y + r), (x + r, y - r)],
                    stroke,
                ))
            }),
        Marker::Plus => area
            .draw(&PathElement::new(
                vec![(x - r - 1, y), (x + r + 1, y)],
                stroke,
            ))
            .and_then(|_| {
                area.draw(&PathElement::new(
                    vec![(x, y - r - 1), (x, y + r + 1)],
                    stroke,
                ))
            }),
    };
    res.map_err(|e| e.to_string())
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegendKind {
    /// A solid line, with the series' marker if it has one.
    Line(Option<Marker>),
    /// A dashed line (reference slopes and values).
    Dashed,
    /// A filled band (a published interval).
    Band,
}

/// One line of a legend.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    pub label: String,
    pub color: RGBColor,
    pub kind: LegendKind,
}

/// Pixels per character of the 13 px sans-serif legend text (an estimate: the SVG leaves
/// the font to the viewer, none is measured here).
const CHAR_PX: u32 = 7;

/// The width a legend of `entries` needs beside a chart.
pub fn legend_width(entries: &[LegendEntry]) -> u32 {
    let chars = entries
        .iter()
        .map(|e| e.label.chars().count())
        .max()
        .unwrap_or(0) as u32;
    40 + CHAR_PX * chars + 12
}

/// A legend drawn in its own area beside the chart (never over the data), entries from the
/// top at `top` pixels, 18 pixels apart.
pub fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[LegendEntry],
    top: i32,
) -> Result<(), String> {
    let font = ("sans-serif", 13).into_font();
    for (k, e) in entries.iter().enumerate() {
        let y = top + 18 * k as i32;
        let c = e.color;
        let r = match e.kind {
            LegendKind::Line(marker) => area
                .draw(&PathElement::new(vec![(4, y), (30, y)], c.stroke_width(2)))
                .map_err(|e| e.to_string())
                .and_then(|_| match marker {
                    Some(m) => draw_marker(area, (17, y), m, c, 4),
                    None => Ok(()),
                }),
            LegendKind::Dashed => area
                .draw(&PathElement::new(vec![(4, y), (12, y)], c.stroke_width(1)))
                .and_then(|_| {
                    area.draw(&PathElement::new(vec![(16, y), (24, y)], c.stroke_width(1)))
                })
                .and_then(|_| {
                    area.draw(&PathElement::new(vec![(28, y), (32, y)], c.stroke_width(1)))
                })
                .map_err(|e| e.to_string()),
            LegendKind::Band => area
                .draw(&Rectangle::new(
                    [(4, y - 5), (30, y + 5)],
                    c.mix(0.25).filled(),
                ))
                .map_err(|e| e.to_string()),
        };
        r?;
        area.draw(&Text::new(
            e.label.clone(),
            (38, y - 7),
            font.clone().color(&BLACK),
        ))
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The ticks of a log axis over `[lo, hi]`: labelled ones at every decade (and at 2 and 5
/// times a decade when the range spans less than two decades, at every integer multiple
/// below half a decade), the other integer multiples of a decade as unlabelled grid lines.
/// Returns (labelled, unlabelled), ascending, no value twice.
pub fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && lo.is_finite() && hi.is_finite()) {
        return (Vec::new(), Vec::new());
    }
    let decades = (hi / lo).log10();
    let labelled_multiples: &[u32] = if decades < 0.5 {
        &[1, 2, 3, 4, 5, 6, 7, 8, 9]
    } else if decades < 2.0 {
        &[1, 2, 5]
    } else {
        &[1]
    };
    // A very wide range labels every second decade only, so that labels never crowd (a
    // 360-pixel axis has room for 14 labels).
    let decade_step = if decades > 14.0 { 2 } else { 1 };
    let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let (mut major, mut minor) = (Vec::new(), Vec::new());
    for e in e0..=e1 {
        for m in 1..=9u32 {
            let v = tick_value(m, e);
            // a tolerance so that the range ends (padded data) keep their ticks exactly
            if v < lo * (1.0 - 1e-9) || v > hi * (1.0 + 1e-9) {
                continue;
            }
            if labelled_multiples.contains(&m) && (m != 1 || e.rem_euclid(decade_step) == 0) {
                major.push(v);
            } else {
                minor.push(v);
            }
        }
    }
    (major, minor)
}

/// m·10^e computed from the decimal text, so that 0.1 is the same double as the literal.
fn tick_value(m: u32, e: i32) -> f64 {
    format!("{m}e{e}").parse().unwrap_or(f64::NAN)
}

/// The label of a log-axis tick: fixed notation from 0.01 to 1000 (`0.05`, `1`, `200`),
/// `2e-4`/`1e6` outside; empty for a non-positive value.
pub fn log_tick_label(v: f64) -> String {
    if !(v > 0.0 && v.is_finite()) {
        return String::new();
    }
    // the decimal exponent and mantissa of the value as printed with 6 digits
    let s = format!("{v:.5e}");
    let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
    let e: i32 = e.parse().unwrap_or(0);
    let m: f64 = m.parse().unwrap_or(v);
    let m_text = {
        let t = format!("{m:.5}");
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    if (-2..=3).contains(&e) {
        let decimals = (-(e as i64)).max(0) as usize + m_text.split('.').nth(1).map_or(0, str::len);
        let t = format!("{v:.decimals$}");
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    } else {
        format!("{m_text}e{e}")
    }
}

/// The label of a linear-axis tick with the decimals the tick spacing `step` needs; never
/// `-0` (`-0.0` rounds to `0`).
pub fn linear_tick_label(v: f64, step: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let decimals = if step > 0.0 && step.is_finite() {
        (-(step.log10().floor()) as i64).clamp(0, 10) as usize
    } else {
        2
    };
    let t = format!("{v:.decimals$}");
    if t.starts_with('-') && t[1..].chars().all(|c| c == '0' || c == '.') {
        t[1..].to_string()
    } else {
        t
    }
}

/// The finest tick spacing plotters may choose for about `n` ticks over `[lo, hi]` (1, 2 or
/// 5 times a power of ten, at least half the even spacing: plotters allows up to twice the
/// ticks asked for), for the decimals of [`linear_tick_label`].
pub fn linear_step(lo: f64, hi: f64, n: usize) -> f64 {
    let raw = (hi - lo).abs() / n.max(1) as f64;
    if !(raw > 0.0 && raw.is_finite()) {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= 0.5 * raw)
        .unwrap_or(10.0 * p)
}

/// Adds a polyline with sub-pixel coordinates (pixels of the whole SVG) to a finished SVG
/// document, after everything drawn so far: plotters rounds every point to whole pixels,
/// which turns a densely sampled curve into a staircase.
pub fn append_polyline(svg: &mut String, points: &[(f64, f64)], color: RGBColor, width: f64) {
    if points.len() < 2 {
        return;
    }
    let pts: Vec<String> = points
        .iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .map(|(x, y)| format!("{x:.2},{y:.2}"))
        .collect();
    let element = format!(
        "<polyline fill=\"none\" stroke=\"#{:02x}{:02x}{:02x}\" stroke-width=\"{width}\" \
         stroke-linejoin=\"round\" points=\"{}\"/>\n",
        color.0,
        color.1,
        color.2,
        pts.join(" ")
    );
    match svg.rfind("</svg>") {
        Some(i) => svg.insert_str(i, &element),
        None => svg.push_str(&element),
    }
}

/// Sorts labels of the form `name=value` (or `name = value`) by their numeric value where
/// every label has one (G = 1, 4, 10, not 1, 10, 4), keeping the order otherwise.
pub fn numeric_label_order<T>(items: &mut [(String, T)]) {
    let value = |s: &str| -> Option<f64> { s.rsplit('=').next()?.trim().parse().ok() };
    if items.iter().all(|(l, _)| value(l).is_some()) {
        items.sort_by(|a, b| {
            value(&a.0)
                .unwrap_or(0.0)
                .total_cmp(&value(&b.0).unwrap_or(0.0))
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_styles_are_distinct_pairs() {
        let styles: Vec<(RGBColor, Marker)> = (0..13).map(series_style).collect();
        for i in 0..styles.len() {
            for j in 0..i {
                assert_ne!(styles[i], styles[j], "series {i} and {j} look alike");
            }
        }
    }

    #[test]
    fn log_ticks_at_every_decade_no_duplicates() {
        // seven decades: every decade labelled, the multiples 2..9 as grid lines
        let (major, minor) = log_ticks(3e-7, 0.4);
        assert_eq!(major, vec![1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1]);
        assert!(minor.contains(&2e-6) && minor.contains(&0.3) && !minor.contains(&0.5));
        let labels: Vec<String> = major.iter().map(|v| log_tick_label(*v)).collect();
        assert_eq!(labels, ["1e-6", "1e-5", "1e-4", "1e-3", "0.01", "0.1"]);
        // h from 0.0078 to 0.25 (1.5 decades): 1, 2, 5 labelled, each label once
        let (major, _) = log_ticks(0.0055, 0.35);
        let labels: Vec<String> = major.iter().map(|v| log_tick_label(*v)).collect();
        assert_eq!(labels, ["0.01", "0.02", "0.05", "0.1", "0.2"]);
        // a narrow range: every integer multiple
        let (major, _) = log_ticks(2.5, 6.5);
        assert_eq!(major, vec![3.0, 4.0, 5.0, 6.0]);
        // eight decades: still every one; twenty: every second
        let (major, _) = log_ticks(1e-8, 1.0);
        assert_eq!(major.len(), 9);
        let (major, _) = log_ticks(1e-20, 1.0);
        assert_eq!(major.len(), 11);
    }

    #[test]
    fn tick_labels() {
        assert_eq!(log_tick_label(0.1), "0.1");
        assert_eq!(log_tick_label(0.09999999999), "0.1");
        assert_eq!(log_tick_label(0.05), "0.05");
        assert_eq!(log_tick_label(200.0), "200");
        assert_eq!(log_tick_label(2e-4), "2e-4");
        assert_eq!(log_tick_label(1e6), "1e6");
        assert_eq!(linear_tick_label(-0.0, 0.05), "0.00");
        assert_eq!(linear_tick_label(-1e-17, 0.05), "0.00");
        assert_eq!(linear_tick_label(-0.15, 0.05), "-0.15");
        assert_eq!(linear_tick_label(4.0, 2.0), "4");
        assert_eq!(linear_step(-0.3, 0.15, 10), 0.05);
        // t from 0 to 5.05: plotters ticks every 0.5, which needs a decimal
        assert_eq!(linear_tick_label(1.5, linear_step(0.0, 5.05, 10)), "1.5");
    }

    #[test]
    fn sweep_labels_sort_by_value() {
        let mut v = vec![
            ("G=1".to_string(), ()),
            ("G=10".into(), ()),
            ("G=4".into(), ()),
        ];
        numeric_label_order(&mut v);
        let l: Vec<&str> = v.iter().map(|x| x.0.as_str()).collect();
        assert_eq!(l, ["G=1", "G=4", "G=10"]);
        let mut w = vec![("b".to_string(), ()), ("a".into(), ())];
        numeric_label_order(&mut w);
        assert_eq!(w[0].0, "b", "non-numeric labels keep their order");
    }

    #[test]
    fn polyline_keeps_sub_pixels() {
        let mut svg = "<svg></svg>".to_string();
        append_polyline(&mut svg, &[(1.25, 2.5), (3.0, 4.375)], PALETTE[0], 1.5);
        assert!(svg.contains("points=\"1.25,2.50 3.00,4.38\""), "{svg}");
        assert!(svg.ends_with("</svg>"));
    }
}
