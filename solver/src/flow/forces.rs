//! Forces on a boundary part by the volume formulation (Babuška & Miller 1984; John 2004
//! for the DFG benchmark), and the DFG drag/lift coefficients (Schäfer & Turek 1996).
//!
//! With v the discrete function that is e_x (e_y) at the Q2 nodes of the part and zero at
//! all others, F = −R(u_h, p_h; v): the momentum residual with the boundary rows kept.
//!
//! **The force of a time step — one rule for every caller.** The θ-step (thesis §2.7) from
//! tⁿ to tⁿ⁺¹ = tⁿ + k solves
//!
//! ```text
//!   ρ/k M(uⁿ⁺¹ − uⁿ) + θ F(uⁿ⁺¹) + (1 − θ) F(uⁿ) − Bᵀ pⁿ⁺¹ = 0
//! ```
//!
//! with the pressure fully implicit. Its residual tested with v is the force *at the time
//! the step is consistent at*: with θ = ½ (Crank–Nicolson) every term approximates its value
//! at t^{n+½} to O(k²): (uⁿ⁺¹ − uⁿ)/k ≈ ∂ₜu, ½(F(uⁿ⁺¹) + F(uⁿ)) ≈ F(u), and therefore pⁿ⁺¹
//! itself approximates p(t^{n+½}), not p(tⁿ⁺¹). Combining pⁿ⁺¹ with the operator at uⁿ⁺¹
//! alone ("the force at the new time", a backward-Euler kernel over the step) would mix the
//! two time levels and be only first order in k. So the force of a θ-step is
//! [`volume_force`] with the step's own kernel and old state, attributed to tⁿ + θk: second
//! order for θ = ½, first order otherwise ([`crate::flow::unsteady::UnsteadyFlow::force`]
//! does this for the last sub-step). Measured on an exact solution whose spatial error
//! vanishes (suite `theta-order`, `force_err_*`): Crank–Nicolson's force error at T is
//! second order with this rule and first order with the new-time kernel; the DFG 2D-2
//! suite's C_L,max converges at order 1.99 in Δt with it.

use crate::fem::assembly::{Assembler, CellKernel};
use crate::fem::mesh::QuadMesh;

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
    let (u1, u2) = (
        dofs.offset(crate::fem::dofmap::Field::U1),
        dofs.offset(crate::fem::dofmap::Field::U2),
    );
    let nodes = dofs.boundary_q2_nodes(mesh, part);
    // only the cells with a node on the part add to its rows (v vanishes on the others):
    // the 16·2^ℓ cells along the DFG cylinder at level ℓ, of the channel's thousands; each
    // entry is summed over the same cells in the same order as in the whole residual
    let mut on_part = vec![false; dofs.n_dofs];
    for &node in &nodes {
        on_part[u1 + node] = true;
    }
    let cells: Vec<usize> = (0..dofs.n_cells)
        .filter(|&c| asm.cell_dofs(c).iter().any(|&g| on_part[g]))
        .collect();
    let mut r = vec![0.0; dofs.n_dofs];
    asm.residual_unconstrained_on_cells(kernel, x, old, &cells, &mut r);
    let (mut fx, mut fy) = (0.0, 0.0);
    for node in nodes {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::dofmap::{DofMap, Field, FieldSet};
    use crate::fem::quadrature::QuadratureRule;
    use crate::flow::navier_stokes::{NavierStokes, ViscousForm};

    /// The force from the cells at the part alone is the one from the whole residual, bit
    /// for bit, on the DFG channel's cylinder for a θ-step and for the steady operator.
    #[test]
    fn the_force_from_the_cells_at_the_part_is_the_whole_residuals() {
        let mesh = crate::fem::coarse_meshes::dfg_channel().unwrap().refined(1);
        let part = mesh
            .boundary_part("cylinder")
            .expect("the channel has a cylinder");
        let dofs = DofMap::new(&mesh, &FieldSet::flow());
        let asm = Assembler::new(&mesh, dofs, QuadratureRule::gauss_square(3));
        let n = asm.n_dofs();
        let (x, old) = crate::fem::assembly::sample_states(n);
        let theta_step = NavierStokes {
            theta: 0.5,
            inv_dt: 100.0,
            ..NavierStokes::steady(1e-3, true, ViscousForm::Gradient, None)
        };
        let steady = NavierStokes::steady(1e-3, true, ViscousForm::Gradient, None);
        for (kernel, old) in [(&theta_step, &old[..]), (&steady, &[][..])] {
            let mut r = vec![0.0; n];
            asm.residual_unconstrained(kernel, &x, old, &mut r);
            let (u1, u2) = (asm.dofs.offset(Field::U1), asm.dofs.offset(Field::U2));
            let (mut fx, mut fy) = (0.0, 0.0);
            for node in asm.dofs.boundary_q2_nodes(&mesh, part) {
                fx -= r[u1 + node];
                fy -= r[u2 + node];
            }
            let f = volume_force(&mesh, &asm, kernel, &x, old, part);
            assert!(fx != 0.0 && fy != 0.0);
            assert_eq!(f, [fx, fy]);
        }
    }
}
