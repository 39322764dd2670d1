//! Adaptive time-step control driven by the Newton convergence (thesis §2.8: "When there
//! was quadratic convergence, only three Newton steps were needed … and hence, an increased
//! time step could also be used. If not, then the time step needs to be reduced.").
//!
//! The controller has no error estimator: it reads how hard Newton worked on a macro step.
//!
//! * Newton failed (no convergence, no decrease in the line search, a non-finite residual):
//!   the state is restored to the start of the step and the step is retried with Δt·shrink,
//!   down to `dt_min`; below that the failure is returned.
//! * converged in at most `fast_iterations` iterations per sub-step (quadratic convergence
//!   from a good start, three steps in the thesis): the next step is Δt·grow (≤ `dt_max`);
//! * converged but needed at least `slow_iterations`: the next step is Δt·shrink (≥ `dt_min`);
//! * otherwise Δt is kept.

use crate::linsolve::LinearSolver;
use crate::newton::NewtonReport;
use crate::time::stepper::{self, Restorable, StepError, ThetaProblem};

/// The parameters of the Newton-driven step control.
#[derive(Debug, Clone, PartialEq)]
pub struct StepControl {
    pub dt_min: f64,
    pub dt_max: f64,
    /// Factor > 1 applied after fast convergence.
    pub grow: f64,
    /// Factor in (0, 1) applied after slow convergence and on each retry.
    pub shrink: f64,
    /// At most this many Newton iterations (in every sub-step) count as fast.
    pub fast_iterations: usize,
    /// At least this many (in some sub-step) count as slow.
    pub slow_iterations: usize,
}

impl Default for StepControl {
    /// Δt ∈ [10⁻⁶, 1], ×1.25 after ≤ 3 iterations (the thesis' quadratic case), ×0.5 after
    /// ≥ 6 iterations or on a failure.
    fn default() -> Self {
        Self {
            dt_min: 1e-6,
            dt_max: 1.0,
            grow: 1.25,
            shrink: 0.5,
            fast_iterations: 3,
            slow_iterations: 6,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum StepControlError {
    #[error(
        "step control: {what} must be {expected}, got {got} \
         (dt_min {dt_min}, dt_max {dt_max}, grow {grow}, shrink {shrink})"
    )]
    Invalid {
        what: &'static str,
        expected: &'static str,
        got: f64,
        dt_min: f64,
        dt_max: f64,
        grow: f64,
        shrink: f64,
    },
    /// The step failed at every Δt down to `dt_min`; the state is the one before the step.
    #[error("step from t = {t} failed down to dt = {dt:.3e} after {attempts} attempts: {source}")]
    Failed {
        t: f64,
        dt: f64,
        attempts: usize,
        // boxed: StepError is large, and the Ok path should not pay for it
        #[source]
        source: Box<StepError>,
    },
}

/// What one controlled step did.
#[derive(Debug, Clone)]
pub struct ControlledStep {
    /// The step size that succeeded.
    pub dt: f64,
    /// The proposal for the next step.
    pub dt_next: f64,
    /// Failed attempts before the successful one.
    pub retries: usize,
    /// The Newton reports of the successful attempt's sub-steps.
    pub reports: Vec<NewtonReport>,
}

impl StepControl {
    pub fn validate(&self) -> Result<(), StepControlError> {
        let bad = |what, expected, got| StepControlError::Invalid {
            what,
            expected,
            got,
            dt_min: self.dt_min,
            dt_max: self.dt_max,
            grow: self.grow,
            shrink: self.shrink,
        };
        if !(self.dt_min > 0.0 && self.dt_min.is_finite()) {
            return Err(bad("dt_min", "positive", self.dt_min));
        }
        if !(self.dt_max >= self.dt_min && self.dt_max.is_finite()) {
            return Err(bad("dt_max", "at least dt_min", self.dt_max));
        }
        if !(self.grow >= 1.0 && self.grow.is_finite()) {
            return Err(bad("grow", "at least 1", self.grow));
        }
        if !(self.shrink > 0.0 && self.shrink < 1.0) {
            return Err(bad("shrink", "in (0, 1)", self.shrink));
        }
        if self.slow_iterations <= self.fast_iterations {
            return Err(bad(
                "slow_iterations",
                "larger than fast_iterations",
                self.slow_iterations as f64,
            ));
        }
        Ok(())
    }

    /// The next step size after a converged step of size `dt` whose sub-steps took
    /// `iterations` Newton iterations each.
    pub fn next_dt(&self, dt: f64, iterations: &[usize]) -> f64 {
        let most = iterations.iter().copied().max().unwrap_or(0);
        let next = if most <= self.fast_iterations {
            dt * self.grow
        } else if most >= self.slow_iterations {
            dt * self.shrink
        } else {
            dt
        };
        next.clamp(self.dt_min, self.dt_max)
    }

    /// Advances `state` of `problem` by one macro step of size at most `dt` (clamped to
    /// [dt_min, dt_max], and to `t_limit − t` so that a run ends on its final time), retrying
    /// failed attempts with smaller steps. On error the state is the one before the call.
    pub fn step<P: ThetaProblem>(
        &self,
        problem: &P,
        state: &mut P::State,
        dt: f64,
        t_limit: f64,
        solver: &mut dyn LinearSolver,
    ) -> Result<ControlledStep, StepControlError> {
        self.validate()?;
        let remaining = t_limit - state.time_state().t;
        let mut k = dt.clamp(self.dt_min, self.dt_max);
        // the last step may be shorter than dt_min: it only closes the interval
        let clamped_to_end = remaining > 0.0 && k >= remaining;
        if clamped_to_end {
            k = remaining;
        }
        let saved = state.save();
        let mut retries = 0;
        loop {
            match stepper::step(problem, state, k, solver) {
                Ok(reports) => {
                    let its: Vec<usize> = reports.iter().map(|r| r.iterations).collect();
                    // a step cut short by the final time says nothing about growing past it:
                    // propose from the step that was asked for
                    let basis = if clamped_to_end && retries == 0 {
                        dt.clamp(self.dt_min, self.dt_max)
                    } else {
                        k
                    };
                    return Ok(ControlledStep {
                        dt: k,
                        dt_next: self.next_dt(basis, &its),
                        retries,
                        reports,
                    });
                }
                Err(e) => {
                    state.restore(&saved);
                    let smaller = k * self.shrink;
                    if !e.is_retryable() || smaller < self.dt_min * (1.0 - 1e-12) {
                        return Err(StepControlError::Failed {
                            t: state.time_state().t,
                            dt: k,
                            attempts: retries + 1,
                            source: Box::new(e),
                        });
                    }
                    k = smaller;
                    retries += 1;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::mesh::QuadMesh;
    use crate::flow::boundary::{SpaceTimeVector, VelocityBc};
    use crate::flow::navier_stokes::ViscousForm;
    use crate::flow::unsteady::UnsteadyFlow;
    use crate::linsolve::default_solver;
    use crate::newton::NewtonSettings;
    use crate::time::scheme::TimeScheme;

    fn lid(p: [f64; 2], t: f64) -> [f64; 2] {
        // a lid that starts quickly to speed 400: Re = 400 on the unit cavity with ν = 1
        if p[1] > 1.0 - 1e-12 {
            [400.0 * (1.0 - (-10.0 * t).exp()), 0.0]
        } else {
            [0.0, 0.0]
        }
    }

    fn cavity<'a>(g: &'a SpaceTimeVector, max_iterations: usize) -> UnsteadyFlow<'a> {
        UnsteadyFlow {
            rho: 1.0,
            nu: 1.0,
            convection: true,
            viscous: ViscousForm::Gradient,
            forcing: None,
            boundary: ["bottom", "right", "top", "left"]
                .into_iter()
                .map(|n| (n, VelocityBc::Dirichlet(g)))
                .collect(),
            scheme: TimeScheme::BackwardEuler,
            quadrature: 3,
            discontinuities: Vec::new(),
            newton: NewtonSettings {
                max_iterations,
                ..NewtonSettings::default()
            },
        }
    }

    #[test]
    fn next_dt_grows_after_fast_and_shrinks_after_slow_convergence() {
        let c = StepControl::default();
        assert_eq!(c.next_dt(0.1, &[2, 3, 2]), 0.125);
        assert_eq!(c.next_dt(0.1, &[4, 5]), 0.1);
        assert_eq!(c.next_dt(0.1, &[2, 7, 2]), 0.05);
        assert_eq!(c.next_dt(0.9, &[1]), 1.0);
        assert!(StepControl {
            shrink: 1.5,
            ..c.clone()
        }
        .validate()
        .is_err());
        assert!(StepControl {
            slow_iterations: 3,
            ..c
        }
        .validate()
        .is_err());
    }

    /// A step that Newton cannot solve within its iteration budget at the large Δt is retried
    /// with smaller ones; the successful step leaves time, counters and state consistent with
    /// a plain step of the size it reports.
    #[test]
    fn a_failed_step_is_retried_with_a_smaller_dt() {
        let mesh = QuadMesh::unit_square(2);
        let flow = cavity(&lid, 3);
        let mut solver = default_solver();
        let control = StepControl {
            dt_min: 1e-3,
            dt_max: 10.0,
            ..StepControl::default()
        };
        // at Δt = 2 the impulsive lid needs more than 3 Newton iterations
        let mut state = flow.start(&mesh, &|_| [0.0, 0.0], 0.0).unwrap();
        let mut plain = flow.start(&mesh, &|_| [0.0, 0.0], 0.0).unwrap();
        assert!(flow.step(&mut plain, 2.0, solver.as_mut()).is_err());
        let done = control
            .step(&flow, &mut state, 2.0, f64::INFINITY, solver.as_mut())
            .unwrap();
        assert!(done.retries >= 1, "{done:?}");
        assert!((done.dt - 2.0 * 0.5f64.powi(done.retries as i32)).abs() < 1e-15);
        assert_eq!(state.t, done.dt);
        assert_eq!(state.steps, 1);
        assert_eq!(
            state.stats.newton_iterations,
            done.reports.iter().map(|r| r.iterations).sum::<usize>()
        );
        // the same step taken directly from the initial state gives the same solution
        let mut direct = flow.start(&mesh, &|_| [0.0, 0.0], 0.0).unwrap();
        flow.step(&mut direct, done.dt, solver.as_mut()).unwrap();
        let diff = state
            .x
            .iter()
            .zip(&direct.x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            diff < 1e-12,
            "restored retry differs from a direct step by {diff}"
        );
    }

    #[test]
    fn a_step_that_fails_down_to_dt_min_returns_the_error_and_the_old_state() {
        let mesh = QuadMesh::unit_square(2);
        let flow = cavity(&lid, 1);
        let mut solver = default_solver();
        let control = StepControl {
            dt_min: 0.5,
            dt_max: 10.0,
            ..StepControl::default()
        };
        let mut state = flow.start(&mesh, &|_| [0.0, 0.0], 0.0).unwrap();
        let before = state.x.clone();
        let err = control
            .step(&flow, &mut state, 2.0, f64::INFINITY, solver.as_mut())
            .unwrap_err();
        assert!(
            matches!(err, StepControlError::Failed { attempts: 3, .. }),
            "{err}"
        );
        assert_eq!(state.t, 0.0);
        assert_eq!(state.steps, 0);
        assert_eq!(state.x, before);
    }

    #[test]
    fn the_last_step_ends_on_the_final_time() {
        let mesh = QuadMesh::unit_square(1);
        let flow = cavity(&lid, 25);
        let mut solver = default_solver();
        let control = StepControl::default();
        let mut state = flow.start(&mesh, &|_| [0.0, 0.0], 0.0).unwrap();
        let done = control
            .step(&flow, &mut state, 0.4, 0.25, solver.as_mut())
            .unwrap();
        assert_eq!(state.t, 0.25);
        assert_eq!(done.dt, 0.25);
    }
}
