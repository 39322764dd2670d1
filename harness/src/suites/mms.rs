//! Suites `mms-stokes` and `mms-ns`: convergence of Q2/P1disc on a manufactured solution
//! (SPEC §5), on the uniform, the smoothly distorted and the trapezoidal unit
//! square.
//!
//! Expected rates: ‖u − u_h‖_L2 ~ h³, |u − u_h|_H1 ~ h², ‖p − p_h‖_L2 ~ h² (floors 2.85, 1.9,
//! 1.9 between the two finest levels). Errors use 6×6 Gauss points per cell, twice the
//! assembly's 3×3, so quadrature error does not pollute the rates.
//!
//! The distorted mesh is a smooth map of a uniform grid: its cells become parallelograms
//! under refinement, so it cannot tell the non-parametric P1disc pressure (SPEC §2) from the
//! mapped one. The trapezoidal mesh stays non-affine at every level; with
//! `pressure_bases` containing [`PressureBasis::Mapped`] the suite shows there the loss of
//! order of the mapped basis (Arnold, Boffi & Falk 2002) beside the optimal rates of the
//! non-parametric one. Only the non-parametric basis has floors; the mapped rows are the
//! comparison.

use std::time::Instant;

use eulerfsi::fem::cell_map::CellGeometry;
use eulerfsi::fem::element::PressureBasis;
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::fem::norms::{field_error_in, ExactScalar};
use eulerfsi::fem::quadrature::QuadratureRule;
use eulerfsi::flow::boundary::{dirichlet_everywhere, SpaceTimeVector};
use eulerfsi::flow::navier_stokes::{Forcing, ViscousForm};
use eulerfsi::flow::steady::{FlowSolution, SteadyFlow};
use eulerfsi::newton::{Forcing as ForcingTerm, NewtonSettings};
use serde::Serialize;
use serde_json::{json, Map};

use super::manufactured as exact;
use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{make_solver, median, HarnessError, Levels};
use crate::progress::Progress;
use crate::results::{Bound, Meta, SuiteResult};

/// Stokes or steady Navier–Stokes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlowKind {
    Stokes,
    NavierStokes,
}

/// Viscosity of the MMS: 1 for Stokes; 0.01 for Navier–Stokes so that convection matters
/// ("Navier–Stokes at ν = 0.01 or smaller").
pub fn viscosity(kind: FlowKind) -> f64 {
    match kind {
        FlowKind::Stokes => 1.0,
        FlowKind::NavierStokes => 0.01,
    }
}

pub use crate::setups::unit_square::MeshKind;

/// The suffix of a series' summary keys (`rate_u_l2<suffix>`): none for the uniform mesh
/// with the non-parametric basis, `_<mesh>` for the other meshes, then `_mapped` for the
/// mapped pressure basis (e.g. `rate_p_l2_trapezoid_mapped`).
pub fn summary_suffix(mesh: MeshKind, basis: PressureBasis) -> String {
    let mut s = match mesh {
        MeshKind::Uniform => String::new(),
        other => format!("_{}", other.name()),
    };
    if basis != PressureBasis::NonParametric {
        s.push('_');
        s.push_str(basis.name());
    }
    s
}

#[derive(Debug, Clone)]
pub struct MmsConfig {
    pub kind: FlowKind,
    pub levels: Levels,
    pub meshes: Vec<MeshKind>,
    /// The P1disc pressure bases, each run on every mesh (default: the non-parametric one).
    pub pressure_bases: Vec<PressureBasis>,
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
            meshes: MeshKind::ALL.to_vec(),
            pressure_bases: vec![PressureBasis::NonParametric],
            repeats: 3,
            solver: "faer+sc".into(),
            quadrature: eulerfsi::flow::navier_stokes::GAUSS_POINTS,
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

/// Solves the manufactured problem on one mesh with the pressure in `basis`.
///
/// Navier–Stokes at ν = 0.01 is reached by continuation in ν (1, 0.1, 0.01), each stage
/// with the forcing of the same exact solution, so every stage's discrete solution is a good
/// Newton guess for the next; the Newton counts of all stages are added up.
pub fn solve(
    kind: FlowKind,
    mesh: &QuadMesh,
    basis: PressureBasis,
    quadrature: usize,
    solver: &str,
    verbose: bool,
) -> Result<FlowSolution, HarnessError> {
    solve_forced(
        kind,
        mesh,
        basis,
        quadrature,
        solver,
        verbose,
        NewtonSettings::default().forcing,
    )
}

/// [`solve`] with the forcing term of an iterative linear solver's Newton steps given
/// (the scaling suite's fixed relative tolerance).
pub fn solve_forced(
    kind: FlowKind,
    mesh: &QuadMesh,
    basis: PressureBasis,
    quadrature: usize,
    solver: &str,
    verbose: bool,
    forcing: ForcingTerm,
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
    let g = |p: [f64; 2], _t: f64| exact::velocity(p);
    let f0 = exact::forcing(stages[0], convection);
    let newton = NewtonSettings {
        verbose,
        forcing,
        ..NewtonSettings::default()
    };
    let (mut disc, mut x) = manufactured_problem(
        mesh,
        stages[0],
        convection,
        &f0,
        &g,
        quadrature,
        newton.clone(),
    )
    .discretise(mesh)?;
    disc.pressure_basis = basis;
    // the solver is built from the discretisation's own dof map (static condensation needs
    // its cell blocks), so no second dof map is made
    let mut lu = make_solver(solver, &disc.assembler.dofs)?;
    let mut total = eulerfsi::newton::NewtonReport::default();
    for &nu in &stages {
        let f = exact::forcing(nu, convection);
        let rep = manufactured_problem(mesh, nu, convection, &f, &g, quadrature, newton.clone())
            .solve_on(&disc, &mut x, lu.as_mut())?;
        total.iterations += rep.iterations;
        total.factorisations += rep.factorisations;
        total.linear_iterations += rep.linear_iterations;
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
    g: &'a SpaceTimeVector,
    quadrature: usize,
    newton: NewtonSettings,
) -> SteadyFlow<'a> {
    SteadyFlow {
        nu,
        convection,
        viscous: ViscousForm::Gradient,
        forcing: Some(f),
        boundary: dirichlet_everywhere(mesh, g),
        time: 0.0,
        quadrature,
        newton,
    }
}

/// ‖u − u_h‖_L2, |u − u_h|_H1, ‖p − p_h‖_L2 with a 6×6 Gauss rule (p_h in the
/// solution's pressure basis).
pub fn errors(mesh: &QuadMesh, sol: &FlowSolution) -> MmsErrors {
    let geo = CellGeometry::new(mesh, QuadratureRule::gauss_square(6));
    let dofs = sol.dofs();
    let basis = sol.disc.pressure_basis;
    let comp = |i: usize, name: &str| {
        let v = move |p: [f64; 2]| exact::velocity(p)[i];
        let gr = move |p: [f64; 2]| exact::velocity_gradient(p)[i];
        field_error_in(
            dofs,
            &geo,
            &sol.x,
            name,
            &ExactScalar {
                value: &v,
                gradient: Some(&gr),
            },
            basis,
        )
    };
    let (e1, e2) = (comp(0, "u1"), comp(1, "u2"));
    let ep = field_error_in(
        dofs,
        &geo,
        &sol.x,
        "p",
        &ExactScalar {
            value: &exact::pressure,
            gradient: None,
        },
        basis,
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
    let kernel = eulerfsi::flow::navier_stokes::NavierStokes {
        pressure_basis: sol.disc.pressure_basis,
        ..eulerfsi::flow::navier_stokes::NavierStokes::steady(
            nu,
            kind == FlowKind::NavierStokes,
            ViscousForm::Gradient,
            Some(&f),
        )
    };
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
        // the system J x = J x_h, whose solution is the discrete solution: a direct solver
        // costs the same for any right-hand side, an iterative one is timed on the problem's
        // own smooth data from a zero start, as the peer's fresh solve is (the residual at
        // x_h would be rounding noise, a right-hand side no user solves for)
        let mut rhs = vec![0.0; r.len()];
        jac.mul_vec(&sol.x, &mut rhs);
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

/// One row: a mesh, pressure basis and level.
#[derive(Debug, Clone, Serialize)]
pub struct MmsRow {
    pub mesh: &'static str,
    pub pressure_basis: &'static str,
    pub level: usize,
    pub h: f64,
    pub ndof: usize,
    pub nnz: usize,
    pub u_l2: f64,
    pub u_h1: f64,
    pub p_l2: f64,
    pub newton_iters: usize,
    /// With an iterative solver (`--solver mg`): its iterations, mean per Newton step, and
    /// the factorisations (absent for a direct solver, so the JSON of an LU run is unchanged).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_iterations: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub factorisations: Option<usize>,
    /// One Jacobian + residual assembly: the median of the repeats, and the repeats.
    pub assemble_s: f64,
    pub assemble_s_samples: Vec<f64>,
    /// A fresh end-to-end direct solve (ordering, factorisation, triangular solves).
    pub solve_s: f64,
    pub solve_s_samples: Vec<f64>,
    pub symbolic_s: f64,
    pub symbolic_s_samples: Vec<f64>,
    pub factor_s: f64,
    pub factor_s_samples: Vec<f64>,
    pub triangular_s: f64,
    pub triangular_s_samples: Vec<f64>,
    /// The pattern, scatter table and geometry, once per mesh.
    pub setup_s: f64,
    /// The whole level: solve (with the ν continuation of Navier–Stokes) and errors.
    pub total_s: f64,
}

/// The floors of the observed rates of ‖u − u_h‖_L2, |u − u_h|_H1, ‖p − p_h‖_L2 between the
/// two finest levels (theory 3, 2, 2).
pub const RATE_FLOORS: [f64; 3] = [2.85, 1.9, 1.9];

/// The summary's rate keys, with their floors.
const RATES: [(&str, f64); 3] = [
    ("rate_u_l2", RATE_FLOORS[0]),
    ("rate_u_h1", RATE_FLOORS[1]),
    ("rate_p_l2", RATE_FLOORS[2]),
];

/// Observed rate log(e₁/e₂)/log(h₁/h₂) between two rows.
pub fn rate(e: [f64; 2], h: [f64; 2]) -> f64 {
    (e[0] / e[1]).ln() / (h[0] / h[1]).ln()
}

/// Work units of a level for the progress estimate: the cost grows with the cells.
fn level_units(level: usize) -> u64 {
    1 << (2 * level)
}

pub fn run(cfg: &MmsConfig) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new(cfg.suite_name());
    let nu = viscosity(cfg.kind);
    let series: Vec<(MeshKind, PressureBasis)> = cfg
        .meshes
        .iter()
        .flat_map(|&m| cfg.pressure_bases.iter().map(move |&b| (m, b)))
        .collect();
    let units: u64 = cfg.levels.iter().map(level_units).sum();
    let pb = Progress::new(cfg.suite_name(), series.len() as u64 * units);
    for &(mk, basis) in &series {
        let mut prev: Option<(f64, MmsErrors)> = None;
        let mut last_rates = None;
        for level in cfg.levels.iter() {
            pb.set_message(format!("{} {basis} level {level}", mk.name()));
            let mesh = mk.mesh(level);
            let s = Instant::now();
            let sol = solve(
                cfg.kind,
                &mesh,
                basis,
                cfg.quadrature,
                &cfg.solver,
                cfg.verbose,
            )?;
            let total = s.elapsed().as_secs_f64();
            let e = errors(&mesh, &sol);
            let h = 1.0 / (1usize << level) as f64;
            let times = time_level(&sol, cfg.kind, &cfg.solver, cfg.repeats)?;
            let row = MmsRow {
                mesh: mk.name(),
                pressure_basis: basis.name(),
                level,
                h,
                ndof: sol.dofs().n_dofs,
                nnz: sol.disc.assembler.pattern.nnz(),
                u_l2: e.u_l2,
                u_h1: e.u_h1,
                p_l2: e.p_l2,
                newton_iters: sol.newton.iterations,
                linear_iterations: (sol.newton.linear_iterations > 0).then(|| {
                    sol.newton.linear_iterations as f64 / sol.newton.iterations.max(1) as f64
                }),
                factorisations: (sol.newton.linear_iterations > 0)
                    .then_some(sol.newton.factorisations),
                assemble_s: median(&times.assemble),
                assemble_s_samples: times.assemble,
                solve_s: median(&times.solve),
                solve_s_samples: times.solve,
                symbolic_s: median(&times.symbolic),
                symbolic_s_samples: times.symbolic,
                factor_s: median(&times.numeric),
                factor_s_samples: times.numeric,
                triangular_s: median(&times.triangular),
                triangular_s_samples: times.triangular,
                setup_s: sol.disc.setup_s,
                total_s: total,
            };
            if cfg.verbose {
                pb.println(format!(
                    "{} {} {basis} level {level}: ndof {} u_l2 {:.3e} u_h1 {:.3e} p_l2 {:.3e} ({} Newton, {:.2} s)",
                    cfg.suite_name(),
                    mk.name(),
                    row.ndof,
                    e.u_l2,
                    e.u_h1,
                    e.p_l2,
                    row.newton_iters,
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
            result.push_row(&row);
            pb.inc(level_units(level));
        }
        if let Some(r) = last_rates {
            let suffix = summary_suffix(mk, basis);
            for ((name, _), value) in RATES.iter().zip(r) {
                result
                    .summary
                    .insert(format!("{name}{suffix}"), json!(value));
            }
        }
    }
    pb.finish_and_clear();
    let (title, what) = match cfg.kind {
        FlowKind::Stokes => ("MMS: Stokes, Q2/P1disc", "Stokes, ν = 1"),
        FlowKind::NavierStokes => (
            "MMS: steady Navier–Stokes, Q2/P1disc",
            "steady Navier–Stokes, ν = 0.01 (convection dominates; reached by continuation ν = 1 → 0.1 → 0.01, Newton with line search)",
        ),
    };
    let mut variants = Map::new();
    // rows of the mapped basis are their own rows and series; the non-parametric ones (and
    // those of older runs, which have no such column) keep the keys `mesh`, `level`
    variants.insert(
        "pressure_basis".into(),
        json!(PressureBasis::NonParametric.name()),
    );
    let mut slopes = Map::new();
    for (c, v) in [("u_l2", 3.0), ("u_h1", 2.0), ("p_l2", 2.0)] {
        slopes.insert(c.into(), json!(v));
    }
    result.set_meta(Meta {
        key_columns: vec!["mesh", "level"],
        error_columns: vec!["u_l2".into(), "u_h1".into(), "p_l2".into()],
        time_columns: vec!["assemble_s", "solve_s"],
        h_column: Some("h"),
        group_column: Some("mesh"),
        variant_columns: Some(variants),
        expected_slopes: Some(slopes),
        title: title.into(),
        description: format!(
            "{what} on [0,1]², level L = 2^L × 2^L cells: uniform; smoothly distorted \
             (interior vertices moved by a smooth map: non-affine cells that become \
             parallelograms under refinement); trapezoidal (after Arnold, Boffi & Falk 2002: \
             the interior horizontal lines zig-zag by ±h/6, every cell a trapezoid with \
             vertical sides in ratio 1 : 2 at every level, so non-affine at every level). \
             Pressure: the non-parametric P1disc basis 1, x − x_c, y − y_c (SPEC §2); rows \
             with `pressure_basis` = mapped use P1 on the reference cell composed with the \
             cell map instead, for comparison (no floors: on non-affine cells it cannot \
             approximate linear functions, and ‖p − p_h‖ drops to O(h)). Exact solution \
             u = curl(X(x)Y(y)) with X = sin(1.3πx + 0.2) + x³/2, Y = cos(πy) + y²/2, \
             p = sin(πx) cos(πy); Dirichlet data u on the whole boundary, p fixed by zero mean. \
             Assembly with {q}×{q} Gauss points, errors with 6×6. Expected: ‖u−u_h‖_L2 ~ h³, \
             |u−u_h|_H1 ~ h², ‖p−p_h‖_L2 ~ h². `assemble_s` is one Jacobian + residual \
             assembly, `solve_s` one fresh direct solve (ordering, factorisation, triangular \
             solves) with `{}` on one thread; medians of {} repeats.",
            cfg.solver,
            cfg.repeats,
            q = cfg.quadrature
        ),
    });
    let m = &mut result.meta;
    m.insert("solver".into(), json!(cfg.solver));
    m.insert("repeats".into(), json!(cfg.repeats));
    m.insert("quadrature".into(), json!(cfg.quadrature));
    m.insert("nu".into(), json!(nu));
    result.set_bounds(bounds(&result));
    Ok(result)
}

/// The rate floors of the series of the non-parametric basis present in the summary (the
/// mapped basis is the comparison: its rates are shown, not judged).
pub fn bounds(result: &SuiteResult) -> Vec<Bound> {
    let mut out = Vec::new();
    for mesh in MeshKind::ALL {
        let suffix = summary_suffix(mesh, PressureBasis::NonParametric);
        for (name, floor) in RATES {
            let key = format!("{name}{suffix}");
            if result.summary.contains_key(&key) {
                out.push(Bound::floor(key, json!(floor)));
            }
        }
    }
    out
}

/// The options of `eulerfsi verify` as the suite's configuration.
fn config(kind: FlowKind, o: &SuiteOptions) -> MmsConfig {
    let mut c = MmsConfig::new(kind);
    if let Some(l) = o.levels {
        c.levels = l;
    }
    c.repeats = o.repeats;
    c.solver = o.solver.clone();
    c.quadrature = o.quadrature;
    c.verbose = o.verbose;
    if !o.meshes.is_empty() {
        c.meshes = o.meshes.clone();
    }
    if !o.pressure_bases.is_empty() {
        c.pressure_bases = o.pressure_bases.clone();
    }
    c
}

/// Suite `mms-stokes`.
pub struct MmsStokes;

/// Suite `mms-ns`.
pub struct MmsNavierStokes;

/// Levels 2 to the plan's finest.
fn report_levels(plan: &ReportPlan) -> Levels {
    Levels {
        first: 2,
        last: plan.max_level,
    }
}

impl Suite for MmsStokes {
    fn name(&self) -> &'static str {
        "mms-stokes"
    }
    fn description(&self) -> &'static str {
        "Q2/P1disc rates for Stokes on a manufactured solution (uniform, distorted, trapezoid meshes)"
    }
    /// The three meshes with the non-parametric pressure, then the mapped basis on the
    /// trapezoids beside it, where the two differ (SPEC §2: the mapped basis loses the
    /// optimal rate there).
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let levels = report_levels(plan);
        vec![
            SuiteOptions::on(levels, plan),
            SuiteOptions {
                meshes: vec![MeshKind::Trapezoid],
                pressure_bases: vec![PressureBasis::Mapped],
                ..SuiteOptions::on(levels, plan)
            },
        ]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        run(&config(FlowKind::Stokes, o))
    }
    fn bounds(&self, r: &SuiteResult) -> Vec<Bound> {
        bounds(r)
    }
    fn merge(&self, into: &mut SuiteResult, other: &SuiteResult) -> bool {
        into.merge_rows_by_key(other);
        true
    }
    /// Our times beside NGSolve's on the uniform rows.
    fn companions(&self, r: &SuiteResult) -> Result<Vec<SuiteResult>, HarnessError> {
        let speed = super::speed::against_ngsolve(r)?;
        Ok(if speed.rows.is_empty() {
            Vec::new()
        } else {
            vec![speed]
        })
    }
    fn takes_mesh_options(&self) -> bool {
        true
    }
}

impl Suite for MmsNavierStokes {
    fn name(&self) -> &'static str {
        "mms-ns"
    }
    fn description(&self) -> &'static str {
        "Q2/P1disc rates for steady Navier–Stokes (ν = 0.01) on a manufactured solution"
    }
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        vec![SuiteOptions::on(report_levels(plan), plan)]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        run(&config(FlowKind::NavierStokes, o))
    }
    fn bounds(&self, r: &SuiteResult) -> Vec<Bound> {
        bounds(r)
    }
    fn merge(&self, into: &mut SuiteResult, other: &SuiteResult) -> bool {
        into.merge_rows_by_key(other);
        true
    }
    fn takes_mesh_options(&self) -> bool {
        true
    }
}
