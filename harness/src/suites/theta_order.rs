//! Suite `theta-order` (SPEC §5): the temporal order of the θ-schemes seen alone.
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
//!
//! The same solution settles the force rule of `eulerfsi::flow::forces`: the force on the
//! bottom wall after the last step, by the solver's rule (the step's own residual, at
//! tⁿ + θk; `force_err`) and by the alternative (a backward-Euler kernel over the step, at
//! tⁿ⁺¹; `force_err_new_time_kernel`), each against the exact force at its time. For CN the
//! first must be second order (floored) and the second is first order (reported).

use eulerfsi::fem::cell_map::CellGeometry;
use eulerfsi::fem::dofmap::Field;
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::fem::norms::{field_error, ExactScalar};
use eulerfsi::fem::quadrature::QuadratureRule;
use eulerfsi::flow::boundary::VelocityBc;
use eulerfsi::flow::forces::volume_force;
use eulerfsi::flow::navier_stokes::{NavierStokes, ViscousForm};
use eulerfsi::flow::unsteady::UnsteadyFlow;
use eulerfsi::linsolve::LinearSolver;
use eulerfsi::newton::NewtonSettings;
use eulerfsi::time::scheme::TimeScheme;
use eulerfsi::time::stepper::TimeState;
use serde::Serialize;
use serde_json::{json, Map};

use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{make_solver, HarnessError, Levels};
use crate::progress::Progress;
use crate::results::{Bound, Meta, SuiteResult};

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

/// The errors at the end of a run.
#[derive(Debug, Clone, Copy)]
pub struct EndErrors {
    pub u_l2: f64,
    pub p_l2: f64,
    /// |F_h − F(t)| / |F(t)| of the bottom wall's force by the solver's rule (t = tⁿ + θk).
    pub force: f64,
    /// The same for the force of a backward-Euler kernel over the last step (t = tⁿ⁺¹).
    pub force_new_time_kernel: f64,
    pub newton_iterations: usize,
}

/// The exact force on boundary part `part` at time `t`: the volume formulation
/// −R(u(t), p(t); v) of the steady residual plus ρ M ∂ₜu(t), which the interpolant of the
/// exact solution (in Q2/P1disc) evaluates exactly (a θ = 1 kernel with 1/k = 1 and the old
/// state u(t) − ∂ₜu(t)).
fn exact_force(flow: &UnsteadyFlow, state: &TimeState, t: f64, part: usize) -> [f64; 2] {
    let dofs = state.dofs();
    let (u1, u2, p) = (
        dofs.offset(Field::U1),
        dofs.offset(Field::U2),
        dofs.offset(Field::P),
    );
    let mut x = vec![0.0; dofs.n_dofs];
    let mut old = vec![0.0; dofs.n_dofs];
    let (_, [da, db, _]) = coeffs(t);
    for (node, q) in dofs.q2_coords.iter().enumerate() {
        let u = velocity(*q, t);
        let (qx, qy) = (q[0], q[1]);
        let ut = [
            da * (qx * qx + qy) + db * qy * qy,
            da * (qx - 2.0 * qx * qy) + db * qx * qx,
        ];
        x[u1 + node] = u[0];
        x[u2 + node] = u[1];
        old[u1 + node] = u[0] - ut[0];
        old[u2 + node] = u[1] - ut[1];
    }
    // p = c(t)(x − y) in the non-parametric basis (value at the centre, ∂x, ∂y)
    let c = coeffs(t).0[2];
    for cell in 0..dofs.n_cells {
        let centre = state.assembler().geometry.centres[cell];
        x[p + 3 * cell] = c * (centre[0] - centre[1]);
        x[p + 3 * cell + 1] = c;
        x[p + 3 * cell + 2] = -c;
    }
    let f = move |q: [f64; 2]| forcing(q, t);
    let kernel = NavierStokes {
        inv_dt: 1.0,
        ..NavierStokes::steady(flow.nu, flow.convection, flow.viscous, Some(&f))
    };
    volume_force(&state.disc.mesh, state.assembler(), &kernel, &x, &old, part)
}

/// Errors of u, p and the force at T after `n` steps of `scheme`.
pub fn errors_at_end(
    scheme: TimeScheme,
    mesh: &QuadMesh,
    t_end: f64,
    n: usize,
    solver: &str,
) -> Result<EndErrors, HarnessError> {
    let problem = UnsteadyFlow {
        rho: 1.0,
        nu: NU,
        convection: true,
        viscous: ViscousForm::Gradient,
        forcing: Some(&forcing),
        boundary: mesh
            .boundary_parts
            .iter()
            .map(|p| (p.name.as_str(), VelocityBc::Dirichlet(&velocity)))
            .collect(),
        scheme,
        quadrature: 3,
        newton: NewtonSettings {
            abs_tol: 1e-12,
            ..NewtonSettings::default()
        },
        discontinuities: Vec::new(),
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
    // the force on the bottom wall after the last step, by the two rules
    let part = 0;
    let rel = |f: [f64; 2], e: [f64; 2]| (f[0] - e[0]).hypot(f[1] - e[1]) / e[0].hypot(e[1]);
    let (t_rule, f_rule) = problem.force(&state, part).expect("a step was taken");
    let last = state.last_substep.as_ref().expect("a step was taken");
    let f_end = move |q: [f64; 2]| forcing(q, t);
    let new_time_kernel = NavierStokes {
        inv_dt: 1.0 / last.k,
        ..NavierStokes::steady(NU, true, ViscousForm::Gradient, Some(&f_end))
    };
    let f_new_time = volume_force(
        mesh,
        state.assembler(),
        &new_time_kernel,
        &state.x,
        &last.x_old,
        part,
    );
    Ok(EndErrors {
        u_l2: eu.sqrt(),
        p_l2: ep.l2,
        force: rel(f_rule, exact_force(&problem, &state, t_rule, part)),
        force_new_time_kernel: rel(f_new_time, exact_force(&problem, &state, t, part)),
        newton_iterations: state.stats.newton_iterations,
    })
}

/// One run: a scheme and a time step.
#[derive(Debug, Clone, Serialize)]
pub struct ThetaRow {
    pub scheme: String,
    pub dt: f64,
    pub steps: usize,
    pub err_u_l2: f64,
    pub err_p_l2: f64,
    pub force_err: f64,
    pub force_err_new_time_kernel: f64,
    pub newton_iters: usize,
    pub wall_s: f64,
}

/// The floor of the force's order for Crank–Nicolson by the solver's rule.
pub const CN_FORCE_ORDER_FLOOR: f64 = 1.9;

/// The schemes a run may have, by their names in the summary keys.
const SCHEMES: [TimeScheme; 3] = [
    TimeScheme::BackwardEuler,
    TimeScheme::CrankNicolson,
    TimeScheme::FractionalStep,
];

pub fn run(cfg: &ThetaOrderConfig) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new("theta-order");
    let mesh = QuadMesh::unit_square(cfg.level);
    // the cost of a run grows with its steps
    let units: u64 = cfg.steps.iter().map(|&n| n as u64).sum();
    let pb = Progress::new("theta-order", cfg.schemes.len() as u64 * units);
    for &scheme in &cfg.schemes {
        let mut last: Vec<(f64, EndErrors)> = Vec::new();
        for &n in &cfg.steps {
            pb.set_message(format!("{} with {n} steps", scheme.name()));
            let t = std::time::Instant::now();
            let e = errors_at_end(scheme, &mesh, cfg.t_end, n, &cfg.solver)?;
            let dt = cfg.t_end / n as f64;
            result.push_row(&ThetaRow {
                scheme: scheme.name(),
                dt,
                steps: n,
                err_u_l2: e.u_l2,
                err_p_l2: e.p_l2,
                force_err: e.force,
                force_err_new_time_kernel: e.force_new_time_kernel,
                newton_iters: e.newton_iterations,
                wall_s: t.elapsed().as_secs_f64(),
            });
            last.push((dt, e));
            pb.inc(n as u64);
        }
        if last.len() >= 2 {
            let (d1, e1) = last[last.len() - 2];
            let (d2, e2) = last[last.len() - 1];
            let order = |a: f64, b: f64| (a / b).ln() / (d1 / d2).ln();
            let name = scheme.name();
            let s = &mut result.summary;
            s.insert(format!("order_{name}"), json!(order(e1.u_l2, e2.u_l2)));
            s.insert(format!("order_p_{name}"), json!(order(e1.p_l2, e2.p_l2)));
            s.insert(
                format!("order_force_{name}"),
                json!(order(e1.force, e2.force)),
            );
            s.insert(
                format!("order_force_new_time_kernel_{name}"),
                json!(order(e1.force_new_time_kernel, e2.force_new_time_kernel)),
            );
        }
    }
    pb.finish_and_clear();
    let mut slopes = Map::new();
    for s in &cfg.schemes {
        slopes.insert(format!("err_u_l2_{}", s.name()), json!(s.order()));
    }
    result.set_meta(Meta {
        key_columns: vec!["scheme", "dt"],
        error_columns: vec!["err_u_l2".into(), "err_p_l2".into()],
        time_columns: vec!["wall_s"],
        h_column: Some("dt"),
        group_column: Some("scheme"),
        expected_slopes: Some(slopes),
        title: "θ-schemes: temporal order".into(),
        description: format!(
            "Unsteady Navier–Stokes (ρ = 1, ν = {NU}) on the uniform unit square, level {}, \
             T = {}, with an exact solution whose velocity is quadratic and pressure linear in \
             space (u = cos t (x²+y, x−2xy) + sin 2t (y², x²), p = (1 + sin t)(x − y)), so the \
             spatial error vanishes and the error at T is the time error alone. Schemes: \
             backward Euler (be), Crank–Nicolson (cn), Fractional-Step-θ (fs, three sub-steps \
             per step). Expected velocity orders 1, 2, 2. The pressure is the multiplier of \
             the last sub-step and is first order against p(T) for CN (it approximates \
             p(tⁿ⁺½)); it is reported, not floored. `force_err`: the relative error of the \
             bottom wall's force by the solver's rule (the last step's own residual, at \
             tⁿ + θk) against the exact force then, floored at order 1.9 for CN; \
             `force_err_new_time_kernel`: the same with a backward-Euler kernel over the step \
             at tⁿ⁺¹ (first order, the rule the scene runner once used).",
            cfg.level, cfg.t_end
        ),
        ..Meta::default()
    });
    result.set_bounds(bounds(&result));
    Ok(result)
}

/// The velocity order of every scheme run, floored 0.1 below its theoretical order, and
/// Crank–Nicolson's force order (floor [`CN_FORCE_ORDER_FLOOR`]).
pub fn bounds(result: &SuiteResult) -> Vec<Bound> {
    let mut out = Vec::new();
    for scheme in SCHEMES {
        let key = format!("order_{}", scheme.name());
        if result.summary.contains_key(&key) {
            out.push(Bound::floor(key, json!(scheme.order() - 0.1)));
        }
    }
    let cn = format!("order_force_{}", TimeScheme::CrankNicolson.name());
    if result.summary.contains_key(&cn) {
        out.push(Bound::floor(cn, json!(CN_FORCE_ORDER_FLOOR)));
    }
    out
}

/// Suite `theta-order`.
pub struct ThetaOrder;

impl Suite for ThetaOrder {
    fn name(&self) -> &'static str {
        "theta-order"
    }
    fn description(&self) -> &'static str {
        "temporal order of backward Euler, Crank–Nicolson and Fractional-Step-θ, and of the force rule"
    }
    /// Level 2 in every profile: the solution lies in the discrete space, so a finer mesh
    /// shows nothing more.
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        vec![SuiteOptions::on(Levels { first: 2, last: 2 }, plan)]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        let mut c = ThetaOrderConfig::default();
        if let Some(l) = o.levels {
            c.level = l.last;
        }
        c.solver = o.solver.clone();
        run(&c)
    }
    fn bounds(&self, r: &SuiteResult) -> Vec<Bound> {
        bounds(r)
    }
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
