//! Time stepping of the fully Eulerian fluid–elastic model (thesis §2.3, §2.7–2.8; SPEC §1):
//! u, p, B (and φ for the `blended` formulation) solved monolithically by Newton with the
//! analytic Jacobian of [`FluidSolid`] at every θ sub-step.
//!
//! Fields (SPEC §2, thesis Table 4.1): u₁, u₂, B₁₁, B₁₂, B₂₂, φ in Q2 and p in P1disc, so
//! NDOF = 6·N_Q2 + 3·NEL. For the `thesis` formulation φ is a passive marker: it lives on
//! the same Q2 nodes but is advanced after the flow step by the level-set transport (thesis
//! §3.2), so the Newton system has 5·N_Q2 + 3·NEL unknowns; for `blended` it is part of it.
//!
//! Boundary conditions: the velocity per named part (Dirichlet or do-nothing, as for the
//! flow); B is fixed on the whole boundary to the fluid's value (thesis §2.5.1: B_h = 0 on
//! ∂Ω_h; blended: B = I), or to given data; φ has none (the solids stay away from ∂Ω).

use crate::assembly::Assembler;
use crate::dofmap::{DofMap, FieldKind};
use crate::elastic::{solid_heaviside, FluidSolid, Formulation, PHI0};
use crate::flow::{velocity_constraints, ConstrainedDof, FlowError};
use crate::level_set::{
    reinitialise, signed_distance_to_disks, Disk, LevelSetError, LevelSetTransport,
    Reinitialisation, Stabilisation, TransportKernel, TransportOptions, Velocity, PHI,
};
use crate::linsolve::faer_lu::FaerLu;
use crate::linsolve::LinearSolver;
use crate::mesh::QuadMesh;
use crate::navier_stokes::{NavierStokes, ViscousForm};
use crate::newton::{JacobianCache, NewtonReport, NewtonSettings};
use crate::quadrature::QuadratureRule;
use crate::time_scheme::TimeScheme;
use crate::unsteady::{solve_substep, SubStep, UnsteadyBc};

/// Why a fluid–elastic step failed.
#[derive(Debug, thiserror::Error)]
pub enum FluidSolidError {
    #[error(transparent)]
    Flow(#[from] FlowError),
    #[error(transparent)]
    LevelSet(#[from] LevelSetError),
}

impl From<crate::newton::NewtonError> for FluidSolidError {
    fn from(e: crate::newton::NewtonError) -> Self {
        FluidSolidError::Flow(FlowError::Newton(e))
    }
}

/// Data for B on the boundary, B(x, t) as (B₁₁, B₁₂, B₂₂).
pub type TensorData = dyn Fn([f64; 2], f64) -> [f64; 3] + Sync;

/// The fields of the full model, in the order of the Newton system.
pub fn fluid_solid_fields(formulation: Formulation) -> Vec<(&'static str, FieldKind)> {
    let mut f = vec![
        ("u1", FieldKind::Q2),
        ("u2", FieldKind::Q2),
        ("p", FieldKind::P1Disc),
        ("B11", FieldKind::Q2),
        ("B12", FieldKind::Q2),
        ("B22", FieldKind::Q2),
    ];
    if formulation.couples_phi() {
        f.push((PHI, FieldKind::Q2));
    }
    f
}

/// The fluid–elastic problem.
pub struct FluidSolidFlow<'a> {
    pub rho: f64,
    pub nu: f64,
    /// G of the neo-Hookean solid.
    pub shear_modulus: f64,
    pub formulation: Formulation,
    /// Symmetric (2ν D(u), SPEC §1) unless stated.
    pub viscous: ViscousForm,
    pub boundary: Vec<(&'a str, UnsteadyBc<'a>)>,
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
    /// Width ε of the initial transition of B from the solid's I to the fluid's value,
    /// B = H_ε(φ) I + (1 − H_ε(φ)) B_fluid; 0: the thesis' sharp nodal jump.
    pub initial_b_width: f64,
}

/// The state of a fluid–elastic run.
pub struct FluidSolidState {
    pub mesh: QuadMesh,
    pub assembler: Assembler,
    velocity_dirichlet: Vec<ConstrainedDof>,
    /// Q2 nodes on ∂Ω, where B is fixed.
    b_nodes: Vec<usize>,
    pub pinned_pressure: bool,
    /// The Newton system's unknowns (u, p, B, and φ for `blended`).
    pub x: Vec<f64>,
    /// φ at the Q2 nodes for the `thesis` formulation (empty for `blended`, where φ is in x).
    pub phi_passive: Vec<f64>,
    /// The φ-only dof map of `phi_passive` and its transport (`thesis` only).
    passive: Option<(DofMap, LevelSetTransport)>,
    pub t: f64,
    pub steps: usize,
    pub newton_iterations: usize,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    /// Time in the level-set transport and reinitialisation (`thesis`: a separate solve).
    pub level_set_s: f64,
    /// Whether the solver's factorisation is still usable (Newton with Jacobian reuse keeps
    /// it across time steps), and the (k, θ) of the operator it belongs to.
    pub jacobian: JacobianCache,
    operator: Option<(f64, f64)>,
    /// Jacobians assembled and factored so far.
    pub factorisations: usize,
}

impl FluidSolidState {
    pub fn dofs(&self) -> &DofMap {
        &self.assembler.dofs
    }

    /// All unknowns of the model, φ included for both formulations (thesis Table 4.1 NDOF).
    pub fn n_model_dofs(&self) -> usize {
        self.assembler.n_dofs() + self.phi_passive.len()
    }

    /// φ at the Q2 nodes.
    pub fn phi(&self) -> &[f64] {
        match self.dofs().field(PHI) {
            Some(f) => &self.x[f.offset..f.offset + f.len],
            None => &self.phi_passive,
        }
    }

    /// The values of Q2 field `name` at the Q2 nodes.
    pub fn q2_field(&self, name: &str) -> Option<&[f64]> {
        if name == PHI {
            return Some(self.phi());
        }
        let f = self.dofs().field(name)?;
        Some(&self.x[f.offset..f.offset + f.len])
    }
}

impl<'a> FluidSolidFlow<'a> {
    /// The fluid's value of B: 0 (thesis) or I (blended).
    fn fluid_b(&self) -> [f64; 3] {
        match self.formulation {
            Formulation::Thesis => [0.0; 3],
            Formulation::Blended { .. } => [1.0, 0.0, 1.0],
        }
    }

    /// Dof map, pattern and constraints; the initial state at rest with φ the signed
    /// distance to the disks and B = I in the solid (φ < 0 at the node) and the fluid's
    /// value elsewhere.
    pub fn start(&self, mesh: &QuadMesh, t0: f64) -> Result<FluidSolidState, FluidSolidError> {
        if self.disks.is_empty() {
            return Err(LevelSetError::Parameter("the scene has no solid disk".into()).into());
        }
        let dofs = DofMap::new(mesh, &fluid_solid_fields(self.formulation));
        let n_q2 = dofs.n_q2_nodes;
        let phi0: Vec<f64> = dofs
            .q2_coords
            .iter()
            .map(|&p| signed_distance_to_disks(p, &self.disks))
            .collect();
        let mut x = vec![0.0; dofs.n_dofs];
        let b_off: Vec<usize> = ["B11", "B12", "B22"]
            .iter()
            .map(|n| dofs.field(n).expect("the model has B").offset)
            .collect();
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
        let (phi_passive, passive) = if let Some(f) = dofs.field(PHI) {
            x[f.offset..f.offset + n_q2].copy_from_slice(&phi0);
            (Vec::new(), None)
        } else {
            let options = TransportOptions {
                stabilisation: self.stabilisation,
                reinitialisation: self.reinitialisation,
                ..TransportOptions::crank_nicolson(1.0)
            };
            let transport = LevelSetTransport::new(mesh, options, Box::new(FaerLu::new()))?;
            (
                phi0,
                Some((DofMap::new(mesh, &[(PHI, FieldKind::Q2)]), transport)),
            )
        };

        let names: Vec<&str> = self.boundary.iter().map(|(n, _)| *n).collect();
        let is_dirichlet: Vec<bool> = self
            .boundary
            .iter()
            .map(|(_, bc)| matches!(bc, UnsteadyBc::Dirichlet(_)))
            .collect();
        let vc = velocity_constraints(mesh, &dofs, &names, &is_dirichlet)?;
        let mut b_nodes: Vec<usize> = (0..mesh.boundary_parts.len())
            .flat_map(|part| dofs.boundary_q2_nodes(mesh, part))
            .collect();
        b_nodes.sort_unstable();
        b_nodes.dedup();
        let mut constrained: Vec<usize> = vc.dofs.iter().map(|d| d.dof).collect();
        for &node in &b_nodes {
            constrained.extend(b_off.iter().map(|o| o + node));
        }
        if vc.all_dirichlet {
            constrained.push(dofs.fields[2].offset);
        }
        let mut assembler =
            Assembler::new(mesh, dofs, QuadratureRule::gauss_square(self.quadrature));
        assembler.set_constrained(&constrained);
        let mut state = FluidSolidState {
            mesh: mesh.clone(),
            assembler,
            velocity_dirichlet: vc.dofs,
            b_nodes,
            pinned_pressure: vc.all_dirichlet,
            x,
            phi_passive,
            passive,
            t: t0,
            steps: 0,
            newton_iterations: 0,
            assemble_s: 0.0,
            factor_s: 0.0,
            solve_s: 0.0,
            level_set_s: 0.0,
            jacobian: JacobianCache::new(),
            operator: None,
            factorisations: 0,
        };
        self.apply_dirichlet(&mut state, t0);
        Ok(state)
    }

    fn apply_dirichlet(&self, state: &mut FluidSolidState, t: f64) {
        let dofs = &state.assembler.dofs;
        for c in &state.velocity_dirichlet {
            if let UnsteadyBc::Dirichlet(g) = self.boundary[c.bc].1 {
                state.x[c.dof] = g(dofs.q2_coords[c.node], t)[c.component];
            }
        }
        let b_off: Vec<usize> = ["B11", "B12", "B22"]
            .iter()
            .map(|n| dofs.field(n).expect("the model has B").offset)
            .collect();
        let fluid = self.fluid_b();
        for &node in &state.b_nodes {
            let b = match self.b_dirichlet {
                Some(g) => g(dofs.q2_coords[node], t),
                None => fluid,
            };
            for c in 0..3 {
                state.x[b_off[c] + node] = b[c];
            }
        }
    }

    /// The cell kernel of a θ sub-step of size `k`.
    pub fn kernel(&self, k: f64, theta: f64) -> FluidSolid<'static> {
        let n = FluidSolid::local_len_of(self.formulation);
        let penalty = match self.reinitialisation {
            Reinitialisation::Implicit { lambda } => Some(lambda),
            _ => None,
        };
        FluidSolid {
            flow: NavierStokes {
                theta,
                mass: self.rho / k,
                ..NavierStokes::steady(self.nu, true, self.viscous, None)
            },
            shear_modulus: self.shear_modulus,
            formulation: self.formulation,
            inv_dt: 1.0 / k,
            transport: self.formulation.couples_phi().then_some(TransportKernel {
                local_len: n,
                phi_local: PHI0,
                velocity: Velocity::Unknowns {
                    u1_local: 0,
                    u2_local: 9,
                },
                step: k,
                theta,
                stabilisation: self.stabilisation,
                penalty,
            }),
        }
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
    ) -> Result<Vec<NewtonReport>, FluidSolidError> {
        let mut reports = Vec::new();
        for (ki, theta) in self.scheme.substeps(k) {
            let t_new = state.t + ki;
            let old = state.x.clone();
            let kernel = self.kernel(ki, theta);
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
            state.factorisations += rep.factorisations;
            let started = std::time::Instant::now();
            if let Some((phi_dofs, transport)) = state.passive.as_mut() {
                let dofs = &state.assembler.dofs;
                let (o1, o2) = (dofs.fields[0].offset, dofs.fields[1].offset);
                let n = dofs.n_q2_nodes;
                let mean = |o: usize| -> Vec<f64> {
                    (0..n)
                        .map(|i| 0.5 * (old[o + i] + state.x[o + i]))
                        .collect()
                };
                transport.set_velocity(&mean(o1), &mean(o2))?;
                transport.set_options(TransportOptions {
                    step: ki,
                    theta,
                    ..*transport.options()
                })?;
                transport.step(&state.mesh, phi_dofs, &mut state.phi_passive)?;
            } else {
                reinitialise(
                    &state.mesh,
                    &state.assembler.dofs,
                    &mut state.x,
                    self.reinitialisation,
                )?;
            }
            state.level_set_s += started.elapsed().as_secs_f64();
            state.t = t_new;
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
                relax_time: 0.1,
            },
        ] {
            let problem = FluidSolidFlow {
                rho: 1.0,
                nu: 1.0,
                shear_modulus: 4.0,
                formulation,
                viscous: ViscousForm::Symmetric,
                boundary: mesh
                    .boundary_parts
                    .iter()
                    .map(|p| (p.name.as_str(), UnsteadyBc::Dirichlet(&shear)))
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
                initial_b_width: 0.0,
            };
            let mut state = problem.start(&mesh, 0.0).unwrap();
            // the initial velocity is the shear itself
            let dofs = state.dofs().clone();
            for (node, p) in dofs.q2_coords.iter().enumerate() {
                state.x[dofs.fields[0].offset + node] = gamma * p[1];
            }
            let mut lu = FaerLu::new();
            let k = 0.1;
            for _ in 0..10 {
                problem.step(&mut state, k, &mut lu).unwrap();
            }
            let b = exact_b([0.0, 0.0], state.t);
            let mut max_err: f64 = 0.0;
            for (c, name) in ["B11", "B12", "B22"].iter().enumerate() {
                for v in state.q2_field(name).unwrap() {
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
