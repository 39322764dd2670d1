//! Restarted flexible GMRES, right-preconditioned, for Newton steps on a kept factorisation.
//!
//! GMRES (Saad & Schultz 1986, "GMRES: a generalized minimal residual algorithm for solving
//! nonsymmetric linear systems", SIAM J. Sci. Stat. Comput. 7) minimises ‖b − A x‖₂ over the
//! Krylov space; preconditioned from the right, A M⁻¹ y = b with x = M⁻¹ y, the residual it
//! minimises and tests is the true residual of A x = b, which is what an inexact Newton
//! method needs for its forcing term. The flexible variant (Saad 1993, "A flexible
//! inner-outer preconditioned GMRES algorithm", SIAM J. Sci. Comput. 14) stores the
//! preconditioned vectors zⱼ = M⁻¹ vⱼ, so the solution x = Z y costs no extra preconditioner
//! solve and the preconditioner may change from one iteration to the next (a multigrid
//! cycle, say); with a fixed M it is right-preconditioned GMRES. Arnoldi by modified
//! Gram–Schmidt, the least-squares problem by Givens rotations (Saad 2003, "Iterative
//! Methods for Sparse Linear Systems", §6.5.3, Algorithm 9.6 for FGMRES).
//!
//! Hand-written because faer 0.24's matrix-free solvers (`faer::operator`) have no GMRES:
//! conjugate gradients need a symmetric positive definite matrix (the Jacobians are
//! nonsymmetric and indefinite), LSMR works on the normal equations (squared condition), and
//! BiCGStab applies the preconditioner twice per iteration with a residual that does not
//! decrease monotonically, while here the preconditioner solve (two triangular solves with the
//! LU factors) is the whole cost of an iteration.

use super::LinearSolverError;

/// When FGMRES stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GmresSettings {
    /// Krylov vectors kept before a restart (the m of GMRES(m)).
    pub restart: usize,
    /// Preconditioner applications in total, over all restarts.
    pub max_iterations: usize,
    /// Converged when ‖b − A x‖₂ ≤ `tol` (absolute).
    pub tol: f64,
}

/// What FGMRES did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GmresOutcome {
    /// Iterations (each one preconditioner application and one product with A).
    pub iterations: usize,
    /// ‖b − A x‖₂ of the returned x as GMRES' recurrence gives it (|gₖ|, exact up to
    /// rounding; the true residual is recomputed only at restarts).
    pub residual: f64,
    pub converged: bool,
    /// Stopped before `max_iterations` because [`STALLED_CYCLES`] whole restart cycles in
    /// a row each kept more than [`STAGNATION_RATIO`] of their residual: the residuals
    /// before and after the last of them.
    pub stagnated: Option<(f64, f64)>,
}

/// A restart cycle whose m iterations keep more than this fraction of the residual it
/// started from has stalled; after [`STALLED_CYCLES`] such cycles in a row FGMRES stops.
/// Restarted GMRES can stagnate where the full method would not, and its progress varies
/// from cycle to cycle (Embree 2003, "The tortoise and the hare restart GMRES", SIAM Rev.
/// 45), so one poor cycle is not enough. After two, a solve that needs orders of magnitude
/// would need a turn of luck the remaining budget cannot wait for: at 1 % per cycle the
/// seven cycles of a 200-iteration budget gain 7 %. A heuristic, measured on the elastic
/// multigrid at level 8, whose cycles after the first gained 0.4 % and less each.
pub const STAGNATION_RATIO: f64 = 0.99;

/// Stalled restart cycles in a row after which FGMRES stops ([`STAGNATION_RATIO`]).
pub const STALLED_CYCLES: usize = 2;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Solves A x = b by restarted FGMRES from the initial guess in `x`: `apply(v, y)` sets
/// y = A v, `precondition(v)` overwrites v with M⁻¹ v.
pub fn fgmres(
    apply: &dyn Fn(&[f64], &mut [f64]),
    precondition: &mut dyn FnMut(&mut [f64]) -> Result<(), LinearSolverError>,
    b: &[f64],
    x: &mut [f64],
    settings: &GmresSettings,
) -> Result<GmresOutcome, LinearSolverError> {
    let n = b.len();
    let m = settings.restart.max(1);
    let mut r = vec![0.0; n];
    let residual = |x: &[f64], r: &mut [f64]| {
        apply(x, r);
        for (ri, bi) in r.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        norm(r)
    };
    // the initial residual: b itself when the guess is zero (the Newton step), which saves
    // a product with A
    let mut beta = if x.iter().all(|&v| v == 0.0) {
        r.copy_from_slice(b);
        norm(&r)
    } else {
        residual(x, &mut r)
    };
    let mut iterations = 0;
    // Krylov basis V (m + 1 vectors), preconditioned vectors Z (m), Hessenberg H (column j
    // holds h[0..=j+1][j]), Givens rotations (c, s), right-hand side g of the LS problem
    let mut v: Vec<Vec<f64>> = Vec::with_capacity(m + 1);
    let mut z: Vec<Vec<f64>> = Vec::with_capacity(m);
    let mut h = vec![vec![0.0; m + 1]; m];
    let mut rot = vec![(0.0, 0.0); m];
    let mut g = vec![0.0; m + 1];
    let mut stagnated = None;
    let mut stalled = 0;
    while beta.is_finite() && beta > settings.tol && iterations < settings.max_iterations {
        let cycle_start = beta;
        v.clear();
        z.clear();
        v.push(r.iter().map(|ri| ri / beta).collect());
        g.iter_mut().for_each(|gi| *gi = 0.0);
        g[0] = beta;
        let mut k = 0; // columns of H in this cycle
        while k < m && iterations < settings.max_iterations {
            let mut zk = v[k].clone();
            precondition(&mut zk)?;
            let mut w = vec![0.0; n];
            apply(&zk, &mut w);
            z.push(zk);
            iterations += 1;
            let col = &mut h[k];
            for (i, vi) in v.iter().enumerate() {
                col[i] = dot(&w, vi);
                for (wl, vl) in w.iter_mut().zip(vi) {
                    *wl -= col[i] * vl;
                }
            }
            let hn = norm(&w);
            col[k + 1] = hn;
            for i in 0..k {
                let (c, s) = rot[i];
                let (a, bb) = (col[i], col[i + 1]);
                col[i] = c * a + s * bb;
                col[i + 1] = -s * a + c * bb;
            }
            let (a, bb) = (col[k], col[k + 1]);
            let d = a.hypot(bb);
            let (c, s) = if d == 0.0 {
                (1.0, 0.0)
            } else {
                (a / d, bb / d)
            };
            rot[k] = (c, s);
            col[k] = d;
            col[k + 1] = 0.0;
            g[k + 1] = -s * g[k];
            g[k] *= c;
            k += 1;
            // breakdown (hn = 0): the solution lies in the space built so far
            if g[k].abs() <= settings.tol || hn == 0.0 || !hn.is_finite() {
                break;
            }
            v.push(w.iter().map(|wl| wl / hn).collect());
        }
        // y = H⁻¹ g (upper triangular k × k), x += Z y
        let mut y = vec![0.0; k];
        for i in (0..k).rev() {
            let mut s = g[i];
            for (j, yj) in y.iter().enumerate().skip(i + 1) {
                s -= h[j][i] * yj;
            }
            y[i] = if h[i][i] != 0.0 { s / h[i][i] } else { 0.0 };
        }
        for (zj, yj) in z.iter().zip(&y) {
            for (xl, zl) in x.iter_mut().zip(zj) {
                *xl += yj * zl;
            }
        }
        let estimate = g[k].abs();
        beta = if estimate <= settings.tol || iterations >= settings.max_iterations {
            estimate
        } else {
            // a restart: from the true residual
            residual(x, &mut r)
        };
        // a whole cycle, ended neither by convergence nor by the budget (then `beta` is the
        // true residual recomputed for the restart, like `cycle_start`)
        let restarted = k == m && beta > settings.tol && iterations < settings.max_iterations;
        if restarted && beta > STAGNATION_RATIO * cycle_start {
            stalled += 1;
            if stalled == STALLED_CYCLES {
                stagnated = Some((cycle_start, beta));
                break;
            }
        } else {
            stalled = 0;
        }
    }
    Ok(GmresOutcome {
        iterations,
        residual: beta,
        converged: beta.is_finite() && beta <= settings.tol,
        stagnated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linsolve::faer_lu::tests::{dense_solve, rel_diff, small_unsymmetric};
    use crate::linsolve::faer_lu::FaerLu;
    use crate::linsolve::LinearSolver;

    #[test]
    fn unpreconditioned_gmres_solves_in_at_most_n_iterations_with_or_without_restarts() {
        let a = small_unsymmetric();
        let n = a.n();
        let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let exact = dense_solve(&a, &b);
        let apply = |v: &[f64], y: &mut [f64]| a.mul_vec(v, y);
        let tol = 1e-12 * norm(&b);
        // full GMRES: exact in n steps in exact arithmetic
        let mut x = vec![0.0; n];
        let out = fgmres(
            &apply,
            &mut |_| Ok(()),
            &b,
            &mut x,
            &GmresSettings {
                restart: n,
                max_iterations: 2 * n,
                tol,
            },
        )
        .unwrap();
        assert!(out.converged && out.iterations <= n + 1, "{out:?}");
        assert!(rel_diff(&x, &exact) < 1e-10);
        // restarted every 3 iterations: still converges (slower), from a non-zero guess
        let mut x = vec![1.0; n];
        let out = fgmres(
            &apply,
            &mut |_| Ok(()),
            &b,
            &mut x,
            &GmresSettings {
                restart: 3,
                max_iterations: 500,
                tol,
            },
        )
        .unwrap();
        assert!(out.converged, "{out:?}");
        assert!(rel_diff(&x, &exact) < 1e-10);
        assert!((out.residual - a.residual_norm(&x, &b)).abs() <= 1e-13 * norm(&b));
        // too few iterations: not converged, and says so
        let mut x = vec![0.0; n];
        let out = fgmres(
            &apply,
            &mut |_| Ok(()),
            &b,
            &mut x,
            &GmresSettings {
                restart: n,
                max_iterations: 2,
                tol,
            },
        )
        .unwrap();
        assert!(!out.converged && out.iterations == 2 && out.residual > tol);
    }

    /// The cyclic shift S eᵢ = eᵢ₊₁ (mod n) with b = e₁: every Krylov space of dimension
    /// m < n is orthogonal to the solution's direction in the residual, so GMRES(m) makes no
    /// progress at all (the classic stagnating example), and FGMRES stops after two stalled
    /// cycles instead of running out its budget; full GMRES solves it in n iterations.
    #[test]
    fn a_restart_cycle_without_progress_stops_fgmres() {
        let n = 8;
        let shift = |v: &[f64], y: &mut [f64]| {
            for i in 0..n {
                y[(i + 1) % n] = v[i];
            }
        };
        let mut b = vec![0.0; n];
        b[0] = 1.0;
        let settings = |restart| GmresSettings {
            restart,
            max_iterations: 200,
            tol: 1e-12,
        };
        let mut x = vec![0.0; n];
        let out = fgmres(&shift, &mut |_| Ok(()), &b, &mut x, &settings(3)).unwrap();
        assert!(!out.converged, "{out:?}");
        assert_eq!(
            out.iterations, 6,
            "two cycles, not the budget of 200: {out:?}"
        );
        let (before, after) = out.stagnated.expect("stagnation is reported");
        assert!(
            (before - 1.0).abs() < 1e-15 && (after - 1.0).abs() < 1e-12,
            "{out:?}"
        );
        let mut x = vec![0.0; n];
        let out = fgmres(&shift, &mut |_| Ok(()), &b, &mut x, &settings(n)).unwrap();
        assert!(out.converged && out.stagnated.is_none(), "{out:?}");
        assert_eq!(out.iterations, n, "{out:?}");
    }

    #[test]
    fn the_exact_inverse_as_preconditioner_converges_in_one_iteration() {
        let a = small_unsymmetric();
        let b: Vec<f64> = (0..a.n()).map(|i| (i as f64).cos()).collect();
        let mut lu = FaerLu::new();
        lu.factor(&a).unwrap();
        let mut x = vec![0.0; a.n()];
        let out = fgmres(
            &|v, y| a.mul_vec(v, y),
            &mut |v| lu.solve_in_place(v),
            &b,
            &mut x,
            &GmresSettings {
                restart: 10,
                max_iterations: 10,
                tol: 1e-13 * norm(&b),
            },
        )
        .unwrap();
        assert_eq!(out.iterations, 1, "{out:?}");
        assert!(out.converged);
    }

    /// FGMRES on a Navier–Stokes Jacobian (level 2, ν = 0.01, condensed LU as the
    /// preconditioner) preconditioned by the factorisation of the Jacobian at another state
    /// and another mass weight (a different Newton iterate and time step): converges to the
    /// direct solution of the current system in a few iterations.
    #[test]
    fn fgmres_on_a_kept_factorisation_reaches_the_exact_solve_of_a_real_jacobian() {
        use crate::fem::mesh::QuadMesh;
        use crate::flow::boundary::dirichlet_everywhere;
        use crate::flow::navier_stokes::{NavierStokes, ViscousForm};
        use crate::flow::steady::SteadyFlow;
        use crate::newton::NewtonSettings;

        let mesh = QuadMesh::distorted_unit_square(2);
        let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]), 0.3 * p[0]];
        let problem = SteadyFlow {
            nu: 0.01,
            convection: true,
            viscous: ViscousForm::Gradient,
            forcing: None,
            boundary: dirichlet_everywhere(&mesh, &g),
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings::default(),
        };
        let (disc, x0) = problem.discretise(&mesh).unwrap();
        let asm = &disc.assembler;
        let n = asm.n_dofs();
        let state = |amp: f64| -> Vec<f64> {
            x0.iter()
                .enumerate()
                .map(|(i, v)| v + amp * ((i * 13 % 7) as f64 - 3.0))
                .collect()
        };
        let jacobian = |x: &[f64], mass: f64| {
            let kernel = NavierStokes {
                inv_dt: mass,
                ..problem.kernel()
            };
            let mut j = asm.new_matrix();
            let mut r = vec![0.0; n];
            asm.residual_and_jacobian_with_old(&kernel, x, x, &mut r, &mut j);
            (j, r)
        };
        let (j_now, r) = jacobian(&state(0.1), 10.0);
        let (j_old, _) = jacobian(&state(0.07), 12.0);
        let b: Vec<f64> = r.iter().map(|v| -v).collect();
        let mut exact_lu = crate::discretisation::linear_solver("faer+sc", &asm.dofs).unwrap();
        exact_lu.factor(&j_now).unwrap();
        let mut exact = b.clone();
        exact_lu.solve_in_place(&mut exact).unwrap();

        let mut kept = crate::discretisation::linear_solver("faer+sc", &asm.dofs).unwrap();
        kept.factor(&j_old).unwrap();
        let mut x = vec![0.0; n];
        let tol = 1e-12 * norm(&b);
        let out = fgmres(
            &|v, y| j_now.mul_vec(v, y),
            &mut |v| kept.solve_in_place(v),
            &b,
            &mut x,
            &GmresSettings {
                restart: 30,
                max_iterations: 30,
                tol,
            },
        )
        .unwrap();
        assert!(out.converged, "{out:?}");
        assert!(out.iterations > 1 && out.iterations <= 15, "{out:?}");
        let d = rel_diff(&x, &exact);
        assert!(d < 1e-9, "|x − x_direct|/|x_direct| = {d:e} after {out:?}");
    }
}
