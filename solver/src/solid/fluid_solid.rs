//! Time stepping of the fully Eulerian fluid–elastic model (thesis §2.3, §2.7–2.8; SPEC §1):
//! u, p, B (and φ for the `blended` formulation) solved monolithically by Newton with the
//! analytic Jacobian of [`FluidSolid`] at every θ sub-step, by the shared θ-stepper
//! ([`crate::time::stepper`]).
//!
//! Fields (SPEC §2, thesis Table 4.1): u₁, u₂, B₁₁, B₁₂, B₂₂, φ in Q2 and p in P1disc, so
//! NDOF = 6·N_Q2 + 3·NEL. For the `thesis` formulation φ is a passive marker: it lives on
//! the same Q2 nodes but is advanced after the flow step by the level-set transport (thesis
//! §3.2), so the Newton system has 5·N_Q2 + 3·NEL unknowns ([`Formulation::fields`]); for
//! `blended` it is part of it.
//!
//! Boundary conditions: the velocity per named part (Dirichlet or do-nothing, as for the
//! flow). B and φ obey hyperbolic equations, which take data only where the flow enters
//! the domain: B is fixed to the fluid's value (thesis §2.5.1: B_h = 0; blended: B = I), or
//! to given data, at the inflow nodes of ∂Ω (u·n < 0), and φ (`blended`) is held at its old
//! value there, as the standalone level-set transport does ([`crate::solid::level_set::Inflow`]).
//! The inflow nodes are decided at each sub-step from the velocity the step starts from
//! (the new Dirichlet data where there is some, the old velocity on do-nothing parts); when
//! they change, so do the constrained rows, and the kept factorisation is dropped (with
//! Krylov acceleration it stays FGMRES' preconditioner, [`crate::newton`]).
//!
//! The pressure unknown is p̃ = p − ½ G tr S ([`crate::solid::elastic`], [`StressForm`]); the
//! physical pressure is [`FluidSolidFlow::physical_pressure`].

use std::time::Instant;

use crate::discretisation::{Discretisation, SetupError};
use crate::fem::assembly::CellKernel;
use crate::fem::dofmap::{DofMap, Field, FieldSet, TENSOR_B, VELOCITY};
use crate::fem::mesh::QuadMesh;
use crate::fem::probe::p1disc_at_nodes;
use crate::flow::boundary::{apply_velocity_data, dirichlet_parts, VelocityBc};
use crate::flow::navier_stokes::{NavierStokes, ViscousForm};
use crate::linsolve::faer_lu::FaerLu;
use crate::linsolve::LinearSolver;
use crate::newton::{NewtonReport, NewtonSettings};
use crate::solid::elastic::{min_eigenvalue, solid_heaviside, FluidSolid, Formulation, StressForm};
use crate::solid::level_set::redistance::{ReinitSchedule, ReinitStats, Reinitialiser};
use crate::solid::level_set::{
    boundary_normals, signed_distance_to_disks, with_periodic_images, Disk, LevelSetError,
    LevelSetTransport, Reinitialisation, Stabilisation, TransportKernel, TransportOptions,
};
use crate::time::scheme::TimeScheme;
use crate::time::stepper::{self, Restorable, SavedTimeState, StepError, ThetaProblem, TimeState};

/// Why a fluid–elastic problem could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum FluidSolidError {
    #[error(transparent)]
    Setup(#[from] SetupError),
    #[error(transparent)]
    LevelSet(#[from] LevelSetError),
}

/// Data for B on the boundary, B(x, t) as (B₁₁, B₁₂, B₂₂).
pub type TensorData = dyn Fn([f64; 2], f64) -> [f64; 3] + Sync;

/// The fluid–elastic problem.
pub struct FluidSolidFlow<'a> {
    pub rho: f64,
    pub nu: f64,
    /// G of the neo-Hookean solid.
    pub shear_modulus: f64,
    pub formulation: Formulation,
    /// Deviatoric (the isotropic part of the solid stress in the pressure) unless stated.
    pub stress_form: StressForm,
    /// Galerkin, SUPG or streamline diffusion for the B equation.
    pub b_stabilisation: Stabilisation,
    /// Symmetric (2ν D(u), SPEC §1) unless stated.
    pub viscous: ViscousForm,
    pub boundary: Vec<(&'a str, VelocityBc<'a>)>,
    /// B on ∂Ω; `None`: the fluid's value (0 for `thesis`, I for `blended`).
    pub b_dirichlet: Option<&'a TensorData>,
    pub disks: Vec<Disk>,
    pub scheme: TimeScheme,
    pub quadrature: usize,
    pub newton: NewtonSettings,
    /// Level-set transport (thesis eq. (3.2.1)): Galerkin or stabilised.
    pub stabilisation: Stabilisation,
    /// Reinitialisation after each step (thesis §3.3); `Implicit` acts inside the step.
    pub reinitialisation: Reinitialisation,
    /// When the post-step reinitialisation is applied, and the area correction.
    pub reinit_schedule: ReinitSchedule,
    /// Width ε of the initial transition of B from the solid's I to the fluid's value,
    /// B = H_ε(φ) I + (1 − H_ε(φ)) B_fluid; 0: the thesis' sharp nodal jump.
    pub initial_b_width: f64,
    /// Times at which the data jump (the start from rest with moving walls, walls that
    /// stop): a step that starts at one of them takes the scheme's
    /// [`TimeScheme::substeps_after_discontinuity`] (Rannacher's start-up for
    /// Crank–Nicolson). Empty: the plain scheme everywhere.
    pub discontinuities: Vec<f64>,
}

/// The passive level set of the `thesis` formulation: φ at the Q2 nodes, its φ-only dof
/// map and its transport.
struct PassiveLevelSet {
    phi: Vec<f64>,
    dofs: DofMap,
    transport: LevelSetTransport,
}

/// The state of a fluid–elastic run.
pub struct FluidSolidState {
    /// The Newton system's unknowns (u, p̃, B, and φ for `blended`), time and statistics.
    pub base: TimeState,
    /// Q2 nodes on ∂Ω with the sum of the outward normals of their boundary edges.
    boundary_normals: Vec<(usize, [f64; 2])>,
    /// The boundary nodes where the flow enters (u·n < 0), where B (and φ) are fixed.
    pub inflow_nodes: Vec<usize>,
    /// Sub-steps at which the inflow nodes changed (each drops the kept factorisation).
    pub inflow_changes: usize,
    /// `thesis` only: φ beside the Newton system.
    passive: Option<PassiveLevelSet>,
    /// Time in the level-set transport and reinitialisation (`thesis`: a separate solve).
    pub level_set_s: f64,
    /// `blended`, `thesis-sharp`: the post-step reinitialisation of the φ in the Newton
    /// system (`thesis` has it in its passive transport); not restored by a retried step.
    reinitialiser: Reinitialiser,
}

/// What a retried step restores of a [`FluidSolidState`] (serialisable: a checkpoint).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SavedFluidSolidState {
    base: SavedTimeState,
    phi_passive: Option<Vec<f64>>,
    inflow_nodes: Vec<usize>,
    inflow_changes: usize,
    level_set_s: f64,
}

impl SavedFluidSolidState {
    /// The shared part (unknowns of the Newton system, time, counters).
    pub fn time_state(&self) -> &SavedTimeState {
        &self.base
    }
    /// The number of values of φ beside the Newton system (`thesis`), if any.
    pub fn n_passive(&self) -> Option<usize> {
        self.phi_passive.as_ref().map(Vec::len)
    }
}

impl FluidSolidState {
    /// The calls and seconds of the post-step reinitialisation (of the passive transport
    /// for `thesis`).
    pub fn reinit_stats(&self) -> ReinitStats {
        match &self.passive {
            Some(p) => p.transport.reinitialiser().stats,
            None => self.reinitialiser.stats,
        }
    }

    /// The number of values of φ beside the Newton system (`thesis`), if any.
    pub fn n_passive(&self) -> Option<usize> {
        self.passive.as_ref().map(|p| p.phi.len())
    }

    pub fn dofs(&self) -> &DofMap {
        self.base.dofs()
    }

    pub fn mesh(&self) -> &QuadMesh {
        &self.base.disc.mesh
    }

    /// All unknowns of the model, φ included for both formulations (thesis Table 4.1 NDOF).
    pub fn n_model_dofs(&self) -> usize {
        self.base.disc.n_dofs() + self.passive.as_ref().map_or(0, |p| p.phi.len())
    }

    /// φ at the Q2 nodes.
    pub fn phi(&self) -> &[f64] {
        match (&self.passive, self.dofs().get(Field::Phi)) {
            (Some(p), _) => &p.phi,
            (None, Some(f)) => &self.base.x[f.range()],
            (None, None) => unreachable!("φ is in the system or beside it"),
        }
    }

    /// The values of Q2 field `f` at the Q2 nodes.
    pub fn q2_field(&self, f: Field) -> Option<&[f64]> {
        if f == Field::Phi {
            return Some(self.phi());
        }
        let d = self.dofs().get(f)?;
        Some(&self.base.x[d.range()])
    }

    /// B at Q2 node `node`, as (B₁₁, B₁₂, B₂₂).
    pub fn b_at(&self, node: usize) -> [f64; 3] {
        TENSOR_B.map(|f| self.base.x[self.dofs().offset(f) + node])
    }

    /// The smallest eigenvalue of B over the Q2 nodes: negative where the discrete B has
    /// lost the positive (semi-)definiteness of a left Cauchy–Green tensor.
    pub fn b_min_eigenvalue(&self) -> f64 {
        (0..self.dofs().n_q2_nodes)
            .map(|n| min_eigenvalue(self.b_at(n)))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether every unknown (the passive φ too) is finite.
    pub fn is_finite(&self) -> bool {
        self.base.x.iter().chain(self.phi()).all(|v| v.is_finite())
    }

    /// The inflow constraints of B (and φ) for the nodes `inflow`.
    fn inflow_constraints(&self, inflow: &[usize]) -> Vec<usize> {
        let dofs = self.dofs();
        let b_off = TENSOR_B.map(|f| dofs.offset(f));
        let phi_off = dofs.get(Field::Phi).map(|f| f.offset);
        let mut constrained = Vec::with_capacity(4 * inflow.len());
        for &node in inflow {
            constrained.extend(b_off.iter().map(|o| o + node));
            constrained.extend(phi_off.map(|o| o + node));
        }
        constrained
    }
}

impl Restorable for FluidSolidState {
    type Saved = SavedFluidSolidState;

    fn save(&self) -> SavedFluidSolidState {
        SavedFluidSolidState {
            base: self.base.save(),
            phi_passive: self.passive.as_ref().map(|p| p.phi.clone()),
            inflow_nodes: self.inflow_nodes.clone(),
            inflow_changes: self.inflow_changes,
            level_set_s: self.level_set_s,
        }
    }

    fn restore(&mut self, s: &SavedFluidSolidState) {
        self.base.restore(&s.base);
        if let (Some(p), Some(phi)) = (self.passive.as_mut(), &s.phi_passive) {
            p.phi.copy_from_slice(phi);
        }
        if self.inflow_nodes != s.inflow_nodes {
            let constraints = self.inflow_constraints(&s.inflow_nodes);
            self.base.disc.set_varying_constraints(constraints);
            self.base.jacobian.constraints_changed();
        }
        self.inflow_nodes = s.inflow_nodes.clone();
        self.inflow_changes = s.inflow_changes;
        self.level_set_s = s.level_set_s;
    }

    fn time_state(&self) -> &TimeState {
        &self.base
    }

    fn time_state_mut(&mut self) -> &mut TimeState {
        &mut self.base
    }
}

/// The physical pressure p = p̃ + ½ G tr S of a fluid–elastic state, in the two views of
/// the VTK output: per cell at its centre, and per Q2 node (the average over the adjacent
/// cells of the P1disc p̃, [`p1disc_at_nodes`], plus the nodal ½ G tr S).
#[derive(Debug, Clone, PartialEq)]
pub struct PhysicalPressure {
    pub cell_centre: Vec<f64>,
    pub nodal: Vec<f64>,
}

impl<'a> FluidSolidFlow<'a> {
    /// The fluid's value of B: 0 (thesis) or I (blended).
    fn fluid_b(&self) -> [f64; 3] {
        match self.formulation {
            Formulation::Thesis => [0.0; 3],
            Formulation::Blended { .. } => [1.0, 0.0, 1.0],
        }
    }

    /// The fields of the Newton system.
    pub fn fields(&self) -> FieldSet {
        self.formulation.fields()
    }

    /// Dof map, pattern and constraints; the initial state at rest with φ the signed
    /// distance to the disks and B = I in the solid (φ < 0 at the node) and the fluid's
    /// value elsewhere.
    pub fn start(&self, mesh: &QuadMesh, t0: f64) -> Result<FluidSolidState, FluidSolidError> {
        if self.disks.is_empty() {
            return Err(LevelSetError::Parameter("the scene has no solid disk".into()).into());
        }
        let disc = Discretisation::new(
            mesh,
            &self.fields(),
            &dirichlet_parts(&self.boundary),
            self.quadrature,
        )?;
        let dofs = disc.dofs();
        let n_q2 = dofs.n_q2_nodes;
        let images = with_periodic_images(mesh, &self.disks);
        let phi0: Vec<f64> = dofs
            .q2_coords
            .iter()
            .map(|&p| signed_distance_to_disks(p, &images))
            .collect();
        let mut x = vec![0.0; dofs.n_dofs];
        let b_off = TENSOR_B.map(|f| dofs.offset(f));
        let fluid = self.fluid_b();
        for node in 0..n_q2 {
            // the solid fraction at the node: sharp (thesis) or smoothed over ε
            let h = if self.initial_b_width > 0.0 {
                solid_heaviside(phi0[node], self.initial_b_width).0
            } else if phi0[node] < 0.0 {
                1.0
            } else {
                0.0
            };
            let solid = [1.0, 0.0, 1.0];
            for c in 0..3 {
                x[b_off[c] + node] = h * solid[c] + (1.0 - h) * fluid[c];
            }
        }
        let passive = if let Some(f) = dofs.get(Field::Phi) {
            x[f.range()].copy_from_slice(&phi0);
            None
        } else {
            let options = TransportOptions {
                stabilisation: self.stabilisation,
                reinitialisation: self.reinitialisation,
                schedule: self.reinit_schedule,
                ..TransportOptions::crank_nicolson(1.0)
            };
            Some(PassiveLevelSet {
                phi: phi0,
                dofs: DofMap::new(mesh, &FieldSet::level_set()),
                transport: LevelSetTransport::new(mesh, options, Box::new(FaerLu::new()))?,
            })
        };
        let normals = boundary_normals(mesh, disc.dofs());
        let mut state = FluidSolidState {
            base: TimeState::new(disc, x, t0),
            boundary_normals: normals,
            inflow_nodes: Vec::new(),
            inflow_changes: 0,
            passive,
            level_set_s: 0.0,
            reinitialiser: Reinitialiser::new(self.reinitialisation, self.reinit_schedule),
        };
        self.prepare(&mut state, t0);
        Ok(state)
    }

    /// Advances `state` by one macro step of size `k` (all sub-steps of the scheme): the
    /// Newton solve of the coupled system, then for `thesis` the transport of the passive φ
    /// with the sub-step's mean velocity ½(uⁿ + uⁿ⁺¹) (second order, like the θ = ½ step),
    /// then the reinitialisation.
    pub fn step(
        &self,
        state: &mut FluidSolidState,
        k: f64,
        solver: &mut dyn LinearSolver,
    ) -> Result<Vec<NewtonReport>, StepError> {
        stepper::step(self, state, k, solver)
    }

    /// ½ G tr S at every Q2 node: the part of the physical pressure that p̃ does not hold.
    pub fn isotropic_pressure(&self, state: &FluidSolidState) -> Vec<f64> {
        let kernel = self.kernel(1.0, 1.0);
        let phi = state.phi();
        (0..state.dofs().n_q2_nodes)
            .map(|n| kernel.isotropic_pressure(state.b_at(n), phi[n]))
            .collect()
    }

    /// The physical pressure p = p̃ + ½ G tr S at point `p` (None outside the mesh).
    pub fn physical_pressure_at(&self, state: &FluidSolidState, p: [f64; 2]) -> Option<f64> {
        let at = |f: Field| {
            crate::fem::probe::evaluate(state.mesh(), state.dofs(), &state.base.x, f.name(), p)
        };
        let b = [at(Field::B11)?, at(Field::B12)?, at(Field::B22)?];
        let phi = if self.formulation.couples_phi() {
            at(Field::Phi)?
        } else {
            0.0
        };
        Some(at(Field::P)? + self.kernel(1.0, 1.0).isotropic_pressure(b, phi))
    }

    /// The physical pressure p = p̃ + ½ G tr S of `state` (for [`StressForm::Full`], p̃ = p).
    pub fn physical_pressure(&self, state: &FluidSolidState) -> PhysicalPressure {
        let dofs = state.dofs();
        let p_tilde = &state.base.x[dofs.get(Field::P).expect("the model has p").range()];
        let iso = self.isotropic_pressure(state);
        let mut nodal = p1disc_at_nodes(state.mesh(), dofs, p_tilde);
        for (v, s) in nodal.iter_mut().zip(&iso) {
            *v += s;
        }
        let cell_centre = (0..dofs.n_cells)
            .map(|c| p_tilde[3 * c] + iso[dofs.cell_q2_nodes[c][crate::fem::element::Q2_CENTRE]])
            .collect();
        PhysicalPressure { cell_centre, nodal }
    }

    /// The cell kernel of a θ sub-step of size `k`.
    pub fn kernel(&self, k: f64, theta: f64) -> FluidSolid<'static> {
        let layout = self.fields().layout();
        let penalty = match self.reinitialisation {
            Reinitialisation::Implicit { lambda } => Some(lambda),
            _ => None,
        };
        FluidSolid {
            flow: NavierStokes {
                theta,
                rho: self.rho,
                inv_dt: 1.0 / k,
                layout,
                ..NavierStokes::steady(self.nu, true, self.viscous, None)
            },
            layout,
            shear_modulus: self.shear_modulus,
            formulation: self.formulation,
            stress_form: self.stress_form,
            b_stabilisation: self.b_stabilisation,
            inv_dt: 1.0 / k,
            transport: self
                .formulation
                .couples_phi()
                .then(|| TransportKernel::coupled(&layout, k, theta, self.stabilisation, penalty)),
        }
    }
}

impl ThetaProblem for FluidSolidFlow<'_> {
    type State = FluidSolidState;

    fn scheme(&self) -> TimeScheme {
        self.scheme
    }

    fn discontinuities(&self) -> &[f64] {
        &self.discontinuities
    }

    fn newton(&self) -> &NewtonSettings {
        &self.newton
    }

    /// Sets the Dirichlet velocity to its data at time `t_new`, decides the inflow nodes
    /// from the velocity now in the state, constrains B (and φ for `blended`) there and sets
    /// B to its data. When the inflow nodes change, the constrained rows of the Jacobian do
    /// too: the kept factorisation is dropped, or with Krylov acceleration kept as FGMRES'
    /// preconditioner ([`crate::newton::JacobianCache::constraints_changed`]).
    fn prepare(&self, state: &mut FluidSolidState, t_new: f64) {
        let base = &mut state.base;
        apply_velocity_data(&base.disc, &self.boundary, &mut base.x, t_new);
        let dofs = base.disc.dofs();
        let [o1, o2] = VELOCITY.map(|f| dofs.offset(f));
        let x = &base.x;
        let inflow: Vec<usize> = state
            .boundary_normals
            .iter()
            .filter(|(k, n)| x[o1 + k] * n[0] + x[o2 + k] * n[1] < 0.0)
            .map(|(k, _)| *k)
            .collect();
        let b_off = TENSOR_B.map(|f| dofs.offset(f));
        let fluid = self.fluid_b();
        let coords = &dofs.q2_coords;
        for &node in &inflow {
            let b = match self.b_dirichlet {
                Some(g) => g(coords[node], t_new),
                None => fluid,
            };
            for c in 0..3 {
                base.x[b_off[c] + node] = b[c];
            }
        }
        if inflow != state.inflow_nodes {
            let constraints = state.inflow_constraints(&inflow);
            state.base.disc.set_varying_constraints(constraints);
            state.base.jacobian.constraints_changed();
            state.inflow_nodes = inflow;
            state.inflow_changes += 1;
        }
    }

    fn with_kernel<R>(
        &self,
        k: f64,
        theta: f64,
        _t_old: f64,
        _t_new: f64,
        run: &mut dyn FnMut(&dyn CellKernel) -> R,
    ) -> R {
        run(&self.kernel(k, theta))
    }

    fn after_substep(
        &self,
        state: &mut FluidSolidState,
        old: &[f64],
        k: f64,
        theta: f64,
    ) -> Result<(), StepError> {
        let started = Instant::now();
        let level_set = |e: LevelSetError| StepError::Model(Box::new(e));
        let mesh = &state.base.disc.mesh;
        if let Some(p) = state.passive.as_mut() {
            let dofs = state.base.disc.dofs();
            let n = dofs.n_q2_nodes;
            let x = &state.base.x;
            let mean = |f: Field| -> Vec<f64> {
                let o = dofs.offset(f);
                (0..n).map(|i| 0.5 * (old[o + i] + x[o + i])).collect()
            };
            p.transport
                .set_velocity(&mean(Field::U1), &mean(Field::U2))
                .map_err(level_set)?;
            p.transport
                .set_options(TransportOptions {
                    step: k,
                    theta,
                    ..*p.transport.options()
                })
                .map_err(level_set)?;
            p.transport
                .step(mesh, &p.dofs, &mut p.phi)
                .map_err(level_set)?;
        } else {
            state
                .reinitialiser
                .after_substep(mesh, state.base.disc.dofs(), &mut state.base.x, old)
                .map_err(level_set)?;
        }
        state.level_set_s += started.elapsed().as_secs_f64();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linsolve::faer_lu::FaerLu;

    /// A homogeneous simple shear u = (γy, 0) carries a uniform B by dB/dt = LB + BLᵀ:
    /// from B(0) = I, B(t) = [[1 + γ²t², γt], [γt, 1]] (F = [[1, γt], [0, 1]], B = FFᵀ).
    /// Uniform B has ∇·B = 0, so the shear flow stays exact; Crank–Nicolson integrates the
    /// linear-in-t B₁₂ and quadratic-in-t B₁₁ exactly, so the discrete B is exact to
    /// round-off at every node, for both formulations.
    #[test]
    fn homogeneous_shear_gives_the_exact_left_cauchy_green_tensor() {
        let gamma = 0.8;
        let shear = move |p: [f64; 2], _t: f64| [gamma * p[1], 0.0];
        let exact_b = move |_p: [f64; 2], t: f64| [1.0 + gamma * gamma * t * t, gamma * t, 1.0];
        let mesh = QuadMesh::square_pm1(2);
        for formulation in [
            Formulation::Thesis,
            Formulation::Blended {
                epsilon: 0.1,
                relax_time: Some(0.1),
            },
        ] {
            let problem = FluidSolidFlow {
                rho: 1.0,
                nu: 1.0,
                shear_modulus: 4.0,
                formulation,
                stress_form: StressForm::Deviatoric,
                b_stabilisation: Stabilisation::Galerkin,
                viscous: ViscousForm::Symmetric,
                boundary: mesh
                    .boundary_parts
                    .iter()
                    .map(|p| (p.name.as_str(), VelocityBc::Dirichlet(&shear)))
                    .collect(),
                b_dirichlet: Some(&exact_b),
                // one disk covering the whole domain: solid everywhere
                disks: vec![Disk {
                    centre: [0.0, 0.0],
                    radius: 10.0,
                }],
                scheme: TimeScheme::CrankNicolson,
                quadrature: 3,
                newton: NewtonSettings::default(),
                stabilisation: Stabilisation::Galerkin,
                reinitialisation: Reinitialisation::None,
                reinit_schedule: ReinitSchedule::default(),
                initial_b_width: 0.0,
                discontinuities: Vec::new(),
            };
            let mut state = problem.start(&mesh, 0.0).unwrap();
            // the initial velocity is the shear itself
            let dofs = state.dofs().clone();
            for (node, p) in dofs.q2_coords.iter().enumerate() {
                state.base.x[dofs.offset(Field::U1) + node] = gamma * p[1];
            }
            let mut lu = FaerLu::new();
            let k = 0.1;
            for _ in 0..10 {
                problem.step(&mut state, k, &mut lu).unwrap();
            }
            let b = exact_b([0.0, 0.0], state.base.t);
            let mut max_err: f64 = 0.0;
            for (c, f) in TENSOR_B.into_iter().enumerate() {
                for v in state.q2_field(f).unwrap() {
                    max_err = max_err.max((v - b[c]).abs());
                }
            }
            assert!(
                max_err < 1e-11,
                "{}: B(1) off by {max_err:e}",
                formulation.name()
            );
        }
    }
}
