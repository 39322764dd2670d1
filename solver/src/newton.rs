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
//!
//! Krylov acceleration ([`JacobianUpdate::Krylov`]): an inexact Newton method (Dembo,
//! Eisenstat & Steihaug 1982). The Jacobian J(xₖ) is assembled at the iterate and the step
//! solves J(xₖ) δ = −R(xₖ) by FGMRES (`linsolve::krylov`) right-preconditioned by the kept
//! factorisation, which may be of any earlier Jacobian: of another iterate, of another
//! operator (another time step size or θ), or with other constrained rows (inflow nodes that
//! changed since, [`JacobianCache::constraints_changed`]; the preconditioned vectors are
//! projected onto the unconstrained unknowns, so a step never moves a constrained one). Only
//! the number of Krylov iterations depends on how far it is. The linear tolerance is the
//! forcing term [`Forcing`]. The factorisation is renewed, with the current Jacobian, when
//! FGMRES has not converged within [`KrylovSettings::max_iterations`] (at once) or needed
//! more than [`KrylovSettings::refresh_after`] (for the next step). Since every step solves
//! the current Newton equation, Newton takes about the exact method's number of iterations,
//! so the Newton-driven step control (`step_control`) still reads quadratic convergence,
//! where chord steps inflate the count.
//!
//! With an iterative linear solver (the multigrid, [`LinearSolver::is_iterative`]) the same
//! inexact Newton method applies to its own solves: a fresh step's setup is solved only to
//! ηₖ ‖R‖ by [`NewtonSettings::forcing`] (a linear system, [`NonlinearSystem::is_linear`], to
//! below Newton's tolerance at once), and a Krylov step's preconditioner is one cycle of the
//! kept setup ([`LinearSolver::precondition`]), not a whole solve. Measured on DFG 2D-1,
//! level 4, W(2,2), one thread, exact Newton from zero: 55 FGMRES iterations over 5 steps
//! (11 each, every solve to 1e-10) and 43–51 s, against 12 over the same 5 steps and 15–18 s.
//!
//! With [`KrylovSettings::chord`] the two are combined: chord steps first, while they
//! contract; after one that does not, FGMRES on the same factorisation, whose own refresh
//! rule decides when it is renewed. (Renewing it at once whenever chord steps stall, as an
//! earlier version did for a factorisation of the current operator, costs more where a
//! factorisation costs tens of solves: cylinder-shear to t = 12, level 5, one thread, 17
//! factorisations and 23.5 s against 7 and 21.5 s; level 6, 120 against 102.) At a fixed
//! step size this is the chord method above with FGMRES taking over its slow last
//! iterations (a chord step costs one triangular solve and one residual, a Newton–Krylov
//! step a Jacobian assembly, about five residuals, and an FGMRES iteration or more). The
//! same holds where the operator changes only by diagonal scalings ([`OperatorScaling`]:
//! the Fractional-Step-θ sub-steps), where the kept factorisation is used as the current
//! one's. Measured together (dfg-2d2 scene, level 1, t ≤ 2, one thread, a loaded machine):
//! Crank–Nicolson 4.7 s with chord steps (45 factorisations), 5.8 s Newton–Krylov;
//! Fractional-Step-θ 8.9 s with chord steps on one factorisation scaled across its
//! sub-steps, 13.0 s Newton–Krylov (before the scaling, chord steps refactorised at every
//! sub-step: 401 factorisations, 17.6 s on a quiet machine). Where the step size changes
//! otherwise (adaptive Δt) FGMRES on the kept factorisation saves the refactorisation.

use std::time::Instant;

use crate::linsolve::krylov::{fgmres, GmresSettings};
use crate::linsolve::{LinearSolver, LinearSolverError};
use crate::sparse::CscMatrix;

/// A nonlinear system R(x) = 0 with a Jacobian.
pub trait NonlinearSystem {
    fn n(&self) -> usize;
    fn residual(&mut self, x: &[f64], r: &mut [f64]);
    /// Residual and Jacobian at x; the matrix keeps its pattern between calls.
    fn residual_and_jacobian(&mut self, x: &[f64], r: &mut [f64], jac: &mut CscMatrix);
    fn new_matrix(&self) -> CscMatrix;
    /// Whether R is affine in x (Stokes): Newton's first step is then exact up to the linear
    /// solve, and an iterative solver is asked for Newton's tolerance at once rather than
    /// for a forcing term, which would only spread the one solve over several steps.
    fn is_linear(&self) -> bool {
        false
    }
    /// Sets the components of the constrained unknowns (unit rows, zero residual) to zero.
    /// A Newton step never moves them; a solve with a factorisation whose constrained rows
    /// were other ones (inflow nodes that changed since) would, so the step is projected.
    fn project_constrained(&self, _v: &mut [f64]) {}
}

/// When Newton assembles and factors a new Jacobian.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum JacobianUpdate {
    /// Exact Newton: a fresh Jacobian at every iterate (quadratic convergence).
    #[default]
    EveryStep,
    /// Keep the last factorisation while ‖R(xₖ₊₁)‖ ≤ `contraction` · ‖R(xₖ)‖.
    WhileContracting { contraction: f64 },
    /// The current Jacobian at every iterate, solved by FGMRES preconditioned by the kept
    /// factorisation (see the module docs).
    Krylov(KrylovSettings),
}

impl JacobianUpdate {
    /// A short description for reports.
    pub fn describe(&self) -> String {
        match self {
            JacobianUpdate::EveryStep => "exact Newton".into(),
            JacobianUpdate::WhileContracting { contraction } => {
                format!("factorisation kept while ‖R‖ contracts by ρ = {contraction} (chord steps)")
            }
            JacobianUpdate::Krylov(k) => match k.chord {
                None => format!(
                    "Newton–Krylov (FGMRES on the kept factorisation, at most {} iterations)",
                    k.max_iterations
                ),
                Some(rho) => format!(
                    "chord steps while ‖R‖ contracts by ρ = {rho}, then FGMRES on the kept \
                     factorisation (at most {} iterations)",
                    k.max_iterations
                ),
            },
        }
    }
}

/// How the Krylov-accelerated Newton step is solved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KrylovSettings {
    /// Refactorise (the current Jacobian) when FGMRES has not reached its tolerance after
    /// this many iterations. One iteration costs a pair of triangular solves and a product
    /// with J; a factorisation costs 10–40 pairs at the levels of the suites, so 20 wastes at
    /// most about one factorisation on the step that gives up.
    pub max_iterations: usize,
    /// Refactorise before the next Newton step when FGMRES needed more than this many
    /// iterations: the kept factorisation has drifted far enough from the Jacobian that the
    /// following solves would cost more than a factorisation saves.
    pub refresh_after: usize,
    /// Relative tolerance ηₖ of the linear solve, ‖J δ + R‖ ≤ ηₖ ‖R‖.
    pub forcing: Forcing,
    /// Chord steps δ = −M⁻¹R (no Jacobian assembly) first, while they contract ‖R‖ by this
    /// factor; Newton–Krylov steps after the first that does not. `None`: Newton–Krylov
    /// steps only.
    pub chord: Option<f64>,
}

impl Default for KrylovSettings {
    fn default() -> Self {
        Self {
            max_iterations: 20,
            refresh_after: 5,
            forcing: Forcing::EisenstatWalker,
            chord: None,
        }
    }
}

/// The forcing term ηₖ of the inexact Newton method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Forcing {
    /// Eisenstat & Walker (1996, SIAM J. Sci. Comput. 17, choice 2 with γ = 0.9, α = 2) with
    /// the safeguards of Kelley (1995, "Iterative Methods for Linear and Nonlinear Equations",
    /// eq. (6.20)): ηₖ = γ (‖Rₖ‖/‖Rₖ₋₁‖)², not below γ ηₖ₋₁² when that exceeds 0.1, at most
    /// η_max = 0.9, and never below 0.5 τ/‖Rₖ‖ where τ is Newton's own tolerance: the linear
    /// solve is as accurate as the convergence rate can use and no more accurate than
    /// Newton's stopping test needs (no oversolving), so ‖R‖ reaches τ in about the exact
    /// method's number of iterations.
    EisenstatWalker,
    /// [`Forcing::EisenstatWalker`] with the first step's η₀ given instead of η_max: for a
    /// start known to be close, such as a nested iteration's prolongated solution, already
    /// where Newton converges quadratically. There η_max spends a Newton step, and a
    /// multigrid setup, on a small decrease (DFG 2D-1, level 4: ‖R‖ from 1.3e-5 to 3.4e-7,
    /// where the exact step reaches 2.7e-11).
    EisenstatWalkerFrom(f64),
    /// A fixed relative tolerance.
    Fixed(f64),
}

impl Forcing {
    const GAMMA: f64 = 0.9;
    const ETA_MAX: f64 = 0.9;

    /// ηₖ from the residuals ‖Rₖ‖ (`res`), ‖Rₖ₋₁‖ and the relative residual the previous
    /// linear solve reached (`previous`, None at the first iterate), and Newton's tolerance τ.
    /// The safeguard uses the η reached rather than the one asked for (Kelley's ηₖ₋₁): FGMRES
    /// on a good preconditioner overshoots its tolerance by orders of magnitude in one
    /// iteration, and the requested η would then keep the next tolerance needlessly loose.
    pub fn eta(self, res: f64, previous: Option<(f64, f64)>, tol: f64) -> f64 {
        match self {
            Forcing::Fixed(eta) => eta,
            Forcing::EisenstatWalker | Forcing::EisenstatWalkerFrom(_) => {
                let eta_b = match previous {
                    None => match self {
                        Forcing::EisenstatWalkerFrom(eta_0) => eta_0,
                        _ => Self::ETA_MAX,
                    },
                    Some((prev_res, prev_eta)) => {
                        let a = Self::GAMMA * (res / prev_res).powi(2);
                        let safeguard = Self::GAMMA * prev_eta * prev_eta;
                        if safeguard <= 0.1 {
                            a.min(Self::ETA_MAX)
                        } else {
                            a.max(safeguard).min(Self::ETA_MAX)
                        }
                    }
                };
                eta_b.max(0.5 * tol / res).min(Self::ETA_MAX)
            }
        }
    }
}

/// Whether the caller's linear solver holds a usable factorisation of the system's
/// Jacobian. Owned by the caller and passed to [`solve_with_cache`] together with the same
/// solver, so the factorisation survives from one Newton solve to the next (e.g. across time
/// steps). Call [`JacobianCache::invalidate`] when the operator changes (new step size, new
/// θ, new mesh), [`JacobianCache::constraints_changed`] when only the constrained rows do.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JacobianCache {
    valid: bool,
    /// Jacobians assembled and factored through this cache so far.
    pub factorisations: usize,
    /// Krylov iterations run on the cached factorisations so far.
    pub linear_iterations: usize,
    /// Diagonal scalings under which the kept factorisation is that of the current
    /// operator (or closer to it); applied around every solve with it.
    scaling: Option<OperatorScaling>,
    /// The constrained rows changed since the factorisation (inflow nodes of a hyperbolic
    /// field): it differs from the current Jacobian in those rows, a change of low rank.
    rows_differ: bool,
}

/// Diagonal scalings D_r, D_c with J ≈ D_r J_f D_c between the current Jacobian J and the
/// factored one J_f, so that J⁻¹ ≈ D_c⁻¹ J_f⁻¹ D_r⁻¹: stored as the two inverses, applied to
/// the right-hand side (`rhs` = D_r⁻¹) and to the solution (`solution` = D_c⁻¹).
///
/// A θ-step's Jacobian is (1/k)(M + kθA) in the rows of the time-dependent fields, with the
/// pressure columns and rows (Bᵀ, B) free of k and θ. Two operators with the same kθ (the
/// three Fractional-Step-θ sub-steps, Glowinski's α, β are chosen so that θkα = θ′kβ;
/// Crank–Nicolson after Rannacher's two backward Euler half steps) therefore differ exactly
/// by D_r = r on the time-dependent rows, D_c = 1/r on the pressure columns, r = k_f/k, for
/// the Stokes part; their factorisation is shared (Turek 1999, §3.2, makes the same point
/// for the FS-θ scheme's operators).
#[derive(Debug, Clone, PartialEq)]
pub struct OperatorScaling {
    pub rhs: Vec<f64>,
    pub solution: Vec<f64>,
}

impl JacobianCache {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn invalidate(&mut self) {
        self.valid = false;
    }
    /// The set of constrained rows changed (e.g. the inflow nodes of B). The kept
    /// factorisation then differs from the current Jacobian by a few rows, a change of low
    /// rank that FGMRES resolves in about as many iterations as rows changed: with
    /// [`JacobianUpdate::Krylov`] it is kept as a preconditioner (until a fresh factorisation),
    /// otherwise the next solve factors afresh.
    pub fn constraints_changed(&mut self) {
        self.rows_differ = true;
    }
    /// The scalings to apply around the kept factorisation for the next solve (`None`: it
    /// is used as it is). A fresh factorisation drops them.
    pub fn set_scaling(&mut self, scaling: Option<OperatorScaling>) {
        self.scaling = scaling;
    }
    /// Solves with the kept factorisation in `solver`, under the scalings if there are any:
    /// v ← D_c⁻¹ J_f⁻¹ D_r⁻¹ v.
    fn solve_kept(
        &self,
        solver: &mut dyn LinearSolver,
        v: &mut [f64],
    ) -> Result<(), LinearSolverError> {
        self.under_scaling(v, |v| solver.solve_in_place(v))
    }
    /// [`LinearSolver::precondition`] with the kept factorisation, under the scalings:
    /// v ← D_c⁻¹ M⁻¹ D_r⁻¹ v.
    fn precondition_kept(
        &self,
        solver: &mut dyn LinearSolver,
        v: &mut [f64],
    ) -> Result<(), LinearSolverError> {
        self.under_scaling(v, |v| solver.precondition(v))
    }
    /// v ← D_c⁻¹ apply(D_r⁻¹ v), or apply(v) without scalings.
    fn under_scaling(
        &self,
        v: &mut [f64],
        apply: impl FnOnce(&mut [f64]) -> Result<(), LinearSolverError>,
    ) -> Result<(), LinearSolverError> {
        let Some(s) = &self.scaling else {
            return apply(v);
        };
        v.iter_mut().zip(&s.rhs).for_each(|(x, d)| *x *= d);
        apply(v)?;
        v.iter_mut().zip(&s.solution).for_each(|(x, d)| *x *= d);
        Ok(())
    }
    pub fn is_valid(&self) -> bool {
        self.valid
    }
    /// Records that the caller's solver holds a factorisation of the Jacobian that the next
    /// solve may reuse, made outside Newton: a restarted run refactoring the Jacobian its
    /// checkpoint kept, so that it takes the same Newton iterates as the run that wrote it.
    pub fn set_factored(&mut self) {
        self.valid = true;
        // factored with the current constrained rows
        self.rows_differ = false;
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
    /// The relative tolerance ηₖ of an iterative linear solver's own solves
    /// ([`LinearSolver::is_iterative`], the multigrid) on a nonlinear system: an inexact
    /// Newton method, as on the Krylov path. Exact Newton asks each multigrid solve for a
    /// residual below Newton's tolerance, ten orders of magnitude below ‖R₀‖, of which the
    /// early steps can use one or two (DFG 2D-1, level 4: 11 FGMRES iterations in each of 5
    /// steps). Direct solvers solve exactly whatever this says.
    pub forcing: Forcing,
    /// With chord steps: a solve that took more than this many leaves its factorisation
    /// invalid, so that the next solve (the next time step) starts from a fresh Jacobian.
    /// The contraction test alone renews a factorisation only once a chord step contracts
    /// by less than ρ, and as a flow drifts from the state it was factored at, the steps'
    /// chord counts grow long before that (the dfg-2d2 flow at level 2, Δt = 0.005: 3, 4, 4,
    /// 5, …, 9, 11 chord steps per time step between two factorisations); with the scaled factorisation of
    /// the Fractional-Step-θ sub-steps ρ = 0.5 is never reached at all (dfg-2d2 scene, level
    /// 1, t ≤ 3: one factorisation for 900 sub-steps, 8.7 iterations each, 22.1 s; with a
    /// limit of 5, 67 factorisations and 4.1 iterations each, 16.3 s). Where the
    /// contraction test is tighter it gains little: dfg-2d2 level 3 at Δt = 0.005, ρ = 0.5
    /// and a limit of 5 against ρ = 0.3 without, side by side, 349 s against 356 s (4,121
    /// chord steps and 151 factorisations against 5,218 and 122). `None`: no limit.
    pub chord_limit: Option<usize>,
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
            forcing: Forcing::EisenstatWalker,
            chord_limit: None,
        }
    }
}

/// What a Newton solve did, with the time spent in each part.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NewtonReport {
    /// Newton steps taken (accepted steps).
    pub iterations: usize,
    /// Jacobians assembled and factored in this solve (= iterations for exact Newton).
    pub factorisations: usize,
    /// FGMRES iterations of [`JacobianUpdate::Krylov`] (each one pair of triangular solves);
    /// steps solved directly with a fresh factorisation count none.
    pub linear_iterations: usize,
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

impl NewtonError {
    /// The work done before the failure (iterations, factorisations, timers), where the
    /// error carries it: a failed solve's cost belongs in a run's statistics too. A failed
    /// linear solve carries none.
    pub fn report(&self) -> Option<&NewtonReport> {
        match self {
            NewtonError::NotConverged { report, .. }
            | NewtonError::LineSearch { report, .. }
            | NewtonError::NotFinite { report, .. } => Some(report),
            NewtonError::Linear { .. } => None,
        }
    }
}

/// The linear residual an iterative solver is asked for, as a fraction of Newton's tolerance
/// ([`LinearSolver::set_target_residual`]).
const LINEAR_TARGET: f64 = 0.1;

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

/// How one Newton iteration gets its step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum StepKind {
    /// Assemble and factor J(xₖ), solve directly.
    Fresh,
    /// δ = −M⁻¹ R(xₖ) with the kept factorisation M, no assembly; taken whole if ‖R‖ drops.
    Chord,
    /// Assemble J(xₖ), solve by FGMRES preconditioned by M.
    Krylov,
}

/// [`solve`] with a Jacobian cache owned by the caller: with [`JacobianUpdate::WhileContracting`]
/// or [`JacobianUpdate::Krylov`] the factorisation in `solver` is reused from the last call
/// if `cache` says it is valid. `solver` must be the one used with `cache` before.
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
    // ρ of the chord steps (none: no chord steps) and the Krylov settings (none: a stale
    // factorisation is replaced instead of preconditioning FGMRES)
    let (contraction, krylov) = match settings.jacobian {
        JacobianUpdate::EveryStep => {
            cache.invalidate();
            (None, None)
        }
        JacobianUpdate::WhileContracting { contraction } => (Some(contraction), None),
        JacobianUpdate::Krylov(k) => (k.chord, Some(k)),
    };
    if cache.rows_differ && krylov.is_none() {
        // chord steps with other constrained rows would move constrained unknowns
        cache.valid = false;
    }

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
    let linear = |iteration: usize| move |source| NewtonError::Linear { iteration, source };
    // chord steps are tried while they contract; after one that does not, the rest of the
    // solve takes Newton (Krylov) steps
    let mut chord_ok = contraction.is_some();
    // (‖Rₖ₋₁‖, achieved ηₖ₋₁) of the last linear solve, for the forcing term
    let mut previous: Option<(f64, f64)> = None;
    // chord steps taken in this solve, for `chord_limit`
    let mut chord_steps = 0;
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
        let mut kind = if !cache.valid {
            StepKind::Fresh
        } else if chord_ok {
            StepKind::Chord
        } else if krylov.is_some() {
            StepKind::Krylov
        } else {
            // chord steps stopped contracting and there is no Krylov fallback
            StepKind::Fresh
        };
        // the forcing term of this iterate, before a fresh factorisation resets `previous`
        let eta_fresh = settings.forcing.eta(res, previous, tol);
        let mut delta = vec![0.0; n];
        // whether the factorisation should be renewed before the next step
        let mut refresh = false;
        if kind == StepKind::Krylov {
            let ks = krylov.expect("Krylov settings");
            let t = Instant::now();
            system.residual_and_jacobian(x, &mut r, &mut jac);
            report.assemble_s += t.elapsed().as_secs_f64();
            let eta = ks.forcing.eta(res, previous, tol);
            let b: Vec<f64> = r.iter().map(|v| -v).collect();
            let t = Instant::now();
            let out = fgmres(
                &|v, y| jac.mul_vec(v, y),
                &mut |v| {
                    cache.precondition_kept(solver, v)?;
                    system.project_constrained(v);
                    Ok(())
                },
                &b,
                &mut delta,
                &GmresSettings {
                    restart: ks.max_iterations,
                    max_iterations: ks.max_iterations,
                    tol: eta * res,
                },
            )
            .map_err(linear(k))?;
            report.solve_s += t.elapsed().as_secs_f64();
            report.linear_iterations += out.iterations;
            cache.linear_iterations += out.iterations;
            previous = Some((res, out.residual / res));
            refresh = out.iterations > ks.refresh_after;
            if settings.verbose {
                eprintln!(
                    "  newton   : FGMRES {} iterations, |Jδ + R|/|R| = {:.1e} (η = {eta:.1e}){}",
                    out.iterations,
                    out.residual / res,
                    if out.converged { "" } else { ", refactorising" }
                );
            }
            if !out.converged {
                // the kept factorisation is too far from J(xₖ): factor J(xₖ) itself
                kind = StepKind::Fresh;
                refresh = false;
            }
        } else if kind == StepKind::Fresh {
            let t = Instant::now();
            system.residual_and_jacobian(x, &mut r, &mut jac);
            report.assemble_s += t.elapsed().as_secs_f64();
        }
        if kind == StepKind::Fresh {
            let t = Instant::now();
            solver.factor(&jac).map_err(linear(k))?;
            report.factor_s += t.elapsed().as_secs_f64();
            report.factorisations += 1;
            cache.factorisations += 1;
            cache.valid = true;
            cache.rows_differ = false;
            cache.scaling = None;
            // with the fresh factorisation chord steps are worth trying again
            chord_ok = contraction.is_some();
            previous = Some((res, 0.0));
        }
        if kind != StepKind::Krylov {
            // δ = −M⁻¹ R: exact for a fresh factorisation, a chord step otherwise. An
            // iterative M is asked for a linear residual below Newton's tolerance, so that
            // an exact step can end the iteration (a linear problem in one step)
            let t = Instant::now();
            // an iterative solver of a nonlinear system solves J δ = −R to the forcing
            // term's ηₖ ‖R‖ (inexact Newton); otherwise to below Newton's tolerance
            let inexact = kind == StepKind::Fresh && solver.is_iterative() && !system.is_linear();
            let eta = eta_fresh;
            let target = if inexact {
                (eta * res).max(LINEAR_TARGET * tol)
            } else {
                LINEAR_TARGET * tol
            };
            solver.set_target_residual(Some(target));
            delta.iter_mut().zip(&r).for_each(|(d, v)| *d = -v);
            cache.solve_kept(solver, &mut delta).map_err(linear(k))?;
            system.project_constrained(&mut delta);
            report.solve_s += t.elapsed().as_secs_f64();
            // an iterative solver's own iterations (multigrid), beside FGMRES' on a kept LU
            report.linear_iterations += solver.iterations();
            cache.linear_iterations += solver.iterations();
            if inexact {
                // the relative residual reached, ‖J δ + R‖/‖R‖, for the next forcing term
                // (one product with J, against the tens a multigrid solve makes)
                let mut jd = vec![0.0; n];
                jac.mul_vec(&delta, &mut jd);
                system.project_constrained(&mut jd);
                jd.iter_mut().zip(&r).for_each(|(a, b)| *a += b);
                let reached = norm(&jd) / res;
                previous = Some((res, reached));
                if settings.verbose {
                    eprintln!(
                        "  newton   : {} {} iterations, |Jδ + R|/|R| = {reached:.1e} (η = {eta:.1e})",
                        solver.name(),
                        solver.iterations()
                    );
                }
            }
        }

        let t = Instant::now();
        if kind == StepKind::Chord {
            // a chord step is taken whole if it contracts by ρ; one that decreases ‖R‖ less
            // is kept and followed by Newton steps; one without decrease is discarded
            for i in 0..n {
                x_trial[i] = x[i] + delta[i];
            }
            system.residual(&x_trial, &mut r_trial);
            report.assemble_s += t.elapsed().as_secs_f64();
            let trial = norm(&r_trial);
            let rho = contraction.unwrap_or(0.0);
            chord_ok = trial <= rho * res || trial <= tol;
            // without Krylov a fresh factorisation follows a chord step that stalls; with
            // Krylov, FGMRES on the kept one
            let replace = krylov.is_none();
            if !(trial.is_finite() && trial < res) {
                report.rejected_stale_steps += 1;
                k -= 1;
                if replace {
                    cache.valid = false;
                }
                if settings.verbose {
                    eprintln!("  newton   : stale Jacobian gives |R| = {trial:.3e}, discarded");
                }
                continue;
            }
            if !chord_ok && replace {
                // a decrease, but too slow: keep the step, refresh for the next one
                cache.valid = false;
            }
            x.copy_from_slice(&x_trial);
            std::mem::swap(&mut r, &mut r_trial);
            res = trial;
            chord_steps += 1;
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
        let mut failed = false;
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
                failed = true;
                break;
            }
            alpha *= 0.5;
            halvings += 1;
        }
        report.assemble_s += t.elapsed().as_secs_f64();
        if failed {
            cache.valid = false;
            if kind == StepKind::Krylov {
                // an inexact step without decrease: redo it exactly with a fresh factorisation
                report.rejected_stale_steps += 1;
                k -= 1;
                continue;
            }
            return Err(NewtonError::LineSearch {
                iteration: k,
                residual: res,
                halvings,
                report,
            });
        }
        x.copy_from_slice(&x_trial);
        std::mem::swap(&mut r, &mut r_trial);
        let prev_res = res;
        res = norm(&r);
        report.residuals.push(res);
        report.iterations = k;
        if settings.verbose {
            eprintln!("  newton {:>2}: |R| = {:.3e}  (step {:.3})", k, res, alpha);
        }
        match (contraction, krylov) {
            // exact Newton: nothing is kept
            (None, None) => cache.valid = false,
            // chord steps follow only a fresh step that itself contracted well
            (Some(rho), None) => cache.valid = alpha == 1.0 && res <= rho * prev_res,
            // Krylov: the factorisation stays the preconditioner unless FGMRES found it
            // too far from the current Jacobian
            (_, Some(_)) => {
                cache.valid = !refresh;
                if kind == StepKind::Krylov {
                    chord_ok = false;
                }
            }
        }
        if !res.is_finite() {
            return Err(NewtonError::NotFinite {
                iteration: k,
                report,
            });
        }
    }
    if settings
        .chord_limit
        .is_some_and(|limit| chord_steps > limit)
    {
        cache.valid = false;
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

    /// A solve with more chord steps than `chord_limit` drops its factorisation, so the next
    /// solve factors afresh; without the limit (or with a limit it stays within) the same
    /// solves keep it.
    #[test]
    fn a_solve_beyond_the_chord_limit_renews_the_factorisation_for_the_next() {
        let solve_twice = |chord_limit: Option<usize>| {
            let mut sys = Cubic::new(40);
            let mut solver = FaerLu::new();
            let mut cache = JacobianCache::new();
            let settings = NewtonSettings {
                jacobian: JacobianUpdate::WhileContracting { contraction: 0.5 },
                chord_limit,
                ..NewtonSettings::default()
            };
            let mut x = vec![0.5; 40];
            let first = solve_with_cache(&mut sys, &mut x, &mut solver, &settings, &mut cache)
                .expect("converges");
            for b in &mut sys.b {
                *b *= 1.001;
            }
            let second = solve_with_cache(&mut sys, &mut x, &mut solver, &settings, &mut cache)
                .expect("converges");
            (first, second)
        };
        let (first, second) = solve_twice(None);
        let chords = first.iterations - first.factorisations;
        assert!(chords >= 2, "the first solve takes chord steps: {first:?}");
        assert_eq!(second.factorisations, 0, "kept without a limit: {second:?}");
        let (_, second) = solve_twice(Some(chords));
        assert_eq!(second.factorisations, 0, "within the limit: {second:?}");
        let (again, second) = solve_twice(Some(chords - 1));
        assert_eq!(
            (again.residuals, again.factorisations),
            (first.residuals, first.factorisations),
            "the limit does not change the solve itself"
        );
        assert!(second.factorisations >= 1, "renewed beyond it: {second:?}");
    }

    fn krylov(chord: Option<f64>) -> JacobianUpdate {
        JacobianUpdate::Krylov(KrylovSettings {
            chord,
            ..KrylovSettings::default()
        })
    }

    #[test]
    fn krylov_newton_reaches_the_exact_newton_state_with_fewer_factorisations() {
        let (exact, rep_exact) = run(JacobianUpdate::EveryStep, 0.5);
        let (x, rep) = run(krylov(None), 0.5);
        assert!(
            rep.factorisations < rep_exact.factorisations,
            "{rep:?} vs {rep_exact:?}"
        );
        assert!(rep.linear_iterations > 0, "{rep:?}");
        // every step solves the current Newton equation: about as many steps as the exact
        // method (the chord steps of `reuse_reaches_…` take many more)
        assert!(rep.iterations <= rep_exact.iterations + 1, "{rep:?}");
        let diff = exact
            .iter()
            .zip(&x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-9, "{diff}");
    }

    #[test]
    fn the_forcing_term_is_bounded_and_tied_to_newtons_tolerance() {
        let ew = Forcing::EisenstatWalker;
        assert_eq!(ew.eta(1.0, None, 1e-10), 0.9);
        // quadratic convergence observed (‖R‖ fell 100×, the last solve reached 1e-3):
        // η = 0.9·(1e-2)²
        let eta = ew.eta(1e-2, Some((1.0, 1e-3)), 1e-12);
        assert!((eta - 0.9e-4).abs() < 1e-12, "{eta}");
        // slow convergence keeps η from dropping faster than γ η²
        let eta = ew.eta(0.9, Some((1.0, 0.5)), 1e-12);
        assert!((eta - 0.729).abs() < 1e-12, "{eta}");
        // near Newton's tolerance: no more accuracy than ‖R‖ ≤ τ/2 needs
        let eta = ew.eta(1e-9, Some((1e-4, 1e-6)), 1e-10);
        assert!((eta - 0.05).abs() < 1e-12, "{eta}");
        assert_eq!(Forcing::Fixed(1e-6).eta(1.0, None, 1e-10), 1e-6);
    }

    struct Steady<'a> {
        asm: &'a crate::fem::assembly::Assembler,
        kernel: &'a dyn crate::fem::assembly::CellKernel,
    }

    impl NonlinearSystem for Steady<'_> {
        fn n(&self) -> usize {
            self.asm.n_dofs()
        }
        fn residual(&mut self, x: &[f64], r: &mut [f64]) {
            self.asm.residual(self.kernel, x, r);
        }
        fn residual_and_jacobian(&mut self, x: &[f64], r: &mut [f64], jac: &mut CscMatrix) {
            self.asm.residual_and_jacobian(self.kernel, x, r, jac);
        }
        fn new_matrix(&self) -> CscMatrix {
            self.asm.new_matrix()
        }
    }

    /// A Navier–Stokes Jacobian's factorisation kept from another viscosity (another
    /// operator) preconditions the Newton steps of the next solve: the converged state is the
    /// exact Newton one within Newton's tolerance, with fewer factorisations.
    #[test]
    fn krylov_reuse_across_operators_gives_the_exact_newton_state_on_navier_stokes() {
        use crate::fem::mesh::QuadMesh;
        use crate::flow::boundary::dirichlet_everywhere;
        use crate::flow::navier_stokes::ViscousForm;
        use crate::flow::steady::SteadyFlow;

        let mesh = QuadMesh::distorted_unit_square(2);
        let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]), 0.0];
        let f = |p: [f64; 2]| [p[0].cos(), p[0] * p[1]];
        let problem = |nu: f64, jacobian: JacobianUpdate| SteadyFlow {
            nu,
            convection: true,
            viscous: ViscousForm::Gradient,
            forcing: Some(&f),
            boundary: dirichlet_everywhere(&mesh, &g),
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings {
                jacobian,
                ..NewtonSettings::default()
            },
        };
        // ν = 0.1 then ν = 0.03, continuation as in the suites
        let solve = |jacobian: JacobianUpdate| {
            let first = problem(0.1, jacobian);
            let (disc, mut x) = first.discretise(&mesh).unwrap();
            let mut lu =
                crate::discretisation::linear_solver("faer+sc", &disc.assembler.dofs).unwrap();
            let mut cache = JacobianCache::new();
            let mut total = NewtonReport::default();
            for nu in [0.1, 0.03] {
                let p = problem(nu, jacobian);
                let kernel = p.kernel();
                let mut sys = Steady {
                    asm: &disc.assembler,
                    kernel: &kernel,
                };
                let rep =
                    solve_with_cache(&mut sys, &mut x, lu.as_mut(), &p.newton, &mut cache).unwrap();
                total.iterations += rep.iterations;
                total.factorisations += rep.factorisations;
                total.linear_iterations += rep.linear_iterations;
            }
            (x, total)
        };
        let (exact, rep_exact) = solve(JacobianUpdate::EveryStep);
        let scale = exact.iter().map(|a| a.abs()).fold(0.0, f64::max);
        // pure Newton–Krylov, and chord steps first with FGMRES on the other ν's factorisation
        for chord in [None, Some(0.5)] {
            let (x, rep) = solve(krylov(chord));
            assert!(
                rep.factorisations < rep_exact.factorisations,
                "{chord:?}: {rep:?} vs {rep_exact:?}"
            );
            assert!(rep.linear_iterations > 0, "{chord:?}: {rep:?}");
            let diff = exact
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                diff <= 1e-8 * scale,
                "{chord:?}: max |x − x_exact| = {diff:e} (scale {scale:e})"
            );
        }
    }

    /// [`Cubic`] with some unknowns constrained (unit rows, zero residual), as the inflow
    /// values of B are: which ones may change between solves.
    struct ConstrainedCubic {
        cubic: Cubic,
        constrained: Vec<bool>,
    }

    impl NonlinearSystem for ConstrainedCubic {
        fn n(&self) -> usize {
            self.cubic.n()
        }
        fn residual(&mut self, x: &[f64], r: &mut [f64]) {
            self.cubic.residual(x, r);
            self.project_constrained(r);
        }
        fn residual_and_jacobian(&mut self, x: &[f64], r: &mut [f64], jac: &mut CscMatrix) {
            self.cubic.residual_and_jacobian(x, r, jac);
            self.project_constrained(r);
            let p = jac.pattern.clone();
            for j in 0..self.n() {
                for k in p.col_ptr()[j]..p.col_ptr()[j + 1] {
                    let i = p.row_idx()[k];
                    if self.constrained[i] {
                        jac.values[k] = if i == j { 1.0 } else { 0.0 };
                    }
                }
            }
        }
        fn new_matrix(&self) -> CscMatrix {
            self.cubic.new_matrix()
        }
        fn project_constrained(&self, v: &mut [f64]) {
            for (x, &c) in v.iter_mut().zip(&self.constrained) {
                if c {
                    *x = 0.0;
                }
            }
        }
    }

    /// The constrained rows change between two solves (inflow nodes that came and went):
    /// with Krylov the kept factorisation preconditions FGMRES on the new rows, no
    /// factorisation is made, the constrained unknowns keep their values exactly and the
    /// state is the exact Newton one; without Krylov the next solve factors afresh.
    #[test]
    fn a_factorisation_with_other_constrained_rows_preconditions_fgmres() {
        let n = 40;
        let constrained_at = |set: &[usize]| {
            let mut c = vec![false; n];
            set.iter().for_each(|&i| c[i] = true);
            c
        };
        let first = constrained_at(&[0, 1, 2, 20]);
        let second = constrained_at(&[0, 1, 3, 4, 21]);
        for update in [
            krylov(None),
            krylov(Some(0.3)),
            JacobianUpdate::WhileContracting { contraction: 0.3 },
        ] {
            let settings = NewtonSettings {
                jacobian: update,
                ..NewtonSettings::default()
            };
            let mut sys = ConstrainedCubic {
                cubic: Cubic::new(n),
                constrained: first.clone(),
            };
            let mut solver = FaerLu::new();
            let mut cache = JacobianCache::new();
            let mut x = vec![0.5; n];
            solve_with_cache(&mut sys, &mut x, &mut solver, &settings, &mut cache).unwrap();
            assert!(cache.is_valid());
            // the new constrained unknowns take their values, the freed ones keep theirs
            sys.constrained = second.clone();
            for i in [3, 4, 21] {
                x[i] = 0.25 + 0.01 * i as f64;
            }
            let fixed: Vec<f64> = x.clone();
            cache.constraints_changed();
            let mut exact = x.clone();
            let rep = solve_with_cache(&mut sys, &mut x, &mut solver, &settings, &mut cache)
                .unwrap_or_else(|e| panic!("{update:?}: {e}"));
            if matches!(update, JacobianUpdate::Krylov(_)) {
                assert_eq!(rep.factorisations, 0, "{update:?}: {rep:?}");
                assert!(rep.linear_iterations > 0, "{update:?}: {rep:?}");
            } else {
                assert!(rep.factorisations >= 1, "{update:?}: {rep:?}");
            }
            for (i, _) in second.iter().enumerate().filter(|(_, &c)| c) {
                assert_eq!(x[i], fixed[i], "{update:?}: constrained unknown {i} moved");
            }
            let settings_exact = NewtonSettings::default();
            solve(&mut sys, &mut exact, &mut FaerLu::new(), &settings_exact).unwrap();
            let diff = exact
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(diff < 1e-9, "{update:?}: {diff}");
        }
    }
}
