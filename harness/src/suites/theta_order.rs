//! Suite `theta-order` (SPEC §5, issue #3): the temporal order of the θ-schemes seen alone.
//!
//! The exact solution is quadratic in space for the velocity and linear for the pressure,
//!
//! ```text
//!   u = a(t) U₁ + b(t) U₂,  U₁ = (x² + y, x − 2xy),  U₂ = (y², x²),  p = c(t) (x − y),
//!   a = cos t,  b = sin 2t,  c = 1 + sin t,      f = ∂ₜu − νΔu + (u·∇)u + ∇p,
//! ```
//!
//! so u(t) ∈ Q2 and p(t) ∈ P1disc for every t, and on the uniform mesh with 3×3 Gauss points
//! every integral is exact: the semi-discrete solution is the exact one and the error at T is
//! the time error alone. Expected orders: backward Euler 1, Crank–Nicolson 2,
//! Fractional-Step-θ 2 (floors 0.9, 1.9, 1.9 between the two smallest steps).
//!
//! The pressure of a θ-scheme with implicit pressure is the multiplier of the step: for CN it
//! approximates p(tⁿ⁺½) to second order, so against p(T) it is first order (a known property,
//! e.g. Rang 2008, JCAM 213); it is reported, not floored.

use eulerfsi::geometry::CellGeometry;
use eulerfsi::linsolve::LinearSolver;
use eulerfsi::mesh::QuadMesh;
use eulerfsi::navier_stokes::ViscousForm;
use eulerfsi::newton::NewtonSettings;
use eulerfsi::norms::{field_error, ExactScalar};
use eulerfsi::quadrature::QuadratureRule;
use eulerfsi::time_scheme::TimeScheme;
use eulerfsi::unsteady::{UnsteadyBc, UnsteadyFlow};
use serde_json::json;

use super::{make_solver, HarnessError};
use crate::results::{Row, SuiteResult};

const NU: f64 = 0.1;

fn coeffs(t: f64) -> ([f64; 3], [f64; 3]) {
    // (a, b, c) and their time derivatives
    (
        [t.cos(), (2.0 * t).sin(), 1.0 + t.sin()],
        [-t.sin(), 2.0 * (2.0 * t).cos(), t.cos()],
    )
}

pub fn velocity(p: [f64; 2], t: f64) -> [f64; 2] {
    let ([a, b, _], _) = coeffs(t);
    let (x, y) = (p[0], p[1]);
    [
        a * (x * x + y) + b * y * y,
        a * (x - 2.0 * x * y) + b * x * x,
    ]
}

fn velocity_gradient(p: [f64; 2], t: f64) -> [[f64; 2]; 2] {
    let ([a, b, _], _) = coeffs(t);
    let (x, y) = (p[0], p[1]);
    [
        [2.0 * a * x, a + 2.0 * b * y],
        [a * (1.0 - 2.0 * y) + 2.0 * b * x, -2.0 * a * x],
    ]
}

pub fn pressure(p: [f64; 2], t: f64) -> f64 {
    coeffs(t).0[2] * (p[0] - p[1])
}

pub fn forcing(p: [f64; 2], t: f64) -> [f64; 2] {
    let ([a, b, c], [da, db, _]) = coeffs(t);
    let (x, y) = (p[0], p[1]);
    let ut = [
        da * (x * x + y) + db * y * y,
        da * (x - 2.0 * x * y) + db * x * x,
    ];
    // ΔU₁ = (2, 0), ΔU₂ = (2, 2)
    let lap = [2.0 * a + 2.0 * b, 2.0 * b];
    let (u, g) = (velocity(p, t), velocity_gradient(p, t));
    let conv = [
        u[0] * g[0][0] + u[1] * g[0][1],
        u[0] * g[1][0] + u[1] * g[1][1],
    ];
    [
        ut[0] - NU * lap[0] + conv[0] + c,
        ut[1] - NU * lap[1] + conv[1] - c,
    ]
}

#[derive(Debug, Clone)]
pub struct ThetaOrderConfig {
    pub level: usize,
    pub t_end: f64,
    pub steps: Vec<usize>,
    pub schemes: Vec<TimeScheme>,
    pub solver: String,
}

impl Default for ThetaOrderConfig {
    fn default() -> Self {
        Self {
            level: 2,
            t_end: 1.0,
            steps: vec![5, 10, 20, 40, 80],
            schemes: vec![
                TimeScheme::BackwardEuler,
                TimeScheme::CrankNicolson,
                TimeScheme::FractionalStep,
            ],
            solver: "faer".into(),
        }
    }
}

/// Errors of u and p at T after `n` steps of `scheme`.
pub fn errors_at_end(
    scheme: TimeScheme,
    mesh: &QuadMesh,
    t_end: f64,
    n: usize,
    solver: &str,
) -> Result<(f64, f64, usize), HarnessError> {
    let problem = UnsteadyFlow {
        rho: 1.0,
        nu: NU,
        convection: true,
        viscous: ViscousForm::Gradient,
        forcing: Some(&forcing),
        boundary: mesh
            .boundary_parts
            .iter()
            .map(|p| (p.name.as_str(), UnsteadyBc::Dirichlet(&velocity)))
            .collect(),
        scheme,
        quadrature: 3,
        newton: NewtonSettings {
            abs_tol: 1e-12,
            ..NewtonSettings::default()
        },
    };
    let mut state = problem.start(mesh, &|p| velocity(p, 0.0), 0.0)?;
    let mut lu: Box<dyn LinearSolver> = make_solver(solver, state.dofs())?;
    let k = t_end / n as f64;
    for _ in 0..n {
        problem.step(&mut state, k, lu.as_mut())?;
    }
    let t = state.t;
    let geo = CellGeometry::new(mesh, QuadratureRule::gauss_square(5));
    let mut eu = 0.0;
    for (i, name) in ["u1", "u2"].iter().enumerate() {
        let v = move |p: [f64; 2]| velocity(p, t)[i];
        let e = field_error(
            state.dofs(),
            &geo,
            &state.x,
            name,
            &ExactScalar {
                value: &v,
                gradient: None,
            },
        );
        eu += e.l2 * e.l2;
    }
    let pe = move |p: [f64; 2]| pressure(p, t);
    let ep = field_error(
        state.dofs(),
        &geo,
        &state.x,
        "p",
        &ExactScalar {
            value: &pe,
            gradient: None,
        },
    );
    Ok((eu.sqrt(), ep.l2, state.newton_iterations))
}

pub fn run(cfg: &ThetaOrderConfig) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new("theta-order");
    let mesh = QuadMesh::unit_square(cfg.level);
    let pb = super::progress(cfg.schemes.len() * cfg.steps.len(), "theta-order");
    for &scheme in &cfg.schemes {
        let mut last: Vec<(f64, f64, f64)> = Vec::new();
        for &n in &cfg.steps {
            pb.set_message(format!("{} with {n} steps", scheme.name()));
            let t = std::time::Instant::now();
            let (eu, ep, iters) = errors_at_end(scheme, &mesh, cfg.t_end, n, &cfg.solver)?;
            let dt = cfg.t_end / n as f64;
            let mut row = Row::new();
            row.insert("scheme".into(), json!(scheme.name()));
            row.insert("dt".into(), json!(dt));
            row.insert("steps".into(), json!(n));
            row.insert("err_u_l2".into(), json!(eu));
            row.insert("err_p_l2".into(), json!(ep));
            row.insert("newton_iters".into(), json!(iters));
            row.insert("wall_s".into(), json!(t.elapsed().as_secs_f64()));
            result.rows.push(row);
            last.push((dt, eu, ep));
            pb.inc(1);
        }
        if last.len() >= 2 {
            let (d1, u1, p1) = last[last.len() - 2];
            let (d2, u2, p2) = last[last.len() - 1];
            let order = (u1 / u2).ln() / (d1 / d2).ln();
            let order_p = (p1 / p2).ln() / (d1 / d2).ln();
            let key = format!("order_{}", scheme.name());
            result.summary.insert(key.clone(), json!(order));
            result
                .summary
                .insert(format!("{key}_floor"), json!(scheme.order() - 0.1));
            result
                .summary
                .insert(format!("order_p_{}", scheme.name()), json!(order_p));
        }
    }
    pb.finish_and_clear();
    let m = &mut result.meta;
    m.insert("key_columns".into(), json!(["scheme", "dt"]));
    m.insert("error_columns".into(), json!(["err_u_l2", "err_p_l2"]));
    m.insert("time_columns".into(), json!(["wall_s"]));
    m.insert("h_column".into(), json!("dt"));
    m.insert("group_column".into(), json!("scheme"));
    let mut slopes = serde_json::Map::new();
    for s in &cfg.schemes {
        slopes.insert(format!("err_u_l2_{}", s.name()), json!(s.order()));
    }
    m.insert("expected_slopes".into(), serde_json::Value::Object(slopes));
    m.insert("title".into(), json!("θ-schemes: temporal order"));
    m.insert(
        "description".into(),
        json!(format!(
            "Unsteady Navier–Stokes (ρ = 1, ν = {NU}) on the uniform unit square, level {}, \
             T = {}, with an exact solution whose velocity is quadratic and pressure linear in \
             space (u = cos t (x²+y, x−2xy) + sin 2t (y², x²), p = (1 + sin t)(x − y)), so the \
             spatial error vanishes and the error at T is the time error alone. Schemes: \
             backward Euler (be), Crank–Nicolson (cn), Fractional-Step-θ (fs, three sub-steps \
             per step). Expected velocity orders 1, 2, 2. The pressure is the multiplier of \
             the last sub-step and is first order against p(T) for CN (it approximates \
             p(tⁿ⁺½)); it is reported, not floored.",
            cfg.level, cfg.t_end
        )),
    );
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forcing_is_consistent_with_the_exact_solution() {
        // ∂ₜu by central differences against the forcing's pieces: f − (−νΔu + conv + ∇p)
        let (p, t, e) = ([0.3, 0.6], 0.7, 1e-6);
        let f = forcing(p, t);
        let ([a, b, c], _) = coeffs(t);
        let (u, g) = (velocity(p, t), velocity_gradient(p, t));
        let conv = [
            u[0] * g[0][0] + u[1] * g[0][1],
            u[0] * g[1][0] + u[1] * g[1][1],
        ];
        let lap = [2.0 * a + 2.0 * b, 2.0 * b];
        for i in 0..2 {
            let grad_p = if i == 0 { c } else { -c };
            let ut = f[i] + NU * lap[i] - conv[i] - grad_p;
            let fd = (velocity(p, t + e)[i] - velocity(p, t - e)[i]) / (2.0 * e);
            assert!((ut - fd).abs() < 1e-8);
        }
        let div = g[0][0] + g[1][1];
        assert!(div.abs() < 1e-14);
    }
}
