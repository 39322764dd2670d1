//! Suite `levelset-area` on levels 3–4 (SPEC §3–§4): the full model's dof counts
//! are the thesis' (Table 4.1), the t = 0 area of the Q2 level set is within 0.1 % of πr²
//! at level 3 and converges, and one rigid rotation keeps the area within a few per cent
//! for the methods that work here (Galerkin, SUPG, brute force, implicit, clipping with
//! held inflow), each with a single interface curve.

use eulerfsi_harness::results::num;
use eulerfsi_harness::suites::{level_set::run, Levels};

#[test]
fn level_set_area_suite_on_levels_3_and_4() {
    let r = run(Levels { first: 3, last: 4 }, "faer", false).expect("suite runs");
    assert_eq!(r.rows.len(), 2);
    let (l3, l4) = (&r.rows[0], &r.rows[1]);
    assert_eq!(num(l3, "ndof"), Some(1926.0));
    assert_eq!(num(l3, "nel"), Some(64.0));
    assert_eq!(num(l4, "ndof"), Some(7302.0));
    assert_eq!(num(l4, "nel"), Some(256.0));
    let (e3, e4) = (
        num(l3, "err_t0_pct").unwrap(),
        num(l4, "err_t0_pct").unwrap(),
    );
    assert!(e3 < 0.1, "level 3 area error {e3} %");
    assert!(e4 < e3 / 4.0, "no convergence: {e3} % → {e4} %");
    // the thesis' own figure is reported beside ours
    assert!(num(l3, "thesis_err_t0_pct").unwrap() > 8.0);
    // at level 4 (8 cells across the rotated disk) every method but streamline diffusion
    // keeps the disk
    for m in ["none", "brute_force", "implicit", "clipping", "supg"] {
        let area = num(l4, &format!("rot_{m}_area_err_pct")).unwrap();
        let drift = num(l4, &format!("rot_{m}_centroid_err")).unwrap();
        let curves = num(l4, &format!("rot_{m}_curves")).unwrap();
        assert!(
            area < 2.0 && drift < 1e-2 && curves == 1.0,
            "{m}: area {area} %, drift {drift}, {curves} curves"
        );
    }
}
