//! DFG 2D-1 on a coarse level (issue #3): C_D, C_L and Δp within a loose tolerance that the
//! report's finer levels tighten (there: 1e−4, 1e−3, 1e−4).

use eulerfsi_harness::suites::dfg::solve_level;

#[test]
fn dfg_2d1_level_2_is_close_to_the_reference() {
    let v = solve_level(2, "faer+sc", None, false).expect("level 2 solves");
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(rel(v.cd, 5.57953523384) < 5e-3, "C_D = {}", v.cd);
    assert!(rel(v.cl, 0.010618948146) < 0.1, "C_L = {}", v.cl);
    assert!(rel(v.dp, 0.11752016697) < 5e-3, "Δp = {}", v.dp);
}
