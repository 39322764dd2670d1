//! Forces on a boundary part by the volume formulation (Babuška & Miller 1984; John 2004
//! for the DFG benchmark), and the DFG drag/lift coefficients (Schäfer & Turek 1996).
//!
//! With v the discrete function that is e_x (e_y) at the Q2 nodes of the part and zero at
//! all others, F = −R(u_h, p_h; v): the momentum residual with the boundary rows kept. For an
//! unsteady step the residual of the θ-step kernel (with its mass term and the old state)
//! gives the force at the new time level.

use crate::assembly::{Assembler, CellKernel};
use crate::mesh::QuadMesh;

/// The force (F_x, F_y) that the flow exerts on boundary part `part` of `mesh`.
///
/// `old` is the previous state for a θ-step kernel, empty for a steady one.
pub fn volume_force(
    mesh: &QuadMesh,
    asm: &Assembler,
    kernel: &dyn CellKernel,
    x: &[f64],
    old: &[f64],
    part: usize,
) -> [f64; 2] {
    let dofs = &asm.dofs;
    let mut r = vec![0.0; dofs.n_dofs];
    asm.residual_unconstrained(kernel, x, old, &mut r);
    let (u1, u2) = (dofs.fields[0].offset, dofs.fields[1].offset);
    let (mut fx, mut fy) = (0.0, 0.0);
    for node in dofs.boundary_q2_nodes(mesh, part) {
        fx -= r[u1 + node];
        fy -= r[u2 + node];
    }
    [fx, fy]
}

/// Drag and lift coefficients C = 2F/(ρ Ū² D) for mean inflow speed Ū and diameter D.
pub fn force_coefficients(force: [f64; 2], rho: f64, u_mean: f64, diameter: f64) -> [f64; 2] {
    let scale = 2.0 / (rho * u_mean * u_mean * diameter);
    [scale * force[0], scale * force[1]]
}
