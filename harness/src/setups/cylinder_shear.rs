//! The cylinder-shear reversibility scene (thesis §4.1, SPEC §4), shared by the suites
//! `area-table`, `rest-state`, `shear-sweeps` and `jacobian-check` (and the matrix export).
//!
//! Domain [−1, 1]² at level L (2^L × 2^L cells), an elastic disk r = 0.5 at the origin,
//! ν = 1, G = 4, ρ = 1, Crank–Nicolson with Δt = 0.1 to T = 12. The walls y = ±1 move with
//! u = (±0.5, 0) for 0 ≤ t ≤ 2 and are at rest after ("the shear velocity on the walls is
//! released", our reading, SPEC §4); left and right are do-nothing. Initial state at rest.

use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::flow::boundary::VelocityBc;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::linsolve::LinearSolver;
use eulerfsi::newton::{JacobianUpdate, NewtonReport, NewtonSettings};
use eulerfsi::solid::elastic::{Formulation, StressForm};
use eulerfsi::solid::fluid_solid::{FluidSolidFlow, FluidSolidState};
use eulerfsi::solid::level_set::{Disk, Reinitialisation, Stabilisation};
use eulerfsi::time::scheme::TimeScheme;

use super::formulation::{FormulationName, DEFAULT_RELAX_TIME};
use crate::common::HarnessError;

/// The scene's parameters (defaults: SPEC §4).
#[derive(Debug, Clone)]
pub struct CylinderShearConfig {
    pub level: usize,
    /// `thesis` or `blended` (SPEC §1).
    pub formulation: String,
    pub nu: f64,
    pub shear_modulus: f64,
    pub dt: f64,
    /// Crank–Nicolson (the thesis') unless stated.
    pub scheme: TimeScheme,
    /// Rannacher's start-up (two backward Euler half steps) for the steps that start at a
    /// jump of the wall data, t = 0 (the walls start from rest) and t = `shear_until` (they
    /// stop). Off by default: it damps the period-2Δt oscillation Crank–Nicolson leaves on
    /// the open sides after the jumps, but its first-order half steps make the Δt error of
    /// the stretch ten times larger at Δt = 0.1 (Taylor D(2) at level 3: −1.6e-3 against
    /// +1.2e-4 for plain CN).
    pub rannacher: bool,
    pub t_end: f64,
    /// The walls move until this time and are at rest after.
    pub shear_until: f64,
    pub wall_speed: f64,
    pub radius: f64,
    /// Width of the smoothed Heaviside of `blended` in cells (ε = width·h).
    pub epsilon_cells: f64,
    /// Width of the initial B transition in cells for `thesis` (`thesis-sharp`: 0, the
    /// nodal jump from I to 0, which at level 3 makes Newton fail at t ≈ 4 when the
    /// Galerkin B oscillates at the interface).
    pub initial_b_cells: f64,
    /// `blended`: B relaxes to I with this time where the fluid is more than ε from the
    /// interface (None: no relaxation).
    pub relax_time: Option<f64>,
    /// Deviatoric (default) or the thesis' full solid stress in the momentum equation.
    pub stress_form: StressForm,
    /// Galerkin (default), SUPG or streamline diffusion for the B equation.
    pub b_stabilisation: Stabilisation,
    /// Symmetric (default: do-nothing is then σn = 0 on the open sides) or gradient form.
    pub viscous: ViscousForm,
    pub solver: String,
    /// Newton's absolute tolerance on ‖R‖₂.
    pub newton_tol: f64,
    /// Newton keeps the factorisation (across steps too) while ‖R‖ contracts by this factor
    /// per iteration; 0: exact Newton.
    pub jacobian_reuse: f64,
    /// Level-set transport and reinitialisation (thesis ch. 3).
    pub stabilisation: Stabilisation,
    pub reinitialisation: Reinitialisation,
    pub verbose: bool,
}

impl Default for CylinderShearConfig {
    fn default() -> Self {
        Self {
            level: 3,
            formulation: "thesis".into(),
            nu: 1.0,
            shear_modulus: 4.0,
            dt: 0.1,
            scheme: TimeScheme::CrankNicolson,
            rannacher: false,
            t_end: 12.0,
            shear_until: 2.0,
            wall_speed: 0.5,
            radius: 0.5,
            epsilon_cells: 1.5,
            initial_b_cells: 1.5,
            relax_time: DEFAULT_RELAX_TIME,
            stress_form: StressForm::Deviatoric,
            b_stabilisation: Stabilisation::Galerkin,
            viscous: ViscousForm::Symmetric,
            solver: "faer+sc".into(),
            newton_tol: 1e-9,
            jacobian_reuse: 0.3,
            stabilisation: Stabilisation::Galerkin,
            reinitialisation: Reinitialisation::None,
            verbose: false,
        }
    }
}

type WallVelocity = Box<dyn Fn([f64; 2], f64) -> [f64; 2] + Sync>;

/// The scene set up on its mesh.
pub struct CylinderShear {
    pub cfg: CylinderShearConfig,
    pub mesh: QuadMesh,
    /// h = 2/2^L, the cell size.
    pub h: f64,
    pub formulation: Formulation,
    /// Width of the initial B transition (0 for `thesis-sharp`).
    initial_b_width: f64,
    top: WallVelocity,
    bottom: WallVelocity,
}

impl CylinderShear {
    pub fn new(cfg: &CylinderShearConfig) -> Result<Self, HarnessError> {
        let mesh = QuadMesh::square_pm1(cfg.level);
        let h = 2.0 / (1usize << cfg.level) as f64;
        let name = FormulationName::from_name(&cfg.formulation).ok_or_else(|| {
            HarnessError::Other(format!(
                "unknown formulation `{}`; expected thesis, thesis-sharp or blended",
                cfg.formulation
            ))
        })?;
        let (formulation, initial_b_width) = name.setup(
            cfg.epsilon_cells * h,
            cfg.initial_b_cells * h,
            cfg.relax_time,
        );
        let (until, speed) = (cfg.shear_until, cfg.wall_speed);
        // a small tolerance so that the step ending at t = 2 still sees the moving walls
        let wall = move |sign: f64| -> WallVelocity {
            Box::new(move |_p, t| {
                if t <= until + 1e-9 {
                    [sign * speed, 0.0]
                } else {
                    [0.0, 0.0]
                }
            })
        };
        Ok(Self {
            cfg: cfg.clone(),
            initial_b_width,
            mesh,
            h,
            formulation,
            top: wall(1.0),
            bottom: wall(-1.0),
        })
    }

    pub fn problem(&self) -> FluidSolidFlow<'_> {
        FluidSolidFlow {
            rho: 1.0,
            nu: self.cfg.nu,
            shear_modulus: self.cfg.shear_modulus,
            formulation: self.formulation,
            stress_form: self.cfg.stress_form,
            b_stabilisation: self.cfg.b_stabilisation,
            viscous: self.cfg.viscous,
            boundary: vec![
                ("top", VelocityBc::Dirichlet(&*self.top)),
                ("bottom", VelocityBc::Dirichlet(&*self.bottom)),
                ("left", VelocityBc::DoNothing),
                ("right", VelocityBc::DoNothing),
            ],
            b_dirichlet: None,
            disks: vec![Disk {
                centre: [0.0, 0.0],
                radius: self.cfg.radius,
            }],
            scheme: self.cfg.scheme,
            quadrature: 3,
            newton: NewtonSettings {
                abs_tol: self.cfg.newton_tol,
                verbose: self.cfg.verbose,
                jacobian: if self.cfg.jacobian_reuse > 0.0 {
                    JacobianUpdate::WhileContracting {
                        contraction: self.cfg.jacobian_reuse,
                    }
                } else {
                    JacobianUpdate::EveryStep
                },
                ..NewtonSettings::default()
            },
            stabilisation: self.cfg.stabilisation,
            reinitialisation: self.cfg.reinitialisation,
            reinit_schedule: Default::default(),
            initial_b_width: self.initial_b_width,
            discontinuities: if self.cfg.rannacher {
                vec![0.0, self.cfg.shear_until]
            } else {
                Vec::new()
            },
        }
    }

    /// One time step of Δt (flow, B, then φ and its reinitialisation).
    pub fn step(
        &self,
        problem: &FluidSolidFlow,
        state: &mut FluidSolidState,
        solver: &mut dyn LinearSolver,
    ) -> Result<Vec<NewtonReport>, HarnessError> {
        Ok(problem.step(state, self.cfg.dt, solver)?)
    }
}
