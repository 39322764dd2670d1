//! Insta snapshots of the MMS convergence tables, rounded to 3 significant digits:
//! a change of the discretisation's numbers shows up as a snapshot diff.
//! Update deliberately with `cargo insta review` (or INSTA_UPDATE=always) and say why.

use eulerfsi_harness::report::convergence_table_markdown;
use eulerfsi_harness::suites::mms::{self, FlowKind, MmsConfig};
use eulerfsi_harness::suites::Levels;

fn table(kind: FlowKind) -> String {
    let mut cfg = MmsConfig::new(kind);
    cfg.levels = Levels { first: 2, last: 4 };
    cfg.repeats = 1;
    let r = mms::run(&cfg).expect("suite runs");
    convergence_table_markdown(&r, 3)
}

#[test]
fn mms_stokes_convergence_table() {
    insta::assert_snapshot!("mms_stokes_levels_2_4", table(FlowKind::Stokes));
}

#[test]
fn mms_ns_convergence_table() {
    insta::assert_snapshot!("mms_ns_levels_2_4", table(FlowKind::NavierStokes));
}
