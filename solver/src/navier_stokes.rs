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

use crate::assembly::{CellContext, CellKernel};
use crate::element::p1_disc;

/// Local layout of the flow unknowns in a cell: u₁ (9), u₂ (9), p (3).
pub const NS_LOCAL: usize = 21;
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
/// with F(u, f) = ν a(u, ·) + (u·∇)u − f. The pressure is fully implicit (a Lagrange
/// multiplier of the constraint), as in FEATFLOW. The steady problem is `mass = 0`,
/// `theta = 1`. The old state uⁿ comes in `CellContext::old`.
pub struct NavierStokes<'f> {
    pub nu: f64,
    /// false: Stokes (no convective term).
    pub convection: bool,
    pub viscous: ViscousForm,
    /// f at the new time (steady: the only one).
    pub forcing: Option<&'f Forcing<'f>>,
    /// Weight θ of the implicit part of F (1 for steady problems and backward Euler).
    pub theta: f64,
    /// ρ/k, the coefficient of the mass term (0 for steady problems).
    pub mass: f64,
    /// f at the old time, for the explicit part (1 − θ) F(uⁿ, fⁿ).
    pub forcing_old: Option<&'f Forcing<'f>>,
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
            mass: 0.0,
            forcing_old: None,
        }
    }

    fn is_unsteady(&self) -> bool {
        self.mass != 0.0 || self.theta != 1.0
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
    /// Viscous flux σ_ij (ν ∂_j u_i, or ν(∂_j u_i + ∂_i u_j)) and convective term (u·∇)u.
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
            [
                u[0] * gu[0][0] + u[1] * gu[0][1],
                u[0] * gu[1][0] + u[1] * gu[1][1],
            ]
        } else {
            [0.0; 2]
        };
        (flux, conv)
    }
}

impl CellKernel for NavierStokes<'_> {
    fn local_len(&self) -> usize {
        NS_LOCAL
    }

    fn evaluate(&self, ctx: &CellContext, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let want_jacobian = jac.is_some();
        let mut jm = SMatrix::<f64, NS_LOCAL, NS_LOCAL>::zeros();
        let nu = self.nu;
        let theta = self.theta;
        let unsteady = self.is_unsteady();
        debug_assert!(
            !unsteady || ctx.old.len() >= 18,
            "a θ-step needs the old state"
        );
        for (q, pg) in ctx.points.iter().enumerate() {
            let phi = &ctx.q2_values[q];
            let g = &pg.grad;
            let w = pg.jxw;
            let psi = p1_disc::values(pg.x, ctx.centre);
            let (u, gu) = velocity_at(x, phi, g);
            let p = psi[0] * x[P0] + psi[1] * x[P0 + 1] + psi[2] * x[P0 + 2];
            let div = gu[0][0] + gu[1][1];
            let f = self.forcing.map(|f| f(pg.x)).unwrap_or([0.0; 2]);
            let (flux, conv) = self.flux_and_convection(u, gu);
            // momentum "source" per component multiplying φ_a, and flux multiplying ∇φ_a
            let mut src = [theta * (conv[0] - f[0]), theta * (conv[1] - f[1])];
            let mut flx = [
                [theta * flux[0][0], theta * flux[0][1]],
                [theta * flux[1][0], theta * flux[1][1]],
            ];
            if unsteady {
                let (u_old, gu_old) = velocity_at(ctx.old, phi, g);
                let (flux_old, conv_old) = self.flux_and_convection(u_old, gu_old);
                let f_old = self.forcing_old.map(|f| f(pg.x)).unwrap_or([0.0; 2]);
                let eta = 1.0 - theta;
                for i in 0..2 {
                    src[i] += self.mass * (u[i] - u_old[i]) + eta * (conv_old[i] - f_old[i]);
                    flx[i][0] += eta * flux_old[i][0];
                    flx[i][1] += eta * flux_old[i][1];
                }
            }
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
                // u·∇φ_b, the advective derivative of each trial function
                let mut adv = [0.0; 9];
                if self.convection {
                    for b in 0..9 {
                        adv[b] = u[0] * g[b][0] + u[1] * g[b][1];
                    }
                }
                let wt = w * theta;
                for a in 0..9 {
                    let wa = wt * phi[a];
                    for b in 0..9 {
                        // θ[ν ∇φ_a·∇φ_b + φ_a (u·∇φ_b)] + ρ/k φ_a φ_b on the blocks i = k
                        let diag = wt * nu * (g[a][0] * g[b][0] + g[a][1] * g[b][1])
                            + wa * adv[b]
                            + w * self.mass * phi[a] * phi[b];
                        // (δu·∇)u part: θ φ_b ∂_k u_i φ_a
                        let pb = wa * phi[b];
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
        if let Some(out) = jac {
            // row-major copy: out[i·n + j] = ∂R_i/∂x_j
            for i in 0..NS_LOCAL {
                for j in 0..NS_LOCAL {
                    out[i * NS_LOCAL + j] += jm[(i, j)];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::CellGeometry;
    use crate::mesh::QuadMesh;
    use crate::quadrature::QuadratureRule;

    /// Central finite differences of the cell residual (thesis eq. (2.8.4)) against the
    /// analytic Jacobian, on a distorted cell with a non-trivial state.
    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let mesh = QuadMesh::distorted_unit_square(2);
        let geo = CellGeometry::new(&mesh, QuadratureRule::gauss_square(3));
        let f = |p: [f64; 2]| [p[0].sin(), p[1] * p[0]];
        for viscous in [ViscousForm::Gradient, ViscousForm::Symmetric] {
            let old: Vec<f64> = (0..NS_LOCAL)
                .map(|i| ((i * 5 % 7) as f64 - 3.0) * 0.11)
                .collect();
            for (theta, mass) in [(1.0, 0.0), (0.5, 7.0)] {
                let k = NavierStokes {
                    theta,
                    mass,
                    forcing_old: Some(&f),
                    ..NavierStokes::steady(0.3, true, viscous, Some(&f))
                };
                let c = 5;
                let ctx = CellContext {
                    cell: c,
                    points: geo.cell(c),
                    q2_values: &geo.tables.values,
                    centre: geo.centres[c],
                    old: &old,
                };
                let x: Vec<f64> = (0..NS_LOCAL)
                    .map(|i| ((i * 7 % 11) as f64 - 5.0) * 0.13)
                    .collect();
                let (mismatch, _) = crate::assembly::relative_fd_mismatch(&k, &ctx, &x, 1e-6);
                assert!(
                    mismatch < 1e-8,
                    "{viscous:?} θ={theta}: relative FD mismatch {mismatch}"
                );
            }
        }
    }
}
