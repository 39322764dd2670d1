//! The manufactured solution of the MMS suites (SPEC §5).
//!
//! u = curl ψ with a separable stream function ψ(x, y) = X(x) Y(y), so u is divergence-free
//! by construction and every derivative is a product of 1D derivatives:
//!
//! ```text
//!   X(s) = sin(a s + b) + c s³,  a = 1.3π, b = 0.2, c = 0.5
//!   Y(s) = cos(π s) + ½ s²
//!   u = (X Y′, −X′ Y),   p = sin(πx) cos(πy)   (zero mean on [0,1]²)
//!   f = −ν Δu + (u·∇)u + ∇p
//! ```
//!
//! Neither u nor ψ vanishes on the boundary, so the Dirichlet data are exercised too; the
//! polynomial parts keep X″ from being proportional to X, so (u·∇)u is not a pure gradient.

use std::f64::consts::PI;

const A: f64 = 1.3 * PI;
const B: f64 = 0.2;
const C: f64 = 0.5;

/// X and its first three derivatives.
fn x_fn(s: f64) -> [f64; 4] {
    let (sn, cs) = (A * s + B).sin_cos();
    [
        sn + C * s.powi(3),
        A * cs + 3.0 * C * s * s,
        -A * A * sn + 6.0 * C * s,
        -A * A * A * cs + 6.0 * C,
    ]
}

/// Y and its first three derivatives.
fn y_fn(s: f64) -> [f64; 4] {
    let (sn, cs) = (PI * s).sin_cos();
    [
        cs + 0.5 * s * s,
        -PI * sn + s,
        -PI * PI * cs + 1.0,
        PI * PI * PI * sn,
    ]
}

pub fn velocity(p: [f64; 2]) -> [f64; 2] {
    let (x, y) = (x_fn(p[0]), y_fn(p[1]));
    [x[0] * y[1], -x[1] * y[0]]
}

/// ∇u as [[∂₁u₁, ∂₂u₁], [∂₁u₂, ∂₂u₂]].
pub fn velocity_gradient(p: [f64; 2]) -> [[f64; 2]; 2] {
    let (x, y) = (x_fn(p[0]), y_fn(p[1]));
    [[x[1] * y[1], x[0] * y[2]], [-x[2] * y[0], -x[1] * y[1]]]
}

pub fn pressure(p: [f64; 2]) -> f64 {
    (PI * p[0]).sin() * (PI * p[1]).cos()
}

/// f = −ν Δu + [(u·∇)u] + ∇p, with the convective part only when `convection`.
pub fn forcing(nu: f64, convection: bool) -> impl Fn([f64; 2]) -> [f64; 2] + Sync {
    move |p: [f64; 2]| {
        let (x, y) = (x_fn(p[0]), y_fn(p[1]));
        let lap = [x[2] * y[1] + x[0] * y[3], -(x[3] * y[0] + x[1] * y[2])];
        let grad_p = [
            PI * (PI * p[0]).cos() * (PI * p[1]).cos(),
            -PI * (PI * p[0]).sin() * (PI * p[1]).sin(),
        ];
        let mut f = [-nu * lap[0] + grad_p[0], -nu * lap[1] + grad_p[1]];
        if convection {
            let u = velocity(p);
            let g = velocity_gradient(p);
            f[0] += u[0] * g[0][0] + u[1] * g[0][1];
            f[1] += u[0] * g[1][0] + u[1] * g[1][1];
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_is_divergence_free_and_derivatives_are_consistent() {
        let eps = 1e-6;
        for p in [[0.3, 0.7], [0.05, 0.95], [0.61, 0.18]] {
            let g = velocity_gradient(p);
            assert!((g[0][0] + g[1][1]).abs() < 1e-12);
            for j in 0..2 {
                let mut pp = p;
                let mut pm = p;
                pp[j] += eps;
                pm[j] -= eps;
                let (up, um) = (velocity(pp), velocity(pm));
                for i in 0..2 {
                    let fd = (up[i] - um[i]) / (2.0 * eps);
                    assert!((fd - g[i][j]).abs() < 1e-7, "∂{j}u{i}");
                }
            }
        }
    }

    #[test]
    fn laplacian_in_forcing_matches_finite_differences() {
        // With ν = 1, no convection: f − ∇p = −Δu; check Δu by a 5-point stencil.
        let f = forcing(1.0, false);
        let h = 1e-4;
        let p = [0.42, 0.33];
        let gp = [
            PI * (PI * p[0]).cos() * (PI * p[1]).cos(),
            -PI * (PI * p[0]).sin() * (PI * p[1]).sin(),
        ];
        let fv = f(p);
        for i in 0..2 {
            let lap = (velocity([p[0] + h, p[1]])[i]
                + velocity([p[0] - h, p[1]])[i]
                + velocity([p[0], p[1] + h])[i]
                + velocity([p[0], p[1] - h])[i]
                - 4.0 * velocity(p)[i])
                / (h * h);
            assert!((-(fv[i] - gp[i]) - lap).abs() < 1e-4);
        }
    }
}
