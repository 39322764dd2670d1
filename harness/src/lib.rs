//! The verification and benchmark harness of eulerfsi: the suites, the report writer,
//! the comparison of two runs, the scenes, and the `eulerfsi` binary.
//!
//! The modules in layers; each uses only those above it in this list (a test,
//! `tests/tests/module_graph.rs`, holds the graph acyclic):
//!
//! * [`common`]: the error type, the linear solver by name, level ranges, references;
//!   [`progress`]: the progress bar, or timed lines where stderr is not a terminal;
//! * [`results`]: the `SuiteResult` JSON, typed rows and meta, bounds; [`conventions`]
//!   reads its conventions, [`convergence`] groups rows and observes rates, [`mod@format`]
//!   formats numbers for the tables;
//! * [`compare`]: two runs against each other (accuracy may fail, timings never do);
//! * [`plots`]: the SVG figures, one module per kind of chart;
//! * [`setups`]: what suites and scenes both set up (the elastic formulations, the
//!   cylinder-shear scene, the meshes of the unit square);
//! * [`suites`]: the `Suite` trait, every suite registered once, the report profiles;
//! * [`report`]: the report directory (README.md, plots, results/*.json) and the run of a
//!   profile; [`scene`]: scene files and `eulerfsi run`;
//! * [`cli`]: the commands of the binary.

pub mod budget;
pub mod cli;
pub mod common;
pub mod compare;
pub mod conventions;
pub mod convergence;
pub mod format;
pub mod input;
pub mod output;
pub mod plots;
pub mod progress;
pub mod report;
pub mod results;
pub mod scene;
pub mod setups;
pub mod suites;
