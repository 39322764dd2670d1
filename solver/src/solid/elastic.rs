//! The solid terms of the fully Eulerian fluid–elastic model (thesis §2.2–2.3, §2.7;
//! SPEC §1), as a cell kernel with its analytic Jacobian.
//!
//! Unknowns per cell, in this order: u₁, u₂ (Q2), p̃ (P1disc), B₁₁, B₁₂, B₂₂ (Q2), and for the
//! `blended` formulation also φ (Q2). B is the left Cauchy–Green tensor, symmetric, stored by
//! its three components; φ is the level set (φ < 0 in the solid, [`crate::solid::level_set`]).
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
//!   into the smoothing band. An optional relaxation toward I, `+ r(φ)(B − I)/τ_r` in the B
//!   equation with a fixed time τ_r (a model parameter, independent of Δt), keeps it
//!   bounded; its weight r(φ) is zero wherever the stress weight H_ε(φ) is not (φ ≤ ε) and
//!   ramps smoothly to one over the next 3ε ([`fluid_relaxation_weight`]), so the solid's
//!   equation, and the band where the stress acts, are left untouched.
//!
//! **The isotropic part of the stress is carried by the pressure** ([`StressForm`]). With
//! B = H_h I (a disk at rest, H_h the discrete solid indicator, a Q2 field), the full stress
//! gives G∫S:∇v = G∫H_h ∇·v, which combines with −∫p∇·v into −∫(p − G H_h)∇·v; since H_h
//! is not in the P1disc pressure space, u = 0 would not be a discrete solution and a disk at
//! rest would start to move and lose area. Writing S = dev S + ½ tr(S) I (2D) and
//! p̃ = p − ½ G tr S, the momentum equation reads ρ(∂u/∂t + u·∇u) = −∇p̃ + ∇·(2νD(u)) +
//! G ∇·dev S: the continuous u and B are unchanged, and any isotropic B now gives u ≡ 0
//! exactly. The unknown is then p̃; the physical pressure is p = p̃ + ½ G tr S
//! ([`FluidSolid::isotropic_pressure`]), which is what outputs and forces must use (the
//! Cauchy stress −pI + 2νD + G S = −p̃I + 2νD + G dev S is the same either way).
//!
//! Weak form (thesis §2.6), with the θ-scheme of thesis §2.7 on every term but the pressure
//! (which is a Lagrange multiplier, as in the flow kernel):
//!
//! ```text
//!   R_v += G ∫ [θ Σ(Bⁿ⁺¹, φⁿ⁺¹) + (1 − θ) Σ(Bⁿ, φⁿ)] : ∇v,   Σ = dev S (or S)   (momentum)
//!   R_C  = ∫ ρ_B (C + τ uⁿ·∇C)  [+ τ_sd (uⁿ·∇B̄)·(uⁿ·∇C)]                         (B)
//!   ρ_B  = (B − Bⁿ)/k + θ [O(u, B) + r(φ)(B − I)/τ_r] + (1 − θ) [O(uⁿ, Bⁿ) + r(φⁿ)(Bⁿ − I)/τ_r]
//!   O(u, B) = u·∇B − L B − B Lᵀ
//! ```
//!
//! The B rows are Galerkin (τ = τ_sd = 0, the thesis), SUPG (the strong residual ρ_B also
//! tested with τ uⁿ·∇C: consistent) or streamline diffusion (τ_sd with B̄ = θB + (1 − θ)Bⁿ:
//! not consistent), with the τ of the level-set transport ([`Stabilisation`]) from the old
//! velocity, so the Jacobian stays exact. For `blended` the rows of φ come from the
//! level-set transport kernel ([`crate::solid::level_set::TransportKernel`], thesis eq. (3.2.1),
//! with uⁿ⁺¹ the unknowns of this system), composed here rather than written twice.
//!
//! The momentum term is G ∇·Σ integrated by parts; the boundary integral vanishes where the
//! solid stress does (S = 0 in the fluid: thesis B_h = 0, §2.5.1; blended B = I), and v = 0
//! on the Dirichlet parts. The thesis builds the Jacobian by central differences (eq.
//! (2.8.4)); here it is analytic and the finite-difference one is its check (suite
//! `jacobian-check`).

use crate::fem::assembly::{CellContext, CellKernel};
use crate::fem::dofmap::{Field, FieldSet, LocalLayout, TENSOR_B, VELOCITY};
use crate::flow::navier_stokes::NavierStokes;
use crate::solid::level_set::{Stabilisation, TransportKernel};

/// Which solid stress the model uses (SPEC §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Formulation {
    /// S = B, B = I in the solid and 0 in the fluid; φ passive (thesis).
    Thesis,
    /// S = H_ε(φ)(B − I), B = I at t = 0 everywhere, φ coupled; with `relax_time` = τ_r, B
    /// relaxes toward I where the fluid is at least ε away from the interface.
    Blended {
        epsilon: f64,
        relax_time: Option<f64>,
    },
}

impl Formulation {
    /// Whether φ is an unknown of the monolithic system.
    pub fn couples_phi(self) -> bool {
        matches!(self, Formulation::Blended { .. })
    }

    /// The unknowns of the Newton system: u, p, B, and φ when it is coupled.
    pub fn fields(self) -> FieldSet {
        FieldSet::fluid_solid(self.couples_phi())
    }

    pub fn name(self) -> &'static str {
        match self {
            Formulation::Thesis => "thesis",
            Formulation::Blended { .. } => "blended",
        }
    }
}

/// How the solid stress enters the momentum equation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StressForm {
    /// G dev S, the isotropic part ½ G tr S carried by the pressure unknown p̃ (module doc):
    /// a body at rest with an isotropic B is an exact discrete equilibrium.
    #[default]
    Deviatoric,
    /// G S as written in the thesis (§2.2.2); kept to show the spurious motion it gives at rest.
    Full,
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

/// The weight r(φ) of the fluid relaxation of `blended` and its derivative: 0 for φ ≤ ε
/// (where the stress weight H_ε may be non-zero), 1 for φ ≥ 4ε, and the same C¹ sine ramp
/// as [`solid_heaviside`] between: r(φ) = 1 − H_{3ε/2}(φ − 5ε/2).
pub fn fluid_relaxation_weight(phi: f64, epsilon: f64) -> (f64, f64) {
    let (h, dh) = solid_heaviside(phi - 2.5 * epsilon, 1.5 * epsilon);
    (1.0 - h, -dh)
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

/// The deviator S − ½ tr(S) I in 2D, as components.
#[inline]
fn deviator(s: [f64; 3]) -> [f64; 3] {
    let half = 0.5 * (s[0] - s[2]);
    [half, s[1], -half]
}

/// The smallest eigenvalue of the symmetric tensor with components `b`.
#[inline]
pub fn min_eigenvalue(b: [f64; 3]) -> f64 {
    0.5 * (b[0] + b[2]) - (0.5 * (b[0] - b[2])).hypot(b[1])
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

/// The local offsets of the fields the solid terms read.
#[derive(Clone, Copy)]
struct Offsets {
    u: [usize; 2],
    b: [usize; 3],
    phi: Option<usize>,
}

impl Offsets {
    fn of(layout: &LocalLayout) -> Self {
        Self {
            u: VELOCITY.map(|f| layout.of(f)),
            b: TENSOR_B.map(|f| layout.of(f)),
            phi: layout.get(Field::Phi),
        }
    }
}

fn point_state(x: &[f64], phi_basis: &[f64; 9], g: &[[f64; 2]; 9], at: &Offsets) -> PointState {
    let (u1, g1) = q2_field(x, at.u[0], phi_basis, g);
    let (u2, g2) = q2_field(x, at.u[1], phi_basis, g);
    let mut b = [0.0; 3];
    let mut grad_b = [[0.0; 2]; 3];
    for c in 0..3 {
        (b[c], grad_b[c]) = q2_field(x, at.b[c], phi_basis, g);
    }
    let phi = match at.phi {
        Some(off) => q2_field(x, off, phi_basis, g).0,
        None => 0.0,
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
    /// The flow part (its θ, ρ and 1/k are the step's; its layout is this kernel's).
    pub flow: NavierStokes<'f>,
    /// Where u, p, B (and φ) sit in the cell's local vector: `formulation.fields()`.
    pub layout: LocalLayout,
    /// G, the shear modulus of the neo-Hookean solid.
    pub shear_modulus: f64,
    pub formulation: Formulation,
    pub stress_form: StressForm,
    /// Galerkin, SUPG or streamline diffusion for the B rows.
    pub b_stabilisation: Stabilisation,
    /// 1/k for the B equation.
    pub inv_dt: f64,
    /// The φ rows (`blended` only): the level-set transport with the velocity read from
    /// this system's unknowns, at the layout's offsets.
    pub transport: Option<TransportKernel<'f>>,
}

impl FluidSolid<'_> {
    /// The solid stress S (as components), its weight h = ∂S/∂B (1 for `thesis`, H_ε(φ) for
    /// `blended`) and ∂S/∂φ.
    #[inline]
    fn stress(&self, b: [f64; 3], phi: f64) -> ([f64; 3], f64, [f64; 3]) {
        match self.formulation {
            Formulation::Thesis => (b, 1.0, [0.0; 3]),
            Formulation::Blended { epsilon, .. } => {
                let (h, dh) = solid_heaviside(phi, epsilon);
                let bm = [b[0] - 1.0, b[1], b[2] - 1.0];
                (
                    [h * bm[0], h * bm[1], h * bm[2]],
                    h,
                    [dh * bm[0], dh * bm[1], dh * bm[2]],
                )
            }
        }
    }

    /// The part of the physical pressure that the unknown p̃ does not hold at a point with
    /// tensor `b` and level set `phi`: p = p̃ + ½ G tr S for [`StressForm::Deviatoric`], 0
    /// for [`StressForm::Full`].
    pub fn isotropic_pressure(&self, b: [f64; 3], phi: f64) -> f64 {
        match self.stress_form {
            StressForm::Deviatoric => {
                let (s, _, _) = self.stress(b, phi);
                0.5 * self.shear_modulus * (s[0] + s[2])
            }
            StressForm::Full => 0.0,
        }
    }

    /// The stress that enters the momentum equation, Σ = dev S or S, and its derivatives
    /// ∂Σ_c/∂B_d (for S's weight `h`) and ∂Σ/∂φ.
    #[inline]
    fn momentum_stress(
        &self,
        s: [f64; 3],
        h: f64,
        ds_dphi: [f64; 3],
    ) -> ([f64; 3], [[f64; 3]; 3], [f64; 3]) {
        match self.stress_form {
            StressForm::Full => (s, [[h, 0.0, 0.0], [0.0, h, 0.0], [0.0, 0.0, h]], ds_dphi),
            StressForm::Deviatoric => {
                let hh = 0.5 * h;
                (
                    deviator(s),
                    [[hh, 0.0, -hh], [0.0, h, 0.0], [-hh, 0.0, hh]],
                    deviator(ds_dphi),
                )
            }
        }
    }

    /// τ (SUPG) and τ_sd (streamline diffusion) of the B rows, the level-set transport's
    /// parameter δ[(2/k)² + (2|u|/h)²]^(−1/2) ([`Stabilisation`]).
    #[inline]
    fn b_tau(&self, speed: f64, h: f64) -> (f64, f64) {
        let tau =
            |delta: f64| delta / ((2.0 * self.inv_dt).powi(2) + (2.0 * speed / h).powi(2)).sqrt();
        match self.b_stabilisation {
            Stabilisation::Galerkin => (0.0, 0.0),
            Stabilisation::Supg { delta } => (tau(delta), 0.0),
            Stabilisation::StreamlineDiffusion { delta } => (0.0, tau(delta)),
        }
    }
}

impl CellKernel for FluidSolid<'_> {
    fn local_len(&self) -> usize {
        self.layout.len()
    }

    fn evaluate(&self, ctx: &CellContext, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        // the whole residual only: this kernel does not split its terms
        debug_assert_eq!(ctx.terms, crate::fem::assembly::Terms::All);
        let n = self.local_len();
        debug_assert_eq!(
            self.flow.layout, self.layout,
            "one layout for the whole kernel"
        );
        let at = Offsets::of(&self.layout);
        let with_phi = at.phi.is_some();
        debug_assert_eq!(with_phi, self.formulation.couples_phi());
        let phi0 = at.phi.unwrap_or(0);
        // the flow terms, from the flow kernel on the same layout
        let mut jac = jac;
        self.flow.evaluate(ctx, x, r, jac.as_deref_mut());

        let theta = self.flow.theta;
        let eta = 1.0 - theta;
        let gmod = self.shear_modulus;
        let (relax_rate, epsilon) = match self.formulation {
            Formulation::Thesis => (0.0, 0.0),
            Formulation::Blended {
                epsilon,
                relax_time,
            } => (relax_time.map_or(0.0, |t| 1.0 / t), epsilon),
        };
        let cell_h = 0.5 * ctx.points.iter().map(|p| p.jxw).sum::<f64>().sqrt();
        for (q, pg) in ctx.points.iter().enumerate() {
            let ph = &ctx.q2_values[q];
            let g = &pg.grad;
            let w = pg.jxw;
            let s = point_state(x, ph, g, &at);
            let so = point_state(ctx.old, ph, g, &at);
            let (stress, h, dstress_dphi) = self.stress(s.b, s.phi);
            let (stress_old, h_old, dstress_old) = self.stress(so.b, so.phi);
            let (sigma, dsigma_db, dsigma_dphi) = self.momentum_stress(stress, h, dstress_dphi);
            let (sigma_old, _, _) = self.momentum_stress(stress_old, h_old, dstress_old);
            let st = tensor(sigma);
            let st_old = tensor(sigma_old);
            let o = oldroyd_rate(&s);
            let o_old = oldroyd_rate(&so);
            // relaxation toward I away from the interface (blended with τ_r only)
            let ((rw, drw), (rw_old, _)) = if relax_rate > 0.0 {
                (
                    fluid_relaxation_weight(s.phi, epsilon),
                    fluid_relaxation_weight(so.phi, epsilon),
                )
            } else {
                ((0.0, 0.0), (0.0, 0.0))
            };
            let b_minus_i = [s.b[0] - 1.0, s.b[1], s.b[2] - 1.0];
            let b_minus_i_old = [so.b[0] - 1.0, so.b[1], so.b[2] - 1.0];
            // the strong residual ρ_B of the B equation
            let mut b_res = [0.0; 3];
            for c in 0..3 {
                b_res[c] = self.inv_dt * (s.b[c] - so.b[c])
                    + theta * (o[c] + relax_rate * rw * b_minus_i[c])
                    + eta * (o_old[c] + relax_rate * rw_old * b_minus_i_old[c]);
            }
            // stabilisation along the old streamlines
            let (tau, tau_sd) = self.b_tau(so.u[0].hypot(so.u[1]), cell_h);
            let mut sa = [0.0; 9];
            if tau != 0.0 || tau_sd != 0.0 {
                for a in 0..9 {
                    sa[a] = so.u[0] * g[a][0] + so.u[1] * g[a][1];
                }
            }
            let mut sd = [0.0; 3];
            if tau_sd != 0.0 {
                for c in 0..3 {
                    let un_grad = |gb: [f64; 2]| so.u[0] * gb[0] + so.u[1] * gb[1];
                    sd[c] = tau_sd * (theta * un_grad(s.grad_b[c]) + eta * un_grad(so.grad_b[c]));
                }
            }
            for a in 0..9 {
                for i in 0..2 {
                    let mut v = 0.0;
                    for j in 0..2 {
                        v += (theta * st[i][j] + eta * st_old[i][j]) * g[a][j];
                    }
                    r[at.u[i] + a] += w * gmod * v;
                }
                let test = ph[a] + tau * sa[a];
                for c in 0..3 {
                    r[at.b[c] + a] += w * (b_res[c] * test + sd[c] * sa[a]);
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
            let ds_phi = tensor(dsigma_dphi);
            for a in 0..9 {
                // momentum rows: ∂/∂B_d and ∂/∂φ of G θ Σ : ∇v
                for i in 0..2 {
                    let row = (at.u[i] + a) * n;
                    for d in 0..3 {
                        let mut coef = 0.0;
                        for j in 0..2 {
                            coef += dsigma_db[comp(i, j)][d] * g[a][j];
                        }
                        if coef == 0.0 {
                            continue;
                        }
                        let coef = wt * gmod * coef;
                        for b in 0..9 {
                            out[row + at.b[d] + b] += coef * ph[b];
                        }
                    }
                    if with_phi {
                        let coef = wt * gmod * (ds_phi[i][0] * g[a][0] + ds_phi[i][1] * g[a][1]);
                        for b in 0..9 {
                            out[row + phi0 + b] += coef * ph[b];
                        }
                    }
                }
                // B rows: the test function (C + τ uⁿ·∇C) times ∂ρ_B, and streamline diffusion
                let wa = w * (ph[a] + tau * sa[a]);
                let wsd = w * tau_sd * theta * sa[a];
                for c in 0..3 {
                    let row = (at.b[c] + a) * n;
                    for b in 0..9 {
                        // mass, advection, relaxation and streamline diffusion on the diagonal
                        let snb = so.u[0] * g[b][0] + so.u[1] * g[b][1];
                        out[row + at.b[c] + b] += wa
                            * (self.inv_dt * ph[b] + theta * (adv[b] + relax_rate * rw * ph[b]))
                            + wsd * snb;
                        for d in 0..3 {
                            out[row + at.b[d] + b] -= wa * theta * dub_db[c][d] * ph[b];
                        }
                        // ∂/∂u_k: θ[φ_b ∂_k B_c − Σ_m ∂(LB+BLᵀ)_c/∂L_km ∂_m φ_b]
                        for k in 0..2 {
                            let v = ph[b] * s.grad_b[c][k]
                                - dub_dl[c][k][0] * g[b][0]
                                - dub_dl[c][k][1] * g[b][1];
                            out[row + at.u[k] + b] += wa * theta * v;
                        }
                        if with_phi && relax_rate > 0.0 {
                            out[row + phi0 + b] +=
                                wa * theta * relax_rate * drw * b_minus_i[c] * ph[b];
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
    use crate::fem::cell_map::CellGeometry;
    use crate::fem::mesh::QuadMesh;
    use crate::fem::quadrature::QuadratureRule;
    use crate::flow::navier_stokes::ViscousForm;

    fn kernel(
        formulation: Formulation,
        stress_form: StressForm,
        b_stabilisation: Stabilisation,
    ) -> FluidSolid<'static> {
        let layout = formulation.fields().layout();
        FluidSolid {
            flow: NavierStokes {
                theta: 0.5,
                rho: 1.3,
                inv_dt: 10.0,
                layout,
                ..NavierStokes::steady(0.7, true, ViscousForm::Symmetric, None)
            },
            layout,
            shear_modulus: 4.0,
            formulation,
            stress_form,
            b_stabilisation,
            inv_dt: 10.0,
            transport: formulation.couples_phi().then(|| {
                TransportKernel::coupled(
                    &layout,
                    0.1,
                    0.5,
                    Stabilisation::Supg { delta: 1.0 },
                    Some(0.01),
                )
            }),
        }
    }

    /// Central differences of the cell residual (thesis eq. (2.8.4)) against the analytic
    /// Jacobian for both formulations, both stress forms and every B stabilisation, on a
    /// distorted cell with a non-trivial state: φ in the smoothing band (ε = 0.8, H′ ≠ 0)
    /// and, with ε = 0.12, in the ramp of the fluid relaxation (ε < φ < 4ε, r′ ≠ 0).
    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let mesh = QuadMesh::distorted_unit_square(2);
        let geo = CellGeometry::new(&mesh, QuadratureRule::gauss_square(3));
        let formulations = [
            Formulation::Thesis,
            Formulation::Blended {
                epsilon: 0.8,
                relax_time: Some(0.3),
            },
            Formulation::Blended {
                epsilon: 0.12,
                relax_time: Some(0.3),
            },
            Formulation::Blended {
                epsilon: 0.12,
                relax_time: None,
            },
        ];
        let stabilisations = [
            Stabilisation::Galerkin,
            Stabilisation::Supg { delta: 0.7 },
            Stabilisation::StreamlineDiffusion { delta: 0.7 },
        ];
        for formulation in formulations {
            for stress_form in [StressForm::Deviatoric, StressForm::Full] {
                for b_stab in stabilisations {
                    let kernel = kernel(formulation, stress_form, b_stab);
                    let n = kernel.local_len();
                    let phi0 = kernel.layout.get(Field::Phi).unwrap_or(n);
                    // φ in [0.12, 0.48] at the nodes: in the band of ε = 0.8 and in the
                    // relaxation ramp of ε = 0.12
                    let state = |s: usize| -> Vec<f64> {
                        (0..n)
                            .map(|i| {
                                let v = ((i * s % 13) as f64 - 6.0) * 0.07;
                                if i >= phi0 {
                                    0.3 + 0.4 * v
                                } else {
                                    v
                                }
                            })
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
                        terms: crate::fem::assembly::Terms::All,
                    };
                    let (mismatch, _) =
                        crate::fem::assembly::relative_fd_mismatch(&kernel, &ctx, &x, 1e-6);
                    assert!(
                        mismatch < 1e-8,
                        "{formulation:?} {stress_form:?} {b_stab:?}: relative FD mismatch {mismatch}"
                    );
                }
            }
        }
    }

    /// A body at rest with an isotropic B = c(x) I (c a non-constant Q2 field, e.g. the
    /// smoothed solid indicator) and p̃ = 0: with the deviatoric stress every residual row
    /// is exactly zero, so u = 0 is a discrete solution; with the thesis' full stress the
    /// momentum rows are not (G∫c ∇·v is not balanced by a P1disc pressure).
    #[test]
    fn isotropic_b_at_rest_is_an_exact_equilibrium_of_the_deviatoric_form() {
        let mesh = QuadMesh::distorted_unit_square(2);
        let geo = CellGeometry::new(&mesh, QuadratureRule::gauss_square(3));
        for formulation in [
            Formulation::Thesis,
            Formulation::Blended {
                epsilon: 0.8,
                relax_time: Some(0.3),
            },
        ] {
            for (stress_form, exact) in [(StressForm::Deviatoric, true), (StressForm::Full, false)]
            {
                let mut kernel =
                    kernel(formulation, stress_form, Stabilisation::Supg { delta: 1.0 });
                // the implicit reinitialisation drives |∇φ| to 1 and is not a rest state
                if let Some(t) = kernel.transport.as_mut() {
                    t.penalty = None;
                }
                let n = kernel.local_len();
                let layout = kernel.layout;
                let mut x = vec![0.0; n];
                for a in 0..9 {
                    let c = 0.3 + 0.1 * a as f64;
                    x[layout.of(Field::B11) + a] = c;
                    x[layout.of(Field::B22) + a] = c;
                    if let Some(phi) = layout.get(Field::Phi) {
                        x[phi + a] = -0.5 + 0.11 * a as f64;
                    }
                }
                let c = 6;
                let ctx = CellContext {
                    cell: c,
                    points: geo.cell(c),
                    q2_values: &geo.tables.values,
                    centre: geo.centres[c],
                    old: &x,
                    terms: crate::fem::assembly::Terms::All,
                };
                let mut r = vec![0.0; n];
                kernel.evaluate(&ctx, &x, &mut r, None);
                let momentum = r[..18].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let rest = r[18..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                assert_eq!(rest, 0.0, "{formulation:?} {stress_form:?}: {r:?}");
                if exact {
                    assert_eq!(momentum, 0.0, "{formulation:?}: momentum rows {r:?}");
                } else {
                    assert!(momentum > 1e-3, "{formulation:?} full stress: {momentum}");
                }
            }
        }
    }

    /// ρ multiplies the whole material derivative: dividing the momentum equation by ρ,
    /// (ρ, ν, G; p) and (1, ν/ρ, G/ρ; p/ρ) are the same problem, so the momentum rows of the
    /// first are ρ times those of the second and the other rows are equal. A kernel that
    /// scaled only ∂u/∂t (or only convection) by ρ fails this.
    #[test]
    fn density_scales_the_whole_material_derivative() {
        let mesh = QuadMesh::distorted_unit_square(2);
        let geo = CellGeometry::new(&mesh, QuadratureRule::gauss_square(3));
        let rho = 2.5;
        let make = |rho: f64, nu: f64, g: f64| {
            let mut k = kernel(
                Formulation::Thesis,
                StressForm::Deviatoric,
                Stabilisation::Galerkin,
            );
            k.flow.rho = rho;
            k.flow.nu = nu;
            k.shear_modulus = g;
            k
        };
        let dense = make(rho, 0.7 * rho, 4.0 * rho);
        let unit = make(1.0, 0.7, 4.0);
        let n = unit.local_len();
        let state =
            |s: usize| -> Vec<f64> { (0..n).map(|i| ((i * s % 13) as f64 - 6.0) * 0.07).collect() };
        let (old, x) = (state(5), state(7));
        let scale_p = |v: &[f64], f: f64| -> Vec<f64> {
            let mut w = v.to_vec();
            for p in &mut w[18..21] {
                *p *= f;
            }
            w
        };
        let c = 6;
        let (mut r_dense, mut r_unit) = (vec![0.0; n], vec![0.0; n]);
        let (x_dense, old_dense) = (scale_p(&x, rho), scale_p(&old, rho));
        for (kernel, x, old, r) in [
            (&dense, &x_dense, &old_dense, &mut r_dense),
            (&unit, &x, &old, &mut r_unit),
        ] {
            let ctx = CellContext {
                cell: c,
                points: geo.cell(c),
                q2_values: &geo.tables.values,
                centre: geo.centres[c],
                old,
                terms: crate::fem::assembly::Terms::All,
            };
            kernel.evaluate(&ctx, x, r, None);
        }
        for i in 0..n {
            let expect = if i < 18 { rho * r_unit[i] } else { r_unit[i] };
            assert!(
                (r_dense[i] - expect).abs() <= 1e-13 * (1.0 + expect.abs()),
                "row {i}: {} vs {expect}",
                r_dense[i]
            );
        }
    }

    #[test]
    fn fluid_relaxation_acts_only_outside_the_stress_band() {
        let eps = 0.1;
        for k in 0..=200 {
            let phi = -0.2 + 0.004 * k as f64;
            let (r, dr) = fluid_relaxation_weight(phi, eps);
            let (h, _) = solid_heaviside(phi, eps);
            // never both: the relaxation leaves every point with a stress weight alone
            assert!(r == 0.0 || h == 0.0, "φ = {phi}: r = {r}, H = {h}");
            assert!((0.0..=1.0).contains(&r) && dr >= 0.0);
            if phi <= eps {
                assert_eq!(r, 0.0);
            }
            if phi >= 4.0 * eps {
                assert_eq!(r, 1.0);
            }
        }
    }

    #[test]
    fn min_eigenvalue_of_a_symmetric_tensor() {
        assert!((min_eigenvalue([2.0, 0.0, 3.0]) - 2.0).abs() < 1e-15);
        // [[1, 2], [2, 1]] has eigenvalues −1 and 3
        assert!((min_eigenvalue([1.0, 2.0, 1.0]) + 1.0).abs() < 1e-15);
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
