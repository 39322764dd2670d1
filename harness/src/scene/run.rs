//! Running a scene (`eulerfsi run`): the steady solve or the time loop, VTK output, and the
//! CSV/JSON time series of the diagnostics, all written as the run goes so that a run that
//! stops (a step Newton cannot solve even at the smallest Δt, a non-finite state) leaves a
//! valid `.pvd` and complete rows up to the last good step.
//!
//! The momentum equation is solved in kinematic form (ν kinematic, p/ρ as the pressure
//! unknown); pressures and forces are reported times ρ.
//!
//! Forces after a θ-step: the volume formulation F = −R(u_h, p_h; v) (see
//! `eulerfsi::forces`) is evaluated with the backward-Euler kernel over the macro step,
//! R = ρ/Δt M(uⁿ⁺¹ − uⁿ) + ν a(uⁿ⁺¹, v) + c(uⁿ⁺¹; uⁿ⁺¹, v) − (pⁿ⁺¹, ∇·v), i.e. every spatial
//! term at the new time and ∂u/∂t by the difference quotient of the step. The θ-kernel's own
//! residual would mix in (1 − θ)F(uⁿ) (for CN the force at tⁿ⁺½, not tⁿ⁺¹). The inertia term
//! only sees the cells next to the part (v vanishes elsewhere), so its first-order time
//! error is small against the spatial terms. The row at the initial time uses the steady
//! kernel (there is no step yet).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use eulerfsi::assembly::{Assembler, CellKernel};
use eulerfsi::dofmap::DofMap;
use eulerfsi::flow::{FlowError, SteadyFlow, VelocityBc};
use eulerfsi::forces::volume_force;
use eulerfsi::geometry::CellGeometry;
use eulerfsi::mesh::QuadMesh;
use eulerfsi::navier_stokes::NavierStokes;
use eulerfsi::newton::{JacobianUpdate, NewtonSettings};
use eulerfsi::norms::{field_error, ExactScalar};
use eulerfsi::probe;
use eulerfsi::quadrature::QuadratureRule;
use eulerfsi::unsteady::{SpaceTimeVector, UnsteadyBc, UnsteadyFlow};
use eulerfsi::vtk::{OutputField, PvdWriter};
use serde_json::{json, Value};

use super::{
    BoundaryCondition, Diagnostic, InitialState, Model, OutputFieldName, ProbeField, Scene,
};
use crate::suites::area_table::ShapeSample;
use crate::suites::{make_solver, HarnessError};

mod elastic;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Draw the progress bar (on a terminal).
    pub progress: bool,
    /// Print Newton residuals.
    pub verbose: bool,
}

/// What a run did. `failure` is set when a step could not be solved; everything up to the
/// last good step is written.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub ndof: usize,
    pub steps: usize,
    pub newton_iterations: usize,
    /// Seconds in Newton's assembly, factorisations and triangular solves.
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    /// The time reached.
    pub t: f64,
    pub wall_s: f64,
    /// The last row of the time series (column, value).
    pub last: Vec<(String, f64)>,
    pub failure: Option<String>,
    pub pvd: Option<PathBuf>,
    pub csv: PathBuf,
    pub json: PathBuf,
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: io::Error,
    },
    #[error("{scene}: {message}")]
    Setup { scene: String, message: String },
    #[error(transparent)]
    Harness(#[from] HarnessError),
}

fn io_error(path: &Path) -> impl Fn(io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The CSV and JSON time series, both brought up to date after every row.
struct TimeSeries {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
    csv: BufWriter<File>,
    csv_path: PathBuf,
    json_path: PathBuf,
    meta: Value,
}

impl TimeSeries {
    fn create(out: &Path, scene: &Scene, ndof: usize) -> Result<Self, RunError> {
        let mut columns: Vec<String> = ["t", "step", "dt", "newton_iters"]
            .map(String::from)
            .to_vec();
        columns.extend(scene.diagnostic_columns());
        let csv_path = out.join(format!("{}.csv", scene.name));
        let json_path = out.join(format!("{}.json", scene.name));
        let mut csv = BufWriter::new(File::create(&csv_path).map_err(io_error(&csv_path))?);
        writeln!(csv, "{}", columns.join(",")).map_err(io_error(&csv_path))?;
        csv.flush().map_err(io_error(&csv_path))?;
        let meta = json!({
            "scene": scene.name,
            "source": scene.source,
            "description": scene.file.description,
            "level": scene.level(),
            "ndof": ndof,
            "steady": scene.is_steady(),
        });
        let ts = Self {
            columns,
            rows: Vec::new(),
            csv,
            csv_path,
            json_path,
            meta,
        };
        ts.write_json("running", None)?;
        Ok(ts)
    }

    fn push(&mut self, row: Vec<f64>) -> Result<(), RunError> {
        let text: Vec<String> = row
            .iter()
            .enumerate()
            .map(|(i, v)| {
                // step and newton_iters are counts
                if i == 1 || i == 3 {
                    format!("{}", *v as u64)
                } else {
                    format!("{v:e}")
                }
            })
            .collect();
        writeln!(self.csv, "{}", text.join(",")).map_err(io_error(&self.csv_path))?;
        self.csv.flush().map_err(io_error(&self.csv_path))?;
        self.rows.push(row);
        self.write_json("running", None)
    }

    /// Rewrites the JSON file (atomically: beside it, then renamed).
    fn write_json(&self, status: &str, failure: Option<&str>) -> Result<(), RunError> {
        let rows: Vec<Value> = self
            .rows
            .iter()
            .map(|r| {
                let mut m = serde_json::Map::new();
                for (i, (c, v)) in self.columns.iter().zip(r).enumerate() {
                    let value = if i == 1 || i == 3 {
                        json!(*v as u64)
                    } else {
                        json!(v)
                    };
                    m.insert(c.clone(), value);
                }
                Value::Object(m)
            })
            .collect();
        let mut doc = self.meta.clone();
        doc["columns"] = json!(self.columns);
        doc["status"] = json!(status);
        doc["failure"] = json!(failure);
        doc["rows"] = Value::Array(rows);
        let tmp = self.json_path.with_extension("json.tmp");
        let text = serde_json::to_string_pretty(&doc).expect("JSON of numbers and strings");
        std::fs::write(&tmp, text).map_err(io_error(&tmp))?;
        std::fs::rename(&tmp, &self.json_path).map_err(io_error(&self.json_path))
    }

    fn last(&self) -> Vec<(String, f64)> {
        self.rows
            .last()
            .map(|r| {
                self.columns
                    .iter()
                    .cloned()
                    .zip(r.iter().copied())
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// Everything the diagnostics and the VTK output need of the discrete state.
struct Outputs<'a> {
    scene: &'a Scene,
    mesh: &'a QuadMesh,
    pvd: Option<PvdWriter>,
    fine: Option<CellGeometry>,
    rho: f64,
}

impl<'a> Outputs<'a> {
    /// The VTK collection (unless `[output] vtk = false`) and what the diagnostics need.
    fn new(scene: &'a Scene, mesh: &'a QuadMesh, opts: &RunOptions) -> Result<Self, RunError> {
        let pvd = if scene.file.output.vtk {
            let path = opts.out.join(format!("{}.pvd", scene.name));
            Some(PvdWriter::new(&path).map_err(io_error(&path))?)
        } else {
            None
        };
        let needs_fine = scene
            .diagnostics
            .iter()
            .any(|d| matches!(d, Diagnostic::L2Error { .. }));
        Ok(Self {
            scene,
            mesh,
            pvd,
            fine: needs_fine.then(|| CellGeometry::new(mesh, QuadratureRule::gauss_square(5))),
            rho: scene.file.physics.rho,
        })
    }

    /// The diagnostics of a flow state: forces by the volume formulation with `kernel`.
    fn diagnostics(
        &self,
        asm: &Assembler,
        kernel: &dyn CellKernel,
        x: &[f64],
        old: &[f64],
        t: f64,
    ) -> Vec<f64> {
        let force = |part: usize| volume_force(self.mesh, asm, kernel, x, old, part);
        self.diagnostics_with(&asm.dofs, x, t, &force, None)
    }

    /// The diagnostics of any state: `force` gives the force on a boundary part, `shape`
    /// the solids' shape (elastic model).
    fn diagnostics_with(
        &self,
        dofs: &DofMap,
        x: &[f64],
        t: f64,
        force: &dyn Fn(usize) -> [f64; 2],
        shape: Option<&ShapeSample>,
    ) -> Vec<f64> {
        let at = |name: &str, p: [f64; 2]| {
            probe::evaluate(self.mesh, dofs, x, name, p).unwrap_or(f64::NAN)
        };
        let mut out = Vec::new();
        for d in &self.scene.diagnostics {
            match d {
                Diagnostic::Force { part, scale, .. } => {
                    let f = force(*part);
                    out.push(self.rho * scale * f[0]);
                    out.push(self.rho * scale * f[1]);
                }
                Diagnostic::PressureDifference { from, to, .. } => {
                    out.push(self.rho * (at("p", *from) - at("p", *to)));
                }
                Diagnostic::Probe { field, at: p, .. } => out.push(match field {
                    ProbeField::U1 => at("u1", *p),
                    ProbeField::U2 => at("u2", *p),
                    ProbeField::P => self.rho * at("p", *p),
                    ProbeField::Speed => at("u1", *p).hypot(at("u2", *p)),
                }),
                Diagnostic::L2Error { exact, .. } => {
                    let geo = self
                        .fine
                        .as_ref()
                        .expect("built when an l2-error is asked for");
                    let mut sum = 0.0;
                    for (i, name) in ["u1", "u2"].into_iter().enumerate() {
                        let value = |p: [f64; 2]| exact.0[i].eval(p, t);
                        let e = field_error(
                            dofs,
                            geo,
                            x,
                            name,
                            &ExactScalar {
                                value: &value,
                                gradient: None,
                            },
                        );
                        sum += e.l2 * e.l2;
                    }
                    out.push(sum.sqrt());
                }
                Diagnostic::Shape => {
                    let s = shape.expect("the elastic runner passes the shape");
                    let model = self.scene.elastic.as_ref().expect("shape is elastic only");
                    // the exact area of the unstrained disks, π Σ r² (the motion conserves it)
                    let exact: f64 = model
                        .disks
                        .iter()
                        .map(|d| std::f64::consts::PI * d.radius * d.radius)
                        .sum();
                    out.extend([
                        s.area,
                        100.0 * (s.area - exact) / exact,
                        s.centroid[0],
                        s.centroid[1],
                        s.taylor_d,
                        s.radius_deviation,
                    ]);
                }
            }
        }
        out
    }

    /// Probe points must lie in the mesh: checked once, before anything is solved.
    fn check_points(&self, asm: &Assembler) -> Result<(), RunError> {
        let x = vec![0.0; asm.n_dofs()];
        for (i, d) in self.scene.diagnostics.iter().enumerate() {
            let points: Vec<(&str, [f64; 2])> = match d {
                Diagnostic::PressureDifference { from, to, .. } => {
                    vec![("from", *from), ("to", *to)]
                }
                Diagnostic::Probe { at, .. } => vec![("at", *at)],
                _ => vec![],
            };
            for (key, p) in points {
                if probe::evaluate(self.mesh, &asm.dofs, &x, "u1", p).is_none() {
                    return Err(RunError::Setup {
                        scene: self.scene.source.clone(),
                        message: format!(
                            "diagnostics[{i}].{key}: the point {p:?} is outside the mesh"
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    fn vtk(&mut self, asm: &Assembler, x: &[f64], t: f64) -> Result<(), RunError> {
        self.vtk_with(&asm.dofs, x, None, t)
    }

    /// One VTK step; `phi` is the level set at the Q2 nodes (elastic model: for the
    /// `thesis` formulation it is not in `x`).
    fn vtk_with(
        &mut self,
        dofs: &DofMap,
        x: &[f64],
        phi: Option<&[f64]>,
        t: f64,
    ) -> Result<(), RunError> {
        let Some(pvd) = self.pvd.as_mut() else {
            return Ok(());
        };
        let mut fields = Vec::new();
        for f in &self.scene.file.output.fields {
            match f {
                OutputFieldName::Velocity => {
                    fields.push(OutputField::q2_vector("velocity", "u1", "u2"))
                }
                OutputFieldName::Pressure => fields.extend(OutputField::p1_both("p")),
                OutputFieldName::Speed => {
                    let (u1, u2) = (dofs.fields[0].offset, dofs.fields[1].offset);
                    let speed = (0..dofs.q2_coords.len())
                        .map(|n| x[u1 + n].hypot(x[u2 + n]))
                        .collect();
                    fields.push(OutputField::point_data("speed", 1, speed));
                }
                OutputFieldName::B => {
                    fields.extend(["B11", "B12", "B22"].map(OutputField::q2));
                }
                OutputFieldName::Phi => {
                    let phi = phi.expect("phi is an output of the elastic model only");
                    fields.push(OutputField::point_data("phi", 1, phi.to_vec()));
                }
            }
        }
        // the solver's pressure is p/ρ: write p
        let scaled;
        let x = if self.rho != 1.0 {
            let p = dofs.field("p").expect("flow has p");
            let mut y = x.to_vec();
            for v in &mut y[p.offset..p.offset + p.len] {
                *v *= self.rho;
            }
            scaled = y;
            &scaled
        } else {
            x
        };
        let path = pvd.path().to_path_buf();
        pvd.write_step(t, self.mesh, dofs, x, &fields)
            .map_err(io_error(&path))?;
        Ok(())
    }
}

type Data = Box<dyn Fn([f64; 2], f64) -> [f64; 2] + Sync>;

/// Newton's settings from the scene's `[newton]` table.
fn newton_settings(scene: &Scene, opts: &RunOptions) -> NewtonSettings {
    let n = &scene.file.newton;
    NewtonSettings {
        abs_tol: n.abs_tol,
        rel_tol: n.rel_tol,
        max_iterations: n.max_iterations,
        max_halvings: n.max_halvings,
        verbose: opts.verbose,
        jacobian: if n.jacobian_reuse > 0.0 {
            JacobianUpdate::WhileContracting {
                contraction: n.jacobian_reuse,
            }
        } else {
            JacobianUpdate::EveryStep
        },
    }
}

/// The Dirichlet data u(x, t) of each boundary part (`None`: do-nothing).
fn boundary_data(scene: &Scene) -> Vec<Option<Data>> {
    scene
        .boundary
        .iter()
        .map(|(_, bc)| match bc {
            BoundaryCondition::Dirichlet(g) => {
                let g = g.clone();
                Some(Box::new(move |p: [f64; 2], t: f64| g.eval(p, t)) as Data)
            }
            BoundaryCondition::DoNothing => None,
        })
        .collect()
}

/// The unsteady boundary conditions over `data` from [`boundary_data`].
fn unsteady_bcs<'a>(scene: &'a Scene, data: &'a [Option<Data>]) -> Vec<(&'a str, UnsteadyBc<'a>)> {
    scene
        .boundary
        .iter()
        .zip(data)
        .map(|((name, _), d)| {
            (
                name.as_str(),
                match d {
                    Some(g) => UnsteadyBc::Dirichlet(g.as_ref() as &SpaceTimeVector),
                    None => UnsteadyBc::DoNothing,
                },
            )
        })
        .collect()
}

fn progress_bar(scene: &Scene, opts: &RunOptions) -> indicatif::ProgressBar {
    if !opts.progress {
        return indicatif::ProgressBar::hidden();
    }
    let pb = crate::suites::progress(1000, &scene.name);
    // the bar measures simulated time: show a percentage, not the per-mille ticks
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>14} [{bar:30}] {percent:>3}% {elapsed_precise} {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb
}

/// When the VTK steps are due: every N steps, or at an interval of simulated time.
struct OutputSchedule {
    every: usize,
    dt: Option<f64>,
    next: Option<f64>,
}

impl OutputSchedule {
    fn new(scene: &Scene, t0: f64) -> Self {
        let out = &scene.file.output;
        Self {
            every: out.every.unwrap_or(1),
            dt: out.dt,
            next: out.dt.map(|d| t0 + d),
        }
    }

    /// Whether step `steps` ending at `t` is written; `tol` absorbs round-off in t.
    fn due(&mut self, t: f64, steps: usize, tol: f64) -> bool {
        match (self.next.as_mut(), self.dt) {
            (Some(next_t), Some(d)) => {
                let due = t >= *next_t - tol;
                while *next_t <= t + tol {
                    *next_t += d;
                }
                due
            }
            _ => steps.is_multiple_of(self.every),
        }
    }
}

/// Marks the JSON complete or failed: the last write of a run.
fn close_series(series: &TimeSeries, failure: Option<&str>) -> Result<(), RunError> {
    series.write_json(
        if failure.is_some() {
            "failed"
        } else {
            "complete"
        },
        failure,
    )
}

/// Newton's work and the time reached, as the summary of a run reports them.
struct RunCounters {
    steps: usize,
    newton_iterations: usize,
    assemble_s: f64,
    factor_s: f64,
    solve_s: f64,
    t: f64,
}

impl RunCounters {
    fn of(state: &eulerfsi::unsteady::UnsteadyState) -> Self {
        Self {
            steps: state.steps,
            newton_iterations: state.newton_iterations,
            assemble_s: state.assemble_s,
            factor_s: state.factor_s,
            solve_s: state.solve_s,
            t: state.t,
        }
    }
}

/// The last act of every run: the series closed (complete or failed) and the summary.
fn conclude(
    series: &TimeSeries,
    outputs: &Outputs,
    failure: Option<String>,
    ndof: usize,
    counters: RunCounters,
    start: Instant,
) -> Result<RunSummary, RunError> {
    close_series(series, failure.as_deref())?;
    Ok(RunSummary {
        ndof,
        steps: counters.steps,
        newton_iterations: counters.newton_iterations,
        assemble_s: counters.assemble_s,
        factor_s: counters.factor_s,
        solve_s: counters.solve_s,
        t: counters.t,
        wall_s: start.elapsed().as_secs_f64(),
        last: series.last(),
        failure,
        pvd: outputs.pvd.as_ref().map(|p| p.path().to_path_buf()),
        csv: series.csv_path.clone(),
        json: series.json_path.clone(),
    })
}

/// Runs `scene` at its level (after overrides), writing into `opts.out`.
pub fn run(scene: &Scene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    if let Some(model) = &scene.elastic {
        return elastic::run(scene, model, opts);
    }
    let start = Instant::now();
    std::fs::create_dir_all(&opts.out).map_err(io_error(&opts.out))?;
    let mesh = scene.coarse_mesh.refined(scene.level());
    let f = &scene.file;
    let physics = &f.physics;
    let convection = physics.model == Model::NavierStokes;
    let newton = newton_settings(scene, opts);
    let data = boundary_data(scene);
    let t0 = scene.time.as_ref().map_or(0.0, |t| t.t_start);
    type SteadyData = Box<dyn Fn([f64; 2]) -> [f64; 2] + Sync>;
    let steady_data: Vec<Option<SteadyData>> = scene
        .boundary
        .iter()
        .map(|(_, bc)| match bc {
            BoundaryCondition::Dirichlet(g) => {
                let g = g.clone();
                Some(Box::new(move |p: [f64; 2]| g.eval(p, t0)) as SteadyData)
            }
            BoundaryCondition::DoNothing => None,
        })
        .collect();
    let steady = SteadyFlow {
        nu: physics.nu,
        convection,
        viscous: physics.viscous,
        forcing: None,
        boundary: scene
            .boundary
            .iter()
            .zip(&steady_data)
            .map(|((name, _), d)| {
                (
                    name.as_str(),
                    match d {
                        Some(g) => VelocityBc::Dirichlet(g.as_ref()),
                        None => VelocityBc::DoNothing,
                    },
                )
            })
            .collect(),
        quadrature: 3,
        newton: newton.clone(),
    };
    let mut outputs = Outputs::new(scene, &mesh, opts)?;
    let pb = progress_bar(scene, opts);

    let Some(ts) = &scene.time else {
        // a steady scene: one Newton solve, one VTK file, the diagnostics once
        let (disc, mut x) = steady.discretise(&mesh).map_err(HarnessError::from)?;
        outputs.check_points(&disc.assembler)?;
        let ndof = disc.assembler.n_dofs();
        let mut series = TimeSeries::create(&opts.out, scene, ndof)?;
        let mut solver = make_solver(&f.newton.linear_solver, &disc.assembler.dofs)?;
        pb.set_message("steady Newton solve");
        let (failure, rep) = match steady.solve_on(&disc, &mut x, solver.as_mut()) {
            Ok(rep) => (None, rep),
            Err(e) => (
                Some(format!("steady solve failed: {e}")),
                Default::default(),
            ),
        };
        let iterations = rep.iterations;
        if failure.is_none() {
            let mut row = vec![0.0, 0.0, 0.0, iterations as f64];
            row.extend(outputs.diagnostics(&disc.assembler, &steady.kernel(), &x, &[], 0.0));
            series.push(row)?;
            outputs.vtk(&disc.assembler, &x, 0.0)?;
        }
        pb.finish_and_clear();
        let counters = RunCounters {
            steps: 0,
            newton_iterations: iterations,
            assemble_s: rep.assemble_s + disc.setup_s,
            factor_s: rep.factor_s,
            solve_s: rep.solve_s,
            t: 0.0,
        };
        return conclude(&series, &outputs, failure, ndof, counters, start);
    };

    let flow = UnsteadyFlow {
        // kinematic form: ρ is applied to the reported pressures and forces
        rho: 1.0,
        nu: physics.nu,
        convection,
        viscous: physics.viscous,
        forcing: None,
        boundary: unsteady_bcs(scene, &data),
        scheme: ts.scheme,
        quadrature: 3,
        newton,
    };
    let initial_formula = match &scene.initial {
        InitialState::Formula(u) => Some(u.clone()),
        _ => None,
    };
    let initial = |p: [f64; 2]| match &initial_formula {
        Some(u) => u.eval(p, t0),
        None => [0.0, 0.0],
    };
    let mut state = flow
        .start(&mesh, &initial, t0)
        .map_err(HarnessError::from)?;
    outputs.check_points(&state.assembler)?;
    let ndof = state.assembler.n_dofs();
    let mut series = TimeSeries::create(&opts.out, scene, ndof)?;
    let mut solver = make_solver(&f.newton.linear_solver, state.dofs())?;
    let steady_kernel = steady.kernel();
    if scene.initial.is_steady() {
        pb.set_message("steady initial state");
        let (disc, mut x) = steady.discretise(&mesh).map_err(HarnessError::from)?;
        if let Err(e) = steady.solve_on(&disc, &mut x, solver.as_mut()) {
            pb.finish_and_clear();
            let failure = format!("the steady initial state could not be solved: {e}");
            let counters = RunCounters::of(&state);
            return conclude(&series, &outputs, Some(failure), ndof, counters, start);
        }
        // same mesh and fields: the same dof numbering
        state.x.copy_from_slice(&x);
        state.newton_iterations = 0;
    }
    let mut row = vec![t0, 0.0, 0.0, 0.0];
    row.extend(outputs.diagnostics(&state.assembler, &steady_kernel, &state.x, &[], t0));
    series.push(row)?;
    outputs.vtk(&state.assembler, &state.x, t0)?;

    let mut schedule = OutputSchedule::new(scene, t0);
    let mut last_written = 0;
    let mut dt = ts.dt;
    let mut failure = None;
    let span = ts.t_end - ts.t_start;
    while state.t < ts.t_end - 1e-9 * ts.dt {
        let old = state.x.clone();
        let t_before = state.t;
        let attempt = match &ts.adaptive {
            Some(control) => control
                .step(&flow, &mut state, dt, ts.t_end, solver.as_mut())
                .map(|c| (c.dt, c.dt_next, c.reports))
                .map_err(|e| e.to_string()),
            None => {
                let k = dt.min(ts.t_end - state.t);
                flow.step(&mut state, k, solver.as_mut())
                    .map(|r| (k, dt, r))
                    .map_err(|e: FlowError| e.to_string())
            }
        };
        let (k, next, reports) = match attempt {
            Ok(a) => a,
            Err(e) => {
                failure = Some(format!(
                    "step {} from t = {t_before} (dt = {dt:.3e}) failed: {e}",
                    state.steps + 1
                ));
                break;
            }
        };
        if state.x.iter().any(|v| !v.is_finite()) {
            failure = Some(format!(
                "step {} to t = {} gave a non-finite state (NaN or Inf)",
                state.steps, state.t
            ));
            break;
        }
        let on_grid = ts.t_start + state.steps as f64 * ts.dt;
        if ts.adaptive.is_none() && (state.t - on_grid).abs() <= 1e-9 * ts.dt {
            // fixed steps: tⁿ = t₀ + n Δt, not the sum of the Δt (which drifts by round-off)
            state.t = on_grid;
        }
        if (state.t - ts.t_end).abs() <= 1e-9 * ts.dt {
            // summed step sizes drift by round-off: end exactly on t-end
            state.t = ts.t_end;
        }
        dt = next;
        let iters: usize = reports.iter().map(|r| r.iterations).sum();
        let kernel = NavierStokes {
            theta: 1.0,
            mass: 1.0 / k,
            forcing_old: None,
            ..NavierStokes::steady(physics.nu, convection, physics.viscous, None)
        };
        let mut row = vec![state.t, state.steps as f64, k, iters as f64];
        row.extend(outputs.diagnostics(&state.assembler, &kernel, &state.x, &old, state.t));
        series.push(row)?;
        if schedule.due(state.t, state.steps, 1e-9 * ts.dt) {
            outputs.vtk(&state.assembler, &state.x, state.t)?;
            last_written = state.steps;
        }
        pb.set_position((1000.0 * (state.t - ts.t_start) / span) as u64);
        pb.set_message(format!(
            "t = {:.4}  step {}  dt = {k:.3e}  newton {iters}",
            state.t, state.steps
        ));
    }
    // the final (or last good) state is always in the collection
    if last_written != state.steps {
        outputs.vtk(&state.assembler, &state.x, state.t)?;
    }
    pb.finish_and_clear();
    let counters = RunCounters::of(&state);
    conclude(&series, &outputs, failure, ndof, counters, start)
}

impl InitialState {
    fn is_steady(&self) -> bool {
        matches!(self, InitialState::Steady)
    }
}
