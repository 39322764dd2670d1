//! Velocity boundary conditions per named boundary part, for the steady and the unsteady
//! flow and for the fluid–elastic model alike: Dirichlet data g(x, t) (imposed at the Q2
//! nodes of the part, i.e. nodal interpolation of the data) or do-nothing (natural: the
//! condition of the weak form, ν∂ₙu − pn = 0 for the gradient form of the viscous term,
//! σn = 0 for the symmetric one).

use crate::discretisation::Discretisation;
use crate::fem::mesh::QuadMesh;

/// Data g(x, t) or f(x, t) of a velocity-like quantity.
pub type SpaceTimeVector = dyn Fn([f64; 2], f64) -> [f64; 2] + Sync;

/// The velocity condition on one boundary part.
pub enum VelocityBc<'a> {
    Dirichlet(&'a SpaceTimeVector),
    DoNothing,
}

impl VelocityBc<'_> {
    pub fn is_dirichlet(&self) -> bool {
        matches!(self, VelocityBc::Dirichlet(_))
    }
}

/// The same Dirichlet data `g` on every boundary part of `mesh` (the MMS and patch tests).
pub fn dirichlet_everywhere<'a>(
    mesh: &'a QuadMesh,
    g: &'a SpaceTimeVector,
) -> Vec<(&'a str, VelocityBc<'a>)> {
    mesh.boundary_parts
        .iter()
        .map(|p| (p.name.as_str(), VelocityBc::Dirichlet(g)))
        .collect()
}

/// Per boundary part, whether its velocity is Dirichlet: what
/// [`Discretisation::new`] needs to know of the conditions.
pub fn dirichlet_parts<'a>(boundary: &[(&'a str, VelocityBc)]) -> Vec<(&'a str, bool)> {
    boundary
        .iter()
        .map(|(name, bc)| (*name, bc.is_dirichlet()))
        .collect()
}

/// Sets the Dirichlet velocity dofs of `x` to the data of `boundary` at time `t` (the list
/// the discretisation was set up with, [`dirichlet_parts`]).
pub fn apply_velocity_data(
    disc: &Discretisation,
    boundary: &[(&str, VelocityBc)],
    x: &mut [f64],
    t: f64,
) {
    let coords = &disc.dofs().q2_coords;
    for c in &disc.velocity_dirichlet {
        if let VelocityBc::Dirichlet(g) = boundary[c.bc].1 {
            x[c.dof] = g(coords[c.node], t)[c.component];
        }
    }
}
