//! Running a scene (`eulerfsi run`): the steady solve or one time loop for every model
//! (flow, elastic, transport), VTK output, and the CSV/JSON time series of the diagnostics,
//! all written as the run goes so that a run that stops (a step Newton cannot solve even at
//! the smallest Δt, a non-finite state) leaves a valid `.pvd` and complete rows up to the
//! last good step.
//!
//! The momentum equation is solved in kinematic form (ν kinematic, p/ρ as the pressure
//! unknown, G/ρ for the solid); pressures and forces are reported times ρ.
//!
//! Forces after a θ-step are the solver's ([`eulerfsi::flow::unsteady::UnsteadyFlow::force`]:
//! the step's own residual, attributed to tⁿ + θk; the column `force_t` says when). The
//! row at the initial time uses the steady operator (there is no step yet).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use eulerfsi::fem::cell_map::CellGeometry;
use eulerfsi::fem::dofmap::{DofMap, Field, TENSOR_B};
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::fem::norms::{field_error, ExactScalar};
use eulerfsi::fem::probe;
use eulerfsi::fem::quadrature::QuadratureRule;
use eulerfsi::flow::boundary::{SpaceTimeVector, VelocityBc};
use eulerfsi::flow::navier_stokes::Forcing;
use eulerfsi::flow::steady::SteadyFlow;
use eulerfsi::flow::unsteady::UnsteadyFlow;
use eulerfsi::io::vtk::{OutputField, PvdWriter};
use eulerfsi::linsolve::LinearSolver;
use eulerfsi::newton::{JacobianUpdate, KrylovSettings, NewtonSettings};
use eulerfsi::solid::fluid_solid::{FluidSolidFlow, FluidSolidState, PhysicalPressure};
use eulerfsi::solid::interface::{interface_gradient_range, interface_polylines};
use eulerfsi::solid::interface::{solid_shape, SolidShape};
use eulerfsi::solid::level_set::redistance::ReinitStats;
use eulerfsi::solid::solids::{SolidTracker, SolidsShape};
use eulerfsi::solid::transport::{TransportProblem, TransportState};
use eulerfsi::time::stepper::{self, Restorable, SolveStats, ThetaProblem};
use serde_json::{json, Value};

use super::checkpoint::{self, Body, Header, KeptJacobian, MeshFingerprint, RecordingSolver};

use super::{
    BoundaryCondition, Diagnostic, ElasticModel, InitialState, Model, OutputFieldName, ProbeField,
    Scene, TimeStepping, TransportModel,
};
use crate::common::{make_solver, HarnessError};

/// Sub-grid of a cut cell for the interface curves (the shape diagnostics, the interface
/// snapshots, the area table).
pub const INTERFACE_SUBDIVISIONS: usize = 4;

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
    /// Jacobians factored, and Krylov iterations (`newton.krylov`) in all.
    pub factorisations: usize,
    pub linear_iterations: usize,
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
    /// The signal (SIGINT 2, SIGTERM 15) that stopped the run after its last step, with the
    /// files finished and the JSON status "interrupted".
    pub interrupted: Option<i32>,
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

/// A scene run's error inside a suite: the harness error it carries (a failed solve keeps
/// its class), or the message of the others (output that cannot be written, a scene that
/// cannot be set up).
impl From<RunError> for HarnessError {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Harness(h) => h,
            other => HarnessError::Other(other.to_string()),
        }
    }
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
    /// Set when a stop signal ended the run ([`crate::output::stop_requested`]).
    interrupted: Option<i32>,
    /// Set when the run ended at the step [`run_stopping_after`] asked for.
    stopped: bool,
}

impl TimeSeries {
    fn create(out: &Path, scene: &Scene, ndof: usize) -> Result<Self, RunError> {
        let mut columns: Vec<String> = ["t", "step", "dt", "newton_iters"]
            .map(String::from)
            .to_vec();
        columns.extend(scene.diagnostic_columns());
        let csv_path = out.join(format!("{}.csv", scene.name));
        let json_path = out.join(format!("{}.json", scene.name));
        // create_new: the folder was cleared of the run's old files
        // (`output::prepare_out_dir`), and a symlink put here since is not followed
        let mut csv = BufWriter::new(
            File::options()
                .write(true)
                .create_new(true)
                .open(&csv_path)
                .map_err(io_error(&csv_path))?,
        );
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
            interrupted: None,
            stopped: false,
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

    /// The rows of the run a checkpoint continues, written as they were (the JSON once).
    fn replay(&mut self, rows: Vec<Vec<f64>>) -> Result<(), RunError> {
        for row in rows {
            let text: Vec<String> = row
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    if i == 1 || i == 3 {
                        format!("{}", *v as u64)
                    } else {
                        format!("{v:e}")
                    }
                })
                .collect();
            writeln!(self.csv, "{}", text.join(",")).map_err(io_error(&self.csv_path))?;
            self.rows.push(row);
        }
        self.csv.flush().map_err(io_error(&self.csv_path))?;
        self.write_json("running", None)
    }

    /// Rewrites the JSON file (atomically: beside it, then renamed).
    fn write_json(&self, status: &str, failure: Option<&str>) -> Result<(), RunError> {
        self.write_json_with(status, failure, None)
    }

    /// [`Self::write_json`] with the run's summary (Newton's work and times) at the end.
    fn write_json_with(
        &self,
        status: &str,
        failure: Option<&str>,
        summary: Option<Value>,
    ) -> Result<(), RunError> {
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
        if let Some(summary) = summary {
            doc["summary"] = summary;
        }
        if let Some(sig) = self.interrupted {
            doc["signal"] = json!(sig);
        }
        let tmp = self.json_path.with_extension("json.tmp");
        let text = serde_json::to_string_pretty(&doc).expect("JSON of numbers and strings");
        // a symlink at the temporary name is removed, not written through
        if tmp.symlink_metadata().is_ok() {
            std::fs::remove_file(&tmp).map_err(io_error(&tmp))?;
        }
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

/// What the diagnostics see of a state.
struct StateView<'v> {
    dofs: &'v DofMap,
    x: &'v [f64],
    t: f64,
    /// The force on a boundary part with the time it belongs to (flow models).
    force: &'v dyn Fn(usize) -> Option<(f64, [f64; 2])>,
    /// The solids' shape (elastic and transport models).
    shape: Option<SolidShape>,
    /// Each solid's shape (`type = "solids"`).
    solids: Option<SolidsShape>,
    /// The level set's |∇φ| range on the interface and the reinitialisations' cost
    /// (`type = "solids"`).
    level_set: Option<LevelSetColumns>,
    /// The physical pressure at a point where it is not the pressure unknown (the elastic
    /// model's p = p̃ + ½ G tr S).
    pressure: Option<&'v dyn Fn([f64; 2]) -> Option<f64>>,
}

/// The level-set columns of `type = "solids"`.
struct LevelSetColumns {
    gradient: Option<(f64, f64)>,
    reinit: ReinitStats,
}

impl LevelSetColumns {
    /// |∇φ| on the interface of `phi` and the reinitialisations' cost so far.
    fn of(mesh: &QuadMesh, dofs: &DofMap, phi: &[f64], reinit: ReinitStats) -> Self {
        Self {
            gradient: interface_gradient_range(mesh, dofs, phi, INTERFACE_SUBDIVISIONS),
            reinit,
        }
    }
}

/// What a VTK step writes of a state.
struct VtkView<'v> {
    dofs: &'v DofMap,
    x: &'v [f64],
    t: f64,
    /// The level set at the Q2 nodes (for the `thesis` formulation it is not in `x`).
    phi: Option<&'v [f64]>,
    /// The physical pressure where the unknown is not it (elastic model).
    pressure: Option<&'v PhysicalPressure>,
}

/// Everything the diagnostics and the VTK output need of the discrete state.
struct Outputs<'a> {
    scene: &'a Scene,
    mesh: &'a QuadMesh,
    pvd: Option<PvdWriter>,
    fine: Option<CellGeometry>,
    rho: f64,
    /// End the run after this many steps (counted from the start of the run a checkpoint
    /// continues), as a stop signal would.
    stop_after: Option<usize>,
    /// The check of the level set after every step ([`run_monitored`]).
    monitor: Option<LevelSetMonitor<'a>>,
    /// With `type = "solids"`: the interface curves at the output times, kept in
    /// `<scene>-interfaces.json` (rewritten at each, like the time series) for the plots of
    /// the two-particle suites; ParaView reads φ from the VTK files instead.
    interfaces: Option<InterfaceSnapshots>,
}

/// The zero level set of φ at each output time: `{"snapshots": [{"t": …, "curves":
/// [{"closed": …, "points": [[x, y], …]}, …]}, …]}` (the curves as the area table keeps
/// them, [`crate::plots::interfaces::polylines_json`]). A run continued from a checkpoint
/// has the snapshots from its restart on.
struct InterfaceSnapshots {
    path: PathBuf,
    snapshots: Vec<Value>,
}

impl InterfaceSnapshots {
    fn push(
        &mut self,
        mesh: &QuadMesh,
        dofs: &DofMap,
        phi: &[f64],
        t: f64,
    ) -> Result<(), RunError> {
        let lines = interface_polylines(mesh, dofs, phi, INTERFACE_SUBDIVISIONS);
        self.snapshots
            .push(json!({ "t": t, "curves": crate::plots::interfaces::polylines_json(&lines) }));
        let text = serde_json::to_string(&json!({ "snapshots": self.snapshots }))
            .expect("JSON of numbers");
        std::fs::write(&self.path, text).map_err(io_error(&self.path))
    }
}

/// What a [`LevelSetMonitor`] sees of a solid (or transport) model's state: the nodal
/// level set on its mesh, at time `t` after `steps` steps.
pub struct LevelSetView<'v> {
    pub mesh: &'v QuadMesh,
    pub dofs: &'v DofMap,
    pub phi: &'v [f64],
    pub t: f64,
    pub steps: usize,
}

/// A check of the level set, called on the initial state and after every step; a message
/// stops the run there as a failed step does (the state and its row are kept: the run
/// reached that time). The cells of the stability map stop on area loss, |∇φ| or a broken
/// interface with it, so that a cell that has failed costs nothing more.
pub type LevelSetMonitor<'m> = &'m dyn Fn(&LevelSetView) -> Option<String>;

impl<'a> Outputs<'a> {
    /// The level-set monitor's verdict on a state ([`run_monitored`]); `None` without one.
    fn check(&self, v: &LevelSetView) -> Option<String> {
        self.monitor.and_then(|m| m(v))
    }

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
            stop_after: None,
            monitor: None,
            interfaces: scene
                .diagnostics
                .iter()
                .any(|d| matches!(d, Diagnostic::Solids))
                .then(|| InterfaceSnapshots {
                    path: opts.out.join(format!("{}-interfaces.json", scene.name)),
                    snapshots: Vec::new(),
                }),
        })
    }

    /// The diagnostic columns of a state, in the order of
    /// [`Scene::diagnostic_columns`].
    fn diagnostics(&self, v: &StateView) -> Vec<f64> {
        let at = |f: Field, p: [f64; 2]| {
            if f == Field::P {
                if let Some(pressure) = v.pressure {
                    return pressure(p).unwrap_or(f64::NAN);
                }
            }
            probe::evaluate(self.mesh, v.dofs, v.x, f.name(), p).unwrap_or(f64::NAN)
        };
        let mut out = Vec::new();
        let mut force_time_written = false;
        for d in &self.scene.diagnostics {
            match d {
                Diagnostic::Force { part, scale, .. } => {
                    let (t, f) = (v.force)(*part).unwrap_or((f64::NAN, [f64::NAN; 2]));
                    if !force_time_written {
                        out.push(t);
                        force_time_written = true;
                    }
                    out.push(self.rho * scale * f[0]);
                    out.push(self.rho * scale * f[1]);
                }
                Diagnostic::PressureDifference { from, to, .. } => {
                    out.push(self.rho * (at(Field::P, *from) - at(Field::P, *to)));
                }
                Diagnostic::Probe { field, at: p, .. } => out.push(match field {
                    ProbeField::U1 => at(Field::U1, *p),
                    ProbeField::U2 => at(Field::U2, *p),
                    ProbeField::P => self.rho * at(Field::P, *p),
                    ProbeField::Speed => at(Field::U1, *p).hypot(at(Field::U2, *p)),
                }),
                Diagnostic::L2Error { exact, .. } => {
                    let geo = self
                        .fine
                        .as_ref()
                        .expect("built when an l2-error is asked for");
                    let mut sum = 0.0;
                    let t = v.t;
                    for (i, f) in [Field::U1, Field::U2].into_iter().enumerate() {
                        let value = |p: [f64; 2]| exact.0[i].eval(p, t);
                        let e = field_error(
                            v.dofs,
                            geo,
                            v.x,
                            f.name(),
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
                    let s = v.shape.expect("the solid models pass the shape");
                    // the exact area of the unstrained disks, π Σ r² (the motion conserves it)
                    let exact: f64 = self
                        .scene
                        .disks()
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
                Diagnostic::Solids => {
                    let s = v.solids.as_ref().expect("the solid models pass the solids");
                    for p in &s.parts {
                        out.extend(match p {
                            Some(p) => [
                                p.area,
                                p.centroid[0],
                                p.centroid[1],
                                p.taylor_d,
                                p.radius_deviation,
                            ],
                            None => [f64::NAN; 5],
                        });
                    }
                    out.push(s.min_gap);
                    out.push(s.curves as f64);
                    let ls = v
                        .level_set
                        .as_ref()
                        .expect("the solid models pass the level set");
                    let (gmin, gmax) = ls.gradient.unwrap_or((f64::NAN, f64::NAN));
                    out.extend([gmin, gmax, ls.reinit.calls as f64, ls.reinit.seconds]);
                }
            }
        }
        out
    }

    /// One VTK step of the scene's output fields.
    fn vtk(&mut self, v: &VtkView) -> Result<(), RunError> {
        if let (Some(snapshots), Some(phi)) = (self.interfaces.as_mut(), v.phi) {
            snapshots.push(self.mesh, v.dofs, phi, v.t)?;
        }
        let Some(pvd) = self.pvd.as_mut() else {
            return Ok(());
        };
        let (dofs, x) = (v.dofs, v.x);
        let mut fields = Vec::new();
        for f in &self.scene.file.output.fields {
            match f {
                OutputFieldName::Velocity => {
                    fields.push(OutputField::q2_vector("velocity", "u1", "u2"))
                }
                OutputFieldName::Pressure => match v.pressure {
                    None => fields.extend(OutputField::p1_both("p")),
                    Some(p) => {
                        let scale = |v: &[f64]| v.iter().map(|v| v * self.rho).collect();
                        // the names of OutputField::p1_both
                        fields.push(OutputField::cell_data(
                            "p_cell_centre",
                            1,
                            scale(&p.cell_centre),
                        ));
                        fields.push(OutputField::point_data("p", 1, scale(&p.nodal)));
                    }
                },
                OutputFieldName::Speed => {
                    let (u1, u2) = (dofs.offset(Field::U1), dofs.offset(Field::U2));
                    let speed = (0..dofs.n_q2_nodes)
                        .map(|n| x[u1 + n].hypot(x[u2 + n]))
                        .collect();
                    fields.push(OutputField::point_data("speed", 1, speed));
                }
                OutputFieldName::B => {
                    fields.extend(TENSOR_B.map(|f| OutputField::q2(f.name())));
                }
                OutputFieldName::Phi => {
                    let phi = v.phi.expect("phi is an output of the solid models only");
                    fields.push(OutputField::point_data("phi", 1, phi.to_vec()));
                }
            }
        }
        // the solver's pressure is p/ρ: write p
        let scaled;
        let x = match dofs.get(Field::P) {
            Some(p) if self.rho != 1.0 => {
                let mut y = x.to_vec();
                for v in &mut y[p.range()] {
                    *v *= self.rho;
                }
                scaled = y;
                &scaled
            }
            _ => x,
        };
        let path = pvd.path().to_path_buf();
        pvd.write_step(v.t, self.mesh, dofs, x, &fields)
            .map_err(io_error(&path))?;
        Ok(())
    }
}

/// Newton's settings from the scene's `[newton]` table.
fn newton_settings(scene: &Scene, opts: &RunOptions) -> NewtonSettings {
    let n = &scene.file.newton;
    NewtonSettings {
        abs_tol: n.abs_tol,
        rel_tol: n.rel_tol,
        max_iterations: n.max_iterations,
        max_halvings: n.max_halvings,
        verbose: opts.verbose,
        jacobian: if n.krylov > 0 {
            JacobianUpdate::Krylov(KrylovSettings {
                max_iterations: n.krylov,
                chord: (n.jacobian_reuse > 0.0).then_some(n.jacobian_reuse),
                refresh_after: n
                    .krylov_refresh
                    .unwrap_or(KrylovSettings::default().refresh_after),
                ..KrylovSettings::default()
            })
        } else {
            chord_steps_or_exact(n.jacobian_reuse)
        },
        chord_limit: n.chord_limit,
        ..NewtonSettings::default()
    }
}

/// `jacobian-reuse` without Krylov: chord steps while ‖R‖ contracts by it, exact Newton if 0.
fn chord_steps_or_exact(jacobian_reuse: f64) -> JacobianUpdate {
    if jacobian_reuse > 0.0 {
        JacobianUpdate::WhileContracting {
            contraction: jacobian_reuse,
        }
    } else {
        JacobianUpdate::EveryStep
    }
}

fn progress_bar(scene: &Scene, opts: &RunOptions) -> indicatif::ProgressBar {
    if !opts.progress {
        return indicatif::ProgressBar::hidden();
    }
    let pb = crate::progress::terminal_bar(1000, &scene.name);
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

type Data = Box<dyn Fn([f64; 2], f64) -> [f64; 2] + Sync>;

/// The Dirichlet data u(x, t) of each boundary part (`None`: do-nothing); at a node shared
/// with another Dirichlet part, the value of the rule of [`super::corners`] (the same for
/// every part there, so the order of the parts does not matter).
fn boundary_data(scene: &Scene) -> Vec<Option<Data>> {
    let corners = super::corners::corner_values(scene);
    scene
        .boundary
        .iter()
        .map(|(_, bc)| match bc {
            BoundaryCondition::Dirichlet(g) => {
                let g = g.clone();
                let corners = corners.clone();
                Some(Box::new(move |p: [f64; 2], t: f64| {
                    match corners
                        .iter()
                        .find(|(q, _)| super::corners::same_point(p, *q))
                    {
                        Some((_, c)) => c.eval(p, t),
                        None => g.eval(p, t),
                    }
                }) as Data)
            }
            BoundaryCondition::DoNothing => None,
        })
        .collect()
}

/// The body force f(x, t) of `[body-force]` (flow models).
fn body_force(scene: &Scene) -> Option<Data> {
    scene
        .body_force
        .clone()
        .map(|f| Box::new(move |p: [f64; 2], t: f64| f.eval(p, t)) as Data)
}

/// The velocity conditions over `data` from [`boundary_data`].
fn velocity_bcs<'a>(scene: &'a Scene, data: &'a [Option<Data>]) -> Vec<(&'a str, VelocityBc<'a>)> {
    scene
        .boundary
        .iter()
        .zip(data)
        .map(|((name, _), d)| {
            (
                name.as_str(),
                match d {
                    Some(g) => VelocityBc::Dirichlet(g.as_ref() as &SpaceTimeVector),
                    None => VelocityBc::DoNothing,
                },
            )
        })
        .collect()
}

/// Marks the JSON complete, failed or interrupted (with the run's summary): the last write
/// of a run.
fn close_series(
    series: &TimeSeries,
    failure: Option<&str>,
    summary: Option<Value>,
) -> Result<(), RunError> {
    let status = match (failure, series.interrupted) {
        (Some(_), _) => "failed",
        (None, Some(_)) => "interrupted",
        (None, None) if series.stopped => "stopped",
        (None, None) => "complete",
    };
    series.write_json_with(status, failure, summary)
}

/// The last act of every run: the series closed (complete or failed) and the summary.
fn conclude(
    series: &TimeSeries,
    outputs: &Outputs,
    failure: Option<String>,
    ndof: usize,
    (steps, t, stats): (usize, f64, SolveStats),
    start: Instant,
) -> Result<RunSummary, RunError> {
    let wall_s = start.elapsed().as_secs_f64();
    let per_newton_step = |v: usize| v as f64 / stats.newton_iterations.max(1) as f64;
    let summary = json!({
        "steps": steps,
        "newton_iterations": stats.newton_iterations,
        "factorisations": stats.factorisations,
        // mean per Newton step, the convention of the suites' rows
        "linear_iterations": per_newton_step(stats.linear_iterations),
        "assemble_s": stats.assemble_s,
        "factor_s": stats.factor_s,
        "solve_s": stats.solve_s,
        "wall_s": wall_s,
    });
    close_series(series, failure.as_deref(), Some(summary))?;
    Ok(RunSummary {
        ndof,
        steps,
        newton_iterations: stats.newton_iterations,
        factorisations: stats.factorisations,
        linear_iterations: stats.linear_iterations,
        assemble_s: stats.assemble_s,
        factor_s: stats.factor_s,
        solve_s: stats.solve_s,
        t,
        wall_s,
        last: series.last(),
        failure,
        interrupted: series.interrupted,
        pvd: outputs.pvd.as_ref().map(|p| p.path().to_path_buf()),
        csv: series.csv_path.clone(),
        json: series.json_path.clone(),
    })
}

/// What the time loop asks of a model beyond its [`ThetaProblem`]: the diagnostics of a
/// state, its VTK step, and whether it is still finite.
struct Hooks<'h, S> {
    diagnostics: &'h dyn Fn(&S, &Outputs) -> Vec<f64>,
    vtk: &'h dyn Fn(&S, &mut Outputs) -> Result<(), RunError>,
    finite: &'h dyn Fn(&S) -> bool,
    /// The scene's [`LevelSetMonitor`] on the state (flow models: none).
    check: &'h dyn Fn(&S, &Outputs) -> Option<String>,
}

/// The tracker of each solid's shape when the scene asks for `type = "solids"` (it keeps
/// the last centroids, so that solids passing each other keep their numbers).
fn solid_tracker(
    scene: &Scene,
    disks: &[eulerfsi::solid::level_set::Disk],
) -> Option<std::cell::RefCell<SolidTracker>> {
    scene
        .diagnostics
        .iter()
        .any(|d| matches!(d, Diagnostic::Solids))
        .then(|| std::cell::RefCell::new(SolidTracker::new(disks, INTERFACE_SUBDIVISIONS)))
}

/// The one time loop of every unsteady model: fixed steps of `ts.dt` (exactly, so that the
/// factorisation of the step operator is kept; only a last step that is really shorter
/// gets its own size) or the Newton-driven Δt of `[time.adaptive]`; a row of the series
/// after every step, VTK output when due, and a failure message (with everything up to the
/// last good step kept) when a step cannot be solved or leaves a non-finite state.
#[allow(clippy::too_many_arguments)]
fn time_loop<P: ThetaProblem>(
    problem: &P,
    state: &mut P::State,
    hooks: &Hooks<P::State>,
    ts: &TimeStepping,
    outputs: &mut Outputs,
    series: &mut TimeSeries,
    solver: &mut dyn LinearSolver,
    pb: &indicatif::ProgressBar,
    (plan, resume): (&CheckpointPlan, Option<Body<Saved<P>>>),
) -> Result<Option<String>, RunError>
where
    Saved<P>: checkpoint::SavedState,
{
    // the copy of the kept Jacobian for the checkpoints (Newton with Jacobian reuse only)
    let reuse = !matches!(problem.newton().jacobian, JacobianUpdate::EveryStep);
    let mut recording = RecordingSolver::new(solver, reuse);
    let solver = &mut recording;
    let mut schedule = OutputSchedule::new(outputs.scene, state.time_state().t);
    let mut dt = ts.dt;
    let mut monitored = None;
    match resume {
        None => {
            let t0 = state.time_state().t;
            let mut row = vec![t0, 0.0, 0.0, 0.0];
            row.extend((hooks.diagnostics)(state, outputs));
            series.push(row)?;
            monitored = (hooks.check)(state, outputs);
        }
        Some(body) => {
            resume_state(state, body.state, body.jacobian, solver, plan)?;
            dt = body.dt_next;
            if schedule.dt.is_some() {
                schedule.next = body.next_output;
            }
            let base = state.time_state();
            series.meta["restarted_from"] = json!({
                "file": plan.resumed_from,
                "t": base.t,
                "steps": base.steps,
            });
            if body.columns == series.columns {
                series.replay(body.rows)?;
            } else {
                eprintln!(
                    "warning: the scene's columns differ from the checkpoint's: {} starts at t = {}",
                    series.csv_path.display(),
                    base.t
                );
                let mut row = vec![base.t, base.steps as f64, 0.0, 0.0];
                row.extend((hooks.diagnostics)(state, outputs));
                series.push(row)?;
            }
        }
    }
    (hooks.vtk)(state, outputs)?;
    plan.write(state, dt, &schedule, series, solver, false)?;
    let mut last_written = state.time_state().steps;
    let span = ts.t_end - ts.t_start;
    let tol = 1e-9 * ts.dt;
    let mut failure = monitored;
    while failure.is_none() && state.time_state().t < ts.t_end - tol {
        if let Some(signal) = crate::output::stop_requested() {
            series.interrupted = Some(signal);
            break;
        }
        if outputs
            .stop_after
            .is_some_and(|n| state.time_state().steps >= n)
        {
            series.stopped = true;
            break;
        }
        let (t_before, steps_before) = (state.time_state().t, state.time_state().steps);
        // the last accepted step, which a failed attempt returns to: the output of a run
        // that stops is that state at its time, not a failed Newton iterate or the time of
        // a sub-step (the cost of the failed attempt is kept in the statistics)
        let accepted = state.save();
        let back_to_accepted = |state: &mut P::State| {
            let stats = state.time_state().stats;
            state.restore(&accepted);
            state.time_state_mut().stats = stats;
        };
        let attempt = match &ts.adaptive {
            Some(control) => control
                .step(problem, state, dt, ts.t_end, solver)
                .map(|c| (c.dt, c.dt_next, c.reports))
                .map_err(|e| e.to_string()),
            None => {
                let rest = ts.t_end - t_before;
                let k = if rest < dt - tol { rest } else { dt };
                stepper::step(problem, state, k, solver)
                    .map(|r| (k, dt, r))
                    .map_err(|e| e.to_string())
            }
        };
        let (k, next, reports) = match attempt {
            Ok(a) => a,
            Err(e) => {
                failure = Some(format!(
                    "step {} from t = {t_before} (dt = {dt:.3e}) failed: {e}",
                    steps_before + 1
                ));
                back_to_accepted(state);
                break;
            }
        };
        let base = state.time_state_mut();
        if ts.adaptive.is_none() {
            // fixed steps: tⁿ = t₀ + n Δt, not the sum of the Δt (which drifts by round-off)
            let on_grid = (ts.t_start + base.steps as f64 * ts.dt).min(ts.t_end);
            if (base.t - on_grid).abs() <= tol {
                base.t = on_grid;
            }
        }
        if (base.t - ts.t_end).abs() <= tol {
            base.t = ts.t_end;
        }
        let (t, steps) = (base.t, base.steps);
        if !(hooks.finite)(state) {
            failure = Some(format!(
                "step {steps} to t = {t} gave a non-finite state (NaN or Inf)"
            ));
            back_to_accepted(state);
            break;
        }
        dt = next;
        let iters: usize = reports.iter().map(|r| r.iterations).sum();
        let mut row = vec![t, steps as f64, k, iters as f64];
        row.extend((hooks.diagnostics)(state, outputs));
        series.push(row)?;
        if schedule.due(t, steps, tol) {
            (hooks.vtk)(state, outputs)?;
            plan.write(state, dt, &schedule, series, solver, false)?;
            last_written = steps;
        }
        if let Some(reason) = (hooks.check)(state, outputs) {
            failure = Some(reason);
        }
        pb.set_position((1000.0 * (t - ts.t_start) / span) as u64);
        pb.set_message(format!(
            "t = {t:.4}  step {steps}  dt = {k:.3e}  newton {iters}"
        ));
    }
    // the final (or last good) state is always in the collection, and in the checkpoint
    // with the kept Jacobian (the checkpoints of the output times leave it out: it has
    // 30 to 75 values per unknown; a run continued from one of them, after a hard kill,
    // refactors at once and differs from an unbroken run within Newton's tolerance)
    if last_written != state.time_state().steps {
        (hooks.vtk)(state, outputs)?;
    }
    plan.write(state, dt, &schedule, series, solver, true)?;
    Ok(failure)
}

/// The saved state of a problem's state.
type Saved<P> = <<P as ThetaProblem>::State as Restorable>::Saved;

/// Where a run's checkpoints go and what identifies them.
struct CheckpointPlan {
    path: PathBuf,
    header: Header,
    /// The checkpoint the run started from.
    resumed_from: Option<String>,
}

/// The model as a checkpoint names it: the formulations of the elastic model have other
/// unknowns.
fn model_name(scene: &Scene) -> String {
    match &scene.elastic {
        Some(m) => format!("elastic ({})", m.formulation.name()),
        None => scene.file.physics.model.name().to_string(),
    }
}

impl CheckpointPlan {
    fn new(
        scene: &Scene,
        opts: &RunOptions,
        mesh: &QuadMesh,
        dofs: &DofMap,
        n_passive: Option<usize>,
    ) -> Self {
        let mut fields: Vec<String> = dofs.fields.iter().map(|f| f.name.to_string()).collect();
        if n_passive.is_some() {
            fields.push("phi (passive)".into());
        }
        Self {
            path: opts.out.join(format!("{}.checkpoint", scene.name)),
            header: Header {
                version: checkpoint::VERSION,
                scene: scene.name.clone(),
                model: model_name(scene),
                level: scene.level(),
                mesh: MeshFingerprint::of(mesh),
                fields,
                n_dofs: dofs.n_dofs,
                t: f64::NAN,
                steps: 0,
            },
            resumed_from: match &scene.initial {
                InitialState::Checkpoint(p) => Some(p.display().to_string()),
                _ => None,
            },
        }
    }

    /// Writes the checkpoint of the state (after its row and its VTK step), with the
    /// Jacobian of the kept factorisation if `with_jacobian`.
    fn write<S: Restorable>(
        &self,
        state: &S,
        dt_next: f64,
        schedule: &OutputSchedule,
        series: &TimeSeries,
        solver: &RecordingSolver,
        with_jacobian: bool,
    ) -> Result<(), RunError>
    where
        S::Saved: serde::Serialize,
    {
        let base = state.time_state();
        let header = Header {
            t: base.t,
            steps: base.steps,
            ..self.header.clone()
        };
        let kept = base.kept_operator().filter(|_| with_jacobian);
        let jacobian = kept.and_then(|(k, theta)| {
            solver.last_factored.as_ref().map(|v| KeptJacobian {
                k,
                theta,
                values: v.clone(),
            })
        });
        let body = Body {
            state: state.save(),
            dt_next,
            next_output: schedule.next,
            columns: series.columns.clone(),
            rows: series.rows.clone(),
            jacobian,
        };
        checkpoint::write(&self.path, &header, &body).map_err(io_error(&self.path))
    }
}

/// The body of the checkpoint to start from, checked against the built state.
fn resume_body<S: Restorable>(
    scene: &Scene,
    resume: Option<(&Path, &checkpoint::Loaded)>,
    plan: &CheckpointPlan,
    state: &S,
) -> Result<Option<Body<S::Saved>>, RunError>
where
    S::Saved: checkpoint::SavedState,
{
    let Some((path, loaded)) = resume else {
        return Ok(None);
    };
    let bad = |e: String| RunError::Setup {
        scene: scene.source.clone(),
        message: format!("initial.file: {}: {e}", path.display()),
    };
    let body = loaded.body::<S::Saved>().map_err(bad)?;
    let n_passive = plan
        .header
        .fields
        .last()
        .filter(|f| f.as_str() == "phi (passive)")
        .map(|_| state.time_state().dofs().n_q2_nodes);
    checkpoint::check_state(
        &loaded.header,
        &body,
        &plan.header.fields,
        state.time_state().disc.n_dofs(),
        n_passive,
    )
    .map_err(bad)?;
    Ok(Some(body))
}

/// Puts a checkpoint's state into a freshly started one, with the factorisation of the
/// Jacobian Newton kept (the same matrix factored again: the same Newton iterates follow).
fn resume_state<S: Restorable>(
    state: &mut S,
    saved: S::Saved,
    jacobian: Option<KeptJacobian>,
    solver: &mut RecordingSolver,
    plan: &CheckpointPlan,
) -> Result<(), RunError> {
    state.restore(&saved);
    if let Some(j) = jacobian {
        let base = state.time_state_mut();
        let mut m = base.assembler().new_matrix();
        if m.values.len() != j.values.len() {
            return Err(RunError::Setup {
                scene: plan.resumed_from.clone().unwrap_or_default(),
                message: format!(
                    "the kept Jacobian has {} entries, the scene's pattern {}",
                    j.values.len(),
                    m.values.len()
                ),
            });
        }
        m.values = j.values;
        let start = Instant::now();
        solver.factor(&m).map_err(|e| RunError::Setup {
            scene: plan.resumed_from.clone().unwrap_or_default(),
            message: format!("the kept Jacobian cannot be factored: {e}"),
        })?;
        base.stats.factorisations += 1;
        base.stats.factor_s += start.elapsed().as_secs_f64();
        base.resume_factorisation((j.k, j.theta));
    }
    Ok(())
}

/// Probe points must lie in the refined mesh: checked before the output folder is made and
/// anything is solved.
fn check_points(scene: &Scene, mesh: &QuadMesh) -> Result<(), RunError> {
    for (i, d) in scene.diagnostics.iter().enumerate() {
        let points: Vec<(&str, [f64; 2])> = match d {
            Diagnostic::PressureDifference { from, to, .. } => {
                vec![("from", *from), ("to", *to)]
            }
            Diagnostic::Probe { at, .. } => vec![("at", *at)],
            _ => vec![],
        };
        for (key, p) in points {
            if !(0..mesh.n_cells()).any(|c| probe::locate_in_cell(mesh, c, p).is_some()) {
                return Err(RunError::Setup {
                    scene: scene.source.clone(),
                    message: format!("diagnostics[{i}].{key}: the point {p:?} is outside the mesh"),
                });
            }
        }
    }
    Ok(())
}

/// Runs `scene` at its level (after overrides), writing into `opts.out`.
pub fn run(scene: &Scene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    run_until(scene, opts, None, None)
}

/// [`run`] with `monitor` checking the level set after every step (the solid and
/// transport models; a flow model has none and runs as [`run`]): the first message it
/// returns ends the run as a failure, at the time of that step.
pub fn run_monitored(
    scene: &Scene,
    opts: &RunOptions,
    monitor: LevelSetMonitor,
) -> Result<RunSummary, RunError> {
    run_until(scene, opts, None, Some(monitor))
}

/// [`run`], ended after `steps` steps as a stop signal ends it (files finished, checkpoint
/// written; the JSON status is "stopped"): a run stopped half-way, to be continued from its
/// checkpoint.
pub fn run_stopping_after(
    scene: &Scene,
    opts: &RunOptions,
    steps: usize,
) -> Result<RunSummary, RunError> {
    run_until(scene, opts, Some(steps), None)
}

fn run_until(
    scene: &Scene,
    opts: &RunOptions,
    stop_after: Option<usize>,
    monitor: Option<LevelSetMonitor>,
) -> Result<RunSummary, RunError> {
    let start = Instant::now();
    let mesh = scene.coarse_mesh.refined(scene.level());
    mesh.check_periodic().map_err(|e| RunError::Setup {
        scene: scene.source.clone(),
        message: format!("mesh.periodic: at level {}: {e}", scene.level()),
    })?;
    check_points(scene, &mesh)?;
    // a checkpoint to start from is checked against the scene before the folder is touched
    let resume = match &scene.initial {
        InitialState::Checkpoint(path) => {
            let bad = |e: String| RunError::Setup {
                scene: scene.source.clone(),
                message: format!("initial.file: {}: {e}", path.display()),
            };
            let loaded = checkpoint::read(path).map_err(bad)?;
            checkpoint::check_scene(
                &loaded.header,
                &model_name(scene),
                scene.level(),
                &MeshFingerprint::of(&mesh),
            )
            .map_err(bad)?;
            Some((path.as_path(), loaded))
        }
        _ => None,
    };
    crate::output::prepare_out_dir(
        &opts.out,
        &scene.name,
        scene.path.as_deref(),
        resume.as_ref().map(|(p, _)| *p),
    )
    .map_err(|message| RunError::Setup {
        scene: scene.source.clone(),
        message,
    })?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let resume = resume.as_ref().map(|(p, l)| (*p, l));
    let mut outputs = Outputs::new(scene, &mesh, opts)?;
    outputs.stop_after = stop_after;
    outputs.monitor = monitor;
    let pb = progress_bar(scene, opts);
    let summary = match (&scene.elastic, &scene.transport, &scene.time) {
        (Some(model), _, Some(ts)) => {
            run_elastic(scene, model, ts, &mesh, &mut outputs, &pb, opts, resume)
        }
        (_, Some(model), Some(ts)) => {
            run_transport(scene, model, ts, &mesh, &mut outputs, &pb, opts, resume)
        }
        (None, None, Some(ts)) => run_flow(scene, ts, &mesh, &mut outputs, &pb, opts, resume),
        (None, None, None) => run_steady(scene, &mesh, &mut outputs, &pb, opts),
        _ => unreachable!("the scene check requires [time] for the solid models"),
    };
    pb.finish_and_clear();
    let (failure, ndof, counters, series) = summary?;
    conclude(&series, &outputs, failure, ndof, counters, start)
}

/// A run's end: the failure (if any), unknowns, (steps, t, statistics), the series.
type RunEnd = (Option<String>, usize, (usize, f64, SolveStats), TimeSeries);

/// The steady scene: one Newton solve, one VTK file, the diagnostics once.
fn run_steady(
    scene: &Scene,
    mesh: &QuadMesh,
    outputs: &mut Outputs,
    pb: &indicatif::ProgressBar,
    opts: &RunOptions,
) -> Result<RunEnd, RunError> {
    let data = boundary_data(scene);
    let force = body_force(scene);
    let force_at_0 = force.as_ref().map(|f| move |p: [f64; 2]| f(p, 0.0));
    let steady = SteadyFlow {
        forcing: force_at_0.as_ref().map(|f| f as &Forcing),
        ..steady_flow(scene, &data, 0.0, opts)
    };
    let (disc, mut x) = steady.discretise(mesh).map_err(HarnessError::from)?;
    let ndof = disc.n_dofs();
    let mut series = TimeSeries::create(&opts.out, scene, ndof)?;
    let mut solver = make_solver(&scene.file.newton.linear_solver, disc.dofs())?;
    pb.set_message("steady Newton solve");
    let (failure, rep) = match steady.solve_on(&disc, &mut x, solver.as_mut()) {
        Ok(rep) => (None, rep),
        Err(e) => (
            Some(format!("steady solve failed: {e}")),
            e.report().cloned().unwrap_or_default(),
        ),
    };
    if failure.is_none() {
        let force = |part: usize| Some((0.0, steady.force(&disc, &x, part)));
        let mut row = vec![0.0, 0.0, 0.0, rep.iterations as f64];
        row.extend(outputs.diagnostics(&StateView {
            dofs: disc.dofs(),
            x: &x,
            t: 0.0,
            force: &force,
            shape: None,
            solids: None,
            level_set: None,
            pressure: None,
        }));
        series.push(row)?;
        outputs.vtk(&VtkView {
            dofs: disc.dofs(),
            x: &x,
            t: 0.0,
            phi: None,
            pressure: None,
        })?;
    }
    series.interrupted = crate::output::stop_requested();
    let mut stats = SolveStats::default();
    stats.add(&rep);
    stats.assemble_s += disc.setup_s;
    Ok((failure, ndof, (0, 0.0, stats), series))
}

/// The steady flow of the scene with its boundary data at time `t`.
fn steady_flow<'a>(
    scene: &'a Scene,
    data: &'a [Option<Data>],
    t: f64,
    opts: &RunOptions,
) -> SteadyFlow<'a> {
    let physics = &scene.file.physics;
    SteadyFlow {
        nu: scene.nu,
        convection: physics.model == Model::NavierStokes,
        viscous: physics.viscous,
        forcing: None,
        boundary: velocity_bcs(scene, data),
        time: t,
        quadrature: 3,
        newton: newton_settings(scene, opts),
    }
}

/// The unsteady flow models (Stokes, Navier–Stokes).
#[allow(clippy::too_many_arguments)]
fn run_flow(
    scene: &Scene,
    ts: &TimeStepping,
    mesh: &QuadMesh,
    outputs: &mut Outputs,
    pb: &indicatif::ProgressBar,
    opts: &RunOptions,
    resume: Option<(&Path, &checkpoint::Loaded)>,
) -> Result<RunEnd, RunError> {
    let physics = &scene.file.physics;
    let data = boundary_data(scene);
    let force = body_force(scene);
    let flow = UnsteadyFlow {
        // kinematic form: ρ is applied to the reported pressures and forces
        rho: 1.0,
        nu: scene.nu,
        convection: physics.model == Model::NavierStokes,
        viscous: physics.viscous,
        forcing: force.as_ref().map(|f| f.as_ref() as &SpaceTimeVector),
        boundary: velocity_bcs(scene, &data),
        scheme: ts.scheme,
        quadrature: 3,
        newton: newton_settings(scene, opts),
        discontinuities: ts.discontinuities.clone(),
    };
    let t0 = ts.t_start;
    let initial = |p: [f64; 2]| match &scene.initial {
        InitialState::Formula(u) => u.eval(p, t0),
        _ => [0.0, 0.0],
    };
    let mut state = flow.start(mesh, &initial, t0).map_err(HarnessError::from)?;
    let ndof = state.disc.n_dofs();
    let mut series = TimeSeries::create(&opts.out, scene, ndof)?;
    let mut solver = make_solver(&scene.file.newton.linear_solver, state.dofs())?;
    let plan = CheckpointPlan::new(scene, opts, mesh, state.dofs(), None);
    let resume = resume_body(scene, resume, &plan, &state)?;
    if let (InitialState::Steady { continuation }, None) = (&scene.initial, &resume) {
        // a one-off solve with the scene's tolerances, through the continuation's
        // viscosities to the scene's: chord steps while they contract by the scene's
        // `jacobian-reuse`, exact Newton if that is 0; no Krylov. A chord step costs one
        // triangular solve and one residual, a factorisation about twenty triangular solves
        // (`suites::dfg_2d2::STEADY_JACOBIAN`); the dfg-2d2 scene's start at level 3 with
        // `faer32+sc` takes 7 factorisations and 18 chord steps, 2 of them discarded,
        // instead of 14 factorisations: 6.4 s instead of 12.5 s
        pb.set_message("steady initial state");
        let force_at_t0 = force.as_ref().map(|f| move |p: [f64; 2]| f(p, t0));
        let steady = SteadyFlow {
            newton: NewtonSettings {
                jacobian: chord_steps_or_exact(scene.file.newton.jacobian_reuse),
                ..newton_settings(scene, opts)
            },
            forcing: force_at_t0.as_ref().map(|f| f as &Forcing),
            ..steady_flow(scene, &data, t0, opts)
        };
        let (disc, mut x) = steady.discretise(mesh).map_err(HarnessError::from)?;
        for &nu in continuation.iter().chain([&scene.nu]) {
            let at_nu = SteadyFlow {
                nu,
                boundary: velocity_bcs(scene, &data),
                newton: steady.newton.clone(),
                ..steady
            };
            if let Err(e) = at_nu.solve_on(&disc, &mut x, solver.as_mut()) {
                let failure =
                    format!("the steady initial state could not be solved (at ν = {nu}): {e}");
                return Ok((Some(failure), ndof, (0, t0, state.stats), series));
            }
        }
        disc.dofs()
            .copy_fields_into(&x, state.disc.dofs(), &mut state.x);
    }
    state.extrapolation_degree = scene.file.newton.extrapolate;
    let diagnostics = |s: &eulerfsi::time::stepper::TimeState, o: &Outputs| {
        let force = |part: usize| {
            flow.force(s, part)
                .or_else(|| Some((s.t, flow.steady_force(s, part))))
        };
        o.diagnostics(&StateView {
            dofs: s.dofs(),
            x: &s.x,
            t: s.t,
            force: &force,
            shape: None,
            solids: None,
            level_set: None,
            pressure: None,
        })
    };
    let vtk = |s: &eulerfsi::time::stepper::TimeState, o: &mut Outputs| {
        o.vtk(&VtkView {
            dofs: s.dofs(),
            x: &s.x,
            t: s.t,
            phi: None,
            pressure: None,
        })
    };
    let finite = |s: &eulerfsi::time::stepper::TimeState| s.x.iter().all(|v| v.is_finite());
    let hooks = Hooks {
        diagnostics: &diagnostics,
        vtk: &vtk,
        finite: &finite,
        check: &|_, _| None,
    };
    let failure = time_loop(
        &flow,
        &mut state,
        &hooks,
        ts,
        outputs,
        &mut series,
        solver.as_mut(),
        pb,
        (&plan, resume),
    )?;
    Ok((failure, ndof, (state.steps, state.t, state.stats), series))
}

/// The mesh size h of the smoothing widths: the longest cell edge.
fn mesh_size(mesh: &QuadMesh) -> f64 {
    mesh.edges
        .iter()
        .map(|&[a, b]| {
            let (p, q) = (mesh.vertices[a], mesh.vertices[b]);
            (p[0] - q[0]).hypot(p[1] - q[1])
        })
        .fold(0.0, f64::max)
}

/// The elastic model (SPEC §1), set up as `suites::cylinder_shear` does (so that the
/// built-in `cylinder-shear` scene reproduces `verify area-table`): `thesis` smooths the
/// initial B over ε = epsilon-cells·h, `thesis-sharp` keeps the nodal jump, `blended` uses
/// ε = epsilon-cells·h; h is the longest cell edge of the mesh (2/2^L on [−1, 1]²). Kinematic
/// form: G/ρ goes to the solver and the reported pressures are times ρ.
#[allow(clippy::too_many_arguments)]
fn run_elastic(
    scene: &Scene,
    model: &ElasticModel,
    ts: &TimeStepping,
    mesh: &QuadMesh,
    outputs: &mut Outputs,
    pb: &indicatif::ProgressBar,
    opts: &RunOptions,
    resume: Option<(&Path, &checkpoint::Loaded)>,
) -> Result<RunEnd, RunError> {
    let physics = &scene.file.physics;
    let epsilon = model.epsilon_cells * mesh_size(mesh);
    let (formulation, initial_b_width) =
        model.formulation.setup(epsilon, epsilon, model.relax_time);
    let data = boundary_data(scene);
    let flow = FluidSolidFlow {
        rho: 1.0,
        nu: scene.nu,
        shear_modulus: model.shear_modulus / physics.rho,
        formulation,
        stress_form: model.stress_form,
        b_stabilisation: model.b_stabilisation,
        viscous: physics.viscous,
        boundary: velocity_bcs(scene, &data),
        b_dirichlet: None,
        disks: model.disks.clone(),
        scheme: ts.scheme,
        quadrature: 3,
        newton: newton_settings(scene, opts),
        stabilisation: model.stabilisation,
        reinitialisation: model.reinitialisation,
        reinit_schedule: model.reinit_schedule,
        initial_b_width,
        discontinuities: ts.discontinuities.clone(),
    };
    let radius = model.disks[0].radius;
    let mut state = flow.start(mesh, ts.t_start).map_err(HarnessError::from)?;
    let ndof = state.n_model_dofs();
    let plan = CheckpointPlan::new(scene, opts, mesh, state.dofs(), state.n_passive());
    let resume = resume_body(scene, resume, &plan, &state)?;
    let mut series = TimeSeries::create(&opts.out, scene, ndof)?;
    let mut solver = make_solver(&scene.file.newton.linear_solver, state.dofs())?;
    let wants_shape = scene
        .diagnostics
        .iter()
        .any(|d| matches!(d, Diagnostic::Shape));
    let tracker = solid_tracker(scene, &model.disks);
    let diagnostics = |s: &FluidSolidState, o: &Outputs| {
        let shape = wants_shape
            .then(|| solid_shape(s.mesh(), s.dofs(), s.phi(), radius, INTERFACE_SUBDIVISIONS).0);
        let solids = tracker
            .as_ref()
            .map(|t| t.borrow_mut().measure(s.mesh(), s.dofs(), s.phi()));
        let pressure = |p: [f64; 2]| flow.physical_pressure_at(s, p);
        let level_set = tracker
            .as_ref()
            .map(|_| LevelSetColumns::of(s.mesh(), s.dofs(), s.phi(), s.reinit_stats()));
        o.diagnostics(&StateView {
            dofs: s.dofs(),
            x: &s.base.x,
            t: s.base.t,
            force: &|_| None,
            shape,
            solids,
            level_set,
            pressure: Some(&pressure),
        })
    };
    let vtk = |s: &FluidSolidState, o: &mut Outputs| {
        o.vtk(&VtkView {
            dofs: s.dofs(),
            x: &s.base.x,
            t: s.base.t,
            phi: Some(s.phi()),
            pressure: Some(&flow.physical_pressure(s)),
        })
    };
    let finite = |s: &FluidSolidState| s.is_finite();
    let check = |s: &FluidSolidState, o: &Outputs| {
        o.check(&LevelSetView {
            mesh: s.mesh(),
            dofs: s.dofs(),
            phi: s.phi(),
            t: s.base.t,
            steps: s.base.steps,
        })
    };
    let hooks = Hooks {
        diagnostics: &diagnostics,
        vtk: &vtk,
        finite: &finite,
        check: &check,
    };
    let failure = time_loop(
        &flow,
        &mut state,
        &hooks,
        ts,
        outputs,
        &mut series,
        solver.as_mut(),
        pb,
        (&plan, resume),
    )?;
    let b = &state.base;
    Ok((failure, ndof, (b.steps, b.t, b.stats), series))
}

/// The transport model: φ alone, carried by the scene's `[velocity]`.
#[allow(clippy::too_many_arguments)]
fn run_transport(
    scene: &Scene,
    model: &TransportModel,
    ts: &TimeStepping,
    mesh: &QuadMesh,
    outputs: &mut Outputs,
    pb: &indicatif::ProgressBar,
    opts: &RunOptions,
    resume: Option<(&Path, &checkpoint::Loaded)>,
) -> Result<RunEnd, RunError> {
    let velocity = model.velocity.clone();
    let u = move |p: [f64; 2], t: f64| velocity.eval(p, t);
    let problem = TransportProblem {
        velocity: &u,
        disks: model.disks.clone(),
        scheme: ts.scheme,
        stabilisation: model.stabilisation,
        reinitialisation: model.reinitialisation,
        reinit_schedule: model.reinit_schedule,
        quadrature: 4,
        newton: newton_settings(scene, opts),
    };
    let radius = model.disks[0].radius;
    let mut state = problem
        .start(mesh, ts.t_start)
        .map_err(HarnessError::from)?;
    let ndof = state.base.disc.n_dofs();
    let plan = CheckpointPlan::new(scene, opts, mesh, state.base.dofs(), None);
    let resume = resume_body(scene, resume, &plan, &state)?;
    let mut series = TimeSeries::create(&opts.out, scene, ndof)?;
    let mut solver = make_solver(&scene.file.newton.linear_solver, state.base.dofs())?;
    let tracker = solid_tracker(scene, &model.disks);
    let diagnostics = |s: &TransportState, o: &Outputs| {
        let shape = solid_shape(
            o.mesh,
            s.base.dofs(),
            s.phi(),
            radius,
            INTERFACE_SUBDIVISIONS,
        )
        .0;
        let solids = tracker
            .as_ref()
            .map(|t| t.borrow_mut().measure(o.mesh, s.base.dofs(), s.phi()));
        let level_set = tracker
            .as_ref()
            .map(|_| LevelSetColumns::of(o.mesh, s.base.dofs(), s.phi(), s.reinitialiser.stats));
        o.diagnostics(&StateView {
            dofs: s.base.dofs(),
            x: &s.base.x,
            t: s.base.t,
            force: &|_| None,
            shape: Some(shape),
            solids,
            level_set,
            pressure: None,
        })
    };
    let vtk = |s: &TransportState, o: &mut Outputs| {
        o.vtk(&VtkView {
            dofs: s.base.dofs(),
            x: &s.base.x,
            t: s.base.t,
            phi: Some(s.phi()),
            pressure: None,
        })
    };
    let finite = |s: &TransportState| s.base.x.iter().all(|v| v.is_finite());
    let check = |s: &TransportState, o: &Outputs| {
        o.check(&LevelSetView {
            mesh: o.mesh,
            dofs: s.base.dofs(),
            phi: s.phi(),
            t: s.base.t,
            steps: s.base.steps,
        })
    };
    let hooks = Hooks {
        diagnostics: &diagnostics,
        vtk: &vtk,
        finite: &finite,
        check: &check,
    };
    let failure = time_loop(
        &problem,
        &mut state,
        &hooks,
        ts,
        outputs,
        &mut series,
        solver.as_mut(),
        pb,
        (&plan, resume),
    )?;
    let b = &state.base;
    Ok((failure, ndof, (b.steps, b.t, b.stats), series))
}
