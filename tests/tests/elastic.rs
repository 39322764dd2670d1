//! The fluid–elastic model: dof counts of thesis Table 4.1 and the Jacobian check.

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

/// A disk at rest stays at rest (suite `rest-state`, level 3, every formulation): with the
/// isotropic part of the stress in the pressure the rest state is an exact discrete
/// solution (max|u| and |ΔA/A₀| ≤ 1e-12 over 20 steps); the thesis' full stress is not, and
/// the same runs with it move (the test would see the defect come back).
#[test]
fn a_disk_at_rest_stays_at_rest() {
    use eulerfsi_harness::suites::rest_state::{self, RestStateConfig};
    use eulerfsi_harness::suites::Levels;
    let result = rest_state::run(&RestStateConfig {
        levels: Levels { first: 3, last: 3 },
        ..RestStateConfig::default()
    })
    .unwrap();
    assert_eq!(result.rows.len(), 6, "3 formulations × 2 stress forms");
    for row in &result.rows {
        let u = row["u_max"].as_f64().unwrap();
        let area = row["area_change_rel"].as_f64().unwrap();
        if row["variant"].as_str() == Some("") {
            assert!(
                u <= rest_state::TOLERANCE && area <= rest_state::TOLERANCE,
                "{row:?}"
            );
        } else if row["formulation"].as_str() != Some("blended") {
            // B = H_h I with a Q2 indicator H_h: the full stress drives a flow of ~5e-3
            assert!(u > 1e-3 && area > 1e-4, "{row:?}");
        }
    }
}

/// The model does not change with Δt: Taylor D(2) of the cylinder-shear scene at level 3
/// converges at Crank–Nicolson's second order in each formulation (observed order from
/// Δt = 0.05, 0.025, 0.0125 ≥ 1.8), and both formulations agree on the stretch. (The
/// blended formulation's Δt error is only 1e-5 at Δt = 0.1; below Δt ≈ 0.01 the switching of
/// the inflow nodes leaves a floor of ~5e-7, so the order is read from these three steps.)
#[test]
fn taylor_deformation_converges_at_second_order_in_dt() {
    use eulerfsi_harness::suites::area_table::{self, AreaTableConfig};
    use eulerfsi_harness::suites::cylinder_shear::CylinderShearConfig;
    use eulerfsi_harness::suites::Levels;
    let result = area_table::run(&AreaTableConfig {
        levels: Levels { first: 3, last: 3 },
        dts: vec![0.05, 0.025, 0.0125],
        model: CylinderShearConfig {
            t_end: 2.0,
            ..CylinderShearConfig::default()
        },
        ..AreaTableConfig::default()
    })
    .unwrap();
    let mut limits = Vec::new();
    for f in ["thesis", "blended"] {
        let order = result.summary[&format!("order_dt_taylor_d_{f}")]
            .as_f64()
            .unwrap();
        assert!(order >= 1.8, "{f}: observed order {order}");
        limits.push(
            result.summary[&format!("taylor_d_t2_dt0_{f}_L3")]
                .as_f64()
                .unwrap(),
        );
    }
    // the two formulations describe the same solid: 0.1803 and 0.1801 at level 3
    assert!((limits[0] - limits[1]).abs() < 2e-3, "{limits:?}");
}

/// B takes data only where the flow enters: in the cylinder-shear scene the walls carry
/// u·n = 0 and are not inflow, the open sides are inflow where the shear drives fluid in
/// (the upper left and lower right halves), and only those nodes are constrained.
#[test]
fn b_is_fixed_at_inflow_nodes_only() {
    let cfg = CylinderShearConfig {
        level: 3,
        ..CylinderShearConfig::default()
    };
    let scene = CylinderShear::new(&cfg).unwrap();
    let problem = scene.problem();
    let mut state = problem.start(&scene.mesh, 0.0).unwrap();
    let mut lu = eulerfsi::linsolve::faer_lu::FaerLu::new();
    scene.step(&problem, &mut state, &mut lu).unwrap();
    assert!(!state.inflow_nodes.is_empty());
    let coords = state.dofs().q2_coords.clone();
    let b11 = state.dofs().field("B11").unwrap().offset;
    for &node in &state.inflow_nodes {
        let [x, y] = coords[node];
        assert!(
            x.abs() > 1.0 - 1e-12,
            "inflow node {node} at ({x}, {y}) is not on a side"
        );
        // upper left (u₁ > 0 enters at x = −1) or lower right (u₁ < 0 enters at x = 1),
        // corners included
        assert!(x * y <= 1e-12, "({x}, {y})");
        assert!(state.base.assembler().is_constrained(b11 + node));
        assert_eq!(state.base.x[b11 + node], 0.0, "thesis: the fluid's B = 0");
    }
    for (node, p) in coords.iter().enumerate() {
        let on_wall = (p[1].abs() - 1.0).abs() < 1e-12 && p[0].abs() < 1.0 - 1e-12;
        if on_wall {
            assert!(
                !state.base.assembler().is_constrained(b11 + node),
                "wall node {p:?}"
            );
        }
    }
}

/// The inflow nodes of B change from step to step once the walls stop (the velocity on the
/// do-nothing sides is nearly zero and flickers in sign: at level 4 at 103 of the 120 steps
/// to t = 12), which changes the constrained rows of the Jacobian. Without Krylov each change
/// costs a factorisation; Newton–Krylov keeps the factorisation as FGMRES' preconditioner
/// across them (22 factorisations measured), and the solution is the same within Newton's
/// tolerance.
#[test]
fn newton_krylov_keeps_the_factorisation_when_the_inflow_nodes_change() {
    use eulerfsi_harness::scene::resolve;
    use eulerfsi_harness::scene::run::RunSummary;
    use eulerfsi_tests::run_quietly;
    let go = |extra: &[&str]| {
        let mut sets: Vec<String> = ["level=4", "output.vtk=false"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        sets.extend(extra.iter().map(|s| s.to_string()));
        let scene = resolve("cylinder-shear", &sets).unwrap();
        let out = std::env::temp_dir().join(format!(
            "eulerfsi-krylov-inflow-{}-{}",
            std::process::id(),
            extra.len()
        ));
        let s = run_quietly(&scene, &out);
        let _ = std::fs::remove_dir_all(&out);
        assert!(s.failure.is_none(), "{extra:?}: {:?}", s.failure);
        s
    };
    // the scene's chord steps (jacobian-reuse = 0.3), then with FGMRES on the kept LU
    let chord = go(&[]);
    let krylov = go(&["newton.krylov=20"]);
    assert_eq!(chord.steps, 120);
    assert!(
        2 * chord.factorisations > chord.steps,
        "chord steps: {} factorisations for {} steps",
        chord.factorisations,
        chord.steps
    );
    assert!(
        3 * krylov.factorisations <= krylov.steps,
        "Newton–Krylov: {} factorisations for {} steps",
        krylov.factorisations,
        krylov.steps
    );
    assert!(krylov.linear_iterations > 0);
    let last = |s: &RunSummary, k: &str| s.last.iter().find(|(c, _)| c == k).map(|p| p.1).unwrap();
    for k in ["area", "taylor_d", "radius_dev"] {
        let (a, b) = (last(&chord, k), last(&krylov, k));
        assert!((a - b).abs() <= 1e-6 * a.abs().max(1e-3), "{k}: {a} vs {b}");
    }
}

/// The elastic model's multigrid (`mg-elastic`: FGMRES with a W(2,2)-cycle of damped Vanka
/// steps) solves the first cylinder-shear step at level 6 as the LU does: the
/// same state within Newton's tolerance, in at most 8 FGMRES iterations per Newton step
/// (measured: 15 over 3 Newton steps, the states 2.5e-9 apart where max |x| = 125; the
/// undamped V(2,2)-cycle of `mg` took 58 iterations). At level 6 the hierarchy has two
/// levels, 4096 and 1024 cells; the W-cycle's recursion comes in from level 7 (three levels,
/// 25 iterations, about 30 s: too long for the regression gate).
#[test]
fn the_damped_multigrid_solves_a_cylinder_shear_step_as_the_lu_does() {
    use eulerfsi::newton::{Forcing, JacobianUpdate};
    let step = |solver: &str| {
        let scene = CylinderShear::new(&CylinderShearConfig {
            level: 6,
            solver: solver.into(),
            jacobian_reuse: 0.0,
            ..CylinderShearConfig::default()
        })
        .unwrap();
        let mut problem = scene.problem();
        problem.newton.jacobian = JacobianUpdate::EveryStep;
        problem.newton.forcing = Forcing::Fixed(1e-8);
        let mut state = problem.start(&scene.mesh, 0.0).unwrap();
        let mut lin = eulerfsi_harness::common::make_solver(solver, state.dofs()).unwrap();
        let reports = scene.step(&problem, &mut state, lin.as_mut()).unwrap();
        let newton: usize = reports.iter().map(|r| r.iterations).sum();
        let linear: usize = reports.iter().map(|r| r.linear_iterations).sum();
        (state.base.x.clone(), newton, linear)
    };
    let (x_lu, _, _) = step("faer+sc");
    let (x_mg, newton, linear) = step("mg-elastic");
    assert!(
        linear <= 8 * newton,
        "{linear} FGMRES iterations in {newton} Newton steps"
    );
    let diff = x_lu
        .iter()
        .zip(&x_mg)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let scale = x_lu.iter().map(|a| a.abs()).fold(0.0, f64::max);
    assert!(
        diff <= 1e-8 * scale,
        "max |x_LU − x_MG| = {diff:e} (max |x| {scale:e})"
    );
}
