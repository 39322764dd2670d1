//! The SVG figures of the report, drawn with plotters' SVG backend, one module per kind of
//! chart; none of them knows a suite (the suites pick their figures and hand over the data):
//!
//! * [`loglog`]: error against h and against CPU time, with reference slopes;
//! * [`lines`]: quantities against time on linear axes (areas, forces);
//! * [`interfaces`]: interface curves on equal axes;
//! * [`heat_map`]: a scalar field on a regular grid.
//!
//! Text is left to the SVG viewer (`<text>` elements, no font is embedded or measured), so
//! no font library is needed.

use std::io;
use std::path::Path;

use plotters::style::RGBColor;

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
