//! Steady incompressible flow on a mesh: fields, boundary conditions, the Newton solve.
//!
//! Velocity boundary conditions per named boundary part: Dirichlet (values at the Q2 nodes
//! of the part, i.e. nodal interpolation of the data) or do-nothing (natural). When every
//! part is Dirichlet the pressure is determined up to a constant: one pressure dof is pinned
//! for the solve and the result is shifted to zero mean (SPEC §5: "p (zero mean)").

use std::time::Instant;

use crate::assembly::{Assembler, CellKernel};
use crate::dofmap::{DofMap, FieldKind};
use crate::element::p1_disc;
use crate::linsolve::LinearSolver;
use crate::mesh::QuadMesh;
use crate::navier_stokes::{Forcing, NavierStokes, ViscousForm};
use crate::newton::{self, NewtonError, NewtonReport, NewtonSettings, NonlinearSystem};
use crate::quadrature::QuadratureRule;
use crate::sparse::CscMatrix;

/// Velocity data on a boundary part.
pub type VelocityData = dyn Fn([f64; 2]) -> [f64; 2] + Sync;

pub enum VelocityBc<'a> {
    Dirichlet(&'a VelocityData),
    DoNothing,
}

/// The same Dirichlet data `g` on every boundary part of `mesh` (the MMS and patch tests).
pub fn dirichlet_everywhere<'a>(
    mesh: &'a QuadMesh,
    g: &'a VelocityData,
) -> Vec<(&'a str, VelocityBc<'a>)> {
    mesh.boundary_parts
        .iter()
        .map(|p| (p.name.as_str(), VelocityBc::Dirichlet(g)))
        .collect()
}

/// The fields of a flow problem: u₁, u₂ in Q2, p in P1disc.
pub fn flow_fields() -> [(&'static str, FieldKind); 3] {
    [
        ("u1", FieldKind::Q2),
        ("u2", FieldKind::Q2),
        ("p", FieldKind::P1Disc),
    ]
}

#[derive(Debug, thiserror::Error)]
pub enum FlowError {
    #[error("boundary part `{name}` does not exist; the mesh has: {available}")]
    UnknownBoundary { name: String, available: String },
    #[error("boundary part `{0}` has no boundary condition")]
    MissingBoundary(String),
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
    /// Gauss points per direction for assembly (3 integrates the Q2 mass exactly).
    pub quadrature: usize,
    pub newton: NewtonSettings,
}

/// The discrete problem set up on one mesh: assembler, constraints, initial vector.
pub struct FlowDiscretisation {
    pub assembler: Assembler,
    pub constrained: Vec<usize>,
    pub pinned_pressure: bool,
    /// Seconds spent building the pattern, scatter table and geometry.
    pub setup_s: f64,
}

/// The result of a steady solve.
pub struct FlowSolution {
    pub disc: FlowDiscretisation,
    pub x: Vec<f64>,
    pub newton: NewtonReport,
}

impl FlowSolution {
    pub fn dofs(&self) -> &DofMap {
        &self.disc.assembler.dofs
    }
}

struct System<'a> {
    asm: &'a Assembler,
    kernel: &'a dyn CellKernel,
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
}

impl<'a> SteadyFlow<'a> {
    pub fn kernel(&self) -> NavierStokes<'a> {
        NavierStokes::steady(self.nu, self.convection, self.viscous, self.forcing)
    }

    /// Builds dof map, pattern, geometry and constraints; `x` gets the Dirichlet values.
    pub fn discretise(&self, mesh: &QuadMesh) -> Result<(FlowDiscretisation, Vec<f64>), FlowError> {
        let t = Instant::now();
        let dofs = DofMap::new(mesh, &flow_fields());
        let mut x = vec![0.0; dofs.n_dofs];
        let names: Vec<&str> = self.boundary.iter().map(|(n, _)| *n).collect();
        let dirichlet: Vec<bool> = self
            .boundary
            .iter()
            .map(|(_, bc)| matches!(bc, VelocityBc::Dirichlet(_)))
            .collect();
        let vc = velocity_constraints(mesh, &dofs, &names, &dirichlet)?;
        for c in &vc.dofs {
            if let VelocityBc::Dirichlet(g) = &self.boundary[c.bc].1 {
                x[c.dof] = g(dofs.q2_coords[c.node])[c.component];
            }
        }
        let all_dirichlet = vc.all_dirichlet;
        let mut constrained: Vec<usize> = vc.dofs.iter().map(|c| c.dof).collect();
        if all_dirichlet {
            constrained.push(dofs.fields[2].offset);
        }
        constrained.sort_unstable();
        constrained.dedup();
        let mut assembler =
            Assembler::new(mesh, dofs, QuadratureRule::gauss_square(self.quadrature));
        assembler.set_constrained(&constrained);
        Ok((
            FlowDiscretisation {
                assembler,
                constrained,
                pinned_pressure: all_dirichlet,
                setup_s: t.elapsed().as_secs_f64(),
            },
            x,
        ))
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

    /// Newton on an existing discretisation from the initial guess `x` (which must carry
    /// the Dirichlet values), e.g. the solution at a larger viscosity in a continuation.
    pub fn solve_on(
        &self,
        disc: &FlowDiscretisation,
        x: &mut [f64],
        solver: &mut dyn LinearSolver,
    ) -> Result<NewtonReport, FlowError> {
        let kernel = self.kernel();
        let mut system = System {
            asm: &disc.assembler,
            kernel: &kernel,
        };
        let report = newton::solve(&mut system, x, solver, &self.newton)?;
        if disc.pinned_pressure {
            shift_pressure_to_zero_mean(&disc.assembler, x);
        }
        Ok(report)
    }
}

/// A velocity dof fixed by a Dirichlet condition: which condition (index into the problem's
/// list), which component, at which Q2 node.
#[derive(Debug, Clone, Copy)]
pub struct ConstrainedDof {
    pub dof: usize,
    pub bc: usize,
    pub component: usize,
    pub node: usize,
}

/// The Dirichlet velocity dofs of a flow problem, shared by the steady and the unsteady one.
pub struct VelocityConstraints {
    pub dofs: Vec<ConstrainedDof>,
    /// Every boundary part is Dirichlet: the pressure is determined up to a constant only.
    pub all_dirichlet: bool,
}

/// Checks that the conditions `names` cover exactly the mesh's boundary parts, and lists the
/// dofs of the parts whose condition is Dirichlet (`is_dirichlet[k]` for `names[k]`).
pub fn velocity_constraints(
    mesh: &QuadMesh,
    dofs: &DofMap,
    names: &[&str],
    is_dirichlet: &[bool],
) -> Result<VelocityConstraints, FlowError> {
    for name in names {
        if mesh.boundary_part(name).is_none() {
            return Err(FlowError::UnknownBoundary {
                name: name.to_string(),
                available: mesh
                    .boundary_parts
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
    }
    let (u1, u2) = (dofs.fields[0].offset, dofs.fields[1].offset);
    let mut out = Vec::new();
    let mut all_dirichlet = true;
    for (part_index, part) in mesh.boundary_parts.iter().enumerate() {
        let bc = names
            .iter()
            .position(|n| *n == part.name)
            .ok_or_else(|| FlowError::MissingBoundary(part.name.clone()))?;
        if !is_dirichlet[bc] {
            all_dirichlet = false;
            continue;
        }
        for node in dofs.boundary_q2_nodes(mesh, part_index) {
            for (component, offset) in [u1, u2].into_iter().enumerate() {
                out.push(ConstrainedDof {
                    dof: offset + node,
                    bc,
                    component,
                    node,
                });
            }
        }
    }
    Ok(VelocityConstraints {
        dofs: out,
        all_dirichlet,
    })
}

/// Subtracts the mean of p_h: the constant dof of each cell carries the shift (the P1disc
/// basis contains 1 on every cell).
pub fn shift_pressure_to_zero_mean(asm: &Assembler, x: &mut [f64]) {
    let p = asm.dofs.field("p").expect("flow has a pressure").offset;
    let (mut integral, mut area) = (0.0, 0.0);
    for c in 0..asm.dofs.n_cells {
        let centre = asm.geometry.centres[c];
        for pg in asm.geometry.cell(c) {
            let psi = p1_disc::values(pg.x, centre);
            let ph: f64 = (0..3).map(|k| psi[k] * x[p + 3 * c + k]).sum();
            integral += pg.jxw * ph;
            area += pg.jxw;
        }
    }
    let mean = integral / area;
    for c in 0..asm.dofs.n_cells {
        x[p + 3 * c] -= mean;
    }
}
