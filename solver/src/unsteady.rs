//! Time-dependent incompressible flow: θ-scheme steps solved monolithically by Newton.
//!
//! Each sub-step of the chosen [`TimeScheme`] is a nonlinear saddle-point problem in
//! (uⁿ⁺¹, pⁿ⁺¹) (thesis §2.7–2.8): the Dirichlet values are set to g(tⁿ⁺¹), the kernel is
//! `NavierStokes` with θᵢ, ρ/kᵢ and the forcing at both ends, and Newton starts from uⁿ.

use crate::assembly::{Assembler, CellKernel};
use crate::dofmap::DofMap;
use crate::flow::{
    flow_fields, shift_pressure_to_zero_mean, velocity_constraints, ConstrainedDof, FlowError,
};
use crate::linsolve::LinearSolver;
use crate::mesh::QuadMesh;
use crate::navier_stokes::{NavierStokes, ViscousForm};
use crate::newton::{self, JacobianCache, NewtonReport, NewtonSettings, NonlinearSystem};
use crate::quadrature::QuadratureRule;
use crate::sparse::CscMatrix;
use crate::time_scheme::TimeScheme;

/// Time-dependent data g(x, t) or f(x, t).
pub type SpaceTimeVector = dyn Fn([f64; 2], f64) -> [f64; 2] + Sync;

pub enum UnsteadyBc<'a> {
    Dirichlet(&'a SpaceTimeVector),
    DoNothing,
}

pub struct UnsteadyFlow<'a> {
    pub rho: f64,
    pub nu: f64,
    pub convection: bool,
    pub viscous: ViscousForm,
    pub forcing: Option<&'a SpaceTimeVector>,
    pub boundary: Vec<(&'a str, UnsteadyBc<'a>)>,
    pub scheme: TimeScheme,
    pub quadrature: usize,
    pub newton: NewtonSettings,
}

/// A flow problem on one mesh, ready to step.
pub struct UnsteadyState {
    pub assembler: Assembler,
    /// The Dirichlet-constrained velocity dofs and their conditions.
    dirichlet: Vec<ConstrainedDof>,
    pub pinned_pressure: bool,
    pub x: Vec<f64>,
    pub t: f64,
    pub steps: usize,
    pub newton_iterations: usize,
    /// Whether the solver passed to [`UnsteadyFlow::step`] holds a factorisation that the
    /// next Newton solve may reuse (with `NewtonSettings::jacobian` = `WhileContracting`).
    /// Always pass the same solver to `step` for one state.
    pub jacobian: JacobianCache,
    /// (kᵢ, θᵢ) of the operator whose Jacobian `jacobian` refers to: the cache is dropped
    /// when the step size or θ changes (e.g. between Fractional-Step-θ sub-steps).
    operator: Option<(f64, f64)>,
    /// Start Newton from the linear extrapolation xⁿ + (k/kₚ)(xⁿ − xⁿ⁻¹) of the last two
    /// states instead of xⁿ (one-sub-step schemes only): its error is O(k²) instead of
    /// O(k), which saves Newton iterations, most with a reused Jacobian. Off by default.
    pub extrapolate: bool,
    /// xⁿ⁻¹ and the step size that led from it to xⁿ, for the extrapolation.
    previous: Option<(Vec<f64>, f64)>,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
}

impl UnsteadyState {
    pub fn dofs(&self) -> &DofMap {
        &self.assembler.dofs
    }
}

/// A θ sub-step to solve: the assembler and kernel, the state before it, its (kᵢ, θᵢ), and
/// whether one pressure dof is pinned (all-Dirichlet flow).
pub(crate) struct SubStep<'a> {
    pub(crate) asm: &'a Assembler,
    pub(crate) kernel: &'a dyn CellKernel,
    pub(crate) old: &'a [f64],
    pub(crate) operator: (f64, f64),
    pub(crate) pinned_pressure: bool,
}

/// Newton on one θ sub-step, shared by the flow and the fluid–elastic model: the caller's
/// factorisation (`cache`) is kept while the operator (kᵢ, θᵢ) stays the one it was made
/// for (thesis §2.8: the Jacobian is renewed when the convergence asks for it), and the
/// pressure is shifted to zero mean when it was pinned.
pub(crate) fn solve_substep(
    step: SubStep,
    x: &mut [f64],
    solver: &mut dyn LinearSolver,
    settings: &NewtonSettings,
    (cache, operator): (&mut JacobianCache, &mut Option<(f64, f64)>),
) -> Result<NewtonReport, newton::NewtonError> {
    let mut system = StepSystem {
        asm: step.asm,
        kernel: step.kernel,
        old: step.old,
    };
    if *operator != Some(step.operator) {
        cache.invalidate();
        *operator = Some(step.operator);
    }
    let rep = newton::solve_with_cache(&mut system, x, solver, settings, cache)?;
    if step.pinned_pressure {
        shift_pressure_to_zero_mean(step.asm, x);
    }
    Ok(rep)
}

/// One θ sub-step as a nonlinear system: the kernel reads the state before the step from
/// `old` (shared with the fluid–elastic model, [`crate::fluid_solid`]).
struct StepSystem<'a> {
    asm: &'a Assembler,
    kernel: &'a dyn CellKernel,
    old: &'a [f64],
}

impl NonlinearSystem for StepSystem<'_> {
    fn n(&self) -> usize {
        self.asm.n_dofs()
    }
    fn residual(&mut self, x: &[f64], r: &mut [f64]) {
        self.asm.residual_with_old(self.kernel, x, self.old, r);
    }
    fn residual_and_jacobian(&mut self, x: &[f64], r: &mut [f64], jac: &mut CscMatrix) {
        self.asm
            .residual_and_jacobian_with_old(self.kernel, x, self.old, r, jac);
    }
    fn new_matrix(&self) -> CscMatrix {
        self.asm.new_matrix()
    }
}

impl<'a> UnsteadyFlow<'a> {
    /// Dof map, pattern, constraints; the state starts from `initial(x)` for the velocity
    /// (nodal interpolation) and zero pressure, at time `t0`.
    pub fn start(
        &self,
        mesh: &QuadMesh,
        initial: &dyn Fn([f64; 2]) -> [f64; 2],
        t0: f64,
    ) -> Result<UnsteadyState, FlowError> {
        let dofs = DofMap::new(mesh, &flow_fields());
        let (u1, u2) = (dofs.fields[0].offset, dofs.fields[1].offset);
        let mut x = vec![0.0; dofs.n_dofs];
        for (node, p) in dofs.q2_coords.iter().enumerate() {
            let v = initial(*p);
            x[u1 + node] = v[0];
            x[u2 + node] = v[1];
        }
        let names: Vec<&str> = self.boundary.iter().map(|(n, _)| *n).collect();
        let is_dirichlet: Vec<bool> = self
            .boundary
            .iter()
            .map(|(_, bc)| matches!(bc, UnsteadyBc::Dirichlet(_)))
            .collect();
        let vc = velocity_constraints(mesh, &dofs, &names, &is_dirichlet)?;
        let (dirichlet, all_dirichlet) = (vc.dofs, vc.all_dirichlet);
        let mut constrained: Vec<usize> = dirichlet.iter().map(|d| d.dof).collect();
        if all_dirichlet {
            constrained.push(dofs.fields[2].offset);
        }
        let mut assembler =
            Assembler::new(mesh, dofs, QuadratureRule::gauss_square(self.quadrature));
        assembler.set_constrained(&constrained);
        let mut state = UnsteadyState {
            assembler,
            dirichlet,
            pinned_pressure: all_dirichlet,
            x,
            t: t0,
            steps: 0,
            newton_iterations: 0,
            jacobian: JacobianCache::new(),
            operator: None,
            extrapolate: false,
            previous: None,
            assemble_s: 0.0,
            factor_s: 0.0,
            solve_s: 0.0,
        };
        self.apply_dirichlet(&mut state, t0);
        Ok(state)
    }

    fn apply_dirichlet(&self, state: &mut UnsteadyState, t: f64) {
        for c in &state.dirichlet {
            if let UnsteadyBc::Dirichlet(g) = self.boundary[c.bc].1 {
                state.x[c.dof] = g(state.assembler.dofs.q2_coords[c.node], t)[c.component];
            }
        }
    }

    /// Advances `state` by one macro step of size `k` (all sub-steps of the scheme).
    pub fn step(
        &self,
        state: &mut UnsteadyState,
        k: f64,
        solver: &mut dyn LinearSolver,
    ) -> Result<Vec<NewtonReport>, FlowError> {
        let mut reports = Vec::new();
        let substeps = self.scheme.substeps(k);
        let single = substeps.len() == 1;
        for (ki, theta) in substeps {
            let (t_old, t_new) = (state.t, state.t + ki);
            let old = state.x.clone();
            if state.extrapolate && single {
                if let Some((prev, k_prev)) = &state.previous {
                    let s = ki / k_prev;
                    for (x, p) in state.x.iter_mut().zip(prev) {
                        *x += s * (*x - p);
                    }
                }
            }
            let f_new = self.forcing.map(|f| move |x: [f64; 2]| f(x, t_new));
            let f_old = self.forcing.map(|f| move |x: [f64; 2]| f(x, t_old));
            let kernel = NavierStokes {
                theta,
                mass: self.rho / ki,
                forcing_old: f_old.as_ref().map(|f| f as _),
                ..NavierStokes::steady(
                    self.nu,
                    self.convection,
                    self.viscous,
                    f_new.as_ref().map(|f| f as _),
                )
            };
            self.apply_dirichlet(state, t_new);
            let rep = solve_substep(
                SubStep {
                    asm: &state.assembler,
                    kernel: &kernel,
                    old: &old,
                    operator: (ki, theta),
                    pinned_pressure: state.pinned_pressure,
                },
                &mut state.x,
                solver,
                &self.newton,
                (&mut state.jacobian, &mut state.operator),
            )?;
            state.t = t_new;
            state.previous = (state.extrapolate && single).then_some((old, ki));
            state.newton_iterations += rep.iterations;
            state.assemble_s += rep.assemble_s;
            state.factor_s += rep.factor_s;
            state.solve_s += rep.solve_s;
            reports.push(rep);
        }
        state.steps += 1;
        Ok(reports)
    }
}
