//! DFG 2D-1 on a coarse level (issue #3): C_D, C_L and Δp within a tolerance that the
//! report's level 3 tightens to the 1e−4, 1e−3, 1e−4. Level 2 of the default mesh
//! (28,704 unknowns) measured 6.9e−5, 2.1e−3 and 1.4e−4.

use eulerfsi_harness::suites::dfg::{solve_level, Dfg1Config};

#[test]
fn dfg_2d1_level_2_is_close_to_the_reference() {
    let v = solve_level(2, &Dfg1Config::default()).expect("level 2 solves");
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(rel(v.cd, 5.57953523384) < 2e-4, "C_D = {}", v.cd);
    assert!(rel(v.cl, 0.010618948146) < 5e-3, "C_L = {}", v.cl);
    assert!(rel(v.dp, 0.11752016697) < 5e-4, "Δp = {}", v.dp);
}

/// DFG 2D-2 on level 1 (7,312 unknowns), Δt = 0.02, a few periods: the lift oscillates
/// with a period near the benchmark's (St ∈ [0.295, 0.305] on fine levels; the coarse mesh
/// gives ≈ 0.28) and an amplitude of the right order. The published intervals are checked
/// in the harness run on finer levels (`eulerfsi verify dfg-2d2`).
#[test]
fn dfg_2d2_level_1_sheds_vortices_with_a_plausible_period() {
    use eulerfsi_harness::suites::dfg_2d2::{solve_level, ShedConfig};
    let cfg = ShedConfig {
        t_max: 2.5,
        periodic_tol: 1e-2,
        ..ShedConfig::new(1, 0.02)
    };
    let v = solve_level(&cfg).expect("level 1 steps");
    assert!(v.periods >= 3, "only {} periods of C_L", v.periods);
    assert!(
        (0.25..0.33).contains(&v.strouhal),
        "St = {} (C_L,max {}, C_D,max {})",
        v.strouhal,
        v.cl_max,
        v.cd_max
    );
    assert!((0.3..1.5).contains(&v.cl_max), "C_L,max = {}", v.cl_max);
    assert!((2.5..3.6).contains(&v.cd_max), "C_D,max = {}", v.cd_max);
}
