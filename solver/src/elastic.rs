//! The solid terms of the fully Eulerian fluid–elastic model (thesis §2.2–2.3, §2.7;
//! SPEC §1), as a cell kernel with its analytic Jacobian.
//!
//! Unknowns per cell, in this order: u₁, u₂ (Q2), p (P1disc), B₁₁, B₁₂, B₂₂ (Q2), and for the
//! `blended` formulation also φ (Q2). B is the left Cauchy–Green tensor, symmetric, stored by
//! its three components; φ is the level set (φ < 0 in the solid, [`crate::level_set`]).
//!
//! Strong form (thesis §2.3):
//!
//! ```text
//!   ρ(∂u/∂t + u·∇u) = −∇p + ∇·(2νD(u)) + G ∇·S,     ∇·u = 0,
//!   ∂B/∂t + u·∇B = L B + B Lᵀ,   L = ∇u, L_ij = ∂u_i/∂x_j   (Oldroyd rate, eq. (2.2.1))
//! ```
//!
//! with the solid stress S (SPEC §1):
//!
//! * `thesis`: S = B, σ_s = G B − pI (thesis §2.2.2). B = I in the solid and 0 in the fluid at
//!   t = 0; B = 0 is a fixed point of the Oldroyd equation, so the stress stays (up to the
//!   discretisation's smearing) inside the solid. φ is a passive marker, transported after
//!   the flow step and not part of this kernel.
//! * `blended` (after Sugiyama et al., JCP 230, 2011): S = H_ε(φ)(B − I), B = I everywhere at
//!   t = 0, φ transported inside the same Newton system. In the fluid nothing stops B from
//!   growing without bound under shear (B₁₁ = 1 + γ²t² for simple shear) and being carried
//!   into the smoothing band. Our choice to keep it bounded: a relaxation toward I that acts
//!   only in the fluid, `+ (1 − H_ε(φ)) (B − I)/τ` in the B equation, with τ of the order
//!   of the time step. It leaves the solid's equation unchanged (1 − H_ε = 0 there), keeps B
//!   = I a solution in the fluid, and needs no extra field or reset step.
//!
//! Weak form (thesis §2.6), with the θ-scheme of thesis §2.7 on every term but the pressure
//! (which is a Lagrange multiplier, as in the flow kernel):
//!
//! ```text
//!   R_v += G ∫ [θ S(Bⁿ⁺¹, φⁿ⁺¹) + (1 − θ) S(Bⁿ, φⁿ)] : ∇v                       (momentum)
//!   R_C  = ∫ [(B − Bⁿ)/k + θ O(u, B) + (1 − θ) O(uⁿ, Bⁿ) + relax] : C             (B)
//!   O(u, B) = u·∇B − L B − B Lᵀ
//! ```
//!
//! and, for `blended`, the rows of φ from the level-set transport kernel
//! ([`crate::level_set::TransportKernel`], thesis eq. (3.2.1), with uⁿ⁺¹ the unknowns of
//! this system), composed here rather than written twice.
//!
//! The momentum term is G ∇·S integrated by parts; the boundary integral vanishes because
//! S = 0 on ∂Ω (thesis: B_h = 0 on ∂Ω_h, §2.5.1; blended: B = I on ∂Ω), and v = 0 on the
//! Dirichlet parts. The thesis builds the Jacobian by central differences (eq. (2.8.4)); here
//! it is analytic and the finite-difference one is its check (suite `jacobian-check`).

use crate::assembly::{CellContext, CellKernel};
use crate::level_set::TransportKernel;
use crate::navier_stokes::{NavierStokes, NS_LOCAL};

/// First local index of B₁₁ (B₁₂, B₂₂ follow, 9 each).
pub const B0: usize = NS_LOCAL;
/// First local index of φ in the blended formulation.
pub const PHI0: usize = B0 + 27;

/// Which solid stress the model uses (SPEC §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Formulation {
    /// S = B, B = I in the solid and 0 in the fluid; φ passive (thesis).
    Thesis,
    /// S = H_ε(φ)(B − I), B = I at t = 0 everywhere, φ coupled; B relaxes toward I in the
    /// fluid with time scale `relax_time`.
    Blended { epsilon: f64, relax_time: f64 },
}

impl Formulation {
    /// Whether φ is an unknown of the monolithic system.
    pub fn couples_phi(self) -> bool {
        matches!(self, Formulation::Blended { .. })
    }

    pub fn name(self) -> &'static str {
        match self {
            Formulation::Thesis => "thesis",
            Formulation::Blended { .. } => "blended",
        }
    }
}

/// The smoothed Heaviside of the solid, H_ε(φ) = 1 for φ ≤ −ε, 0 for φ ≥ ε and
/// ½(1 − φ/ε − sin(πφ/ε)/π) between (φ < 0 is solid), and its derivative.
pub fn solid_heaviside(phi: f64, epsilon: f64) -> (f64, f64) {
    use std::f64::consts::PI;
    if phi <= -epsilon {
        (1.0, 0.0)
    } else if phi >= epsilon {
        (0.0, 0.0)
    } else {
        let s = phi / epsilon;
        (
            0.5 * (1.0 - s - (PI * s).sin() / PI),
            -0.5 * (1.0 + (PI * s).cos()) / epsilon,
        )
    }
}

/// Component index of the symmetric tensor entry (i, j): (1,1) → 0, (1,2) = (2,1) → 1,
/// (2,2) → 2.
#[inline]
const fn comp(i: usize, j: usize) -> usize {
    i + j
}

/// (i, j) of component c (the upper triangle).
const COMP_IJ: [(usize, usize); 3] = [(0, 0), (0, 1), (1, 1)];

/// The full 2 × 2 tensor from its components.
#[inline]
fn tensor(b: [f64; 3]) -> [[f64; 2]; 2] {
    [[b[0], b[1]], [b[1], b[2]]]
}

/// Values and gradients of a Q2 field whose 9 local values are `x[off..off + 9]`.
#[inline]
fn q2_field(x: &[f64], off: usize, phi: &[f64; 9], g: &[[f64; 2]; 9]) -> (f64, [f64; 2]) {
    let (mut v, mut d) = (0.0, [0.0; 2]);
    for a in 0..9 {
        let xa = x[off + a];
        v += xa * phi[a];
        d[0] += xa * g[a][0];
        d[1] += xa * g[a][1];
    }
    (v, d)
}

/// The local state of the model at a quadrature point.
struct PointState {
    u: [f64; 2],
    /// L_ij = ∂u_i/∂x_j
    l: [[f64; 2]; 2],
    b: [f64; 3],
    grad_b: [[f64; 2]; 3],
    phi: f64,
}

fn point_state(x: &[f64], phi_basis: &[f64; 9], g: &[[f64; 2]; 9], with_phi: bool) -> PointState {
    let (u1, g1) = q2_field(x, 0, phi_basis, g);
    let (u2, g2) = q2_field(x, 9, phi_basis, g);
    let mut b = [0.0; 3];
    let mut grad_b = [[0.0; 2]; 3];
    for c in 0..3 {
        (b[c], grad_b[c]) = q2_field(x, B0 + 9 * c, phi_basis, g);
    }
    let phi = if with_phi {
        q2_field(x, PHI0, phi_basis, g).0
    } else {
        0.0
    };
    PointState {
        u: [u1, u2],
        l: [g1, g2],
        b,
        grad_b,
        phi,
    }
}

/// (L B + B Lᵀ)_c for the components c of a symmetric B.
#[inline]
fn upper_convected(l: &[[f64; 2]; 2], b: [f64; 3]) -> [f64; 3] {
    let bt = tensor(b);
    let mut out = [0.0; 3];
    for (c, &(i, j)) in COMP_IJ.iter().enumerate() {
        for m in 0..2 {
            out[c] += l[i][m] * bt[m][j] + bt[i][m] * l[j][m];
        }
    }
    out
}

/// O(u, B)_c = u·∇B_c − (L B + B Lᵀ)_c, the Oldroyd operator of eq. (2.2.1).
#[inline]
fn oldroyd_rate(s: &PointState) -> [f64; 3] {
    let ub = upper_convected(&s.l, s.b);
    let mut out = [0.0; 3];
    for c in 0..3 {
        out[c] = s.u[0] * s.grad_b[c][0] + s.u[1] * s.grad_b[c][1] - ub[c];
    }
    out
}

/// ∂(L B + B Lᵀ)_c / ∂B_d.
#[inline]
fn d_upper_convected_d_b(l: &[[f64; 2]; 2]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (c, &(i, j)) in COMP_IJ.iter().enumerate() {
        for m in 0..2 {
            out[c][comp(m, j)] += l[i][m];
            out[c][comp(i, m)] += l[j][m];
        }
    }
    out
}

/// ∂(L B + B Lᵀ)_c / ∂L_km = δ_ik B_mj + δ_jk B_im.
#[inline]
fn d_upper_convected_d_l(b: [f64; 3]) -> [[[f64; 2]; 2]; 3] {
    let bt = tensor(b);
    let mut out = [[[0.0; 2]; 2]; 3];
    for (c, &(i, j)) in COMP_IJ.iter().enumerate() {
        for m in 0..2 {
            out[c][i][m] += bt[m][j];
            out[c][j][m] += bt[i][m];
        }
    }
    out
}

/// The fluid–elastic model on one cell: the flow kernel plus the solid terms.
pub struct FluidSolid<'f> {
    /// The flow part (its θ and mass = ρ/k are the step's).
    pub flow: NavierStokes<'f>,
    /// G, the shear modulus of the neo-Hookean solid.
    pub shear_modulus: f64,
    pub formulation: Formulation,
    /// 1/k for the B equation.
    pub inv_dt: f64,
    /// The φ rows (`blended` only): the level-set transport with the velocity read from
    /// this system's unknowns (local offsets 0 and 9), φ at local offset [`PHI0`].
    pub transport: Option<TransportKernel<'f>>,
}

impl FluidSolid<'_> {
    /// Local unknowns per cell of a formulation: 48, or 57 with φ.
    pub fn local_len_of(formulation: Formulation) -> usize {
        if formulation.couples_phi() {
            PHI0 + 9
        } else {
            PHI0
        }
    }

    /// The solid stress S (as components) and its derivative with respect to φ.
    #[inline]
    fn stress(&self, s: &PointState) -> ([f64; 3], f64, [f64; 3]) {
        match self.formulation {
            Formulation::Thesis => (s.b, 1.0, [0.0; 3]),
            Formulation::Blended { epsilon, .. } => {
                let (h, dh) = solid_heaviside(s.phi, epsilon);
                let bm = [s.b[0] - 1.0, s.b[1], s.b[2] - 1.0];
                (
                    [h * bm[0], h * bm[1], h * bm[2]],
                    h,
                    [dh * bm[0], dh * bm[1], dh * bm[2]],
                )
            }
        }
    }
}

impl CellKernel for FluidSolid<'_> {
    fn local_len(&self) -> usize {
        Self::local_len_of(self.formulation)
    }

    fn evaluate(&self, ctx: &CellContext, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let n = self.local_len();
        let with_phi = self.formulation.couples_phi();
        // The flow terms, from the flow kernel on the first 21 local unknowns.
        let mut r_flow = [0.0; NS_LOCAL];
        let mut j_flow = jac.as_ref().map(|_| vec![0.0; NS_LOCAL * NS_LOCAL]);
        self.flow
            .evaluate(ctx, &x[..NS_LOCAL], &mut r_flow, j_flow.as_deref_mut());
        for i in 0..NS_LOCAL {
            r[i] += r_flow[i];
        }
        let mut jac = jac;
        if let (Some(out), Some(jf)) = (jac.as_deref_mut(), j_flow.as_ref()) {
            for i in 0..NS_LOCAL {
                for j in 0..NS_LOCAL {
                    out[i * n + j] += jf[i * NS_LOCAL + j];
                }
            }
        }

        let theta = self.flow.theta;
        let eta = 1.0 - theta;
        let gmod = self.shear_modulus;
        let (relax_rate, epsilon) = match self.formulation {
            Formulation::Thesis => (0.0, 0.0),
            Formulation::Blended {
                epsilon,
                relax_time,
            } => (1.0 / relax_time, epsilon),
        };
        for (q, pg) in ctx.points.iter().enumerate() {
            let ph = &ctx.q2_values[q];
            let g = &pg.grad;
            let w = pg.jxw;
            let s = point_state(x, ph, g, with_phi);
            let so = point_state(ctx.old, ph, g, with_phi);
            let (stress, h, dstress_dphi) = self.stress(&s);
            let (stress_old, _, _) = self.stress(&so);
            let st = tensor(stress);
            let st_old = tensor(stress_old);
            let o = oldroyd_rate(&s);
            let o_old = oldroyd_rate(&so);
            // relaxation toward I in the fluid (blended only)
            let (fluid, dfluid_dphi) = if with_phi {
                let (hh, dh) = solid_heaviside(s.phi, epsilon);
                (1.0 - hh, -dh)
            } else {
                (0.0, 0.0)
            };
            let b_minus_i = [s.b[0] - 1.0, s.b[1], s.b[2] - 1.0];
            let mut b_src = [0.0; 3];
            for c in 0..3 {
                b_src[c] = self.inv_dt * (s.b[c] - so.b[c])
                    + theta * o[c]
                    + eta * o_old[c]
                    + relax_rate * fluid * b_minus_i[c];
            }
            for a in 0..9 {
                for i in 0..2 {
                    let mut v = 0.0;
                    for j in 0..2 {
                        v += (theta * st[i][j] + eta * st_old[i][j]) * g[a][j];
                    }
                    r[9 * i + a] += w * gmod * v;
                }
                for c in 0..3 {
                    r[B0 + 9 * c + a] += w * b_src[c] * ph[a];
                }
            }

            let Some(out) = jac.as_deref_mut() else {
                continue;
            };
            let dub_db = d_upper_convected_d_b(&s.l);
            let dub_dl = d_upper_convected_d_l(s.b);
            let mut adv = [0.0; 9];
            for b in 0..9 {
                adv[b] = s.u[0] * g[b][0] + s.u[1] * g[b][1];
            }
            let wt = w * theta;
            for a in 0..9 {
                // momentum rows: ∂/∂B_d and ∂/∂φ of G θ S : ∇v
                for i in 0..2 {
                    let row = (9 * i + a) * n;
                    for j in 0..2 {
                        let d = comp(i, j);
                        let coef = wt * gmod * h * g[a][j];
                        for b in 0..9 {
                            out[row + B0 + 9 * d + b] += coef * ph[b];
                        }
                    }
                    if with_phi {
                        let ds = tensor(dstress_dphi);
                        let coef = wt * gmod * (ds[i][0] * g[a][0] + ds[i][1] * g[a][1]);
                        for b in 0..9 {
                            out[row + PHI0 + b] += coef * ph[b];
                        }
                    }
                }
                // B rows
                for c in 0..3 {
                    let row = (B0 + 9 * c + a) * n;
                    let wa = w * ph[a];
                    for b in 0..9 {
                        // mass, advection and relaxation on the diagonal block
                        out[row + B0 + 9 * c + b] += wa
                            * (self.inv_dt * ph[b] + theta * adv[b] + relax_rate * fluid * ph[b]);
                        for d in 0..3 {
                            out[row + B0 + 9 * d + b] -= wa * theta * dub_db[c][d] * ph[b];
                        }
                        // ∂/∂u_k: θ[φ_b ∂_k B_c − Σ_m ∂(LB+BLᵀ)_c/∂L_km ∂_m φ_b]
                        for k in 0..2 {
                            let v = ph[b] * s.grad_b[c][k]
                                - dub_dl[c][k][0] * g[b][0]
                                - dub_dl[c][k][1] * g[b][1];
                            out[row + 9 * k + b] += wa * theta * v;
                        }
                        if with_phi {
                            out[row + PHI0 + b] +=
                                wa * relax_rate * dfluid_dphi * b_minus_i[c] * ph[b];
                        }
                    }
                }
            }
        }
        if let Some(transport) = &self.transport {
            debug_assert_eq!(transport.local_len, n);
            transport.evaluate(ctx, x, r, jac);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::CellGeometry;
    use crate::level_set::{Stabilisation, Velocity};
    use crate::mesh::QuadMesh;
    use crate::navier_stokes::ViscousForm;
    use crate::quadrature::QuadratureRule;

    /// Central differences of the cell residual (thesis eq. (2.8.4)) against the analytic
    /// Jacobian for both formulations, on a distorted cell with a non-trivial state (φ in
    /// the smoothing band so that H′ ≠ 0).
    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let mesh = QuadMesh::distorted_unit_square(2);
        let geo = CellGeometry::new(&mesh, QuadratureRule::gauss_square(3));
        for formulation in [
            Formulation::Thesis,
            Formulation::Blended {
                epsilon: 0.8,
                relax_time: 0.3,
            },
        ] {
            let kernel = FluidSolid {
                flow: NavierStokes {
                    theta: 0.5,
                    mass: 10.0,
                    ..NavierStokes::steady(0.7, true, ViscousForm::Symmetric, None)
                },
                shear_modulus: 4.0,
                formulation,
                inv_dt: 10.0,
                transport: formulation.couples_phi().then_some(TransportKernel {
                    local_len: PHI0 + 9,
                    phi_local: PHI0,
                    velocity: Velocity::Unknowns {
                        u1_local: 0,
                        u2_local: 9,
                    },
                    step: 0.1,
                    theta: 0.5,
                    stabilisation: Stabilisation::Supg { delta: 1.0 },
                    penalty: Some(0.01),
                }),
            };
            let n = kernel.local_len();
            let state = |s: usize| -> Vec<f64> {
                (0..n)
                    .map(|i| ((i * s % 13) as f64 - 6.0) * 0.07 + if i >= PHI0 { 0.1 } else { 0.0 })
                    .collect()
            };
            let old = state(5);
            let x = state(7);
            let c = 6;
            let ctx = CellContext {
                cell: c,
                points: geo.cell(c),
                q2_values: &geo.tables.values,
                centre: geo.centres[c],
                old: &old,
            };
            let (mismatch, _) = crate::assembly::relative_fd_mismatch(&kernel, &ctx, &x, 1e-6);
            assert!(
                mismatch < 1e-8,
                "{formulation:?}: relative FD mismatch {mismatch}"
            );
        }
    }

    #[test]
    fn heaviside_is_smooth_and_monotone() {
        let eps = 0.1;
        let (h0, _) = solid_heaviside(0.0, eps);
        assert!((h0 - 0.5).abs() < 1e-15);
        let mut prev = 1.0;
        for k in 0..=100 {
            let phi = -0.15 + 0.003 * k as f64;
            let (h, dh) = solid_heaviside(phi, eps);
            assert!(h <= prev + 1e-15 && dh <= 0.0);
            let d = 1e-7;
            let fd =
                (solid_heaviside(phi + d, eps).0 - solid_heaviside(phi - d, eps).0) / (2.0 * d);
            assert!((fd - dh).abs() < 1e-5, "H′ at {phi}: {dh} vs {fd}");
            prev = h;
        }
    }
}
