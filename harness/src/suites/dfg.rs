//! Suite `dfg-2d1` (SPEC §5, issue #3): the DFG "flow around a cylinder" benchmark 2D-1
//! (Schäfer & Turek 1996), steady, Re = 20.
//!
//! Channel [0, 2.2] × [0, 0.41], cylinder of radius 0.05 at (0.2, 0.2) with the exact circle
//! followed by refinement (isoparametric Q2 on the cylinder), parabolic inflow
//! U(y) = 4 U_max y (H − y)/H² with U_max = 0.3, do-nothing outflow, ν = 10⁻³, ρ = 1.
//!
//! Drag and lift from the volume formulation (Babuška & Miller 1984; John 2004): with v the
//! discrete function that is e_x (e_y) at the cylinder's nodes and zero at all others,
//! F = −R(u_h, p_h; v), the momentum residual without the boundary rows removed.
//! C = 2F/(ρ Ū² D) with Ū = 2U_max/3 = 0.2, D = 0.1. Δp = p(0.15, 0.2) − p(0.25, 0.2).

use std::time::Instant;

use eulerfsi::flow::{SteadyFlow, VelocityBc};
use eulerfsi::forces::{force_coefficients, volume_force};
use eulerfsi::geometries::dfg_channel;
use eulerfsi::navier_stokes::ViscousForm;
use eulerfsi::newton::{JacobianUpdate, NewtonSettings};
use eulerfsi::probe;
use serde_json::json;

use super::{make_solver, reference, HarnessError, Levels};
use crate::results::{Row, SuiteResult};

const H: f64 = 0.41;
const U_MAX: f64 = 0.3;
const NU: f64 = 1e-3;

fn inflow(p: [f64; 2]) -> [f64; 2] {
    [4.0 * U_MAX * p[1] * (H - p[1]) / (H * H), 0.0]
}

fn zero(_: [f64; 2]) -> [f64; 2] {
    [0.0, 0.0]
}

/// Values of one level.
pub struct DfgValues {
    pub ndof: usize,
    pub cd: f64,
    pub cl: f64,
    pub dp: f64,
    pub newton_iters: usize,
    pub factorisations: usize,
    pub wall_s: f64,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
}

/// One level of 2D-1; `reuse`: ρ of the Newton Jacobian reuse (None: exact Newton).
pub fn solve_level(
    level: usize,
    solver: &str,
    reuse: Option<f64>,
    verbose: bool,
) -> Result<DfgValues, HarnessError> {
    let t = Instant::now();
    let mesh = dfg_channel()
        .map_err(|e| HarnessError::Other(format!("DFG coarse mesh: {e}")))?
        .refined(level);
    let problem = SteadyFlow {
        nu: NU,
        convection: true,
        viscous: ViscousForm::Gradient,
        forcing: None,
        boundary: vec![
            ("inflow", VelocityBc::Dirichlet(&inflow)),
            ("wall", VelocityBc::Dirichlet(&zero)),
            ("cylinder", VelocityBc::Dirichlet(&zero)),
            ("outflow", VelocityBc::DoNothing),
        ],
        quadrature: 3,
        newton: NewtonSettings {
            verbose,
            abs_tol: 1e-11,
            jacobian: match reuse {
                Some(contraction) => JacobianUpdate::WhileContracting { contraction },
                None => JacobianUpdate::EveryStep,
            },
            ..NewtonSettings::default()
        },
    };
    let (disc, mut x) = problem.discretise(&mesh)?;
    let mut lu = make_solver(solver, &disc.assembler.dofs)?;
    let newton = problem.solve_on(&disc, &mut x, lu.as_mut())?;
    let asm = &disc.assembler;
    let dofs = &asm.dofs;
    // forces by the volume formulation
    let cyl = mesh
        .boundary_part("cylinder")
        .expect("the DFG mesh has a cylinder");
    let force = volume_force(&mesh, asm, &problem.kernel(), &x, &[], cyl);
    let [cd, cl] = force_coefficients(force, 1.0, 2.0 * U_MAX / 3.0, 0.1);
    let p = |pt| {
        probe::evaluate(&mesh, dofs, &x, "p", pt)
            .ok_or_else(|| HarnessError::Other(format!("pressure probe {pt:?} outside the mesh")))
    };
    let dp = p([0.15, 0.2])? - p([0.25, 0.2])?;
    Ok(DfgValues {
        ndof: dofs.n_dofs,
        cd,
        cl,
        dp,
        newton_iters: newton.iterations,
        factorisations: newton.factorisations,
        wall_s: t.elapsed().as_secs_f64(),
        assemble_s: newton.assemble_s + disc.setup_s,
        factor_s: newton.factor_s,
        solve_s: newton.solve_s,
    })
}

pub fn run(
    levels: Levels,
    solver: &str,
    reuse: Option<f64>,
    verbose: bool,
) -> Result<SuiteResult, HarnessError> {
    let refv = reference("dfg-2d1.json")?;
    let (cd_ref, cl_ref, dp_ref) = (
        refv["cd"].as_f64().unwrap_or(f64::NAN),
        refv["cl"].as_f64().unwrap_or(f64::NAN),
        refv["dp"].as_f64().unwrap_or(f64::NAN),
    );
    let mut result = SuiteResult::new("dfg-2d1");
    let pb = super::progress(levels.iter().count(), "dfg-2d1");
    let mut best: Option<(usize, f64)> = None;
    for level in levels.iter() {
        pb.set_message(format!("level {level}"));
        let v = solve_level(level, solver, reuse, verbose)?;
        let (ecd, ecl, edp) = (
            ((v.cd - cd_ref) / cd_ref).abs(),
            ((v.cl - cl_ref) / cl_ref).abs(),
            ((v.dp - dp_ref) / dp_ref).abs(),
        );
        let mut row = Row::new();
        row.insert("level".into(), json!(level));
        row.insert("ndof".into(), json!(v.ndof));
        row.insert("h".into(), json!(0.1 / (1usize << level) as f64));
        row.insert("cd".into(), json!(v.cd));
        row.insert("cl".into(), json!(v.cl));
        row.insert("dp".into(), json!(v.dp));
        row.insert("err_cd".into(), json!(ecd));
        row.insert("err_cl".into(), json!(ecl));
        row.insert("err_dp".into(), json!(edp));
        row.insert("newton_iters".into(), json!(v.newton_iters));
        row.insert("factorisations".into(), json!(v.factorisations));
        row.insert("wall_s".into(), json!(v.wall_s));
        row.insert("assemble_s".into(), json!(v.assemble_s));
        row.insert("factor_s".into(), json!(v.factor_s));
        row.insert("solve_s".into(), json!(v.solve_s));
        if verbose {
            pb.println(format!(
                "dfg-2d1 level {level}: {}",
                serde_json::Value::Object(row.clone())
            ));
        }
        if ecd <= 1e-4 && ecl <= 1e-3 && edp <= 1e-4 && best.is_none() {
            best = Some((level, v.wall_s));
        }
        result.rows.push(row);
        pb.inc(1);
    }
    pb.finish_and_clear();
    // The issue-#3 accuracy targets are informative here (`*_target`, not `*_ceiling`) until
    // the suite meets them on a level within its time budget.
    if let Some(last) = result.rows.last() {
        for k in ["err_cd", "err_cl", "err_dp"] {
            result
                .summary
                .insert(format!("{k}_finest"), last[k].clone());
        }
        result.summary.insert("err_cd_target".into(), json!(1e-4));
        result.summary.insert("err_cl_target".into(), json!(1e-3));
        result.summary.insert("err_dp_target".into(), json!(1e-4));
    }
    if let Some((level, wall)) = best {
        result
            .summary
            .insert("first_level_meeting_all".into(), json!(level));
        result
            .summary
            .insert("wall_s_first_level_meeting_all".into(), json!(wall));
    }
    let m = &mut result.meta;
    m.insert("key_columns".into(), json!(["level"]));
    m.insert(
        "error_columns".into(),
        json!(["err_cd", "err_cl", "err_dp"]),
    );
    m.insert("time_columns".into(), json!(["wall_s"]));
    m.insert("h_column".into(), json!("h"));
    m.insert("expected_slopes".into(), json!({}));
    m.insert(
        "title".into(),
        json!("DFG benchmark 2D-1 (steady flow around a cylinder, Re = 20)"),
    );
    m.insert(
        "description".into(),
        json!(format!(
            "Schäfer & Turek (1996) 2D-1 on a 56-cell coarse quad mesh refined L times, the \
             cylinder followed exactly (refined nodes projected on the circle, isoparametric \
             Q2 there). Newton from rest. C_D, C_L from the volume (Babuška–Miller) \
             formulation, Δp = p(0.15,0.2) − p(0.25,0.2). Reference: C_D = {cd_ref}, \
             C_L = {cl_ref}, Δp = {dp_ref} (`references/dfg-2d1.json`). `err_*` are relative \
             errors; `wall_s` is the whole run of the level (mesh to forces), one thread, \
             solver `{solver}`; h is the size of the ring cells at the cylinder (0.1/2^L)."
        )),
    );
    Ok(result)
}
