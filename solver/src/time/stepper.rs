//! The θ-stepper every time-dependent problem shares (thesis §2.7–2.8).
//!
//! A macro step of size k is the sequence of θ sub-steps (kᵢ, θᵢ) of the scheme
//! ([`TimeScheme::substeps`]; Rannacher's start-up after a jump of the data,
//! [`TimeScheme::substeps_after_discontinuity`]). Each sub-step is a nonlinear saddle-point
//! problem solved monolithically by Newton: the problem sets its data at tⁿ⁺¹ (Dirichlet
//! values, constraints that follow the flow), gives the cell kernel of the sub-step, and may
//! act after it (advance a passive level set, reinitialise). What differs between the flow,
//! the fluid–elastic model and pure transport is only that: the [`ThetaProblem`] hooks.
//! Everything else — the sub-step loop, the kept factorisation across steps, the statistics,
//! saving and restoring a state for a retried step — is here, once.

use crate::discretisation::Discretisation;
use crate::fem::assembly::{Assembler, CellKernel};
use crate::linsolve::LinearSolver;
use crate::newton::{
    self, JacobianCache, JacobianUpdate, NewtonError, NewtonReport, NewtonSettings, NonlinearSystem,
};
use crate::sparse::CscMatrix;
use crate::time::scheme::TimeScheme;
use serde::{Deserialize, Serialize};

/// Why a time step failed.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error(transparent)]
    Newton(#[from] NewtonError),
    /// A failure of the model's own part of the step (e.g. the level-set transport).
    #[error("{0}")]
    Model(Box<dyn std::error::Error + Send + Sync>),
}

impl StepError {
    /// Whether a smaller step may succeed: Newton did not converge or blew up. A failed
    /// linear solve (a singular matrix) is structural, and so are the model's own failures.
    pub fn is_retryable(&self) -> bool {
        matches!(self, StepError::Newton(n) if !matches!(n, NewtonError::Linear { .. }))
    }
}

/// What the steps of a run cost, summed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    pub newton_iterations: usize,
    /// Jacobians assembled and factored.
    pub factorisations: usize,
    /// Krylov iterations of the linear solves (0 for plain direct solves).
    pub linear_iterations: usize,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
}

impl SolveStats {
    pub fn add(&mut self, rep: &NewtonReport) {
        self.newton_iterations += rep.iterations;
        self.factorisations += rep.factorisations;
        self.linear_iterations += rep.linear_iterations;
        self.assemble_s += rep.assemble_s;
        self.factor_s += rep.factor_s;
        self.solve_s += rep.solve_s;
    }
}

/// The last sub-step taken: its size, θ, the time it started from and the state before it,
/// so that quantities defined by the step's own residual (forces) can be evaluated after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LastSubstep {
    pub k: f64,
    pub theta: f64,
    pub t_old: f64,
    pub x_old: Vec<f64>,
}

/// The state of a time-dependent problem: its discretisation, unknowns and time, and what
/// the steps so far cost.
pub struct TimeState {
    pub disc: Discretisation,
    /// The unknowns of the Newton system.
    pub x: Vec<f64>,
    pub t: f64,
    /// Macro steps taken.
    pub steps: usize,
    pub stats: SolveStats,
    /// Whether the solver passed to the steps holds a usable factorisation (Newton with
    /// Jacobian reuse keeps it across steps); always pass the same solver for one state.
    pub jacobian: JacobianCache,
    /// (kᵢ, θᵢ) of the operator the kept factorisation belongs to.
    operator: Option<(f64, f64)>,
    /// Start Newton from the polynomial of this degree through the last degree + 1 states,
    /// evaluated at the new time, instead of xⁿ (0, the default: off; 1: the linear
    /// xⁿ + (k/kₚ)(xⁿ − xⁿ⁻¹); for Fractional-Step-θ the last sub-step states, at their
    /// times): its error is O(k^(degree+1)) instead of O(k), which saves Newton
    /// iterations, most with a reused Jacobian ([`extrapolation_weights`]). Before enough
    /// states exist the degree is what they allow.
    pub extrapolation_degree: usize,
    /// xⁿ⁻¹ and the step size that led from it to xⁿ, for the extrapolation.
    previous: Option<(Vec<f64>, f64)>,
    /// xⁿ⁻², xⁿ⁻³, … (as many as the degree needs beyond `previous`), each with the step
    /// size that led from it to the next.
    earlier: Vec<(Vec<f64>, f64)>,
    pub last_substep: Option<LastSubstep>,
}

impl TimeState {
    pub fn new(disc: Discretisation, x: Vec<f64>, t: f64) -> Self {
        assert_eq!(x.len(), disc.n_dofs(), "one value per unknown");
        Self {
            disc,
            x,
            t,
            steps: 0,
            stats: SolveStats::default(),
            jacobian: JacobianCache::new(),
            operator: None,
            extrapolation_degree: 0,
            previous: None,
            earlier: Vec::new(),
            last_substep: None,
        }
    }

    pub fn dofs(&self) -> &crate::fem::dofmap::DofMap {
        self.disc.dofs()
    }

    pub fn assembler(&self) -> &Assembler {
        &self.disc.assembler
    }

    /// What [`Restorable::restore`] needs of this part of a state.
    pub fn save(&self) -> SavedTimeState {
        SavedTimeState {
            x: self.x.clone(),
            t: self.t,
            steps: self.steps,
            stats: self.stats,
            previous: self.previous.clone(),
            earlier: self.earlier.clone(),
            last_substep: self.last_substep.clone(),
        }
    }

    /// The operator (kᵢ, θᵢ) of the factorisation the solver keeps for the next step, if it
    /// keeps one: what a checkpoint needs, with the matrix, to continue with the same Newton
    /// iterates ([`TimeState::resume_factorisation`]).
    pub fn kept_operator(&self) -> Option<(f64, f64)> {
        self.operator.filter(|_| self.jacobian.is_valid())
    }

    /// A restarted run's kept factorisation: the solver passed to the steps has just
    /// factored the Jacobian of the operator (kᵢ, θᵢ) that [`TimeState::kept_operator`]
    /// named when the checkpoint was written.
    pub fn resume_factorisation(&mut self, operator: (f64, f64)) {
        self.operator = Some(operator);
        self.jacobian.set_factored();
    }

    pub fn restore(&mut self, s: &SavedTimeState) {
        self.x.copy_from_slice(&s.x);
        self.t = s.t;
        self.steps = s.steps;
        self.stats = s.stats;
        self.previous = s.previous.clone();
        self.earlier = s.earlier.clone();
        self.last_substep = s.last_substep.clone();
    }
}

/// A copy of a [`TimeState`]'s unknowns, time and counters; serialisable, so that a run can
/// be continued from it (a checkpoint).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SavedTimeState {
    x: Vec<f64>,
    t: f64,
    steps: usize,
    stats: SolveStats,
    previous: Option<(Vec<f64>, f64)>,
    /// Absent in checkpoints written before the higher-degree extrapolation.
    #[serde(default)]
    earlier: Vec<(Vec<f64>, f64)>,
    last_substep: Option<LastSubstep>,
}

impl SavedTimeState {
    /// The number of unknowns (what a restored state must have).
    pub fn n_dofs(&self) -> usize {
        self.x.len()
    }
    pub fn t(&self) -> f64 {
        self.t
    }
    pub fn steps(&self) -> usize {
        self.steps
    }
}

/// A problem's state that a retried step can go back to.
pub trait Restorable {
    type Saved;
    fn save(&self) -> Self::Saved;
    fn restore(&mut self, saved: &Self::Saved);
    /// The shared part of the state.
    fn time_state(&self) -> &TimeState;
    fn time_state_mut(&mut self) -> &mut TimeState;
}

impl Restorable for TimeState {
    type Saved = SavedTimeState;
    fn save(&self) -> SavedTimeState {
        TimeState::save(self)
    }
    fn restore(&mut self, saved: &SavedTimeState) {
        TimeState::restore(self, saved)
    }
    fn time_state(&self) -> &TimeState {
        self
    }
    fn time_state_mut(&mut self) -> &mut TimeState {
        self
    }
}

/// The physics of a θ-step problem: what the shared stepper ([`step`]) asks of it.
pub trait ThetaProblem {
    type State: Restorable;

    fn scheme(&self) -> TimeScheme;
    /// Times at which the data jump (Rannacher's start-up there, see [`step`]).
    fn discontinuities(&self) -> &[f64] {
        &[]
    }
    fn newton(&self) -> &NewtonSettings;
    /// Whether the sub-step from the state may start Newton from the extrapolation of the
    /// last states (`TimeState::extrapolation_degree`; only where the unknowns are all part
    /// of the Newton system).
    fn may_extrapolate(&self) -> bool {
        false
    }
    /// Sets the data of the sub-step ending at `t_new` in the state: Dirichlet values,
    /// constraints that follow the flow. Called before the Newton solve, with `x` still the
    /// state at the start of the sub-step.
    fn prepare(&self, state: &mut Self::State, t_new: f64);
    /// Calls `run` with the cell kernel of the sub-step of size `k` and weight `theta` from
    /// `t_old` to `t_new` (a callback, so that the kernel may borrow data built for it).
    fn with_kernel<R>(
        &self,
        k: f64,
        theta: f64,
        t_old: f64,
        t_new: f64,
        run: &mut dyn FnMut(&dyn CellKernel) -> R,
    ) -> R;
    /// What follows the Newton solve of a sub-step (e.g. transport of a passive level set
    /// with the sub-step's velocity, reinitialisation); `old` is the state before it.
    fn after_substep(
        &self,
        _state: &mut Self::State,
        _old: &[f64],
        _k: f64,
        _theta: f64,
    ) -> Result<(), StepError> {
        Ok(())
    }
}

/// Advances `state` by one macro step of size `k` (all sub-steps of the scheme), with the
/// same `solver` for every step of one state (its factorisation is kept while the operator
/// (kᵢ, θᵢ) and the constrained rows stay those it was made for, thesis §2.8: the Jacobian
/// is renewed when the convergence asks for it). A step that starts at one of the problem's
/// discontinuities takes [`TimeScheme::substeps_after_discontinuity`].
pub fn step<P: ThetaProblem>(
    problem: &P,
    state: &mut P::State,
    k: f64,
    solver: &mut dyn LinearSolver,
) -> Result<Vec<NewtonReport>, StepError> {
    let t0 = state.time_state().t;
    let at_jump = problem
        .discontinuities()
        .iter()
        .any(|&t| (t0 - t).abs() <= 1e-9 * k.max(t.abs()));
    let scheme = problem.scheme();
    let substeps = if at_jump {
        scheme.substeps_after_discontinuity(k)
    } else {
        scheme.substeps(k)
    };
    let mut reports = Vec::with_capacity(substeps.len());
    for (ki, theta) in substeps {
        let (t_old, t_new) = {
            let ts = state.time_state();
            (ts.t, ts.t + ki)
        };
        let old = state.time_state().x.clone();
        {
            let ts = state.time_state_mut();
            if ts.extrapolation_degree > 0 && problem.may_extrapolate() {
                if let Some((prev, k_prev)) = &ts.previous {
                    // the past states at their times relative to tⁿ = 0
                    let mut past = vec![(-k_prev, prev.as_slice())];
                    let mut t = -k_prev;
                    for (x, k) in ts.earlier.iter().take(ts.extrapolation_degree - 1) {
                        t -= k;
                        past.push((t, x.as_slice()));
                    }
                    let times: Vec<f64> = std::iter::once(0.0)
                        .chain(past.iter().map(|p| p.0))
                        .collect();
                    let w = extrapolation_weights(&times, ki);
                    for (i, x) in ts.x.iter_mut().enumerate() {
                        *x = w[0] * *x
                            + past
                                .iter()
                                .zip(&w[1..])
                                .map(|(p, w)| w * p.1[i])
                                .sum::<f64>();
                    }
                }
            }
        }
        problem.prepare(state, t_new);
        let ts = state.time_state_mut();
        // The kept factorisation is of the operator (k_f, θ_f). With k_f θ_f = kᵢ θᵢ it is
        // the current operator's up to diagonal scalings (`OperatorScaling`: every
        // Fractional-Step-θ sub-step, Crank–Nicolson after the backward Euler start-up), so
        // it is used as the current one's: chord steps, renewed when they stop contracting
        // (with Krylov acceleration FGMRES on it takes over instead).
        // Otherwise (a new step size of the adaptive Δt, a retried step) it is kept only with
        // Krylov acceleration, scaled to match the mass term, as the preconditioner of
        // FGMRES, which solves with the current Jacobian: a new step size costs a few Krylov
        // iterations instead of a factorisation. Without Krylov it is dropped: chord steps
        // with a factorisation of another step size would inflate the Newton counts that
        // the adaptive step control reads.
        let krylov = matches!(problem.newton().jacobian, JacobianUpdate::Krylov(_));
        // the kept operator if it is another one than this sub-step's
        let other = ts
            .operator
            .filter(|&op| ts.jacobian.is_valid() && op != (ki, theta));
        let equivalent = other.is_some_and(|(kf, tf)| same_up_to_scaling(kf, tf, ki, theta));
        let scaled = other.filter(|_| krylov || equivalent);
        if other.is_some() && scaled.is_none() {
            ts.jacobian.invalidate();
        }
        ts.jacobian
            .set_scaling(scaled.map(|(kf, _)| ts.disc.operator_scaling(kf / ki)));
        let factorisations = ts.jacobian.factorisations;
        let result = problem.with_kernel(ki, theta, t_old, t_new, &mut |kernel| {
            let t = std::time::Instant::now();
            let mut system = StepSystem::new(&ts.disc.assembler, kernel, &old);
            let explicit_s = t.elapsed().as_secs_f64();
            newton::solve_with_cache(
                &mut system,
                &mut ts.x,
                solver,
                problem.newton(),
                &mut ts.jacobian,
            )
            .map(|mut rep| {
                rep.assemble_s += explicit_s;
                rep
            })
        });
        // whatever the outcome, a factorisation made in the solve is of this operator
        if ts.jacobian.factorisations > factorisations {
            ts.operator = Some((ki, theta));
        }
        let rep = result?;
        ts.disc.normalise_pressure(&mut ts.x);
        ts.stats.add(&rep);
        if ts.extrapolation_degree > 0 {
            if let Some(p) = ts.previous.take() {
                ts.earlier.insert(0, p);
                ts.earlier.truncate(ts.extrapolation_degree - 1);
            }
            ts.previous = Some((old.clone(), ki));
        } else {
            // switched off: states kept now would be at the wrong times when switched on
            ts.previous = None;
            ts.earlier.clear();
        }
        problem.after_substep(state, &old, ki, theta)?;
        let ts = state.time_state_mut();
        ts.t = t_new;
        ts.last_substep = Some(LastSubstep {
            k: ki,
            theta,
            t_old,
            x_old: old,
        });
        reports.push(rep);
    }
    state.time_state_mut().steps += 1;
    Ok(reports)
}

/// Whether the θ-step Jacobians of (k_f, θ_f) and (k, θ) differ by diagonal scalings only
/// (the same kθ, [`crate::newton::OperatorScaling`]).
fn same_up_to_scaling(k_f: f64, theta_f: f64, k: f64, theta: f64) -> bool {
    (k_f * theta_f - k * theta).abs() <= 1e-12 * (k * theta).abs()
}

/// The weights of the Lagrange extrapolation from the states at `times` (distinct) to
/// time `t`: the polynomial of degree `times.len() − 1` through (tⱼ, xⱼ) is Σⱼ wⱼ xⱼ at
/// t, wⱼ = Πᵢ≠ⱼ (t − tᵢ)/(tⱼ − tᵢ). For equal steps k and t = k: 2, −1 (linear); 3, −3, 1
/// (quadratic); 4, −6, 4, −1 (cubic).
pub fn extrapolation_weights(times: &[f64], t: f64) -> Vec<f64> {
    (0..times.len())
        .map(|j| {
            (0..times.len())
                .filter(|&i| i != j)
                .map(|i| (t - times[i]) / (times[j] - times[i]))
                .product()
        })
        .collect()
}

/// One θ sub-step as a nonlinear system: the kernel reads the state before the step from
/// `old`.
struct StepSystem<'a> {
    asm: &'a Assembler,
    kernel: &'a dyn CellKernel,
    old: &'a [f64],
    /// The terms that do not depend on the new state (the old state's and the data's),
    /// assembled once for all Newton iterates of the step when the kernel can split them:
    /// with chord steps a Crank–Nicolson step evaluates its residual 6–8 times.
    explicit: Option<Vec<f64>>,
}

impl<'a> StepSystem<'a> {
    fn new(asm: &'a Assembler, kernel: &'a dyn CellKernel, old: &'a [f64]) -> Self {
        let explicit = asm.explicit_residual(kernel, old);
        Self {
            asm,
            kernel,
            old,
            explicit,
        }
    }
}

impl NonlinearSystem for StepSystem<'_> {
    fn n(&self) -> usize {
        self.asm.n_dofs()
    }
    fn residual(&mut self, x: &[f64], r: &mut [f64]) {
        match &self.explicit {
            Some(e) => self.asm.residual_with_explicit(self.kernel, x, e, r),
            None => self.asm.residual_with_old(self.kernel, x, self.old, r),
        }
    }
    fn residual_and_jacobian(&mut self, x: &[f64], r: &mut [f64], jac: &mut CscMatrix) {
        match &self.explicit {
            Some(e) => self
                .asm
                .residual_and_jacobian_with_explicit(self.kernel, x, e, r, jac),
            None => self
                .asm
                .residual_and_jacobian_with_old(self.kernel, x, self.old, r, jac),
        }
    }
    fn new_matrix(&self) -> CscMatrix {
        self.asm.new_matrix()
    }
    fn project_constrained(&self, v: &mut [f64]) {
        self.asm.zero_constrained(v);
    }
}

#[cfg(test)]
mod tests {
    use super::extrapolation_weights;

    #[test]
    fn extrapolation_weights_reproduce_polynomials_of_their_degree() {
        // equal steps k = 1 to t = 1: the weights of the doc comment
        let equal = [
            (vec![0.0, -1.0], vec![2.0, -1.0]),
            (vec![0.0, -1.0, -2.0], vec![3.0, -3.0, 1.0]),
            (vec![0.0, -1.0, -2.0, -3.0], vec![4.0, -6.0, 4.0, -1.0]),
        ];
        for (times, expected) in equal {
            let w = extrapolation_weights(&times, 1.0);
            for (a, b) in w.iter().zip(&expected) {
                assert!((a - b).abs() < 1e-14, "{times:?}: {w:?}");
            }
        }
        // uneven steps (Fractional-Step-θ sub-steps): exact for every polynomial of degree
        // ≤ d through d + 1 points, one degree higher is not reproduced
        let times = [0.0, -0.29, -0.71, -1.0];
        let t = 0.29;
        let w = extrapolation_weights(&times, t);
        for degree in 0..=4 {
            let p = |s: f64| (1.0 + s).powi(degree) + 0.5 * s;
            let value: f64 = times.iter().zip(&w).map(|(s, w)| w * p(*s)).sum();
            let err = (value - p(t)).abs();
            if degree <= 3 {
                assert!(err < 1e-13, "degree {degree}: {err:e}");
            } else {
                assert!(err > 1e-6, "degree {degree} reproduced: {err:e}");
            }
        }
    }
}
