//! Steady incompressible flow on a mesh: the Newton solve of the steady operator.
//!
//! Velocity boundary conditions per named boundary part ([`crate::flow::boundary`]), the
//! data evaluated at the problem's time. When every part is Dirichlet the pressure is
//! determined up to a constant: one pressure dof is pinned for the solve and the result is
//! shifted to zero mean (SPEC §5: "p (zero mean)"), as the shared
//! [`Discretisation`] does for every model.

use crate::discretisation::{Discretisation, SetupError};
use crate::fem::assembly::{Assembler, CellKernel};
use crate::fem::dofmap::{DofMap, FieldSet};
use crate::fem::mesh::QuadMesh;
use crate::flow::boundary::{apply_velocity_data, dirichlet_parts, VelocityBc};
use crate::flow::navier_stokes::{Forcing, NavierStokes, ViscousForm};
use crate::linsolve::multigrid::prolongate;
use crate::linsolve::LinearSolver;
use crate::newton::{self, NewtonError, NewtonReport, NewtonSettings, NonlinearSystem};
use crate::sparse::CscMatrix;

/// Why a steady flow problem could not be solved.
#[derive(Debug, thiserror::Error)]
pub enum FlowError {
    #[error(transparent)]
    Setup(#[from] SetupError),
    #[error(transparent)]
    Newton(#[from] NewtonError),
}

/// A steady (Navier–)Stokes problem.
pub struct SteadyFlow<'a> {
    pub nu: f64,
    pub convection: bool,
    pub viscous: ViscousForm,
    pub forcing: Option<&'a Forcing<'a>>,
    pub boundary: Vec<(&'a str, VelocityBc<'a>)>,
    /// The time at which the boundary data are evaluated.
    pub time: f64,
    /// Gauss points per direction for assembly (3, `navier_stokes::GAUSS_POINTS`,
    /// integrates the Q2 mass exactly).
    pub quadrature: usize,
    pub newton: NewtonSettings,
}

/// The result of a steady solve.
pub struct FlowSolution {
    pub disc: Discretisation,
    pub x: Vec<f64>,
    pub newton: NewtonReport,
}

impl FlowSolution {
    pub fn dofs(&self) -> &DofMap {
        self.disc.dofs()
    }
}

struct System<'a> {
    asm: &'a Assembler,
    kernel: &'a dyn CellKernel,
    /// Stokes (no convection): R is affine in x.
    linear: bool,
}

impl NonlinearSystem for System<'_> {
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
    fn is_linear(&self) -> bool {
        self.linear
    }
}

impl<'a> SteadyFlow<'a> {
    /// The kernel with the non-parametric pressure basis.
    pub fn kernel(&self) -> NavierStokes<'a> {
        NavierStokes::steady(self.nu, self.convection, self.viscous, self.forcing)
    }

    /// The kernel on `disc`, with its pressure basis.
    pub fn kernel_on(&self, disc: &Discretisation) -> NavierStokes<'a> {
        NavierStokes {
            pressure_basis: disc.pressure_basis,
            ..self.kernel()
        }
    }

    /// Builds the discretisation of the flow fields; `x` gets the Dirichlet values.
    pub fn discretise(&self, mesh: &QuadMesh) -> Result<(Discretisation, Vec<f64>), SetupError> {
        let disc = Discretisation::new(
            mesh,
            &FieldSet::flow(),
            &dirichlet_parts(&self.boundary),
            self.quadrature,
        )?;
        let mut x = vec![0.0; disc.n_dofs()];
        apply_velocity_data(&disc, &self.boundary, &mut x, self.time);
        Ok((disc, x))
    }

    /// The force (F_x, F_y) the flow `x` exerts on boundary part `part` (the volume
    /// formulation of [`crate::flow::forces`] with the steady operator).
    pub fn force(&self, disc: &Discretisation, x: &[f64], part: usize) -> [f64; 2] {
        crate::flow::forces::volume_force(
            &disc.mesh,
            &disc.assembler,
            &self.kernel_on(disc),
            x,
            &[],
            part,
        )
    }

    /// Solves the steady problem on `mesh` by Newton from the state that is zero but for the
    /// Dirichlet values.
    pub fn solve(
        &self,
        mesh: &QuadMesh,
        solver: &mut dyn LinearSolver,
    ) -> Result<FlowSolution, FlowError> {
        let (disc, mut x) = self.discretise(mesh)?;
        let newton = self.solve_on(&disc, &mut x, solver)?;
        Ok(FlowSolution { disc, x, newton })
    }

    /// The start of Newton on `fine` from the solution `xc` on `coarse`, whose mesh `fine`'s
    /// refines once: a nested iteration (Hackbusch 1985, "Multi-Grid Methods and
    /// Applications", §5.4), the coarse solution prolongated ([`prolongate`]) with `fine`'s
    /// Dirichlet values. It is within the coarse mesh's discretisation error of the fine
    /// solution, where a zero start is O(1) away, so Newton on the fine mesh, the costly one,
    /// needs only the last steps of its quadratic convergence. `None` where the meshes are not
    /// so related (see [`prolongate`]).
    pub fn prolongated_start(
        &self,
        coarse: &Discretisation,
        xc: &[f64],
        fine: &Discretisation,
    ) -> Option<Vec<f64>> {
        let mut x = prolongate(coarse.dofs(), fine.dofs(), xc)?;
        apply_velocity_data(fine, &self.boundary, &mut x, self.time);
        if let Some(pin) = fine.pinned_pressure {
            // the constraint of the pinned pressure, which Newton's iterates satisfy
            x[pin] = 0.0;
        }
        Some(x)
    }

    /// Newton on an existing discretisation from the initial guess `x` (which must carry
    /// the Dirichlet values), e.g. the solution at a larger viscosity in a continuation.
    pub fn solve_on(
        &self,
        disc: &Discretisation,
        x: &mut [f64],
        solver: &mut dyn LinearSolver,
    ) -> Result<NewtonReport, NewtonError> {
        let kernel = self.kernel_on(disc);
        let mut system = System {
            asm: &disc.assembler,
            kernel: &kernel,
            linear: !self.convection,
        };
        let report = newton::solve(&mut system, x, solver, &self.newton)?;
        disc.normalise_pressure(x);
        Ok(report)
    }
}
