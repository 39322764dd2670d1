//! Level-set transport on its own: φ carried by a given velocity u(x, t) (thesis §3.2, eq.
//! (3.2.1)), stepped by the shared θ-stepper ([`crate::time::stepper`]) — no pressure, no
//! flow, no Newton for anything but φ (the step is linear, Newton converges in one
//! iteration). It runs the level-set tests (rigid rotation, shear) on their own, with every
//! stabilisation and reinitialisation of [`crate::solid::level_set`].
//!
//! Boundary condition: φ is held at its old value at the inflow nodes (u·n < 0 at tⁿ⁺¹), as
//! the standalone transport ([`crate::solid::level_set::Inflow::HoldOld`]) and the
//! fluid–elastic model do; the equation takes no data elsewhere.

use crate::discretisation::{Discretisation, SetupError};
use crate::fem::assembly::CellKernel;
use crate::fem::dofmap::{Field, FieldSet};
use crate::fem::mesh::QuadMesh;
use crate::newton::NewtonSettings;
use crate::solid::level_set::redistance::{ReinitSchedule, Reinitialiser};
use crate::solid::level_set::{
    boundary_normals, signed_distance_to_disks, with_periodic_images, Disk, LevelSetError,
    Reinitialisation, Stabilisation, TransportKernel, Velocity,
};
use crate::time::scheme::TimeScheme;
use crate::time::stepper::{Restorable, SavedTimeState, StepError, ThetaProblem, TimeState};

/// A velocity field u(x, t).
pub type VelocityField = dyn Fn([f64; 2], f64) -> [f64; 2] + Sync;

/// The transport of the level set of some disks by a given velocity.
pub struct TransportProblem<'a> {
    pub velocity: &'a VelocityField,
    pub disks: Vec<Disk>,
    pub scheme: TimeScheme,
    pub stabilisation: Stabilisation,
    /// After each step (thesis §3.3); `Implicit` acts inside the step.
    pub reinitialisation: Reinitialisation,
    /// When the post-step reinitialisation is applied, and the area correction.
    pub reinit_schedule: ReinitSchedule,
    /// Gauss points per direction (4: exact for the Q2 × linear-velocity integrand on
    /// affine cells, as the standalone transport).
    pub quadrature: usize,
    pub newton: NewtonSettings,
}

/// The state of a transport run.
pub struct TransportState {
    pub base: TimeState,
    boundary_normals: Vec<(usize, [f64; 2])>,
    /// The boundary nodes where u·n < 0 at the end of the last sub-step: φ held there.
    pub inflow_nodes: Vec<usize>,
    /// The post-step reinitialisation with its counters (not restored by a retried step).
    pub reinitialiser: Reinitialiser,
}

impl TransportState {
    /// φ at the Q2 nodes.
    pub fn phi(&self) -> &[f64] {
        &self.base.x[self.base.dofs().offset(Field::Phi)..]
    }
}

impl Restorable for TransportState {
    type Saved = (SavedTimeState, Vec<usize>);

    fn save(&self) -> Self::Saved {
        (self.base.save(), self.inflow_nodes.clone())
    }

    fn restore(&mut self, (base, inflow): &Self::Saved) {
        self.base.restore(base);
        if *inflow != self.inflow_nodes {
            let phi = self.base.dofs().offset(Field::Phi);
            let constraints = inflow.iter().map(|k| phi + k).collect();
            self.base.disc.set_varying_constraints(constraints);
            self.base.jacobian.constraints_changed();
            self.inflow_nodes = inflow.clone();
        }
    }

    fn time_state(&self) -> &TimeState {
        &self.base
    }

    fn time_state_mut(&mut self) -> &mut TimeState {
        &mut self.base
    }
}

impl TransportProblem<'_> {
    /// φ = the signed distance to the disks (negative inside) at time `t0`.
    pub fn start(&self, mesh: &QuadMesh, t0: f64) -> Result<TransportState, SetupError> {
        let disc = Discretisation::new(mesh, &FieldSet::level_set(), &[], self.quadrature)?;
        let images = with_periodic_images(mesh, &self.disks);
        let x = disc
            .dofs()
            .q2_coords
            .iter()
            .map(|&p| signed_distance_to_disks(p, &images))
            .collect();
        let normals = boundary_normals(mesh, disc.dofs());
        let mut state = TransportState {
            base: TimeState::new(disc, x, t0),
            boundary_normals: normals,
            inflow_nodes: Vec::new(),
            reinitialiser: Reinitialiser::new(self.reinitialisation, self.reinit_schedule),
        };
        self.prepare(&mut state, t0);
        Ok(state)
    }
}

impl ThetaProblem for TransportProblem<'_> {
    type State = TransportState;

    fn scheme(&self) -> TimeScheme {
        self.scheme
    }

    fn newton(&self) -> &NewtonSettings {
        &self.newton
    }

    /// φ is held at the nodes where the velocity at `t_new` points into the domain (the
    /// state's φ there is the old value, which the constrained row keeps).
    fn prepare(&self, state: &mut TransportState, t_new: f64) {
        let coords = &state.base.dofs().q2_coords;
        let inflow: Vec<usize> = state
            .boundary_normals
            .iter()
            .filter(|(k, n)| {
                let u = (self.velocity)(coords[*k], t_new);
                u[0] * n[0] + u[1] * n[1] < 0.0
            })
            .map(|(k, _)| *k)
            .collect();
        if inflow != state.inflow_nodes {
            let phi = state.base.dofs().offset(Field::Phi);
            let constraints = inflow.iter().map(|k| phi + k).collect();
            state.base.disc.set_varying_constraints(constraints);
            state.base.jacobian.constraints_changed();
            state.inflow_nodes = inflow;
        }
    }

    fn with_kernel<R>(
        &self,
        k: f64,
        theta: f64,
        t_old: f64,
        t_new: f64,
        run: &mut dyn FnMut(&dyn CellKernel) -> R,
    ) -> R {
        let penalty = match self.reinitialisation {
            Reinitialisation::Implicit { lambda } => Some(lambda),
            _ => None,
        };
        let kernel = TransportKernel::alone(
            Velocity::Function {
                u: self.velocity,
                t_new,
                t_old,
            },
            k,
            theta,
            self.stabilisation,
            penalty,
        );
        run(&kernel)
    }

    fn after_substep(
        &self,
        state: &mut TransportState,
        old: &[f64],
        _k: f64,
        _theta: f64,
    ) -> Result<(), StepError> {
        let base = &mut state.base;
        state
            .reinitialiser
            .after_substep(&base.disc.mesh, base.disc.dofs(), &mut base.x, old)
            .map_err(|e: LevelSetError| StepError::Model(Box::new(e)))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linsolve::faer_lu::FaerLu;
    use crate::solid::interface::{solid_moments, AreaQuadrature};
    use crate::time::stepper;

    /// A disk r = 0.25 at (0.4, 0) turned once about the origin by u = 2π(−y, x) in 64 CN
    /// steps: the same φ as the standalone transport (whose nodal velocity is exact for this
    /// linear field), and back near its start (at level 4: centroid within 1e-2, measured
    /// (0.3972, −0.0070), the phase error of Galerkin CN; area within 0.3 %, measured 0.2 %).
    #[test]
    fn a_rigid_rotation_equals_the_standalone_transport_and_returns_the_disk() {
        use crate::fem::dofmap::DofMap;
        use crate::solid::level_set::{LevelSetTransport, TransportOptions};
        let tau = 2.0 * std::f64::consts::PI;
        let u = move |p: [f64; 2], _t: f64| [-tau * p[1], tau * p[0]];
        let disk = Disk {
            centre: [0.4, 0.0],
            radius: 0.25,
        };
        let problem = TransportProblem {
            velocity: &u,
            disks: vec![disk],
            scheme: TimeScheme::CrankNicolson,
            stabilisation: Stabilisation::Galerkin,
            reinitialisation: Reinitialisation::None,
            reinit_schedule: ReinitSchedule::default(),
            quadrature: 4,
            newton: NewtonSettings::default(),
        };
        let mesh = QuadMesh::square_pm1(4);
        let mut state = problem.start(&mesh, 0.0).unwrap();
        let dofs = state.base.dofs().clone();
        let area = |phi: &[f64]| solid_moments(&mesh, &dofs, phi, AreaQuadrature::default());
        let a0 = area(state.phi()).area;
        // the standalone transport of the same field
        let k = 1.0 / 64.0;
        let mut standalone = LevelSetTransport::new(
            &mesh,
            TransportOptions::crank_nicolson(k),
            Box::new(FaerLu::new()),
        )
        .unwrap();
        let (u1, u2): (Vec<f64>, Vec<f64>) = dofs
            .q2_coords
            .iter()
            .map(|&p| (u(p, 0.0)[0], u(p, 0.0)[1]))
            .unzip();
        standalone.set_velocity(&u1, &u2).unwrap();
        let phi_dofs = DofMap::new(&mesh, &FieldSet::level_set());
        let mut phi = state.phi().to_vec();
        let mut lu = FaerLu::new();
        for _ in 0..64 {
            let reports = stepper::step(&problem, &mut state, k, &mut lu).unwrap();
            // linear: one Newton step
            assert!(reports[0].iterations <= 1, "{:?}", reports[0]);
            standalone.step(&mesh, &phi_dofs, &mut phi).unwrap();
        }
        let diff = phi
            .iter()
            .zip(state.phi())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-11, "the two transports differ by {diff}");
        let m = area(state.phi());
        assert!((state.base.t - 1.0).abs() < 1e-12);
        assert!((m.area - a0).abs() / a0 < 3e-3, "{} vs {a0}", m.area);
        assert!(
            (m.centroid[0] - 0.4).abs() < 1e-2 && m.centroid[1].abs() < 1e-2,
            "{:?}",
            m.centroid
        );
    }
}
