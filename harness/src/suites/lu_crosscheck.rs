//! Suite `lu-crosscheck`: the same Jacobians solved by faer's sparse LU and by UMFPACK
//! (SPEC §5), with the difference of the solutions, both residuals and both timings.
//!
//! The matrices are the Navier–Stokes MMS Jacobians (ν = 0.01, non-symmetric) at the nodal
//! interpolant of the exact solution, the right-hand side the residual there: exactly the
//! systems a Newton step of `mms-ns` solves near convergence.

use std::time::Instant;

use eulerfsi::flow::{dirichlet_everywhere, SteadyFlow};
use eulerfsi::linsolve::{self, LinearSolver};
use eulerfsi::mesh::QuadMesh;
use eulerfsi::navier_stokes::ViscousForm;
use eulerfsi::newton::NewtonSettings;
use eulerfsi::sparse::CscMatrix;
use serde_json::json;

use super::manufactured as exact;
use super::{HarnessError, Levels};
use crate::results::{Row, SuiteResult};

/// The MMS Navier–Stokes Jacobian and residual at level `level` of the unit square.
pub fn mms_jacobian(level: usize) -> Result<(CscMatrix, Vec<f64>), HarnessError> {
    let mesh = QuadMesh::unit_square(level);
    let nu = 0.01;
    let f = exact::forcing(nu, true);
    let g = exact::velocity;
    let problem = SteadyFlow {
        nu,
        convection: true,
        viscous: ViscousForm::Gradient,
        forcing: Some(&f),
        boundary: dirichlet_everywhere(&mesh, &g),
        quadrature: 3,
        newton: NewtonSettings::default(),
    };
    let (disc, mut x) = problem.discretise(&mesh)?;
    let dofs = &disc.assembler.dofs;
    let (u1, u2) = (dofs.fields[0].offset, dofs.fields[1].offset);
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

pub fn run(levels: Levels, verbose: bool) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new("lu-crosscheck");
    let built = umfpack_built();
    let mut worst_diff: f64 = 0.0;
    let pb = super::progress(levels.iter().count(), "lu-crosscheck");
    for level in levels.iter() {
        pb.set_message(format!("level {level}"));
        let (a, b) = mms_jacobian(level)?;
        let mut faer = linsolve::solver_by_name("faer")?;
        let f = solve_with(faer.as_mut(), &a, &b)?;
        let mut row = Row::new();
        row.insert("level".into(), json!(level));
        row.insert("n".into(), json!(a.n()));
        row.insert("nnz".into(), json!(a.nnz()));
        row.insert("faer_factor_s".into(), json!(f.factor_s));
        row.insert("faer_symbolic_s".into(), json!(f.symbolic_s));
        row.insert("faer_solve_s".into(), json!(f.solve_s));
        row.insert("faer_residual".into(), json!(f.residual));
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
            row.insert("umfpack_factor_s".into(), json!(u.factor_s));
            row.insert("umfpack_symbolic_s".into(), json!(u.symbolic_s));
            row.insert("umfpack_solve_s".into(), json!(u.solve_s));
            row.insert("umfpack_residual".into(), json!(u.residual));
            row.insert("rel_diff".into(), json!(rel));
            row.insert("factor_ratio".into(), json!(f.factor_s / u.factor_s));
        }
        if verbose {
            eprintln!(
                "lu-crosscheck level {level}: {}",
                serde_json::Value::Object(row.clone())
            );
        }
        result.rows.push(row);
        pb.inc(1);
    }
    pb.finish_and_clear();
    result.summary.insert("umfpack_built".into(), json!(built));
    if built {
        result
            .summary
            .insert("max_rel_diff".into(), json!(worst_diff));
        result
            .summary
            .insert("max_rel_diff_ceiling".into(), json!(1e-10));
    }
    let m = &mut result.meta;
    m.insert("key_columns".into(), json!(["level"]));
    // The difference of the two solutions and the residuals are round-off: another
    // ordering (faer's default became METIS) changes them by factors of a few. They are
    // judged against `max_rel_diff_ceiling`, not against the baseline.
    m.insert("error_columns".into(), json!([]));
    m.insert(
        "time_columns".into(),
        json!([
            "faer_factor_s",
            "umfpack_factor_s",
            "faer_solve_s",
            "umfpack_solve_s"
        ]),
    );
    m.insert(
        "title".into(),
        json!("LU cross-check: faer against UMFPACK"),
    );
    let blas = blas_note();
    m.insert("blas".into(), json!(blas));
    m.insert(
        "description".into(),
        json!(format!(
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
        )),
    );
    Ok(result)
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
