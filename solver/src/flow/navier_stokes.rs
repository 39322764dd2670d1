//! The incompressible (Navier–)Stokes terms on Q2/P1disc (thesis eqs. (2.1.1)–(2.1.2),
//! §2.5–2.6), as a cell kernel with its analytic Jacobian.
//!
//! Weak form, steady, for test functions (v, q):
//!
//! ```text
//!   R_v = ∫ ν a(u, v) + (u·∇u)·v − p ∇·v − f·v          (momentum)
//!   R_q = −∫ q ∇·u                                       (continuity)
//! ```
//!
//! with a(u, v) = ∇u : ∇v (gradient form; its natural condition ν ∂ₙu − p n = 0 is the
//! "do-nothing" outflow of the DFG benchmark) or 2 D(u) : D(v) (symmetric form of SPEC §1,
//! natural condition σ n = 0). For divergence-free solutions with Dirichlet data both give
//! the same continuous problem.
//!
//! Newton's Jacobian of the convective term (thesis §2.8, here analytic rather than by
//! finite differences): δ[(u·∇)u] = (δu·∇)u + (u·∇)δu.

use nalgebra::SMatrix;

use crate::fem::assembly::{CellContext, CellKernel, Terms};
use crate::fem::dofmap::{Field, FieldSet, LocalLayout};
use crate::fem::element::PressureBasis;

/// Gauss points per direction of the rule the flow kernel is assembled with (the MMS and
/// DFG suites' default). 3 × 3 integrate the Q2 mass and stiffness matrices and the
/// velocity–pressure coupling exactly on affine cells (integrands of degree ≤ 4 per
/// direction, thesis §2.5); the convective terms (degree 6) and every term on a non-affine
/// cell (rational integrands, through J⁻¹) only approximately, with an error that the unit
/// test `default_rule_matches_a_6x6_rule_on_a_non_affine_cell` bounds.
pub const GAUSS_POINTS: usize = 3;

/// The kernel's own numbering of the flow unknowns of a cell: u₁ (9), u₂ (9), p (3);
/// [`NavierStokes::layout`] maps it to the model's local vector.
const NS_LOCAL: usize = 21;
const P0: usize = 18;

/// Which bilinear form the viscous term uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ViscousForm {
    /// ν ∇u : ∇v
    #[default]
    Gradient,
    /// 2ν D(u) : D(v)
    Symmetric,
}

/// A body force f(x).
pub type Forcing<'f> = dyn Fn([f64; 2]) -> [f64; 2] + Sync + 'f;

/// Incompressible flow on one cell: the steady operator, or one θ-step of the unsteady one.
///
/// One-step θ-scheme (thesis §2.7, SPEC §2) for a step of size k from (uⁿ, tⁿ) to tⁿ⁺¹:
///
/// ```text
///   ρ/k M(uⁿ⁺¹ − uⁿ) + θ F(uⁿ⁺¹, fⁿ⁺¹) + (1 − θ) F(uⁿ, fⁿ) − Bᵀ pⁿ⁺¹ = 0,   B uⁿ⁺¹ = 0,
/// ```
///
/// with F(u, f) = ν a(u, ·) + ρ(u·∇)u − f: the momentum balance of SPEC §1,
/// ρ(∂u/∂t + u·∇u) = −∇p + 2ν∇·D(u) + f, so ν is the dynamic viscosity and ρ multiplies the
/// whole material derivative (with ρ = 1, the default, ν is also the kinematic one). The
/// pressure is fully implicit (a Lagrange multiplier of the constraint), as in FEATFLOW.
/// The steady problem is `inv_dt = 0`, `theta = 1`. The old state uⁿ comes in
/// `CellContext::old`.
pub struct NavierStokes<'f> {
    pub nu: f64,
    /// false: Stokes (no convective term).
    pub convection: bool,
    pub viscous: ViscousForm,
    /// f at the new time (steady: the only one).
    pub forcing: Option<&'f Forcing<'f>>,
    /// Weight θ of the implicit part of F (1 for steady problems and backward Euler).
    pub theta: f64,
    /// The density ρ of ρ(∂u/∂t + u·∇u).
    pub rho: f64,
    /// 1/k, the inverse step size of the time difference (0 for steady problems).
    pub inv_dt: f64,
    /// f at the old time, for the explicit part (1 − θ) F(uⁿ, fⁿ).
    pub forcing_old: Option<&'f Forcing<'f>>,
    /// The P1disc basis of the pressure: non-parametric (SPEC §2, the default); the mapped
    /// one only to show its loss of order on non-affine cells.
    pub pressure_basis: PressureBasis,
    /// Where u₁, u₂ and p sit in the cell's local vector: the flow fields alone by default,
    /// the model's layout when the kernel is a part of a larger one (the fluid–elastic
    /// model), so that the two read the same unknowns.
    pub layout: LocalLayout,
}

impl<'f> NavierStokes<'f> {
    /// The steady operator.
    pub fn steady(
        nu: f64,
        convection: bool,
        viscous: ViscousForm,
        forcing: Option<&'f Forcing<'f>>,
    ) -> Self {
        Self {
            nu,
            convection,
            viscous,
            forcing,
            theta: 1.0,
            rho: 1.0,
            inv_dt: 0.0,
            forcing_old: None,
            pressure_basis: PressureBasis::NonParametric,
            layout: FieldSet::flow().layout(),
        }
    }

    /// The local indices of the 21 flow unknowns (u₁ 0..9, u₂ 9..18, p 18..21 in the kernel's
    /// own numbering) in the cell's local vector.
    fn local_indices(&self) -> [usize; NS_LOCAL] {
        let (u1, u2, p) = (
            self.layout.of(Field::U1),
            self.layout.of(Field::U2),
            self.layout.of(Field::P),
        );
        let mut map = [0; NS_LOCAL];
        for a in 0..9 {
            map[a] = u1 + a;
            map[9 + a] = u2 + a;
        }
        for k in 0..3 {
            map[P0 + k] = p + k;
        }
        map
    }

    fn is_unsteady(&self) -> bool {
        self.inv_dt != 0.0 || self.theta != 1.0
    }
}

/// u, ∇u (gu[i][j] = ∂u_i/∂x_j) at a point from the local velocity dofs.
#[inline]
fn velocity_at(x: &[f64], phi: &[f64; 9], g: &[[f64; 2]; 9]) -> ([f64; 2], [[f64; 2]; 2]) {
    let mut u = [0.0; 2];
    let mut gu = [[0.0; 2]; 2];
    for a in 0..9 {
        for i in 0..2 {
            let ua = x[9 * i + a];
            u[i] += ua * phi[a];
            gu[i][0] += ua * g[a][0];
            gu[i][1] += ua * g[a][1];
        }
    }
    (u, gu)
}

impl NavierStokes<'_> {
    /// Viscous flux σ_ij (ν ∂_j u_i, or ν(∂_j u_i + ∂_i u_j)) and convective term ρ(u·∇)u.
    #[inline]
    fn flux_and_convection(&self, u: [f64; 2], gu: [[f64; 2]; 2]) -> ([[f64; 2]; 2], [f64; 2]) {
        let nu = self.nu;
        let flux = match self.viscous {
            ViscousForm::Gradient => [
                [nu * gu[0][0], nu * gu[0][1]],
                [nu * gu[1][0], nu * gu[1][1]],
            ],
            ViscousForm::Symmetric => [
                [2.0 * nu * gu[0][0], nu * (gu[0][1] + gu[1][0])],
                [nu * (gu[1][0] + gu[0][1]), 2.0 * nu * gu[1][1]],
            ],
        };
        let conv = if self.convection {
            let rho = self.rho;
            [
                rho * (u[0] * gu[0][0] + u[1] * gu[0][1]),
                rho * (u[0] * gu[1][0] + u[1] * gu[1][1]),
            ]
        } else {
            [0.0; 2]
        };
        (flux, conv)
    }
}

impl CellKernel for NavierStokes<'_> {
    fn local_len(&self) -> usize {
        self.layout.len()
    }

    fn splits_explicit_terms(&self) -> bool {
        true
    }

    /// Adds the flow terms to `r` (and `jac`, row-major `local_len()²`) at the layout's
    /// indices; computed in the kernel's own 21-unknown numbering and scattered at the end.
    fn evaluate(
        &self,
        ctx: &CellContext,
        x_cell: &[f64],
        r_cell: &mut [f64],
        jac: Option<&mut [f64]>,
    ) {
        let map = self.local_indices();
        let gather = |v: &[f64]| -> [f64; NS_LOCAL] {
            let mut out = [0.0; NS_LOCAL];
            if !v.is_empty() {
                for i in 0..NS_LOCAL {
                    out[i] = v[map[i]];
                }
            }
            out
        };
        let (xl, old) = (gather(x_cell), gather(ctx.old));
        let mut rl = [0.0; NS_LOCAL];
        let (x, r) = (&xl[..], &mut rl[..]);
        let want_jacobian = jac.is_some();
        let mut jm = SMatrix::<f64, NS_LOCAL, NS_LOCAL>::zeros();
        let nu = self.nu;
        let theta = self.theta;
        let mass = self.rho * self.inv_dt;
        let unsteady = self.is_unsteady();
        // the terms in x (implicit) and those of the old state and the data (explicit)
        let implicit = ctx.terms != Terms::Explicit;
        let explicit = ctx.terms != Terms::Implicit;
        debug_assert!(
            !(unsteady && explicit) || ctx.old.len() >= self.layout.len(),
            "a θ-step needs the old state"
        );
        debug_assert!(
            implicit || !want_jacobian,
            "the explicit terms have no Jacobian"
        );
        for (q, pg) in ctx.points.iter().enumerate() {
            let phi = &ctx.q2_values[q];
            let g = &pg.grad;
            let w = pg.jxw;
            let psi = pg.pressure_values(self.pressure_basis, ctx.centre);
            // momentum "source" per component multiplying φ_a, and flux multiplying ∇φ_a
            let mut src = [0.0; 2];
            let mut flx = [[0.0; 2]; 2];
            let (mut u, mut gu, mut p) = ([0.0; 2], [[0.0; 2]; 2], 0.0);
            if implicit {
                (u, gu) = velocity_at(x, phi, g);
                p = psi[0] * x[P0] + psi[1] * x[P0 + 1] + psi[2] * x[P0 + 2];
                let (flux, conv) = self.flux_and_convection(u, gu);
                for i in 0..2 {
                    src[i] = theta * conv[i] + mass * u[i];
                    flx[i] = [theta * flux[i][0], theta * flux[i][1]];
                }
            }
            if explicit {
                let f = self.forcing.map(|f| f(pg.x)).unwrap_or([0.0; 2]);
                for i in 0..2 {
                    src[i] -= theta * f[i];
                }
                if unsteady {
                    let (u_old, gu_old) = velocity_at(&old, phi, g);
                    let (flux_old, conv_old) = self.flux_and_convection(u_old, gu_old);
                    let f_old = self.forcing_old.map(|f| f(pg.x)).unwrap_or([0.0; 2]);
                    let eta = 1.0 - theta;
                    for i in 0..2 {
                        src[i] += eta * (conv_old[i] - f_old[i]) - mass * u_old[i];
                        flx[i][0] += eta * flux_old[i][0];
                        flx[i][1] += eta * flux_old[i][1];
                    }
                }
            }
            let div = gu[0][0] + gu[1][1];
            for a in 0..9 {
                for i in 0..2 {
                    r[9 * i + a] += w
                        * (flx[i][0] * g[a][0] + flx[i][1] * g[a][1] + src[i] * phi[a]
                            - p * g[a][i]);
                }
            }
            for k in 0..3 {
                r[P0 + k] -= w * psi[k] * div;
            }

            if want_jacobian {
                // ρ u·∇φ_b, the advective derivative of each trial function
                let mut adv = [0.0; 9];
                if self.convection {
                    for b in 0..9 {
                        adv[b] = self.rho * (u[0] * g[b][0] + u[1] * g[b][1]);
                    }
                }
                let wt = w * theta;
                for a in 0..9 {
                    let wa = wt * phi[a];
                    for b in 0..9 {
                        // θ[ν ∇φ_a·∇φ_b + ρ φ_a (u·∇φ_b)] + ρ/k φ_a φ_b on the blocks i = k
                        let diag = wt * nu * (g[a][0] * g[b][0] + g[a][1] * g[b][1])
                            + wa * adv[b]
                            + w * mass * phi[a] * phi[b];
                        // (δu·∇)u part: θ ρ φ_b ∂_k u_i φ_a
                        let pb = wa * self.rho * phi[b];
                        for i in 0..2 {
                            for k in 0..2 {
                                let mut v = if i == k { diag } else { 0.0 };
                                if self.viscous == ViscousForm::Symmetric {
                                    // θ ν ∂_i φ_b ∂_k φ_a
                                    v += wt * nu * g[b][i] * g[a][k];
                                }
                                if self.convection {
                                    v += pb * gu[i][k];
                                }
                                jm[(9 * i + a, 9 * k + b)] += v;
                            }
                        }
                    }
                    for k in 0..3 {
                        let wp = w * psi[k];
                        for i in 0..2 {
                            jm[(9 * i + a, P0 + k)] -= wp * g[a][i];
                            jm[(P0 + k, 9 * i + a)] -= wp * g[a][i];
                        }
                    }
                }
            }
        }
        for i in 0..NS_LOCAL {
            r_cell[map[i]] += rl[i];
        }
        if let Some(out) = jac {
            // row-major: out[i·n + j] = ∂R_i/∂x_j
            let n = self.layout.len();
            for i in 0..NS_LOCAL {
                for j in 0..NS_LOCAL {
                    out[map[i] * n + map[j]] += jm[(i, j)];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::cell_map::CellGeometry;
    use crate::fem::mesh::QuadMesh;
    use crate::fem::quadrature::QuadratureRule;

    /// Central finite differences of the cell residual (thesis eq. (2.8.4)) against the
    /// analytic Jacobian, on a distorted cell with a non-trivial state.
    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let mesh = QuadMesh::distorted_unit_square(2);
        let geo = CellGeometry::new(&mesh, QuadratureRule::gauss_square(3));
        let f = |p: [f64; 2]| [p[0].sin(), p[1] * p[0]];
        for (viscous, pressure_basis) in [
            (ViscousForm::Gradient, PressureBasis::NonParametric),
            (ViscousForm::Symmetric, PressureBasis::NonParametric),
            (ViscousForm::Gradient, PressureBasis::Mapped),
        ] {
            let old: Vec<f64> = (0..NS_LOCAL)
                .map(|i| ((i * 5 % 7) as f64 - 3.0) * 0.11)
                .collect();
            for (theta, rho, inv_dt) in [(1.0, 1.0, 0.0), (0.5, 1.7, 7.0)] {
                let k = NavierStokes {
                    theta,
                    rho,
                    inv_dt,
                    forcing_old: Some(&f),
                    pressure_basis,
                    ..NavierStokes::steady(0.3, true, viscous, Some(&f))
                };
                let c = 5;
                let ctx = CellContext {
                    cell: c,
                    points: geo.cell(c),
                    q2_values: &geo.tables.values,
                    centre: geo.centres[c],
                    old: &old,
                    terms: Terms::All,
                };
                let x: Vec<f64> = (0..NS_LOCAL)
                    .map(|i| ((i * 7 % 11) as f64 - 5.0) * 0.13)
                    .collect();
                let (mismatch, _) = crate::fem::assembly::relative_fd_mismatch(&k, &ctx, &x, 1e-6);
                assert!(
                    mismatch < 1e-8,
                    "{viscous:?} {pressure_basis:?} θ={theta}: relative FD mismatch {mismatch}"
                );
            }
        }
    }

    /// Local residual and Jacobian of one cell with the rule of `n` Gauss points per
    /// direction.
    fn cell_operator(
        mesh: &QuadMesh,
        c: usize,
        n: usize,
        kernel: &NavierStokes,
        x: &[f64],
        old: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let geo = CellGeometry::new(mesh, QuadratureRule::gauss_square(n));
        let ctx = CellContext {
            cell: c,
            points: geo.cell(c),
            q2_values: &geo.tables.values,
            centre: geo.centres[c],
            old,
            terms: Terms::All,
        };
        let mut r = vec![0.0; NS_LOCAL];
        let mut jac = vec![0.0; NS_LOCAL * NS_LOCAL];
        kernel.evaluate(&ctx, x, &mut r, Some(&mut jac));
        (r, jac)
    }

    fn max_abs(v: &[f64]) -> f64 {
        v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
    }

    /// The flow kernel with the default rule ([`GAUSS_POINTS`]) against a 6 × 6 Gauss rule,
    /// local Jacobian and residual of one θ-step (mass, viscous and pressure terms; then
    /// with convection) at a non-trivial state, relative to the largest entry.
    ///
    /// * On a parallelogram the Stokes terms are polynomials of degree ≤ 4 per direction,
    ///   integrated exactly by 3 × 3 points: agreement to round-off.
    /// * On a cell of the distorted MMS mesh the integrands are rational (J⁻¹); measured
    ///   difference 3.7e-5 / 4.3e-5 (Jacobian, gradient / symmetric form) and 5.4e-5
    ///   (residual), bound 1e-4; with convection (degree 6 per direction, not exact even on
    ///   affine cells) 1.9e-3 / 4.2e-3, bound 1e-2.
    ///
    /// Under-integrating by one point per direction (2 × 2) gives 0.17 … 0.28 in every case.
    #[test]
    fn default_rule_matches_a_6x6_rule_on_a_non_affine_cell() {
        let old: Vec<f64> = (0..NS_LOCAL)
            .map(|i| ((i * 5 % 7) as f64 - 3.0) * 0.11)
            .collect();
        let x: Vec<f64> = (0..NS_LOCAL)
            .map(|i| ((i * 7 % 11) as f64 - 5.0) * 0.13)
            .collect();
        let mut parallelograms = QuadMesh::unit_square(2);
        for p in &mut parallelograms.vertices {
            *p = [1.5 * p[0] + 0.4 * p[1], 0.2 * p[0] + 0.8 * p[1]];
        }
        let distorted = QuadMesh::distorted_unit_square(3);
        let c = 20;
        let p = distorted.cells[c].map(|v| distorted.vertices[v]);
        let defect =
            (p[0][0] + p[2][0] - p[1][0] - p[3][0]).hypot(p[0][1] + p[2][1] - p[1][1] - p[3][1]);
        assert!(
            defect > 1e-3,
            "cell {c} is nearly a parallelogram ({defect:e})"
        );
        for (mesh, name, convection, tol) in [
            (&parallelograms, "parallelogram", false, 1e-13),
            (&distorted, "distorted", false, 1e-4),
            (&distorted, "distorted", true, 1e-2),
        ] {
            for viscous in [ViscousForm::Gradient, ViscousForm::Symmetric] {
                let k = NavierStokes {
                    theta: 0.5,
                    inv_dt: 7.0,
                    ..NavierStokes::steady(0.3, convection, viscous, None)
                };
                let (r6, j6) = cell_operator(mesh, c % mesh.n_cells(), 6, &k, &x, &old);
                let (r, j) = cell_operator(mesh, c % mesh.n_cells(), GAUSS_POINTS, &k, &x, &old);
                let (dj, dr) = (
                    max_diff(&j, &j6) / max_abs(&j6),
                    max_diff(&r, &r6) / max_abs(&r6),
                );
                assert!(
                    dj < tol && dr < tol,
                    "{name} cell, {viscous:?}, convection {convection}: {GAUSS_POINTS}×{GAUSS_POINTS} \
                     against 6×6 differs by {dj:.3e} (Jacobian), {dr:.3e} (residual); bound {tol:e}"
                );
            }
        }
    }
}
