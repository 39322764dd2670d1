//! Suite `stability-map`: where the methods fail. A grid of runs of the scenes
//! `cylinder-shear` (thesis §4.1) and `two-balls-shear` (thesis §4.2.2, SPEC §4) over the
//! time step Δt, the shear modulus G (G = 0: the control run without elastic stress), the
//! wall speed, the level, the formulation (SPEC §1) and the reinitialisation (thesis §3.3).
//!
//! Every cell is one run of the built-in scene with overrides (the same set-up as
//! `eulerfsi run`), watched after every `check_every` steps by a monitor of the level set
//! that stops the run at the first failed check, so a cell that has failed costs nothing
//! more. A cell records the time it reached and why it stopped:
//!
//! * `newton`: a step Newton could not solve (Δt is the swept parameter and is not cut);
//! * `non-finite`: a step left NaN or Inf in the state;
//! * `curves`: the interface broke: not one outer closed curve per solid, a hole, or a
//!   piece entering from the boundary (thesis §4.2.2's "intrusions");
//! * `area`: a solid's area changed by more than [`MAX_AREA_CHANGE_PCT`] against its own
//!   initial (discrete) area;
//! * `grad-phi`: |∇φ| on the interface left [`GRAD_PHI_BAND`] (the level set is no longer
//!   near a distance there).
//!
//! The cells are independent: `eulerfsi sweep plan stability-map` prints one command per
//! cell (each writes its own JSON, a one-row result of this suite), `eulerfsi sweep run`
//! runs them as child processes, `eulerfsi sweep merge` (or `report --with`) joins them.

use std::cell::RefCell;
use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};
use std::time::Instant;

use eulerfsi::solid::interface::{count_curves, interface_gradient_range, interface_polylines};
use eulerfsi::solid::solids::SolidTracker;
use serde::Serialize;
use serde_json::{json, Value};

use super::suite::{Profile, ReportPlan, Suite, SuiteOptions};
use crate::common::{HarnessError, Levels};
use crate::plots::PlotFile;
use crate::results::{Bound, Row, SuiteResult};
use crate::scene::run::{run_monitored, LevelSetView, RunOptions};

pub mod render;

/// The suite's name (and the `sweep` commands').
pub const NAME: &str = "stability-map";

/// The largest change of a solid's area, in per cent of its initial area, of a good run.
pub const MAX_AREA_CHANGE_PCT: f64 = 1.0;

/// The band of |∇φ| on the interface of a good run (a signed distance has 1).
pub const GRAD_PHI_BAND: [f64; 2] = [0.5, 2.0];

/// Sub-grid of a cut cell for the interface curves of the monitor (as the diagnostics).
const SUBDIVISIONS: usize = 4;

/// The scenes of the map.
pub const SCENES: [&str; 2] = ["cylinder-shear", "two-balls-shear"];

/// The reinitialisations by today's scene names (`[level-set] reinitialisation`); a name is
/// handed to the scene as it is, so every name the scene files accept works here.
pub const REINITIALISATIONS: [&str; 4] = ["none", "brute-force", "implicit", "clipping"];

/// The formulations (SPEC §1).
pub const FORMULATIONS: [&str; 3] = ["thesis", "thesis-sharp", "blended"];

/// One cell of the grid: one run of a scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    pub scene: String,
    pub dt: f64,
    #[serde(rename = "G")]
    pub shear_modulus: f64,
    pub v_wall: f64,
    pub level: usize,
    pub formulation: String,
    pub reinit: String,
    /// The end time (default: the scene's, 12 for cylinder-shear, 10 for two-balls-shear).
    pub t_end: f64,
    /// The monitor checks after every this many steps (and at the end).
    pub check_every: usize,
}

/// The default end time of a scene of the map.
pub fn scene_t_end(scene: &str) -> f64 {
    if scene == "two-balls-shear" {
        10.0
    } else {
        12.0
    }
}

impl Cell {
    /// The scene overrides of the cell (`eulerfsi run --set` syntax).
    pub fn sets(&self) -> Vec<String> {
        vec![
            format!("level={}", self.level),
            format!("time.dt={:?}", self.dt),
            format!("time.t-end={:?}", self.t_end),
            format!("physics.shear-modulus={:?}", self.shear_modulus),
            format!("physics.formulation=\"{}\"", self.formulation),
            format!("parameters.U={:?}", self.v_wall),
            format!("level-set.reinitialisation=\"{}\"", self.reinit),
            "output.vtk=false".into(),
        ]
    }

    /// The arguments of `eulerfsi sweep cell stability-map` for this cell.
    pub fn args(&self, json: &Path) -> Vec<String> {
        vec![
            "sweep".into(),
            "cell".into(),
            NAME.into(),
            "--scene".into(),
            self.scene.clone(),
            "--dt".into(),
            format!("{:?}", self.dt),
            "--G".into(),
            format!("{:?}", self.shear_modulus),
            "--v-wall".into(),
            format!("{:?}", self.v_wall),
            "--level".into(),
            self.level.to_string(),
            "--formulation".into(),
            self.formulation.clone(),
            "--reinit".into(),
            self.reinit.clone(),
            "--t-end".into(),
            format!("{:?}", self.t_end),
            "--check-every".into(),
            self.check_every.to_string(),
            "--json".into(),
            json.display().to_string(),
        ]
    }

    /// A file name that identifies the cell (the same cell, the same name: `sweep run`
    /// skips the cells whose file exists).
    pub fn file_stem(&self) -> String {
        format!(
            "cell-{}-L{}-{}-{}-G{}-v{}-dt{}",
            self.scene,
            self.level,
            self.formulation,
            self.reinit,
            self.shear_modulus,
            self.v_wall,
            self.dt
        )
    }

    /// Checks the values (bad input is a one-line error naming the option).
    pub fn check(&self) -> Result<(), String> {
        if !SCENES.contains(&self.scene.as_str()) {
            return Err(format!(
                "--scene: unknown scene `{}`; expected {}",
                self.scene,
                SCENES.join(" or ")
            ));
        }
        let positive = |name: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(format!("--{name}: must be positive, got {v}"))
            }
        };
        positive("dt", self.dt)?;
        positive("t-end", self.t_end)?;
        if !(self.shear_modulus >= 0.0 && self.shear_modulus.is_finite()) {
            return Err(format!(
                "--G: must be ≥ 0 (0: the control run), got {}",
                self.shear_modulus
            ));
        }
        if !self.v_wall.is_finite() {
            return Err(format!("--v-wall: must be finite, got {}", self.v_wall));
        }
        if !(1..=8).contains(&self.level) {
            return Err(format!("--level: expected 1..=8, got {}", self.level));
        }
        if !FORMULATIONS.contains(&self.formulation.as_str()) {
            return Err(format!(
                "--formulation: unknown formulation `{}`; expected {}",
                self.formulation,
                FORMULATIONS.join(", ")
            ));
        }
        if self.check_every == 0 {
            return Err("--check-every: must be at least 1".into());
        }
        // the reinitialisation is the scene's to check (new names just work)
        Ok(())
    }
}

/// The grid of one scene: the Cartesian product of the lists.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneGrid {
    pub scene: String,
    pub dts: Vec<f64>,
    pub shear_moduli: Vec<f64>,
    pub v_walls: Vec<f64>,
    pub levels: Vec<usize>,
    pub formulations: Vec<String>,
    pub reinits: Vec<String>,
    pub t_end: f64,
    pub check_every: usize,
}

/// The grid of the map: one product per scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub scenes: Vec<SceneGrid>,
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// Overrides of the grid's lists (empty or `None`: keep the profile's).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GridOverrides {
    pub scenes: Vec<String>,
    pub dts: Vec<f64>,
    pub shear_moduli: Vec<f64>,
    pub v_walls: Vec<f64>,
    pub levels: Vec<usize>,
    pub formulations: Vec<String>,
    pub reinits: Vec<String>,
    pub t_end: Option<f64>,
    pub check_every: Option<usize>,
}

impl Grid {
    /// The profile's grid. Quick (≲ 1 minute, level 2): cylinder-shear over Δt × v_wall for
    /// two formulations with the G = 0 control, and two-balls-shear with two
    /// reinitialisations. Nightly: cylinder-shear at levels 3–4 over four Δt and four wall
    /// speeds, every formulation, G ∈ {0, 4}, with and without brute-force redistancing;
    /// two-balls-shear at level 3 with every reinitialisation.
    pub fn of(profile: Profile) -> Self {
        let scene = |name: &str,
                     dts: &[f64],
                     gs: &[f64],
                     vs: &[f64],
                     levels: &[usize],
                     fs: &[&str],
                     rs: &[&str]| SceneGrid {
            scene: name.into(),
            dts: dts.to_vec(),
            shear_moduli: gs.to_vec(),
            v_walls: vs.to_vec(),
            levels: levels.to_vec(),
            formulations: strings(fs),
            reinits: strings(rs),
            t_end: scene_t_end(name),
            check_every: 1,
        };
        match profile {
            Profile::Quick => Self {
                scenes: vec![
                    scene(
                        "cylinder-shear",
                        &[0.1, 0.4],
                        &[0.0, 4.0],
                        &[0.5, 2.0],
                        &[2],
                        &["thesis", "blended"],
                        &["none"],
                    ),
                    scene(
                        "two-balls-shear",
                        &[0.2],
                        &[4.0],
                        &[0.5],
                        &[2],
                        &["thesis"],
                        &["none", "clipping"],
                    ),
                ],
            },
            Profile::Nightly => Self {
                scenes: vec![
                    scene(
                        "cylinder-shear",
                        &[0.05, 0.1, 0.2, 0.4],
                        &[0.0, 4.0],
                        &[0.25, 0.5, 1.0, 2.0],
                        &[3, 4],
                        &FORMULATIONS,
                        &["none", "brute-force"],
                    ),
                    scene(
                        "two-balls-shear",
                        &[0.05, 0.1, 0.2],
                        &[4.0],
                        &[0.5],
                        &[3],
                        &["thesis", "blended"],
                        &REINITIALISATIONS,
                    ),
                ],
            },
        }
    }

    /// The grid with the overrides applied to every scene's lists (`scenes`: keep only
    /// those, in the order given; a scene not in the profile gets the first scene's lists).
    pub fn with(mut self, o: &GridOverrides) -> Self {
        if !o.scenes.is_empty() {
            let template = self.scenes[0].clone();
            self.scenes = o
                .scenes
                .iter()
                .map(|name| {
                    self.scenes
                        .iter()
                        .find(|g| &g.scene == name)
                        .cloned()
                        .unwrap_or_else(|| SceneGrid {
                            scene: name.clone(),
                            t_end: scene_t_end(name),
                            ..template.clone()
                        })
                })
                .collect();
        }
        for g in &mut self.scenes {
            if !o.dts.is_empty() {
                g.dts = o.dts.clone();
            }
            if !o.shear_moduli.is_empty() {
                g.shear_moduli = o.shear_moduli.clone();
            }
            if !o.v_walls.is_empty() {
                g.v_walls = o.v_walls.clone();
            }
            if !o.levels.is_empty() {
                g.levels = o.levels.clone();
            }
            if !o.formulations.is_empty() {
                g.formulations = o.formulations.clone();
            }
            if !o.reinits.is_empty() {
                g.reinits = o.reinits.clone();
            }
            if let Some(t) = o.t_end {
                g.t_end = t;
            }
            if let Some(k) = o.check_every {
                g.check_every = k;
            }
        }
        self
    }

    /// Every cell, cheapest levels first (so that a map run in the background fills in
    /// from the coarse levels).
    pub fn cells(&self) -> Vec<Cell> {
        let mut out = Vec::new();
        for g in &self.scenes {
            for &level in &g.levels {
                for f in &g.formulations {
                    for r in &g.reinits {
                        for &shear_modulus in &g.shear_moduli {
                            for &v_wall in &g.v_walls {
                                for &dt in &g.dts {
                                    out.push(Cell {
                                        scene: g.scene.clone(),
                                        dt,
                                        shear_modulus,
                                        v_wall,
                                        level,
                                        formulation: f.clone(),
                                        reinit: r.clone(),
                                        t_end: g.t_end,
                                        check_every: g.check_every,
                                    });
                                }
                            }
                        }
                    }
                }
            }
        }
        out.sort_by_key(|c| c.level);
        out
    }
}

/// Why a cell stopped early (the `reason` column; the `failure` text says more).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    Newton,
    NonFinite,
    Curves,
    Area,
    GradPhi,
    /// The scene could not be set up with the cell's values (e.g. a reinitialisation name
    /// the scene does not know): the cell did not run.
    Setup,
    /// The cell's process ended without writing its result (`sweep run`).
    Crashed,
}

impl Reason {
    pub fn code(self) -> &'static str {
        match self {
            Reason::Newton => "newton",
            Reason::NonFinite => "non-finite",
            Reason::Curves => "curves",
            Reason::Area => "area",
            Reason::GradPhi => "grad-phi",
            Reason::Setup => "setup",
            Reason::Crashed => "crashed",
        }
    }
}

/// What a cell's monitor found at its worst, and the first failed check.
#[derive(Debug, Clone, Default)]
struct Watch {
    initial_areas: Vec<f64>,
    max_area_change_pct: f64,
    grad_phi: Option<(f64, f64)>,
    failed: Option<(Reason, String)>,
}

/// One cell's row (the swept parameters by name, `t_reached`, `failure`, `wall_s`).
#[derive(Debug, Clone, Serialize)]
pub struct CellRow {
    #[serde(flatten)]
    pub cell: Cell,
    pub t_reached: f64,
    /// Empty when the run reached `t_end`.
    pub failure: String,
    /// The failure's kind ([`Reason::code`]); empty when the run reached `t_end`.
    pub reason: String,
    pub wall_s: f64,
    pub steps: usize,
    pub ndof: usize,
    /// The worst solid's largest area change over the checks, per cent.
    pub max_area_change_pct: f64,
    /// The extremes of |∇φ| on the interface over the checks.
    pub grad_phi_min: f64,
    pub grad_phi_max: f64,
}

/// Runs one cell. A cell that fails is a result (its row says why), not an error; an error
/// is a cell that could not be set up from the values given.
pub fn run_cell(cell: &Cell, verbose: bool) -> Result<CellRow, HarnessError> {
    cell.check().map_err(HarnessError::Other)?;
    let started = Instant::now();
    let scene = crate::scene::resolve(&cell.scene, &cell.sets())
        .map_err(|e| HarnessError::Other(e.to_string()))?;
    let disks = scene.disks().to_vec();
    let watch = RefCell::new(Watch::default());
    let tracker = RefCell::new(SolidTracker::new(&disks, SUBDIVISIONS));
    let monitor = |v: &LevelSetView| -> Option<String> {
        let last_step = (v.t - cell.t_end).abs() <= 1e-9 * cell.dt;
        if !v.steps.is_multiple_of(cell.check_every) && !last_step {
            return None;
        }
        let mut w = watch.borrow_mut();
        let mut failed: Vec<(Reason, String)> = Vec::new();
        // the interface: one outer curve per solid, no hole, nothing from the boundary
        let lines = interface_polylines(v.mesh, v.dofs, v.phi, SUBDIVISIONS);
        let counts = count_curves(&lines);
        if counts.outer != disks.len() || counts.holes > 0 || counts.open > 0 {
            failed.push((
                Reason::Curves,
                format!(
                    "the interface has {} closed curve(s) around solid, {} hole(s), {} piece(s) \
                     from the boundary for {} solid(s)",
                    counts.outer,
                    counts.holes,
                    counts.open,
                    disks.len()
                ),
            ));
        }
        // each solid's area against its own initial one
        let solids = tracker.borrow_mut().measure(v.mesh, v.dofs, v.phi);
        let areas: Vec<f64> = solids
            .parts
            .iter()
            .map(|p| p.map_or(f64::NAN, |p| p.area))
            .collect();
        if w.initial_areas.is_empty() {
            w.initial_areas = areas.clone();
        }
        let mut worst = (0.0f64, 0usize);
        for (i, (a, a0)) in areas.iter().zip(&w.initial_areas).enumerate() {
            let change = 100.0 * (a - a0).abs() / a0;
            // a solid without its own curve (merged or lost) has lost its area
            let change = if change.is_finite() { change } else { 100.0 };
            if change > worst.0 {
                worst = (change, i);
            }
        }
        w.max_area_change_pct = w.max_area_change_pct.max(worst.0);
        if worst.0 > MAX_AREA_CHANGE_PCT {
            failed.push((
                Reason::Area,
                format!(
                    "solid {} changed its area by {:.3} % (> {MAX_AREA_CHANGE_PCT} %)",
                    worst.1 + 1,
                    worst.0
                ),
            ));
        }
        if let Some((lo, hi)) = interface_gradient_range(v.mesh, v.dofs, v.phi, SUBDIVISIONS) {
            w.grad_phi = Some(match w.grad_phi {
                None => (lo, hi),
                Some((a, b)) => (a.min(lo), b.max(hi)),
            });
            if lo < GRAD_PHI_BAND[0] || hi > GRAD_PHI_BAND[1] {
                failed.push((
                    Reason::GradPhi,
                    format!(
                        "|∇φ| on the interface in [{lo:.3}, {hi:.3}], outside [{}, {}]",
                        GRAD_PHI_BAND[0], GRAD_PHI_BAND[1]
                    ),
                ));
            }
        }
        let first = failed.first()?.0;
        let text = failed
            .iter()
            .map(|(_, m)| m.as_str())
            .collect::<Vec<_>>()
            .join("; ");
        let message = format!(
            "{}: at t = {:.4} (step {}): {text}",
            first.code(),
            v.t,
            v.steps
        );
        w.failed = Some((first, message.clone()));
        Some(message)
    };
    let out = std::env::temp_dir().join(format!(
        "eulerfsi-{}-{}-{}",
        NAME,
        cell.file_stem(),
        std::process::id()
    ));
    let summary = run_monitored(
        &scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
            verbose,
        },
        &monitor,
    );
    let _ = std::fs::remove_dir_all(&out);
    let summary = summary?;
    let w = watch.into_inner();
    let (reason, failure) = match (&w.failed, &summary.failure) {
        (Some((r, m)), _) => (r.code(), m.clone()),
        (None, Some(f)) if f.contains("non-finite") => {
            (Reason::NonFinite.code(), format!("non-finite: {f}"))
        }
        (None, Some(f)) => (
            Reason::Newton.code(),
            format!("newton: at Δt = {} (the swept step, not cut): {f}", cell.dt),
        ),
        (None, None) => ("", String::new()),
    };
    let (gmin, gmax) = w.grad_phi.unwrap_or((f64::NAN, f64::NAN));
    Ok(CellRow {
        cell: cell.clone(),
        t_reached: summary.t,
        failure,
        reason: reason.into(),
        wall_s: started.elapsed().as_secs_f64(),
        steps: summary.steps,
        ndof: summary.ndof,
        max_area_change_pct: w.max_area_change_pct,
        grad_phi_min: gmin,
        grad_phi_max: gmax,
    })
}

/// The row of a cell that could not be set up (`Reason::Setup`) or whose process ended
/// without a result (`Reason::Crashed`).
pub fn failure_row(cell: &Cell, reason: Reason, message: &str) -> CellRow {
    CellRow {
        cell: cell.clone(),
        t_reached: 0.0,
        failure: format!("{}: {message}", reason.code()),
        reason: reason.code().into(),
        wall_s: 0.0,
        steps: 0,
        ndof: 0,
        max_area_change_pct: f64::NAN,
        grad_phi_min: f64::NAN,
        grad_phi_max: f64::NAN,
    }
}

/// The columns that identify a cell.
pub const KEY_COLUMNS: [&str; 7] = [
    "scene",
    "level",
    "formulation",
    "reinit",
    "G",
    "v_wall",
    "dt",
];

/// A result of this suite with `rows` (and its meta).
pub fn result_of(rows: &[CellRow]) -> SuiteResult {
    let mut r = SuiteResult::new(NAME);
    for row in rows {
        r.push_row(row);
    }
    set_meta(&mut r);
    r
}

fn set_meta(r: &mut SuiteResult) {
    r.meta.insert("key_columns".into(), json!(KEY_COLUMNS));
    r.meta.insert("time_columns".into(), json!(["wall_s"]));
    r.meta.insert(
        "title".into(),
        json!("Stability map: where the formulations and reinitialisations fail"),
    );
    r.meta.insert(
        "description".into(),
        json!(format!(
            "One run per cell of Δt × G × v_wall × level × formulation × reinitialisation on \
             cylinder-shear (T = 12) and two-balls-shear (T = 10), stopped at the first failed \
             check of the level set (after every `check_every` steps): a solid's area changed \
             by more than {MAX_AREA_CHANGE_PCT} % of its initial area (`area`), |∇φ| on the \
             interface outside [{}, {}] (`grad-phi`), the interface not one closed curve per \
             solid (`curves`); or a step Newton could not solve at the cell's Δt (`newton`), \
             or a non-finite state (`non-finite`). `t_reached`: the time of the last step \
             (for a failed check the step that failed it).",
            GRAD_PHI_BAND[0], GRAD_PHI_BAND[1]
        )),
    );
    let ran = r
        .rows
        .iter()
        .filter(|row| row.get("failure").and_then(Value::as_str) == Some(""))
        .count();
    r.summary.insert("cells".into(), json!(r.rows.len()));
    r.summary.insert("cells_ran_to_t_end".into(), json!(ran));
}

/// The key of a row (its swept parameters), for replacing a cell run again.
fn row_key(row: &Row) -> String {
    KEY_COLUMNS
        .iter()
        .map(|k| row.get(*k).map(Value::to_string).unwrap_or_default())
        .collect::<Vec<_>>()
        .join("|")
}

/// Adds the rows of `other` to `into`; a cell in both keeps `other`'s (the later run).
pub fn merge_rows(into: &mut SuiteResult, other: &SuiteResult) {
    for row in &other.rows {
        let key = row_key(row);
        match into.rows.iter_mut().find(|r| row_key(r) == key) {
            Some(r) => *r = row.clone(),
            None => into.rows.push(row.clone()),
        }
    }
    set_meta(into);
}

/// Merges the cell results (one-row `stability-map` JSONs, or merged ones) of the files and
/// directories (every `*.json` in them whose suite is this one) into one result.
pub fn merge_paths(paths: &[PathBuf]) -> Result<SuiteResult, String> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let entries =
                std::fs::read_dir(p).map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
            let mut in_dir: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "json"))
                .collect();
            in_dir.sort();
            files.extend(in_dir);
        } else {
            files.push(p.clone());
        }
    }
    let mut merged = result_of(&[]);
    for f in &files {
        let text =
            std::fs::read_to_string(f).map_err(|e| format!("{}: cannot read: {e}", f.display()))?;
        let r = match SuiteResult::from_json(&text) {
            Ok(r) if r.suite == NAME => r,
            // other JSON in the folder (a merged result of another suite): not a cell
            Ok(_) => continue,
            Err(e) => return Err(format!("{}: not a suite result: {e}", f.display())),
        };
        merge_rows(&mut merged, &r);
    }
    sort_rows(&mut merged);
    Ok(merged)
}

/// Orders the rows by scene, level, formulation, reinitialisation, G, v_wall, Δt.
pub fn sort_rows(r: &mut SuiteResult) {
    let key = |row: &Row| {
        let s = |k: &str| row.get(k).and_then(Value::as_str).unwrap_or("").to_string();
        let n = |k: &str| row.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
        (
            s("scene"),
            n("level"),
            s("formulation"),
            s("reinit"),
            n("G"),
            n("v_wall"),
            n("dt"),
        )
    };
    r.rows.sort_by(|a, b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(ka.2.cmp(&kb.2))
            .then(ka.3.cmp(&kb.3))
            .then(ka.4.total_cmp(&kb.4))
            .then(ka.5.total_cmp(&kb.5))
            .then(ka.6.total_cmp(&kb.6))
    });
}

/// Runs the cells in this process, one after the other, with a progress line.
pub fn run_grid(grid: &Grid, verbose: bool) -> Result<SuiteResult, HarnessError> {
    let cells = grid.cells();
    let mut rows = Vec::with_capacity(cells.len());
    let started = Instant::now();
    for (i, cell) in cells.iter().enumerate() {
        let row = match run_cell(cell, verbose) {
            Ok(r) => r,
            Err(e) => failure_row(cell, Reason::Setup, &e.to_string()),
        };
        eprint!(
            "\r{NAME}: {}/{} cells, {:.0} s  ",
            i + 1,
            cells.len(),
            started.elapsed().as_secs_f64()
        );
        rows.push(row);
    }
    eprintln!();
    let mut r = result_of(&rows);
    sort_rows(&mut r);
    Ok(r)
}

/// Suite `stability-map`.
pub struct StabilityMap;

impl Suite for StabilityMap {
    fn name(&self) -> &'static str {
        NAME
    }
    fn description(&self) -> &'static str {
        "where the methods fail: cylinder-shear and two-balls-shear over Δt × G × v_wall × level × formulation × reinitialisation, each cell stopped at its first failed check"
    }
    /// One run of the profile's grid (quick: level 2; nightly: levels 3–4).
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let levels: Vec<usize> = Grid::of(plan.profile)
            .scenes
            .iter()
            .flat_map(|g| g.levels.iter().copied())
            .collect();
        let (first, last) = (
            levels.iter().copied().min().unwrap_or(2),
            levels.iter().copied().max().unwrap_or(2),
        );
        vec![SuiteOptions::on(Levels { first, last }, plan)]
    }
    /// The profile's grid (as the report runs it) or, from `eulerfsi verify`, the quick
    /// grid with the levels, formulations and time steps given.
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        let grid = match o.profile {
            Some(p) => Grid::of(p),
            None => Grid::of(Profile::Quick).with(&GridOverrides {
                levels: o.levels.map(|l| l.iter().collect()).unwrap_or_default(),
                formulations: o.formulations.clone(),
                dts: o.dts.clone(),
                ..GridOverrides::default()
            }),
        };
        run_grid(&grid, o.verbose)
    }
    /// None: the map is the result (a cell that fails is data, not a failed floor).
    fn bounds(&self, _: &SuiteResult) -> Vec<Bound> {
        Vec::new()
    }
    fn merge(&self, into: &mut SuiteResult, other: &SuiteResult) -> bool {
        merge_rows(into, other);
        sort_rows(into);
        true
    }
    fn markdown(&self, result: &SuiteResult) -> Option<String> {
        Some(render::markdown(result))
    }
    fn plots(&self, r: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
        render::heat_maps(r, dir, stem)
    }
}

/// A command line word quoted for a POSIX shell where it needs it.
pub fn shell_quote(word: &str) -> String {
    let plain = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:+,@%".contains(c));
    if plain {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// The plan: one shell command per cell, `exe sweep cell stability-map … --json DIR/….json`.
pub fn plan_lines(grid: &Grid, exe: &str, dir: &Path) -> Vec<String> {
    grid.cells()
        .iter()
        .map(|c| {
            let json = dir.join(format!("{}.json", c.file_stem()));
            let mut words = vec![shell_quote(exe)];
            words.extend(c.args(&json).iter().map(|w| shell_quote(w)));
            words.join(" ")
        })
        .collect()
}

/// A summary line of a merged result (for the `sweep` commands).
pub fn summary_line(r: &SuiteResult) -> String {
    let mut by_reason: std::collections::BTreeMap<String, usize> = Default::default();
    for row in &r.rows {
        let reason = row.get("reason").and_then(Value::as_str).unwrap_or("");
        let key = if reason.is_empty() {
            "ran to T"
        } else {
            reason
        };
        *by_reason.entry(key.to_string()).or_default() += 1;
    }
    let mut s = format!("{} cells:", r.rows.len());
    for (k, n) in by_reason {
        let _ = write!(s, " {k} {n},");
    }
    s.pop();
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_the_product_of_its_lists_and_overrides_replace_them() {
        let g = Grid::of(Profile::Quick);
        let n: usize = g
            .scenes
            .iter()
            .map(|s| {
                s.dts.len()
                    * s.shear_moduli.len()
                    * s.v_walls.len()
                    * s.levels.len()
                    * s.formulations.len()
                    * s.reinits.len()
            })
            .sum();
        assert_eq!(g.cells().len(), n);
        // the control run G = 0 is in the quick grid
        assert!(g.cells().iter().any(|c| c.shear_modulus == 0.0));
        let o = GridOverrides {
            scenes: vec!["cylinder-shear".into()],
            dts: vec![0.5],
            levels: vec![1],
            v_walls: vec![0.5, 1.0],
            ..GridOverrides::default()
        };
        let cells = g.clone().with(&o).cells();
        assert!(cells
            .iter()
            .all(|c| c.scene == "cylinder-shear" && c.dt == 0.5));
        assert_eq!(cells.len(), 2 * 2 * 2); // G × v_wall × formulation
        for c in &cells {
            c.check().unwrap();
        }
        // the nightly grid is larger and finer
        let nightly = Grid::of(Profile::Nightly).cells();
        assert!(nightly.len() > g.cells().len());
        assert!(
            nightly.iter().map(|c| c.level).min()
                > Grid::of(Profile::Quick)
                    .cells()
                    .iter()
                    .map(|c| c.level)
                    .max()
        );
    }

    #[test]
    fn bad_cell_values_are_one_line_errors() {
        let good = Grid::of(Profile::Quick).cells()[0].clone();
        let bad = |f: &dyn Fn(&mut Cell)| {
            let mut c = good.clone();
            f(&mut c);
            c.check().unwrap_err()
        };
        assert!(bad(&|c| c.scene = "nowhere".into()).starts_with("--scene:"));
        assert!(bad(&|c| c.dt = 0.0).starts_with("--dt:"));
        assert!(bad(&|c| c.shear_modulus = -1.0).starts_with("--G:"));
        assert!(bad(&|c| c.formulation = "x".into()).starts_with("--formulation:"));
        assert!(bad(&|c| c.check_every = 0).starts_with("--check-every:"));
    }

    #[test]
    fn shell_quoting_keeps_plain_words_and_quotes_the_rest() {
        assert_eq!(shell_quote("--dt"), "--dt");
        assert_eq!(shell_quote("/a b/c"), "'/a b/c'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
    }

    /// A cell with a huge Δt and a fast wall at level 1 loses its area at once: it stops
    /// early and says why.
    #[test]
    fn a_cell_with_a_huge_step_stops_early_with_its_reason() {
        let cell = Cell {
            scene: "cylinder-shear".into(),
            dt: 2.0,
            shear_modulus: 4.0,
            v_wall: 4.0,
            level: 2,
            formulation: "thesis".into(),
            reinit: "none".into(),
            t_end: 12.0,
            check_every: 1,
        };
        let row = run_cell(&cell, false).unwrap();
        assert!(row.t_reached < 12.0, "{row:?}");
        assert!(
            !row.reason.is_empty() && row.failure.starts_with(&row.reason),
            "{row:?}"
        );
        // the same scene gently, a few steps: it runs to its end
        let calm = Cell {
            dt: 0.1,
            v_wall: 0.5,
            t_end: 0.3,
            ..cell
        };
        let row = run_cell(&calm, false).unwrap();
        assert_eq!(row.failure, "", "{row:?}");
        assert!((row.t_reached - 0.3).abs() < 1e-9);
        assert!(row.max_area_change_pct < MAX_AREA_CHANGE_PCT);
        assert!(row.grad_phi_min > 0.9 && row.grad_phi_max < 1.1, "{row:?}");
    }

    #[test]
    fn an_unknown_reinitialisation_is_left_to_the_scene_to_reject() {
        let cell = Cell {
            reinit: "no-such-method".into(),
            ..Grid::of(Profile::Quick).cells()[0].clone()
        };
        let e = run_cell(&cell, false).unwrap_err().to_string();
        assert!(e.contains("reinitialisation"), "{e}");
    }
}
