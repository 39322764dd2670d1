//! Suite `lu-crosscheck`: the same Jacobians solved by faer's sparse LU and by UMFPACK
//! (SPEC §5), with the difference of the solutions, both residuals and both timings.
//!
//! The matrices are the Navier–Stokes MMS Jacobians (ν = 0.01, non-symmetric) at the nodal
//! interpolant of the exact solution, the right-hand side the residual there: exactly the
//! systems a Newton step of `mms-ns` solves near convergence.

use std::time::Instant;

use eulerfsi::fem::dofmap::Field;
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::flow::boundary::dirichlet_everywhere;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::flow::steady::SteadyFlow;
use eulerfsi::linsolve::{self, LinearSolver};
use eulerfsi::newton::NewtonSettings;
use eulerfsi::sparse::CscMatrix;
use serde::Serialize;
use serde_json::json;

use super::manufactured as exact;
use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{HarnessError, Levels};
use crate::progress::Progress;
use crate::results::{Bound, Meta, SuiteResult};

/// The MMS Navier–Stokes Jacobian and residual at level `level` of the unit square.
pub fn mms_jacobian(level: usize) -> Result<(CscMatrix, Vec<f64>), HarnessError> {
    let mesh = QuadMesh::unit_square(level);
    let nu = 0.01;
    let f = exact::forcing(nu, true);
    let g = |p: [f64; 2], _t: f64| exact::velocity(p);
    let problem = SteadyFlow {
        nu,
        convection: true,
        viscous: ViscousForm::Gradient,
        forcing: Some(&f),
        boundary: dirichlet_everywhere(&mesh, &g),
        time: 0.0,
        quadrature: 3,
        newton: NewtonSettings::default(),
    };
    let (disc, mut x) = problem.discretise(&mesh)?;
    let dofs = &disc.assembler.dofs;
    let (u1, u2) = (dofs.offset(Field::U1), dofs.offset(Field::U2));
    for (node, p) in dofs.q2_coords.iter().enumerate() {
        let u = exact::velocity(*p);
        x[u1 + node] = u[0];
        x[u2 + node] = u[1];
    }
    let mut jac = disc.assembler.new_matrix();
    let mut r = vec![0.0; x.len()];
    disc.assembler
        .residual_and_jacobian(&problem.kernel(), &x, &mut r, &mut jac);
    Ok((jac, r))
}

struct Solved {
    x: Vec<f64>,
    symbolic_s: f64,
    factor_s: f64,
    solve_s: f64,
    residual: f64,
}

fn solve_with(lu: &mut dyn LinearSolver, a: &CscMatrix, b: &[f64]) -> Result<Solved, HarnessError> {
    let t = Instant::now();
    lu.factor(a)?;
    let _ = t;
    let mut x = b.to_vec();
    lu.solve_in_place(&mut x)?;
    let tm = lu.timings();
    let bn = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    let residual = a.residual_norm(&x, b) / bn;
    Ok(Solved {
        x,
        symbolic_s: tm.symbolic_s,
        factor_s: tm.symbolic_s + tm.numeric_s,
        solve_s: tm.solve_s,
        residual,
    })
}

/// Whether the UMFPACK back end is compiled in (cargo feature `umfpack`).
pub fn umfpack_built() -> bool {
    linsolve::available_solvers().contains(&"umfpack")
}

/// One level: faer's solve, and UMFPACK's beside it when it is built.
#[derive(Debug, Clone, Serialize)]
pub struct LuRow {
    pub level: usize,
    pub n: usize,
    pub nnz: usize,
    /// Symbolic analysis (ordering) and numeric factorisation of a fresh solver.
    pub faer_factor_s: f64,
    pub faer_symbolic_s: f64,
    /// The triangular solves.
    pub faer_solve_s: f64,
    /// ‖b − A x‖/‖b‖.
    pub faer_residual: f64,
    #[serde(flatten)]
    pub umfpack: Option<UmfpackColumns>,
}

/// The UMFPACK columns of a row.
#[derive(Debug, Clone, Serialize)]
pub struct UmfpackColumns {
    pub umfpack_factor_s: f64,
    pub umfpack_symbolic_s: f64,
    pub umfpack_solve_s: f64,
    pub umfpack_residual: f64,
    /// ‖x_faer − x_umf‖/‖x_umf‖.
    pub rel_diff: f64,
    pub factor_ratio: f64,
}

/// The bound on the difference of the two solutions.
pub const TOLERANCE: f64 = 1e-10;

/// Work units of a level for the progress estimate.
fn level_units(level: usize) -> u64 {
    1 << (2 * level)
}

pub fn run(levels: Levels, verbose: bool) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new("lu-crosscheck");
    let built = umfpack_built();
    let mut worst_diff: f64 = 0.0;
    let pb = Progress::new("lu-crosscheck", levels.iter().map(level_units).sum());
    for level in levels.iter() {
        pb.set_message(format!("level {level}"));
        let (a, b) = mms_jacobian(level)?;
        let mut faer = linsolve::solver_by_name("faer")?;
        let f = solve_with(faer.as_mut(), &a, &b)?;
        let mut row = LuRow {
            level,
            n: a.n(),
            nnz: a.nnz(),
            faer_factor_s: f.factor_s,
            faer_symbolic_s: f.symbolic_s,
            faer_solve_s: f.solve_s,
            faer_residual: f.residual,
            umfpack: None,
        };
        if built {
            let mut umf = linsolve::solver_by_name("umfpack")?;
            let u = solve_with(umf.as_mut(), &a, &b)?;
            let num: f64 =
                f.x.iter()
                    .zip(&u.x)
                    .map(|(p, q)| (p - q) * (p - q))
                    .sum::<f64>()
                    .sqrt();
            let den: f64 = u.x.iter().map(|q| q * q).sum::<f64>().sqrt();
            let rel = num / den;
            worst_diff = worst_diff.max(rel);
            row.umfpack = Some(UmfpackColumns {
                umfpack_factor_s: u.factor_s,
                umfpack_symbolic_s: u.symbolic_s,
                umfpack_solve_s: u.solve_s,
                umfpack_residual: u.residual,
                rel_diff: rel,
                factor_ratio: f.factor_s / u.factor_s,
            });
        }
        if verbose {
            pb.println(format!(
                "lu-crosscheck level {level}: {}",
                serde_json::Value::Object(crate::results::to_row(&row))
            ));
        }
        result.push_row(&row);
        pb.inc(level_units(level));
    }
    pb.finish_and_clear();
    result.summary.insert("umfpack_built".into(), json!(built));
    if built {
        result
            .summary
            .insert("max_rel_diff".into(), json!(worst_diff));
    }
    let blas = blas_note();
    result.set_meta(Meta {
        key_columns: vec!["level"],
        // The difference of the two solutions and the residuals are round-off: another
        // ordering (faer's default became METIS) changes them by factors of a few. They are
        // judged against `max_rel_diff_ceiling`, not against the baseline.
        error_columns: Vec::new(),
        time_columns: vec![
            "faer_factor_s",
            "umfpack_factor_s",
            "faer_solve_s",
            "umfpack_solve_s",
        ],
        title: "LU cross-check: faer against UMFPACK".into(),
        description: format!(
            "The Navier–Stokes MMS Jacobian (ν = 0.01) at the interpolated exact solution on the \
             unit square, solved by faer's sparse LU (default back end) and by UMFPACK. \
             `*_factor_s` includes the symbolic analysis (ordering) and the numeric \
             factorisation of a fresh solver, `*_solve_s` the triangular solves, one thread. \
             `rel_diff` = ‖x_faer − x_umf‖/‖x_umf‖ (must be ≤ 1e−10), residuals are \
             ‖b − A x‖/‖b‖. {}",
            if built {
                format!("UMFPACK's BLAS: {blas}.")
            } else {
                "UMFPACK is not built: rebuild with `--features umfpack` for the comparison."
                    .to_string()
            }
        ),
        ..Meta::default()
    });
    result.meta.insert("blas".into(), json!(blas));
    result.set_bounds(bounds(&result));
    Ok(result)
}

/// The ceiling on the largest difference of the solutions (when UMFPACK was built).
pub fn bounds(result: &SuiteResult) -> Vec<Bound> {
    if result.summary.contains_key("max_rel_diff") {
        vec![Bound::ceiling("max_rel_diff", json!(TOLERANCE))]
    } else {
        Vec::new()
    }
}

/// Suite `lu-crosscheck`.
pub struct LuCrosscheck;

impl Suite for LuCrosscheck {
    fn name(&self) -> &'static str {
        "lu-crosscheck"
    }
    fn description(&self) -> &'static str {
        "the MMS Navier–Stokes Jacobians solved by faer and by UMFPACK: difference, residuals, times"
    }
    /// From level 3 to the plan's finest, at most 6: UMFPACK (default control) loses
    /// accuracy on the level-7 Jacobian (rcond ~1e-20, residual ~1e-2 where faer's is
    /// ~1e-13).
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let levels = Levels {
            first: 3.min(plan.max_level),
            last: plan.max_level.min(6),
        };
        vec![SuiteOptions::on(levels, plan)]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        run(o.levels.unwrap_or(Levels { first: 3, last: 6 }), o.verbose)
    }
    fn bounds(&self, r: &SuiteResult) -> Vec<Bound> {
        bounds(r)
    }
}

/// Which BLAS UMFPACK runs with (OpenBLAS core), for the report.
pub fn blas_note() -> String {
    #[cfg(feature = "umfpack")]
    {
        eulerfsi::linsolve::umfpack::blas_kernel()
    }
    #[cfg(not(feature = "umfpack"))]
    {
        "UMFPACK not built".to_string()
    }
}
