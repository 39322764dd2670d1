//! The fluid–elastic model (issue #4): dof counts of thesis Table 4.1 and the Jacobian check.

use eulerfsi_harness::suites::cylinder_shear::{CylinderShear, CylinderShearConfig};
use eulerfsi_harness::suites::jacobian_check;

/// NDOF = 6·N_Q2 + 3·NEL on [−1, 1]² (thesis Table 4.1, SPEC §2), for both formulations:
/// `thesis` keeps φ beside the Newton system, `blended` inside it. Counting only, no solve.
#[test]
fn model_dof_counts_equal_thesis_table_4_1() {
    let thesis = [
        (3, 1926, 64),
        (4, 7302, 256),
        (5, 28422, 1024),
        (6, 112134, 4096),
    ];
    for formulation in ["thesis", "blended"] {
        for (level, ndof, nel) in thesis {
            let cfg = CylinderShearConfig {
                level,
                formulation: formulation.into(),
                ..CylinderShearConfig::default()
            };
            let scene = CylinderShear::new(&cfg).unwrap();
            let state = scene.problem().start(&scene.mesh, 0.0).unwrap();
            assert_eq!(state.dofs().n_cells, nel, "{formulation} level {level}");
            assert_eq!(state.n_model_dofs(), ndof, "{formulation} level {level}");
        }
    }
}

/// Analytic against central-difference Jacobian, per block, both formulations (suite
/// `jacobian-check` at level 2); the bound is 1e-6.
#[test]
fn analytic_jacobian_matches_thesis_finite_differences() {
    let result = jacobian_check::run(2).unwrap();
    assert!(
        result.rows.len() >= 12,
        "blocks checked: {}",
        result.rows.len()
    );
    for row in &result.rows {
        let rel = row["rel_diff"].as_f64().unwrap();
        assert!(rel <= jacobian_check::TOLERANCE, "{row:?}");
    }
}
