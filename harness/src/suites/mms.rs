//! Suites `mms-stokes` and `mms-ns`: convergence of Q2/P1disc on a manufactured solution
//! (SPEC §5, issue #2), on the uniform and on the smoothly distorted unit square.
//!
//! Expected rates: ‖u − u_h‖_L2 ~ h³, |u − u_h|_H1 ~ h², ‖p − p_h‖_L2 ~ h² (floors 2.85, 1.9,
//! 1.9 between the two finest levels). Errors use 6×6 Gauss points per cell, twice the
//! assembly's 3×3, so quadrature error does not pollute the rates.

use std::time::Instant;

use eulerfsi::flow::{dirichlet_everywhere, FlowSolution, SteadyFlow, VelocityData};
use eulerfsi::geometry::CellGeometry;
use eulerfsi::mesh::QuadMesh;
use eulerfsi::navier_stokes::{Forcing, ViscousForm};
use eulerfsi::newton::NewtonSettings;
use eulerfsi::norms::{field_error, ExactScalar};
use eulerfsi::quadrature::QuadratureRule;
use serde_json::{json, Value};

use super::manufactured as exact;
use super::{make_solver, median, HarnessError, Levels};
use crate::results::{Row, SuiteResult};

/// Stokes or steady Navier–Stokes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlowKind {
    Stokes,
    NavierStokes,
}

/// Viscosity of the MMS: 1 for Stokes; 0.01 for Navier–Stokes so that convection matters
/// (issue #2: "Navier–Stokes at ν = 0.01 or smaller").
pub fn viscosity(kind: FlowKind) -> f64 {
    match kind {
        FlowKind::Stokes => 1.0,
        FlowKind::NavierStokes => 0.01,
    }
}

/// The uniform or the distorted unit square.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshKind {
    Uniform,
    Distorted,
}

impl MeshKind {
    pub fn name(self) -> &'static str {
        match self {
            MeshKind::Uniform => "uniform",
            MeshKind::Distorted => "distorted",
        }
    }
    pub fn mesh(self, level: usize) -> QuadMesh {
        match self {
            MeshKind::Uniform => QuadMesh::unit_square(level),
            MeshKind::Distorted => QuadMesh::distorted_unit_square(level),
        }
    }
}

#[derive(Debug, Clone)]
pub struct MmsConfig {
    pub kind: FlowKind,
    pub levels: Levels,
    pub meshes: Vec<MeshKind>,
    /// Timing repeats per level (median reported, samples kept).
    pub repeats: usize,
    pub solver: String,
    /// Gauss points per direction in assembly (3 by default; lower degrades accuracy, which
    /// `eulerfsi compare` must flag).
    pub quadrature: usize,
    pub verbose: bool,
}

impl MmsConfig {
    pub fn new(kind: FlowKind) -> Self {
        Self {
            kind,
            levels: Levels { first: 2, last: 6 },
            meshes: vec![MeshKind::Uniform, MeshKind::Distorted],
            repeats: 3,
            solver: "faer+sc".into(),
            quadrature: 3,
            verbose: false,
        }
    }
    pub fn suite_name(&self) -> &'static str {
        match self.kind {
            FlowKind::Stokes => "mms-stokes",
            FlowKind::NavierStokes => "mms-ns",
        }
    }
}

/// Errors of one solved level.
#[derive(Debug, Clone, Copy)]
pub struct MmsErrors {
    pub u_l2: f64,
    pub u_h1: f64,
    pub p_l2: f64,
}

/// Solves the manufactured problem on one mesh.
///
/// Navier–Stokes at ν = 0.01 is reached by continuation in ν (1, 0.1, 0.01), each stage
/// with the forcing of the same exact solution, so every stage's discrete solution is a good
/// Newton guess for the next; the Newton counts of all stages are added up.
pub fn solve(
    kind: FlowKind,
    mesh: &QuadMesh,
    quadrature: usize,
    solver: &str,
    verbose: bool,
) -> Result<FlowSolution, HarnessError> {
    let target = viscosity(kind);
    let convection = kind == FlowKind::NavierStokes;
    let stages: Vec<f64> = match kind {
        FlowKind::Stokes => vec![target],
        FlowKind::NavierStokes => {
            let mut v = vec![];
            let mut nu = 1.0;
            while nu > target * 1.0001 {
                v.push(nu);
                nu *= 0.1;
            }
            v.push(target);
            v
        }
    };
    let g = exact::velocity;
    let f0 = exact::forcing(stages[0], convection);
    let (disc, mut x) =
        manufactured_problem(mesh, stages[0], convection, &f0, &g, quadrature, verbose)
            .discretise(mesh)?;
    // the solver is built from the discretisation's own dof map (static condensation needs
    // its cell blocks), so no second dof map is made
    let mut lu = make_solver(solver, &disc.assembler.dofs)?;
    let mut total = eulerfsi::newton::NewtonReport::default();
    for &nu in &stages {
        let f = exact::forcing(nu, convection);
        let rep = manufactured_problem(mesh, nu, convection, &f, &g, quadrature, verbose)
            .solve_on(&disc, &mut x, lu.as_mut())?;
        total.iterations += rep.iterations;
        total.residuals.extend(rep.residuals);
        total.assemble_s += rep.assemble_s;
        total.factor_s += rep.factor_s;
        total.solve_s += rep.solve_s;
    }
    Ok(FlowSolution {
        disc,
        x,
        newton: total,
    })
}

fn manufactured_problem<'a>(
    mesh: &'a QuadMesh,
    nu: f64,
    convection: bool,
    f: &'a Forcing<'a>,
    g: &'a VelocityData,
    quadrature: usize,
    verbose: bool,
) -> SteadyFlow<'a> {
    SteadyFlow {
        nu,
        convection,
        viscous: ViscousForm::Gradient,
        forcing: Some(f),
        boundary: dirichlet_everywhere(mesh, g),
        quadrature,
        newton: NewtonSettings {
            verbose,
            ..NewtonSettings::default()
        },
    }
}

/// ‖u − u_h‖_L2, |u − u_h|_H1, ‖p − p_h‖_L2 with a 6×6 Gauss rule.
pub fn errors(mesh: &QuadMesh, sol: &FlowSolution) -> MmsErrors {
    let geo = CellGeometry::new(mesh, QuadratureRule::gauss_square(6));
    let dofs = sol.dofs();
    let comp = |i: usize, name: &str| {
        let v = move |p: [f64; 2]| exact::velocity(p)[i];
        let gr = move |p: [f64; 2]| exact::velocity_gradient(p)[i];
        field_error(
            dofs,
            &geo,
            &sol.x,
            name,
            &ExactScalar {
                value: &v,
                gradient: Some(&gr),
            },
        )
    };
    let (e1, e2) = (comp(0, "u1"), comp(1, "u2"));
    let ep = field_error(
        dofs,
        &geo,
        &sol.x,
        "p",
        &ExactScalar {
            value: &exact::pressure,
            gradient: None,
        },
    );
    MmsErrors {
        u_l2: (e1.l2.powi(2) + e2.l2.powi(2)).sqrt(),
        u_h1: (e1.h1_semi.powi(2) + e2.h1_semi.powi(2)).sqrt(),
        p_l2: ep.l2,
    }
}

/// Times of one level: Jacobian assembly and a fresh end-to-end direct solve (symbolic +
/// numeric + triangular), each repeated and kept as samples.
pub struct LevelTimes {
    pub assemble: Vec<f64>,
    pub solve: Vec<f64>,
    pub symbolic: Vec<f64>,
    pub numeric: Vec<f64>,
    pub triangular: Vec<f64>,
}

pub fn time_level(
    sol: &FlowSolution,
    kind: FlowKind,
    solver: &str,
    repeats: usize,
) -> Result<LevelTimes, HarnessError> {
    let asm = &sol.disc.assembler;
    let nu = viscosity(kind);
    let f = exact::forcing(nu, kind == FlowKind::NavierStokes);
    let kernel = eulerfsi::navier_stokes::NavierStokes::steady(
        nu,
        kind == FlowKind::NavierStokes,
        ViscousForm::Gradient,
        Some(&f),
    );
    let mut jac = asm.new_matrix();
    let mut r = vec![0.0; asm.n_dofs()];
    let mut t = LevelTimes {
        assemble: vec![],
        solve: vec![],
        symbolic: vec![],
        numeric: vec![],
        triangular: vec![],
    };
    for _ in 0..repeats.max(1) {
        let s = Instant::now();
        asm.residual_and_jacobian(&kernel, &sol.x, &mut r, &mut jac);
        t.assemble.push(s.elapsed().as_secs_f64());
        let mut lu = make_solver(solver, &sol.disc.assembler.dofs)?;
        let mut rhs = r.clone();
        let s = Instant::now();
        lu.factor(&jac)?;
        lu.solve_in_place(&mut rhs)?;
        t.solve.push(s.elapsed().as_secs_f64());
        let tm = lu.timings();
        t.symbolic.push(tm.symbolic_s);
        t.numeric.push(tm.numeric_s);
        t.triangular.push(tm.solve_s);
    }
    Ok(t)
}

fn timed(row: &mut Row, key: &str, samples: &[f64]) {
    row.insert(key.into(), json!(median(samples)));
    row.insert(format!("{key}_samples"), json!(samples));
}

/// Observed rate log(e₁/e₂)/log(h₁/h₂) between two rows.
pub fn rate(e: [f64; 2], h: [f64; 2]) -> f64 {
    (e[0] / e[1]).ln() / (h[0] / h[1]).ln()
}

pub fn run(cfg: &MmsConfig) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new(cfg.suite_name());
    let nu = viscosity(cfg.kind);
    let pb = super::progress(
        cfg.meshes.len() * cfg.levels.iter().count(),
        cfg.suite_name(),
    );
    for &mk in &cfg.meshes {
        let mut prev: Option<(f64, MmsErrors)> = None;
        let mut last_rates = None;
        for level in cfg.levels.iter() {
            pb.set_message(format!("{} level {level}", mk.name()));
            let mesh = mk.mesh(level);
            let s = Instant::now();
            let sol = solve(cfg.kind, &mesh, cfg.quadrature, &cfg.solver, cfg.verbose)?;
            let total = s.elapsed().as_secs_f64();
            let e = errors(&mesh, &sol);
            let h = 1.0 / (1usize << level) as f64;
            let times = time_level(&sol, cfg.kind, &cfg.solver, cfg.repeats)?;
            let mut row = Row::new();
            row.insert("mesh".into(), json!(mk.name()));
            row.insert("level".into(), json!(level));
            row.insert("h".into(), json!(h));
            row.insert("ndof".into(), json!(sol.dofs().n_dofs));
            row.insert("nnz".into(), json!(sol.disc.assembler.pattern.nnz()));
            row.insert("u_l2".into(), json!(e.u_l2));
            row.insert("u_h1".into(), json!(e.u_h1));
            row.insert("p_l2".into(), json!(e.p_l2));
            row.insert("newton_iters".into(), json!(sol.newton.iterations));
            timed(&mut row, "assemble_s", &times.assemble);
            timed(&mut row, "solve_s", &times.solve);
            timed(&mut row, "symbolic_s", &times.symbolic);
            timed(&mut row, "factor_s", &times.numeric);
            timed(&mut row, "triangular_s", &times.triangular);
            row.insert("setup_s".into(), json!(sol.disc.setup_s));
            row.insert("total_s".into(), json!(total));
            if cfg.verbose {
                pb.println(format!(
                    "{} {} level {level}: ndof {} u_l2 {:.3e} u_h1 {:.3e} p_l2 {:.3e} ({} Newton, {:.2} s)",
                    cfg.suite_name(),
                    mk.name(),
                    sol.dofs().n_dofs,
                    e.u_l2,
                    e.u_h1,
                    e.p_l2,
                    sol.newton.iterations,
                    total
                ));
            }
            if let Some((hp, ep)) = prev {
                last_rates = Some([
                    rate([ep.u_l2, e.u_l2], [hp, h]),
                    rate([ep.u_h1, e.u_h1], [hp, h]),
                    rate([ep.p_l2, e.p_l2], [hp, h]),
                ]);
            }
            prev = Some((h, e));
            result.rows.push(row);
            pb.inc(1);
        }
        if let Some(r) = last_rates {
            let suffix = match mk {
                MeshKind::Uniform => String::new(),
                other => format!("_{}", other.name()),
            };
            for (name, value, floor) in [
                ("rate_u_l2", r[0], 2.85),
                ("rate_u_h1", r[1], 1.9),
                ("rate_p_l2", r[2], 1.9),
            ] {
                result
                    .summary
                    .insert(format!("{name}{suffix}"), json!(value));
                result
                    .summary
                    .insert(format!("{name}{suffix}_floor"), json!(floor));
            }
        }
    }
    pb.finish_and_clear();
    let m = &mut result.meta;
    m.insert("key_columns".into(), json!(["mesh", "level"]));
    m.insert("error_columns".into(), json!(["u_l2", "u_h1", "p_l2"]));
    m.insert("time_columns".into(), json!(["assemble_s", "solve_s"]));
    m.insert("h_column".into(), json!("h"));
    m.insert("group_column".into(), json!("mesh"));
    m.insert(
        "expected_slopes".into(),
        json!({"u_l2": 3.0, "u_h1": 2.0, "p_l2": 2.0}),
    );
    m.insert("solver".into(), json!(cfg.solver));
    m.insert("repeats".into(), json!(cfg.repeats));
    m.insert("quadrature".into(), json!(cfg.quadrature));
    m.insert("nu".into(), json!(nu));
    let (title, what) = match cfg.kind {
        FlowKind::Stokes => ("MMS: Stokes, Q2/P1disc", "Stokes, ν = 1"),
        FlowKind::NavierStokes => (
            "MMS: steady Navier–Stokes, Q2/P1disc",
            "steady Navier–Stokes, ν = 0.01 (convection dominates; reached by continuation ν = 1 → 0.1 → 0.01, Newton with line search)",
        ),
    };
    m.insert("title".into(), json!(title));
    m.insert(
        "description".into(),
        Value::String(format!(
            "{what} on [0,1]², level L = 2^L × 2^L cells, uniform and smoothly distorted \
             (interior vertices moved by a smooth map; non-affine cells). Exact solution \
             u = curl(X(x)Y(y)) with X = sin(1.3πx + 0.2) + x³/2, Y = cos(πy) + y²/2, \
             p = sin(πx) cos(πy); Dirichlet data u on the whole boundary, p fixed by zero mean. \
             Assembly with 3×3 Gauss points, errors with 6×6. Expected: ‖u−u_h‖_L2 ~ h³, \
             |u−u_h|_H1 ~ h², ‖p−p_h‖_L2 ~ h². `assemble_s` is one Jacobian + residual \
             assembly, `solve_s` one fresh direct solve (ordering, factorisation, triangular \
             solves) with `{}` on one thread; medians of {} repeats.",
            cfg.solver, cfg.repeats
        )),
    );
    Ok(result)
}
