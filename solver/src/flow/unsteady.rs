//! Time-dependent incompressible flow: θ-scheme steps solved monolithically by Newton.
//!
//! Each sub-step of the chosen [`TimeScheme`] is a nonlinear saddle-point problem in
//! (uⁿ⁺¹, pⁿ⁺¹) (thesis §2.7–2.8): the Dirichlet values are set to g(tⁿ⁺¹), the kernel is
//! [`NavierStokes`] with θᵢ, 1/kᵢ and the forcing at both ends, and Newton starts from uⁿ.
//! The stepping itself is the shared θ-stepper ([`crate::time::stepper`]); this module
//! gives it the flow's data and kernel.

use crate::discretisation::{Discretisation, SetupError};
use crate::fem::assembly::CellKernel;
use crate::fem::dofmap::{Field, FieldSet};
use crate::fem::mesh::QuadMesh;
use crate::flow::boundary::{apply_velocity_data, dirichlet_parts, SpaceTimeVector, VelocityBc};
use crate::flow::forces::volume_force;
use crate::flow::navier_stokes::{NavierStokes, ViscousForm};
use crate::linsolve::LinearSolver;
use crate::newton::{NewtonReport, NewtonSettings};
use crate::time::scheme::TimeScheme;
use crate::time::stepper::{self, StepError, ThetaProblem, TimeState};

/// An unsteady (Navier–)Stokes problem.
pub struct UnsteadyFlow<'a> {
    pub rho: f64,
    pub nu: f64,
    pub convection: bool,
    pub viscous: ViscousForm,
    pub forcing: Option<&'a SpaceTimeVector>,
    pub boundary: Vec<(&'a str, VelocityBc<'a>)>,
    pub scheme: TimeScheme,
    pub quadrature: usize,
    pub newton: NewtonSettings,
    /// Times at which the data jump: a step that starts at one of them takes
    /// [`TimeScheme::substeps_after_discontinuity`] (Rannacher's start-up for CN).
    pub discontinuities: Vec<f64>,
}

impl<'a> UnsteadyFlow<'a> {
    /// The discretisation of the flow fields on `mesh`; the state starts from `initial(x)`
    /// for the velocity (nodal interpolation) and zero pressure, at time `t0`.
    pub fn start(
        &self,
        mesh: &QuadMesh,
        initial: &dyn Fn([f64; 2]) -> [f64; 2],
        t0: f64,
    ) -> Result<TimeState, SetupError> {
        let disc = Discretisation::new(
            mesh,
            &FieldSet::flow(),
            &dirichlet_parts(&self.boundary),
            self.quadrature,
        )?;
        let dofs = disc.dofs();
        let (u1, u2) = (dofs.offset(Field::U1), dofs.offset(Field::U2));
        let mut x = vec![0.0; dofs.n_dofs];
        for (node, p) in dofs.q2_coords.iter().enumerate() {
            let v = initial(*p);
            x[u1 + node] = v[0];
            x[u2 + node] = v[1];
        }
        apply_velocity_data(&disc, &self.boundary, &mut x, t0);
        Ok(TimeState::new(disc, x, t0))
    }

    /// Advances `state` by one macro step of size `k` (all sub-steps of the scheme).
    pub fn step(
        &self,
        state: &mut TimeState,
        k: f64,
        solver: &mut dyn LinearSolver,
    ) -> Result<Vec<NewtonReport>, StepError> {
        stepper::step(self, state, k, solver)
    }

    /// The force (F_x, F_y) the flow exerts on boundary part `part` during the last
    /// sub-step, with the time it belongs to ([`crate::flow::forces`]: the step's own
    /// residual, attributed to tⁿ + θk); `None` before the first step.
    pub fn force(&self, state: &TimeState, part: usize) -> Option<(f64, [f64; 2])> {
        let last = state.last_substep.as_ref()?;
        let t_new = last.t_old + last.k;
        let force = self.with_kernel(last.k, last.theta, last.t_old, t_new, &mut |kernel| {
            volume_force(
                &state.disc.mesh,
                state.assembler(),
                kernel,
                &state.x,
                &last.x_old,
                part,
            )
        });
        Some((last.t_old + last.theta * last.k, force))
    }

    /// The steady operator's force on `part` at the state (the initial state of a run,
    /// before any step).
    pub fn steady_force(&self, state: &TimeState, part: usize) -> [f64; 2] {
        let kernel = NavierStokes {
            rho: self.rho,
            ..NavierStokes::steady(self.nu, self.convection, self.viscous, None)
        };
        volume_force(
            &state.disc.mesh,
            state.assembler(),
            &kernel,
            &state.x,
            &[],
            part,
        )
    }
}

impl ThetaProblem for UnsteadyFlow<'_> {
    type State = TimeState;

    fn scheme(&self) -> TimeScheme {
        self.scheme
    }

    fn discontinuities(&self) -> &[f64] {
        &self.discontinuities
    }

    fn newton(&self) -> &NewtonSettings {
        &self.newton
    }

    fn may_extrapolate(&self) -> bool {
        true
    }

    fn prepare(&self, state: &mut TimeState, t_new: f64) {
        apply_velocity_data(&state.disc, &self.boundary, &mut state.x, t_new);
    }

    fn with_kernel<R>(
        &self,
        k: f64,
        theta: f64,
        t_old: f64,
        t_new: f64,
        run: &mut dyn FnMut(&dyn CellKernel) -> R,
    ) -> R {
        let f_new = self.forcing.map(|f| move |x: [f64; 2]| f(x, t_new));
        let f_old = self.forcing.map(|f| move |x: [f64; 2]| f(x, t_old));
        let kernel = NavierStokes {
            theta,
            rho: self.rho,
            inv_dt: 1.0 / k,
            forcing_old: f_old.as_ref().map(|f| f as _),
            ..NavierStokes::steady(
                self.nu,
                self.convection,
                self.viscous,
                f_new.as_ref().map(|f| f as _),
            )
        };
        run(&kernel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::newton::{JacobianUpdate, KrylovSettings};

    /// A few Fractional-Step-θ steps of a driven cavity flow (ν = 0.01) with exact Newton,
    /// chord steps and Krylov acceleration (the last two keep their factorisation across
    /// the sub-steps, scaled, `newton::OperatorScaling`); `convection = false` makes it a
    /// Stokes flow.
    fn cavity(jacobian: JacobianUpdate) -> (Vec<f64>, usize, usize) {
        let mesh = QuadMesh::unit_square(3);
        let flow = cavity_flow(&mesh, jacobian, true);
        let mut state = flow.start(&mesh, &|_| [0.0, 0.0], 0.0).unwrap();
        let mut lu = crate::discretisation::linear_solver("faer+sc", state.dofs()).unwrap();
        for _ in 0..4 {
            flow.step(&mut state, 0.05, lu.as_mut()).unwrap();
        }
        assert_eq!(state.stats.factorisations, state.jacobian.factorisations);
        assert_eq!(
            state.stats.linear_iterations,
            state.jacobian.linear_iterations
        );
        (
            state.x,
            state.stats.factorisations,
            state.stats.linear_iterations,
        )
    }

    /// A regularised lid (zero at the corners and on the other walls), switched on.
    fn lid(p: [f64; 2], t: f64) -> [f64; 2] {
        let bump = 16.0 * p[0] * p[0] * (1.0 - p[0]) * (1.0 - p[0]);
        [(1.0 - (-20.0 * t).exp()) * bump * p[1].powi(4), 0.0]
    }

    fn cavity_flow(
        mesh: &QuadMesh,
        jacobian: JacobianUpdate,
        convection: bool,
    ) -> UnsteadyFlow<'_> {
        UnsteadyFlow {
            rho: 1.0,
            nu: 0.01,
            convection,
            viscous: ViscousForm::Gradient,
            forcing: None,
            boundary: mesh
                .boundary_parts
                .iter()
                .map(|p| {
                    (
                        p.name.as_str(),
                        VelocityBc::Dirichlet(&lid as &SpaceTimeVector),
                    )
                })
                .collect(),
            scheme: TimeScheme::FractionalStep,
            quadrature: 3,
            newton: NewtonSettings {
                jacobian,
                ..NewtonSettings::default()
            },
            discontinuities: Vec::new(),
        }
    }

    /// The Jacobians of the Fractional-Step-θ sub-steps (θk, α) and (θ′k, β) of a Stokes
    /// flow differ exactly by the diagonal scalings of `Discretisation::operator_scaling`
    /// (θkα = θ′kβ), constrained rows included: J₂ = D_r J₁ D_c entry by entry.
    #[test]
    fn fractional_step_jacobians_differ_by_the_operator_scaling() {
        let mesh = QuadMesh::unit_square(2);
        let flow = cavity_flow(&mesh, JacobianUpdate::EveryStep, false);
        let state = flow.start(&mesh, &|_| [0.0, 0.0], 0.0).unwrap();
        let n = state.disc.n_dofs();
        let x: Vec<f64> = (0..n)
            .map(|i| ((i * 37 % 101) as f64) / 101.0 - 0.5)
            .collect();
        let subs = TimeScheme::FractionalStep.substeps(0.1);
        let jacobian = |(k, theta): (f64, f64)| {
            flow.with_kernel(k, theta, 0.0, k, &mut |kernel| {
                let mut r = vec![0.0; n];
                let mut j = state.assembler().new_matrix();
                state
                    .assembler()
                    .residual_and_jacobian_with_old(kernel, &x, &x, &mut r, &mut j);
                j.to_dense()
            })
        };
        let (j1, j2) = (jacobian(subs[0]), jacobian(subs[1]));
        let s = state.disc.operator_scaling(subs[0].0 / subs[1].0);
        let scale = j2.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut worst = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let scaled = j1[i][j] / s.rhs[i] / s.solution[j];
                worst = worst.max((scaled - j2[i][j]).abs());
            }
        }
        assert!(
            worst <= 1e-12 * scale,
            "max |D_r J₁ D_c − J₂| = {worst:e} (scale {scale:e})"
        );
        // and the scaling is not the identity: without it the two differ at O(1)
        let unscaled = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| (j1[i][j] - j2[i][j]).abs())
            .fold(0.0, f64::max);
        assert!(unscaled > 0.1 * scale, "{unscaled:e}");
    }

    /// Newton's start from the extrapolation of the last states (`extrapolation_degree`):
    /// Crank–Nicolson steps of the cavity with chord steps need fewer Newton iterations the
    /// higher the degree (each degree gains an order of k in the start's error; 47, 42, 36,
    /// 36 for degrees 0–3: the counts are whole iterations, so the last gain can fall
    /// below one) and reach the same solution.
    #[test]
    fn higher_degree_extrapolation_saves_newton_iterations() {
        let mesh = QuadMesh::unit_square(3);
        let mut flow = cavity_flow(
            &mesh,
            JacobianUpdate::WhileContracting { contraction: 0.5 },
            true,
        );
        flow.scheme = TimeScheme::CrankNicolson;
        let run = |degree: usize| {
            let mut state = flow.start(&mesh, &|_| [0.0, 0.0], 0.0).unwrap();
            state.extrapolation_degree = degree;
            let mut lu = crate::discretisation::linear_solver("faer+sc", state.dofs()).unwrap();
            for _ in 0..12 {
                flow.step(&mut state, 0.01, lu.as_mut()).unwrap();
            }
            (state.x, state.stats.newton_iterations)
        };
        let runs: Vec<_> = (0..=3).map(run).collect();
        let its: Vec<usize> = runs.iter().map(|r| r.1).collect();
        assert!(
            its[1] < its[0] && its[2] < its[1] && its[3] <= its[2],
            "Newton iterations with degree 0, 1, 2, 3: {its:?}"
        );
        let scale = runs[0].0.iter().map(|a| a.abs()).fold(0.0, f64::max);
        for (degree, (x, _)) in runs.iter().enumerate().skip(1) {
            let diff = runs[0]
                .0
                .iter()
                .zip(x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(diff <= 1e-8 * scale, "degree {degree}: max |Δx| = {diff:e}");
        }
    }

    #[test]
    fn fractional_step_substeps_share_one_factorisation() {
        let (exact, f_exact, _) = cavity(JacobianUpdate::EveryStep);
        let (x_chord, f_chord, _) = cavity(JacobianUpdate::WhileContracting { contraction: 0.5 });
        let (x_krylov, f_krylov, _) = cavity(JacobianUpdate::Krylov(KrylovSettings::default()));
        // 12 sub-steps with 8 changes of (kᵢ, θᵢ): one factorisation serves them all while
        // the chord steps contract (it used to be renewed at every change)
        assert!(f_chord < 8 && f_chord < f_exact, "{f_chord} vs {f_exact}");
        assert!(
            f_krylov < 8 && f_krylov < f_exact,
            "{f_krylov} vs {f_exact}"
        );
        let scale = exact.iter().map(|a| a.abs()).fold(0.0, f64::max);
        for x in [&x_chord, &x_krylov] {
            let diff = exact
                .iter()
                .zip(x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                diff <= 1e-8 * scale,
                "max |x − x_exact| = {diff:e} (scale {scale:e})"
            );
        }
    }
}
