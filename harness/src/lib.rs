//! The verification and benchmark harness of eulerfsi: the suites, the report writer,
//! the comparison of two runs, and the `eulerfsi` binary.

pub mod results;
pub mod suites;
