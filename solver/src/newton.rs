//! Damped Newton's method for the monolithic nonlinear systems (thesis §2.8).
//!
//! Each step solves J(xₖ) δ = −R(xₖ) with a sparse direct solver and takes x ← x + α δ, where
//! α is halved from 1 until ‖R‖ decreases (a backtracking line search, the "damping" of thesis
//! §2.8). The iteration stops when ‖R‖ ≤ abs_tol or ‖R‖ ≤ rel_tol ‖R₀‖, and fails with a
//! diagnostic when it exceeds `max_iterations`, when the line search finds no decrease, or
//! when a residual is not finite.

use std::time::Instant;

use crate::linsolve::{LinearSolver, LinearSolverError};
use crate::sparse::CscMatrix;

/// A nonlinear system R(x) = 0 with a Jacobian.
pub trait NonlinearSystem {
    fn n(&self) -> usize;
    fn residual(&mut self, x: &[f64], r: &mut [f64]);
    /// Residual and Jacobian at x; the matrix keeps its pattern between calls.
    fn residual_and_jacobian(&mut self, x: &[f64], r: &mut [f64], jac: &mut CscMatrix);
    fn new_matrix(&self) -> CscMatrix;
}

#[derive(Debug, Clone, PartialEq)]
pub struct NewtonSettings {
    pub abs_tol: f64,
    pub rel_tol: f64,
    pub max_iterations: usize,
    /// Largest number of step halvings in the line search.
    pub max_halvings: usize,
    /// Print each iteration's residual to stderr.
    pub verbose: bool,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            abs_tol: 1e-10,
            rel_tol: 1e-12,
            max_iterations: 25,
            max_halvings: 10,
            verbose: false,
        }
    }
}

/// What a Newton solve did, with the time spent in each part.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NewtonReport {
    pub iterations: usize,
    /// ‖R‖₂ before each step and after the last.
    pub residuals: Vec<f64>,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum NewtonError {
    #[error("Newton did not converge in {iterations} iterations: residual {last:.3e} (started at {first:.3e}; tolerance {tol:.1e})")]
    NotConverged {
        iterations: usize,
        first: f64,
        last: f64,
        tol: f64,
        report: NewtonReport,
    },
    #[error("Newton line search found no decrease at iteration {iteration}: residual {residual:.3e} after {halvings} halvings")]
    LineSearch {
        iteration: usize,
        residual: f64,
        halvings: usize,
        report: NewtonReport,
    },
    #[error("Newton residual is not finite at iteration {iteration} (NaN or Inf in the state)")]
    NotFinite {
        iteration: usize,
        report: NewtonReport,
    },
    #[error("linear solve failed in Newton iteration {iteration}: {source}")]
    Linear {
        iteration: usize,
        #[source]
        source: LinearSolverError,
    },
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves R(x) = 0 from the initial guess in `x` (which must satisfy the constraints).
pub fn solve(
    system: &mut dyn NonlinearSystem,
    x: &mut [f64],
    solver: &mut dyn LinearSolver,
    settings: &NewtonSettings,
) -> Result<NewtonReport, NewtonError> {
    let n = system.n();
    let mut report = NewtonReport::default();
    let mut r = vec![0.0; n];
    let mut jac = system.new_matrix();
    let mut x_trial = vec![0.0; n];
    let mut r_trial = vec![0.0; n];

    let t = Instant::now();
    system.residual_and_jacobian(x, &mut r, &mut jac);
    report.assemble_s += t.elapsed().as_secs_f64();
    let mut res = norm(&r);
    let first = res;
    report.residuals.push(res);
    let tol = settings.abs_tol.max(settings.rel_tol * first);
    if settings.verbose {
        eprintln!("  newton {:>2}: |R| = {:.3e}", 0, res);
    }
    if !res.is_finite() {
        return Err(NewtonError::NotFinite {
            iteration: 0,
            report,
        });
    }
    let mut k = 0;
    while res > tol {
        if k == settings.max_iterations {
            return Err(NewtonError::NotConverged {
                iterations: k,
                first,
                last: res,
                tol,
                report,
            });
        }
        k += 1;
        let t = Instant::now();
        solver.factor(&jac).map_err(|source| NewtonError::Linear {
            iteration: k,
            source,
        })?;
        report.factor_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        // δ = −J⁻¹ R
        let mut delta: Vec<f64> = r.iter().map(|v| -v).collect();
        solver
            .solve_in_place(&mut delta)
            .map_err(|source| NewtonError::Linear {
                iteration: k,
                source,
            })?;
        report.solve_s += t.elapsed().as_secs_f64();

        // backtracking: α = 1, ½, ¼, … until ‖R(x + αδ)‖ < (1 − 10⁻⁴ α) ‖R(x)‖
        let mut alpha = 1.0;
        let mut halvings = 0;
        let t = Instant::now();
        loop {
            for i in 0..n {
                x_trial[i] = x[i] + alpha * delta[i];
            }
            system.residual(&x_trial, &mut r_trial);
            let trial = norm(&r_trial);
            if trial.is_finite() && (trial < (1.0 - 1e-4 * alpha) * res || trial <= tol) {
                break;
            }
            if halvings == settings.max_halvings {
                report.assemble_s += t.elapsed().as_secs_f64();
                return Err(NewtonError::LineSearch {
                    iteration: k,
                    residual: res,
                    halvings,
                    report,
                });
            }
            alpha *= 0.5;
            halvings += 1;
        }
        x.copy_from_slice(&x_trial);
        std::mem::swap(&mut r, &mut r_trial);
        res = norm(&r);
        report.assemble_s += t.elapsed().as_secs_f64();
        report.residuals.push(res);
        report.iterations = k;
        if settings.verbose {
            eprintln!("  newton {:>2}: |R| = {:.3e}  (step {:.3})", k, res, alpha);
        }
        if res > tol {
            // the line search already gave R(x); only the Jacobian is new work
            let t = Instant::now();
            system.residual_and_jacobian(x, &mut r, &mut jac);
            report.assemble_s += t.elapsed().as_secs_f64();
        }
        if !res.is_finite() {
            return Err(NewtonError::NotFinite {
                iteration: k,
                report,
            });
        }
    }
    Ok(report)
}
