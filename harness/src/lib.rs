//! The verification and benchmark harness of eulerfsi: the suites, the report writer,
//! the comparison of two runs, and the `eulerfsi` binary.
//!
//! * [`results`]: the `SuiteResult` JSON and its conventions ([`conventions`] reads them);
//! * [`convergence`]: groups of rows and observed rates;
//! * [`report`]: the report directory (README.md, SVG plots from [`plots`], results/*.json);
//! * [`compare`]: two runs against each other (accuracy may fail, timings never do);
//! * [`mod@format`]: number formatting of the Markdown tables.

pub mod compare;
pub mod conventions;
pub mod convergence;
pub mod format;
pub mod plots;
pub mod report;
pub mod results;
