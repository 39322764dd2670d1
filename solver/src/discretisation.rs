//! One discretisation for every model: the fields a model needs on a mesh, their dofs, the
//! assembler and the constraints, set up in one place.
//!
//! Every problem (steady and unsteady flow, the fluid–elastic model, pure level-set
//! transport) builds its unknowns the same way: the [`FieldSet`] decided from the model →
//! the dof map → the Dirichlet velocity dofs of the boundary parts that have data → one
//! pressure dof pinned when every part is Dirichlet (the pressure is then determined up to a
//! constant; the solution is shifted to zero mean, SPEC §5) → the assembler with those rows
//! constrained. Constraints that change with the flow (the inflow values of B and φ, whose
//! equations are hyperbolic) are added on top with [`Discretisation::set_varying_constraints`].
//!
//! The linear solver of a discretisation is chosen here too ([`linear_solver`]): the static
//! condensation of the Q2 cell-centre dofs needs to know which dofs those are.

use std::sync::Arc;
use std::time::Instant;

use crate::fem::assembly::Assembler;
use crate::fem::dofmap::{DofMap, Field, FieldKind, FieldSet, VELOCITY};
use crate::fem::element::{PressureBasis, Q2_CENTRE};
use crate::fem::mesh::QuadMesh;
use crate::fem::quadrature::QuadratureRule;
use crate::linsolve::condensation::{CellBlocks, StaticCondensation};
use crate::linsolve::multigrid;
use crate::linsolve::node_ordering::DofNodes;
use crate::linsolve::{solver_for_layout, LinearSolver, LinearSolverError};
use crate::newton::OperatorScaling;

/// Why a discretisation could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("boundary part `{name}` does not exist; the mesh has: {available}")]
    UnknownBoundary { name: String, available: String },
    #[error("boundary part `{0}` has no boundary condition")]
    MissingBoundary(String),
    #[error("boundary part `{0}` is periodic: it takes no boundary condition")]
    PeriodicBoundary(String),
}

/// A velocity dof fixed by a Dirichlet condition: which condition (index into the problem's
/// list of boundary conditions), which component, at which Q2 node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConstrainedDof {
    pub dof: usize,
    pub bc: usize,
    pub component: usize,
    pub node: usize,
}

/// A model's unknowns on one mesh, with their constraints.
pub struct Discretisation {
    pub mesh: QuadMesh,
    pub assembler: Assembler,
    /// The Dirichlet velocity dofs (empty for a model without velocity).
    pub velocity_dirichlet: Vec<ConstrainedDof>,
    /// The pressure dof pinned when every boundary part is Dirichlet.
    pub pinned_pressure: Option<usize>,
    /// The pressure basis the kernels use (for the zero-mean shift).
    pub pressure_basis: PressureBasis,
    /// Seconds spent on the dof map, pattern, scatter table and geometry.
    pub setup_s: f64,
    /// Velocity dofs and the pinned pressure: constrained whatever the flow does.
    fixed: Vec<usize>,
    /// Constraints that follow the flow (inflow data), on top of `fixed`.
    varying: Vec<usize>,
}

impl Discretisation {
    /// Sets up `fields` on `mesh` with `quadrature` Gauss points per direction.
    ///
    /// `velocity_bc` names, for a model with a velocity, every boundary part of the mesh
    /// with whether its velocity is Dirichlet (true) or natural (do-nothing, false); it must
    /// be empty for a model without velocity. The parts of the mesh's periodic pairs are
    /// not boundaries of the domain: they take no condition, and the pressure is pinned
    /// when every other part is Dirichlet (a periodic channel between walls).
    pub fn new(
        mesh: &QuadMesh,
        fields: &FieldSet,
        velocity_bc: &[(&str, bool)],
        quadrature: usize,
    ) -> Result<Self, SetupError> {
        let started = Instant::now();
        let dofs = DofMap::new(mesh, fields);
        let (velocity_dirichlet, all_dirichlet) = if fields.contains(Field::U1) {
            velocity_constraints(mesh, &dofs, velocity_bc)?
        } else {
            (Vec::new(), false)
        };
        let pinned_pressure = match dofs.get(Field::P) {
            Some(p) if all_dirichlet => Some(p.offset),
            _ => None,
        };
        let mut fixed: Vec<usize> = velocity_dirichlet.iter().map(|c| c.dof).collect();
        fixed.extend(pinned_pressure);
        fixed.sort_unstable();
        fixed.dedup();
        let mut assembler = Assembler::new(mesh, dofs, QuadratureRule::gauss_square(quadrature));
        assembler.set_constrained(&fixed);
        Ok(Self {
            mesh: mesh.clone(),
            assembler,
            velocity_dirichlet,
            pinned_pressure,
            pressure_basis: PressureBasis::NonParametric,
            setup_s: started.elapsed().as_secs_f64(),
            fixed,
            varying: Vec::new(),
        })
    }

    pub fn dofs(&self) -> &DofMap {
        &self.assembler.dofs
    }

    pub fn n_dofs(&self) -> usize {
        self.assembler.n_dofs()
    }

    /// The dofs constrained whatever the flow does (Dirichlet velocity, pinned pressure).
    pub fn fixed_constraints(&self) -> &[usize] {
        &self.fixed
    }

    /// Replaces the constraints that follow the flow (e.g. B and φ at the inflow nodes);
    /// returns whether they changed (the constrained rows of the Jacobian, and so any kept
    /// factorisation, then belong to another operator).
    pub fn set_varying_constraints(&mut self, mut varying: Vec<usize>) -> bool {
        varying.sort_unstable();
        varying.dedup();
        if varying == self.varying {
            return false;
        }
        let mut all = self.fixed.clone();
        all.extend(&varying);
        self.assembler.set_constrained(&all);
        self.varying = varying;
        true
    }

    /// Shifts the pressure of `x` to zero mean when a pressure dof was pinned.
    pub fn normalise_pressure(&self, x: &mut [f64]) {
        if self.pinned_pressure.is_some() {
            shift_pressure_to_zero_mean_in(&self.assembler, self.pressure_basis, x);
        }
    }

    /// The scalings under which the factorisation of a θ-step Jacobian of step size k_f
    /// serves one of step size k = k_f / r ([`OperatorScaling`]; exact for the Stokes part
    /// when k_f θ_f = k θ): D_r = r on the rows of the time-dependent fields (every field
    /// but the pressure), D_c = 1/r on the pressure columns. A constrained row is a unit row
    /// eᵢ in both Jacobians, so it takes D_r = 1/D_c(i) there.
    pub fn operator_scaling(&self, r: f64) -> OperatorScaling {
        let pressure = self.dofs().get(Field::P).map(|f| f.range());
        let (rhs, solution) = (0..self.n_dofs())
            .map(|i| {
                let is_pressure = pressure.as_ref().is_some_and(|p| p.contains(&i));
                let d_c = if is_pressure { 1.0 / r } else { 1.0 };
                let rhs = if self.assembler.is_constrained(i) {
                    d_c
                } else if is_pressure {
                    1.0
                } else {
                    1.0 / r
                };
                (rhs, 1.0 / d_c)
            })
            .unzip();
        OperatorScaling { rhs, solution }
    }
}

/// Checks that `velocity_bc` covers exactly the mesh's boundary parts, and lists the dofs of
/// the parts whose condition is Dirichlet; with whether every part is Dirichlet.
fn velocity_constraints(
    mesh: &QuadMesh,
    dofs: &DofMap,
    velocity_bc: &[(&str, bool)],
) -> Result<(Vec<ConstrainedDof>, bool), SetupError> {
    for (name, _) in velocity_bc {
        if let Some(part) = mesh.boundary_part(name) {
            if mesh.is_periodic_part(part) {
                return Err(SetupError::PeriodicBoundary(name.to_string()));
            }
        } else {
            return Err(SetupError::UnknownBoundary {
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
    let offsets = VELOCITY.map(|f| dofs.offset(f));
    let mut out = Vec::new();
    let mut all_dirichlet = true;
    for (part_index, part) in mesh.boundary_parts.iter().enumerate() {
        if mesh.is_periodic_part(part_index) {
            continue;
        }
        let bc = velocity_bc
            .iter()
            .position(|(n, _)| *n == part.name)
            .ok_or_else(|| SetupError::MissingBoundary(part.name.clone()))?;
        if !velocity_bc[bc].1 {
            all_dirichlet = false;
            continue;
        }
        for node in dofs.boundary_q2_nodes(mesh, part_index) {
            for (component, offset) in offsets.into_iter().enumerate() {
                out.push(ConstrainedDof {
                    dof: offset + node,
                    bc,
                    component,
                    node,
                });
            }
        }
    }
    Ok((out, all_dirichlet))
}

/// Subtracts the mean of p_h: the constant dof of each cell carries the shift (the P1disc
/// basis contains 1 on every cell).
pub fn shift_pressure_to_zero_mean(asm: &Assembler, x: &mut [f64]) {
    shift_pressure_to_zero_mean_in(asm, PressureBasis::NonParametric, x)
}

/// [`shift_pressure_to_zero_mean`] for a pressure in the basis `basis`.
pub fn shift_pressure_to_zero_mean_in(asm: &Assembler, basis: PressureBasis, x: &mut [f64]) {
    let p = asm.dofs.offset(Field::P);
    let (mut integral, mut area) = (0.0, 0.0);
    for c in 0..asm.dofs.n_cells {
        let centre = asm.geometry.centres[c];
        for pg in asm.geometry.cell(c) {
            let psi = pg.pressure_values(basis, centre);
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

/// The cell-interior dofs (the Q2 centre node of every Q2 field) and the rest of each
/// cell's dofs, for static condensation ([`StaticCondensation`]).
pub fn cell_blocks(dofs: &DofMap) -> CellBlocks {
    let ni = dofs
        .fields
        .iter()
        .filter(|f| f.kind == FieldKind::Q2)
        .count();
    let ne = dofs.local_len() - ni;
    let mut interior = Vec::with_capacity(dofs.n_cells * ni);
    let mut exterior = Vec::with_capacity(dofs.n_cells * ne);
    let mut local = vec![0; dofs.local_len()];
    for c in 0..dofs.n_cells {
        dofs.cell_dofs(c, &mut local);
        for f in &dofs.fields {
            for k in 0..f.kind.local_len() {
                let g = local[f.local_offset + k];
                if f.kind == FieldKind::Q2 && k == Q2_CENTRE {
                    interior.push(g);
                } else {
                    exterior.push(g);
                }
            }
        }
    }
    CellBlocks {
        n_interior: ni,
        n_exterior: ne,
        interior,
        exterior,
    }
}

/// The linear solver called `name` for systems on `dofs`: a back end of
/// [`crate::linsolve::available_solvers`], with `+sc` for the static condensation of the Q2
/// cell-centre dofs (e.g. `faer+sc`). `faer` orders by the nested dissection of the mesh's
/// cells ([`DofNodes`]), computed once for the solver's whole life. `mg`, `mg-w`, `mg-w1`,
/// `mg-cycles` and `mg-elastic` are the geometric multigrid on the mesh's refinement levels
/// ([`multigrid`]).
pub fn linear_solver(
    name: &str,
    dofs: &DofMap,
) -> Result<Box<dyn LinearSolver>, LinearSolverError> {
    if let Some(settings) = multigrid::settings_by_name(name) {
        return Ok(Box::new(multigrid::Multigrid::new(dofs, settings)));
    }
    let nodes = DofNodes::of_dofmap(dofs);
    match name.strip_suffix("+sc") {
        Some(base) => {
            let blocks = Arc::new(cell_blocks(dofs));
            let kept = nodes.restrict(&blocks.kept_dofs(dofs.n_dofs));
            Ok(Box::new(StaticCondensation::new(
                solver_for_layout(base, kept)?,
                blocks,
            )))
        }
        None => solver_for_layout(name, nodes),
    }
}
