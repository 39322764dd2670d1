//! Damped Newton's method for the monolithic nonlinear systems (thesis §2.8).
//!
//! Each step solves J(xₖ) δ = −R(xₖ) with a sparse direct solver and takes x ← x + α δ, where
//! α is halved from 1 until ‖R‖ decreases (a backtracking line search, the "damping" of thesis
//! §2.8). The iteration stops when ‖R‖ ≤ abs_tol or ‖R‖ ≤ rel_tol ‖R₀‖, and fails with a
//! diagnostic when it exceeds `max_iterations`, when the line search finds no decrease, or
//! when a residual is not finite.
//!
//! Jacobian reuse ([`JacobianUpdate::WhileContracting`]): the factorisation of an earlier
//! Jacobian J(x_j) is kept and the step is the simplified (chord) Newton step
//! δ = −J(x_j)⁻¹ R(xₖ) as long as the residual contracts, ‖R(xₖ₊₁)‖ ≤ ρ ‖R(xₖ)‖. A stale
//! Jacobian converges only linearly, but when the state moves little (small time steps, the
//! last iterations of a steady solve) one factorisation costs as much as tens of solves, so
//! contraction by ρ ≈ 0.3 per solve is cheaper than quadratic convergence per factorisation.
//! A stale step that decreases ‖R‖ by less than ρ is kept and the next iteration gets a fresh
//! Jacobian; one that does not decrease ‖R‖ at all is discarded and redone with a fresh
//! Jacobian (then with the usual line search), so reuse never makes Newton fail where the
//! exact method succeeds. The factorisation lives in the caller's [`LinearSolver`]; the
//! caller's [`JacobianCache`] records whether it is valid, so an unsteady driver can keep
//! one across time steps (thesis §2.8 chooses the Jacobian update by the same kind of
//! convergence monitor).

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

/// When Newton assembles and factors a new Jacobian.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum JacobianUpdate {
    /// Exact Newton: a fresh Jacobian at every iterate (quadratic convergence).
    #[default]
    EveryStep,
    /// Keep the last factorisation while ‖R(xₖ₊₁)‖ ≤ `contraction` · ‖R(xₖ)‖.
    WhileContracting { contraction: f64 },
}

/// Whether the caller's linear solver holds a usable factorisation of the system's
/// Jacobian. Owned by the caller and passed to [`solve_with_cache`] together with the same
/// solver, so the factorisation survives from one Newton solve to the next (e.g. across time
/// steps). Call [`JacobianCache::invalidate`] when the operator changes (new step size, new
/// θ, new mesh).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JacobianCache {
    valid: bool,
    /// Jacobians assembled and factored through this cache so far.
    pub factorisations: usize,
}

impl JacobianCache {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn invalidate(&mut self) {
        self.valid = false;
    }
    pub fn is_valid(&self) -> bool {
        self.valid
    }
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
    /// Exact Newton or reuse of the factorisation while the residual contracts.
    pub jacobian: JacobianUpdate,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            abs_tol: 1e-10,
            rel_tol: 1e-12,
            max_iterations: 25,
            max_halvings: 10,
            verbose: false,
            jacobian: JacobianUpdate::EveryStep,
        }
    }
}

/// What a Newton solve did, with the time spent in each part.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NewtonReport {
    /// Linear solves (accepted steps).
    pub iterations: usize,
    /// Jacobians assembled and factored in this solve (= iterations for exact Newton).
    pub factorisations: usize,
    /// Steps with a stale Jacobian that did not decrease ‖R‖ and were redone with a fresh one.
    pub rejected_stale_steps: usize,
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

/// Solves R(x) = 0 from the initial guess in `x` (which must satisfy the constraints), with a
/// fresh Jacobian cache (the solver's old factorisation, if any, is not used).
pub fn solve(
    system: &mut dyn NonlinearSystem,
    x: &mut [f64],
    solver: &mut dyn LinearSolver,
    settings: &NewtonSettings,
) -> Result<NewtonReport, NewtonError> {
    solve_with_cache(system, x, solver, settings, &mut JacobianCache::new())
}

/// [`solve`] with a Jacobian cache owned by the caller: with
/// [`JacobianUpdate::WhileContracting`] the factorisation in `solver` is reused from the last
/// call if `cache` says it is valid. `solver` must be the one used with `cache` before.
pub fn solve_with_cache(
    system: &mut dyn NonlinearSystem,
    x: &mut [f64],
    solver: &mut dyn LinearSolver,
    settings: &NewtonSettings,
    cache: &mut JacobianCache,
) -> Result<NewtonReport, NewtonError> {
    let n = system.n();
    let mut report = NewtonReport::default();
    let mut r = vec![0.0; n];
    let mut jac = system.new_matrix();
    let mut x_trial = vec![0.0; n];
    let mut r_trial = vec![0.0; n];
    let contraction = match settings.jacobian {
        JacobianUpdate::EveryStep => {
            cache.invalidate();
            None
        }
        JacobianUpdate::WhileContracting { contraction } => Some(contraction),
    };

    let t = Instant::now();
    system.residual(x, &mut r);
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
        let fresh = !cache.valid;
        if fresh {
            let t = Instant::now();
            system.residual_and_jacobian(x, &mut r, &mut jac);
            report.assemble_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            solver.factor(&jac).map_err(|source| NewtonError::Linear {
                iteration: k,
                source,
            })?;
            report.factor_s += t.elapsed().as_secs_f64();
            report.factorisations += 1;
            cache.factorisations += 1;
            cache.valid = true;
        }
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

        let t = Instant::now();
        if !fresh {
            // a stale Jacobian's step is taken whole if it contracts by ρ, else redone fresh
            for i in 0..n {
                x_trial[i] = x[i] + delta[i];
            }
            system.residual(&x_trial, &mut r_trial);
            report.assemble_s += t.elapsed().as_secs_f64();
            let trial = norm(&r_trial);
            let rho = contraction.unwrap_or(0.0);
            if !(trial.is_finite() && trial < res) {
                // no decrease: discard the step and redo it with a fresh Jacobian
                cache.valid = false;
                report.rejected_stale_steps += 1;
                k -= 1;
                if settings.verbose {
                    eprintln!("  newton   : stale Jacobian gives |R| = {trial:.3e}, refreshing");
                }
                continue;
            }
            if trial > rho * res && trial > tol {
                // a decrease, but too slow: keep the step, refresh for the next one
                cache.valid = false;
            }
            x.copy_from_slice(&x_trial);
            std::mem::swap(&mut r, &mut r_trial);
            res = trial;
            report.residuals.push(res);
            report.iterations = k;
            if settings.verbose {
                eprintln!("  newton {k:>2}: |R| = {res:.3e}  (stale Jacobian)");
            }
            continue;
        }
        // backtracking: α = 1, ½, ¼, … until ‖R(x + αδ)‖ < (1 − 10⁻⁴ α) ‖R(x)‖
        let mut alpha = 1.0;
        let mut halvings = 0;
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
                cache.valid = false;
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
        let previous = res;
        res = norm(&r);
        report.assemble_s += t.elapsed().as_secs_f64();
        report.residuals.push(res);
        report.iterations = k;
        if settings.verbose {
            eprintln!("  newton {:>2}: |R| = {:.3e}  (step {:.3})", k, res, alpha);
        }
        // keep this factorisation only if the fresh step itself contracted well
        cache.valid = match contraction {
            Some(rho) => alpha == 1.0 && res <= rho * previous,
            None => false,
        };
        if !res.is_finite() {
            return Err(NewtonError::NotFinite {
                iteration: k,
                report,
            });
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::linsolve::faer_lu::FaerLu;
    use crate::sparse::SparsityPattern;

    /// Rᵢ(x) = xᵢ³ + xᵢ + c (xᵢ₋₁ + xᵢ₊₁) − bᵢ: a tridiagonal nonlinear system whose
    /// Jacobian changes with x (so a stale one converges only linearly).
    struct Cubic {
        b: Vec<f64>,
        pattern: Arc<SparsityPattern>,
    }

    const C: f64 = 0.2;

    impl Cubic {
        fn new(n: usize) -> Self {
            let columns = (0..n)
                .map(|j| (j.saturating_sub(1)..(j + 2).min(n)).collect())
                .collect();
            Self {
                b: (0..n).map(|i| 1.0 + (i as f64).sin()).collect(),
                pattern: Arc::new(SparsityPattern::from_columns(n, columns)),
            }
        }
    }

    impl NonlinearSystem for Cubic {
        fn n(&self) -> usize {
            self.b.len()
        }
        fn residual(&mut self, x: &[f64], r: &mut [f64]) {
            let n = self.n();
            for i in 0..n {
                let left = if i > 0 { x[i - 1] } else { 0.0 };
                let right = if i + 1 < n { x[i + 1] } else { 0.0 };
                r[i] = x[i].powi(3) + x[i] + C * (left + right) - self.b[i];
            }
        }
        fn residual_and_jacobian(&mut self, x: &[f64], r: &mut [f64], jac: &mut CscMatrix) {
            self.residual(x, r);
            let p = jac.pattern.clone();
            for j in 0..self.n() {
                for k in p.col_ptr()[j]..p.col_ptr()[j + 1] {
                    let i = p.row_idx()[k];
                    jac.values[k] = if i == j { 3.0 * x[i] * x[i] + 1.0 } else { C };
                }
            }
        }
        fn new_matrix(&self) -> CscMatrix {
            CscMatrix::zeros(self.pattern.clone())
        }
    }

    fn run(update: JacobianUpdate, x0: f64) -> (Vec<f64>, NewtonReport) {
        let mut sys = Cubic::new(40);
        let mut x = vec![x0; 40];
        let settings = NewtonSettings {
            jacobian: update,
            ..NewtonSettings::default()
        };
        let rep = solve(&mut sys, &mut x, &mut FaerLu::new(), &settings).expect("converges");
        (x, rep)
    }

    #[test]
    fn reuse_reaches_the_same_solution_with_fewer_factorisations() {
        let (exact, rep_exact) = run(JacobianUpdate::EveryStep, 0.5);
        let (reused, rep_reuse) = run(JacobianUpdate::WhileContracting { contraction: 0.5 }, 0.5);
        assert_eq!(rep_exact.factorisations, rep_exact.iterations);
        assert!(
            rep_reuse.factorisations < rep_reuse.iterations,
            "{rep_reuse:?}"
        );
        assert!(rep_reuse.factorisations < rep_exact.factorisations);
        let diff = exact
            .iter()
            .zip(&reused)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-9, "{diff}");
    }

    #[test]
    fn a_stale_jacobian_that_does_not_contract_is_refreshed() {
        // ρ = 0 accepts no stale step: every iteration gets a fresh Jacobian
        let (_, rep) = run(JacobianUpdate::WhileContracting { contraction: 0.0 }, 2.0);
        assert_eq!(rep.factorisations, rep.iterations);
    }

    #[test]
    fn the_cache_carries_a_factorisation_into_the_next_solve() {
        let mut sys = Cubic::new(40);
        let mut solver = FaerLu::new();
        let mut cache = JacobianCache::new();
        let settings = NewtonSettings {
            jacobian: JacobianUpdate::WhileContracting { contraction: 0.5 },
            ..NewtonSettings::default()
        };
        let mut x = vec![0.5; 40];
        solve_with_cache(&mut sys, &mut x, &mut solver, &settings, &mut cache).unwrap();
        assert!(cache.is_valid());
        let before = cache.factorisations;
        // a slightly changed right-hand side: the old factorisation is good enough
        for b in &mut sys.b {
            *b *= 1.001;
        }
        let rep = solve_with_cache(&mut sys, &mut x, &mut solver, &settings, &mut cache).unwrap();
        assert_eq!(rep.factorisations, 0, "{rep:?}");
        assert_eq!(cache.factorisations, before);
        assert!(rep.iterations >= 1);
    }
}
