//! The checks of a scene that need more than its schema: the size (unknowns and memory
//! before anything is built), the ranges of the solver settings, the time span in steps,
//! the solids against the domain and each other, the names of the CSV columns, and every
//! formula evaluated on the coarse mesh before the first solve. Each failure is one line
//! naming the file, the key and what is allowed (exit 2), so that nonsense is refused up
//! front instead of running for ever, returning an unsolved state, or failing later as a
//! "Newton residual is not finite".

use eulerfsi::fem::mesh::QuadMesh;

use super::formula::VectorFormula;
use super::{
    invalid, BoundaryCondition, Diagnostic, DiagnosticTable, GeometryKind, InitialState, MeshTable,
    Model, Scene, SceneError, SceneFile,
};
use crate::budget;

/// More macro steps than this are refused: at 1 ms a step (a tiny mesh) they take longer
/// than a day, and no scene of this solver needs them (DFG 2D-2: 3,200, thesis §4.1: 960).
pub const MAX_STEPS: f64 = 1e7;

/// Newton iterations beyond this are no longer a converging Newton method.
pub const MAX_NEWTON_ITERATIONS: usize = 1000;

/// A step halved more often than this is below the resolution of an f64 (2⁻⁵²).
pub const MAX_HALVINGS: usize = 52;

/// A number for a message: plain where that is short, else in e-notation (1e300 is not
/// 301 digits).
fn num(v: f64) -> String {
    if v == 0.0 || (1e-4..1e9).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The coarse cells of a built-in geometry, known without building it (None: Gmsh or the
/// DFG channel, counted after they are built).
pub fn coarse_cells(m: &MeshTable) -> Option<f64> {
    match m.geometry? {
        GeometryKind::UnitSquare => Some(1.0),
        GeometryKind::Rectangle => m.cells.map(|[nx, ny]| nx as f64 * ny as f64).or(Some(1.0)),
        GeometryKind::Annulus => m.cells.map(|[nt, nr]| nt as f64 * nr as f64).or(Some(8.0)),
        GeometryKind::DfgChannel => None,
    }
}

/// The unknowns per node and cell of the scene's model.
fn fields(model: Model) -> budget::Fields {
    match model {
        Model::NavierStokes | Model::Stokes => budget::FLOW,
        Model::Elastic => budget::ELASTIC,
        Model::Transport => budget::TRANSPORT,
    }
}

/// Refuses a scene whose mesh at its level needs more memory than this machine has.
pub fn check_size(file: &SceneFile, source: &str, coarse_cells: f64) -> Result<(), SceneError> {
    let key = if coarse_cells > 1e7 {
        "mesh.cells"
    } else {
        "level"
    };
    budget::check_level(coarse_cells, file.level, fields(file.physics.model))
        .map_err(|m| invalid(source, key, m))
}

/// The checks of a compiled scene (see the module doc), in the order of the file.
pub fn check_scene(scene: &Scene) -> Result<(), SceneError> {
    let source = scene.source.as_str();
    let bad = |key: &str, message: String| invalid(source, key, message);
    let file = &scene.file;
    for (name, v) in &file.parameters {
        if !v.is_finite() {
            return Err(bad(
                &format!("parameters.{name}"),
                format!("must be a finite number, got {}", num(*v)),
            ));
        }
    }
    check_newton(scene)?;
    if let Some(t) = &file.time {
        let span = t.t_end - t.t_start;
        if t.dt > span {
            return Err(bad(
                "time.dt",
                format!(
                    "must not exceed t-end − t-start = {}, got {} (no step would be taken)",
                    num(span),
                    num(t.dt)
                ),
            ));
        }
        let (largest, key) = match scene.time.as_ref().and_then(|ts| ts.adaptive.as_ref()) {
            Some(a) => (a.dt_max, "time.adaptive.dt-max"),
            None => (t.dt, "time.dt"),
        };
        if span / largest > MAX_STEPS {
            return Err(bad(
                "time.t-end",
                format!(
                    "(t-end − t-start) / {key} = {} / {} = {:.3e} steps; at most {MAX_STEPS:e} \
                     are run (shorten the run or take larger steps)",
                    num(span),
                    num(largest),
                    span / largest
                ),
            ));
        }
        if let Some(a) = scene.time.as_ref().and_then(|ts| ts.adaptive.as_ref()) {
            if !(a.dt_min <= t.dt && t.dt <= a.dt_max) {
                return Err(bad(
                    "time.adaptive",
                    format!(
                        "the first step dt = {} must lie in [dt-min, dt-max] = [{}, {}]",
                        num(t.dt),
                        num(a.dt_min),
                        num(a.dt_max)
                    ),
                ));
            }
        }
    }
    for (i, d) in file.diagnostics.iter().enumerate() {
        let names: Vec<(String, &String)> = match d {
            DiagnosticTable::Force { columns, .. } => columns
                .iter()
                .enumerate()
                .map(|(k, c)| (format!("diagnostics[{i}].columns[{k}]"), c))
                .collect(),
            DiagnosticTable::PressureDifference { name, .. }
            | DiagnosticTable::Probe { name, .. }
            | DiagnosticTable::L2Error { name, .. } => {
                vec![(format!("diagnostics[{i}].name"), name)]
            }
            DiagnosticTable::Shape {} | DiagnosticTable::Solids {} => vec![],
        };
        for (key, name) in names {
            check_column_name(name).map_err(|m| bad(&key, m))?;
        }
    }
    for (i, d) in scene.diagnostics.iter().enumerate() {
        if let Diagnostic::Force { scale, .. } = d {
            if !(scale.is_finite() && *scale > 0.0) {
                return Err(bad(
                    &format!("diagnostics[{i}].coefficient"),
                    format!(
                        "2/(ρ u-mean² length) = {} is not a finite positive number; \
                         u-mean and length must be finite and positive",
                        num(*scale)
                    ),
                ));
            }
        }
    }
    check_solids(scene)?;
    check_formulas(scene)
}

fn check_newton(scene: &Scene) -> Result<(), SceneError> {
    let n = &scene.file.newton;
    let bad = |key: &str, message: String| invalid(&scene.source, key, message);
    if !(1..=MAX_NEWTON_ITERATIONS).contains(&n.max_iterations) {
        return Err(bad(
            "newton.max-iterations",
            format!(
                "must be in 1..={MAX_NEWTON_ITERATIONS}, got {}",
                n.max_iterations
            ),
        ));
    }
    // ‖R‖ ≤ abs-tol ends Newton: a tolerance of 1 or more accepts an unsolved state
    if !(n.abs_tol > 0.0 && n.abs_tol < 1.0) {
        return Err(bad(
            "newton.abs-tol",
            format!("must be in (0, 1), got {}", num(n.abs_tol)),
        ));
    }
    if !(n.rel_tol >= 0.0 && n.rel_tol < 1.0) {
        return Err(bad(
            "newton.rel-tol",
            format!("must be in [0, 1), got {}", num(n.rel_tol)),
        ));
    }
    if n.max_halvings > MAX_HALVINGS {
        return Err(bad(
            "newton.max-halvings",
            format!("must be at most {MAX_HALVINGS}, got {}", n.max_halvings),
        ));
    }
    if let Some(k) = n.krylov_refresh {
        if n.krylov == 0 || k > n.krylov {
            return Err(bad(
                "newton.krylov-refresh",
                format!(
                    "needs newton.krylov > 0 and must be at most it (krylov = {}), got {k}",
                    n.krylov
                ),
            ));
        }
    }
    if let Some(limit) = n.chord_limit {
        check_chord_limit(limit, Some(n.jacobian_reuse))
            .map_err(|m| bad("newton.chord-limit", m))?;
    }
    check_jacobian_reuse(n.jacobian_reuse).map_err(|m| bad("newton.jacobian-reuse", m))
}

/// `chord-limit`: at least one chord step, and chord steps at all (`jacobian-reuse` > 0;
/// `None`: not given, the default of a suite that reuses).
pub fn check_chord_limit(limit: usize, jacobian_reuse: Option<f64>) -> Result<(), String> {
    if limit == 0 {
        Err("must be at least 1 (chord steps per time step), got 0".into())
    } else if jacobian_reuse.is_some_and(|r| r <= 0.0) {
        Err("limits chord steps: it needs jacobian-reuse > 0".into())
    } else {
        Ok(())
    }
}

/// `jacobian-reuse`: 0 (exact Newton) or a contraction factor in (0, 1) (the kept
/// factorisation is renewed when ‖R‖ falls by less than this factor).
pub fn check_jacobian_reuse(r: f64) -> Result<(), String> {
    if r == 0.0 || (r > 0.0 && r < 1.0) {
        Ok(())
    } else {
        Err(format!(
            "must be 0 (exact Newton) or a contraction factor in (0, 1), got {}",
            num(r)
        ))
    }
}

/// A CSV/JSON column name: not empty, letters, digits, `_`, `-`, `.` only (a comma, a
/// quote, a space or a newline would break the CSV header).
pub fn check_column_name(name: &str) -> Result<(), String> {
    if !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.'))
    {
        Ok(())
    } else {
        Err(format!(
            "column name {name:?} must be non-empty and use letters, digits, _ - . only"
        ))
    }
}

/// Whether `p` lies in a cell of `mesh`.
fn inside(mesh: &QuadMesh, p: [f64; 2]) -> bool {
    (0..mesh.n_cells()).any(|c| eulerfsi::fem::probe::locate_in_cell(mesh, c, p).is_some())
}

/// Every solid lies inside the domain (its centre and 64 points of its circle in the
/// coarse mesh) and no two overlap: the model starts each as an unstrained disk of its own
/// (SPEC §1), which neither a disk cut by the boundary nor two merged ones are.
fn check_solids(scene: &Scene) -> Result<(), SceneError> {
    let disks = scene.disks();
    let bad = |key: String, message: String| invalid(&scene.source, key, message);
    for (i, d) in disks.iter().enumerate() {
        let mut points = vec![d.centre];
        points.extend((0..64).map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 64.0;
            [
                d.centre[0] + d.radius * a.cos(),
                d.centre[1] + d.radius * a.sin(),
            ]
        }));
        if let Some(p) = points.iter().find(|p| !inside(&scene.coarse_mesh, **p)) {
            return Err(bad(
                format!("solid[{i}]"),
                format!(
                    "the disk (centre {:?}, radius {}) is not inside the domain: ({}, {}) is outside the mesh",
                    d.centre, d.radius, p[0], p[1]
                ),
            ));
        }
        for (j, e) in disks.iter().enumerate().take(i) {
            let dist = (d.centre[0] - e.centre[0]).hypot(d.centre[1] - e.centre[1]);
            if dist < d.radius + e.radius {
                return Err(bad(
                    format!("solid[{i}]"),
                    format!(
                        "overlaps solid[{j}]: their centres are {dist} apart, less than the sum of the radii {}",
                        d.radius + e.radius
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Evaluates a vector formula at `points` and times `times`; the first non-finite value
/// names the key, the formula and where.
fn finite_at(
    source: &str,
    key: &str,
    u: &VectorFormula,
    points: &[[f64; 2]],
    times: &[f64],
    steady: bool,
) -> Result<(), SceneError> {
    for &t in times {
        for &p in points {
            let v = u.eval(p, t);
            if let Some(i) = (0..2).find(|&i| !v[i].is_finite()) {
                let when = if steady {
                    String::new()
                } else {
                    format!(", t = {t}")
                };
                return Err(invalid(
                    source,
                    format!("{key}[{i}]"),
                    format!(
                        "formula \"{}\" is not finite at ({}, {}){when}: {}",
                        u.0[i].text(),
                        p[0],
                        p[1],
                        v[i]
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Boundary data on their parts (the coarse boundary vertices and edge midpoints), the
/// initial state, exact solutions and the given velocity on the coarse vertices and cell
/// centres, at the first time and the last: a formula that is not finite there (`1/0`,
/// `sqrt(-1)`, `exp(1000)`) is an error before anything is solved.
fn check_formulas(scene: &Scene) -> Result<(), SceneError> {
    let mesh = &scene.coarse_mesh;
    let source = scene.source.as_str();
    let steady = scene.time.is_none();
    let (t0, t1) = scene
        .time
        .as_ref()
        .map_or((0.0, 0.0), |t| (t.t_start, t.t_end));
    let mut everywhere: Vec<[f64; 2]> = mesh.vertices.clone();
    everywhere.extend((0..mesh.n_cells()).map(|c| mesh.cell_geometry(c)[8]));
    for (part, (name, bc)) in scene.boundary.iter().enumerate() {
        let BoundaryCondition::Dirichlet(g) = bc else {
            continue;
        };
        let mut points = Vec::new();
        for (e, &[a, b]) in mesh.edges.iter().enumerate() {
            if mesh.edge_boundary[e] == Some(part) {
                points.extend([mesh.vertices[a], mesh.vertices[b], mesh.edge_midpoint(e)]);
            }
        }
        let key = match scene.file.boundary.get(name) {
            Some(super::BoundaryTable::Dirichlet { .. }) => format!("boundary.{name}.u"),
            _ => format!("boundary.{name}"),
        };
        finite_at(source, &key, g, &points, &[t0, t1], steady)?;
    }
    if let InitialState::Formula(u) = &scene.initial {
        finite_at(source, "initial.u", u, &everywhere, &[t0], steady)?;
    }
    for (i, d) in scene.diagnostics.iter().enumerate() {
        if let Diagnostic::L2Error { exact, .. } = d {
            let key = format!("diagnostics[{i}].u");
            finite_at(source, &key, exact, &everywhere, &[t0, t1], steady)?;
        }
    }
    if let Some(m) = &scene.transport {
        finite_at(
            source,
            "velocity.u",
            &m.velocity,
            &everywhere,
            &[t0, t1],
            steady,
        )?;
    }
    Ok(())
}
