//! The report: a directory with `README.md`, the SVG plots and the raw results, written by
//! a report profile.
//!
//! * [`info`]: the header (machine, compiler, commit, date);
//! * [`render`]: the directory from results (tables, rates, plots, the comparison);
//! * [`runner`]: a profile run end to end (`eulerfsi report`).

pub mod info;
pub mod render;
pub mod runner;

pub use info::RunInfo;
pub use render::{convergence_table_markdown, write_report, write_report_with};
