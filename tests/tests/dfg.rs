//! DFG 2D-1 at level 3, the level on which the default mesh meets the targets:
//! C_D within 1e−5 relative of the reference (the suite's bound from level 3 on, ten times
//! the 1e−4, so that a scale error of 1e−4 in the force cannot pass: level 2, at
//! 6.9e−5 from the reference, could not tell it), C_L within 1e−3 and Δp within 1e−4.
//! Measured at level 3 (113,728 unknowns, about 11 s): 4.6e−6, 1.4e−4 and 1.2e−6.

use eulerfsi_harness::suites::dfg::{
    solve_level, Dfg1Config, CD_TOLERANCE_FROM_TARGET_LEVEL, TARGET_LEVEL,
};

#[test]
fn dfg_2d1_level_3_meets_the_reference_to_1e_5_in_drag() {
    let v = solve_level(TARGET_LEVEL, &Dfg1Config::default()).expect("level 3 solves");
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    let (ecd, ecl, edp) = (
        rel(v.cd, 5.57953523384),
        rel(v.cl, 0.010618948146),
        rel(v.dp, 0.11752016697),
    );
    assert!(
        ecd < CD_TOLERANCE_FROM_TARGET_LEVEL,
        "C_D = {} (relative error {ecd:.3e})",
        v.cd
    );
    assert!(ecl < 1e-3, "C_L = {} (relative error {ecl:.3e})", v.cl);
    assert!(edp < 1e-4, "Δp = {} (relative error {edp:.3e})", v.dp);
}

/// Nested iteration: Newton on level 2 from the prolongated level-1 solution (itself from
/// level 0) takes fewer steps on the finest mesh than from zero and gives the same C_D, C_L
/// and Δp to well within the discretisation error (level 2 is 6.9e−5 from the reference).
#[test]
fn nested_iteration_saves_fine_newton_steps_and_keeps_the_values() {
    let nested = solve_level(2, &Dfg1Config::default()).expect("level 2 solves");
    let direct = solve_level(
        2,
        &Dfg1Config {
            nested: false,
            ..Dfg1Config::default()
        },
    )
    .expect("level 2 solves");
    assert!(
        nested.newton_iters < direct.newton_iters,
        "fine Newton steps: nested {}, from zero {}",
        nested.newton_iters,
        direct.newton_iters
    );
    assert!(direct.coarse_levels_s < 1e-3 && nested.coarse_levels_s > 0.0);
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    for (name, a, b) in [
        ("C_D", nested.cd, direct.cd),
        ("C_L", nested.cl, direct.cl),
        ("Δp", nested.dp, direct.dp),
    ] {
        assert!(rel(a, b) < 1e-8, "{name}: nested {a}, from zero {b}");
    }
}
