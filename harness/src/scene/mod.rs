//! Scene files (issue #3): a flow problem described in TOML, checked and compiled here, run
//! by [`run`].
//!
//! ```toml
//! description = "one line for `eulerfsi scenes`"
//! level = 2                      # refinements of the coarse mesh
//!
//! [mesh]                         # geometry = unit-square | rectangle | annulus | dfg-channel
//! geometry = "rectangle"         # or: gmsh = "file.msh" (relative to the scene file)
//! x = [0, 4]                     # rectangle: bounds and coarse cells
//! y = [0, 1]
//! cells = [4, 1]                 # annulus: r-inner, r-outer, cells = [sectors, rings]
//!
//! [physics]
//! model = "navier-stokes"        # or "stokes", or "elastic" (below)
//! nu = 0.1                       # kinematic viscosity
//! rho = 1                        # density: scales the reported pressures and forces
//! viscous = "gradient"           # or "symmetric" (2ν D(u):D(v))
//!
//! # model = "elastic" (SPEC §1, issue #4) also takes:
//! #   shear-modulus = 4            # G of the neo-Hookean solid (required)
//! #   formulation = "thesis"       # | "thesis-sharp" | "blended"
//! #   epsilon-cells = 1.5          # smoothing width in cells (ε = epsilon-cells·h)
//! # and needs at least one
//! # [[solid]]
//! # centre = [0, 0]
//! # radius = 0.5
//! # with an optional
//! # [level-set]                    # stabilisation = "galerkin" | "supg" (delta = 1)
//! # reinitialisation = "none"      # | "brute-force" (subdivisions = 8)
//! #                                #   | "clipping" (band = 0.2) | "implicit" (lambda = 0.01)
//!
//! [parameters]                   # names usable in every formula
//! Um = 1.5
//!
//! [boundary]                     # one entry per boundary part of the mesh
//! left = { type = "dirichlet", u = ["4*Um*y*(1-y)", "0"] }   # formulas in x, y, t
//! top = { type = "no-slip" }
//! right = { type = "do-nothing" }
//!
//! [initial]                      # type = rest | formula (u = [..]) | steady
//! type = "rest"
//!
//! [time]                         # no [time] table: a steady scene
//! scheme = "fs"                  # be | cn | fs | theta (with theta = 0.6)
//! dt = 0.01
//! t-end = 1.0
//! [time.adaptive]                # optional: dt-min, dt-max, grow, shrink,
//! dt-min = 1e-4                  #   fast-iterations, slow-iterations
//!
//! [newton]                       # max-iterations, abs-tol, rel-tol, max-halvings,
//! max-iterations = 25            #   linear-solver, jacobian-reuse (0.3: keep the LU while ‖R‖ drops 3×)
//!
//! [output]
//! every = 10                     # VTK every N steps, or dt = 0.1 (time between outputs)
//! fields = ["velocity", "pressure", "speed"]
//!
//! [[diagnostics]]                # columns of the CSV/JSON time series
//! type = "force"                 # force | pressure-difference | probe | l2-error | shape
//! boundary = "cylinder"
//! columns = ["cd", "cl"]
//! coefficient = { u-mean = "2*Um/3", length = 0.1 }   # C = 2F/(ρ Ū² L)
//! ```
//!
//! Every error names the file, the key (dotted path) and what was expected.

pub mod formula;
pub mod run;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use eulerfsi::elastic::Formulation;
use eulerfsi::level_set::{Disk, Reinitialisation, Stabilisation};
use eulerfsi::mesh::QuadMesh;
use eulerfsi::navier_stokes::ViscousForm;
use eulerfsi::time_scheme::TimeScheme;
use serde::{Deserialize, Deserializer};

use formula::{Formula, FormulaError, VectorFormula};

/// The scenes shipped with the binary (`harness/scenes/*.toml`).
pub const BUILTIN: [(&str, &str); 6] = [
    ("dfg-2d1", include_str!("../../scenes/dfg-2d1.toml")),
    ("dfg-2d2", include_str!("../../scenes/dfg-2d2.toml")),
    ("lid-cavity", include_str!("../../scenes/lid-cavity.toml")),
    (
        "annulus-couette",
        include_str!("../../scenes/annulus-couette.toml"),
    ),
    ("channel", include_str!("../../scenes/channel.toml")),
    (
        "cylinder-shear",
        include_str!("../../scenes/cylinder-shear.toml"),
    ),
];

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}:{line}:{column}: not valid TOML: {message}")]
    Syntax {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{file}: {key}: {message}")]
    Invalid {
        file: String,
        key: String,
        message: String,
    },
    #[error("--set {arg}: {message}")]
    Override { arg: String, message: String },
    #[error("unknown scene `{name}`: not a built-in scene ({builtin}) and no such file")]
    Unknown { name: String, builtin: String },
}

// ---------------------------------------------------------------------------------------
// The file schema (serde, unknown keys rejected everywhere)

/// A scene file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct SceneFile {
    #[serde(default)]
    pub description: String,
    pub level: usize,
    pub mesh: MeshTable,
    pub physics: PhysicsTable,
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
    pub boundary: BTreeMap<String, BoundaryTable>,
    #[serde(default)]
    pub initial: InitialTable,
    pub time: Option<TimeTable>,
    #[serde(default)]
    pub newton: NewtonTable,
    #[serde(default)]
    pub output: OutputTable,
    #[serde(default)]
    pub diagnostics: Vec<DiagnosticTable>,
    /// The elastic particles (`model = "elastic"` only).
    #[serde(default)]
    pub solid: Vec<SolidTable>,
    /// Level-set transport and reinitialisation (`model = "elastic"` only).
    pub level_set: Option<LevelSetTable>,
}

/// `[[solid]]`: an elastic disk, at rest and unstrained at the start (SPEC §1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct SolidTable {
    pub centre: [f64; 2],
    pub radius: f64,
}

/// `[level-set]`: thesis ch. 3; every parameter belongs to one method.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct LevelSetTable {
    #[serde(default)]
    pub stabilisation: StabilisationName,
    /// SUPG: τ = delta·h/|u|.
    pub delta: Option<f64>,
    #[serde(default)]
    pub reinitialisation: ReinitialisationName,
    /// Brute force: sub-grid of a cut cell for the zero-level segments.
    pub subdivisions: Option<usize>,
    /// Clipping: φ held at ±band outside |φ| < band.
    pub band: Option<f64>,
    /// Implicit: the penalty λ (length²/time), thesis eq. (3.3.4).
    pub lambda: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StabilisationName {
    #[default]
    Galerkin,
    Supg,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReinitialisationName {
    #[default]
    None,
    BruteForce,
    Clipping,
    Implicit,
}

/// `[mesh]`: one of `geometry` (with its keys) or `gmsh`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct MeshTable {
    pub geometry: Option<GeometryKind>,
    pub gmsh: Option<String>,
    pub x: Option<[f64; 2]>,
    pub y: Option<[f64; 2]>,
    pub cells: Option<[usize; 2]>,
    pub r_inner: Option<f64>,
    pub r_outer: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GeometryKind {
    UnitSquare,
    Rectangle,
    Annulus,
    DfgChannel,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct PhysicsTable {
    pub model: Model,
    #[serde(default = "one")]
    pub rho: f64,
    pub nu: f64,
    #[serde(default)]
    pub viscous: ViscousForm,
    /// G of the neo-Hookean solid (`model = "elastic"` only).
    pub shear_modulus: Option<f64>,
    /// `model = "elastic"` only; default thesis.
    pub formulation: Option<FormulationName>,
    /// Width of the smoothed transitions in cells (`model = "elastic"` only; default 1.5).
    pub epsilon_cells: Option<f64>,
}

/// The formulations of the elastic model (SPEC §1), as `suites::cylinder_shear` sets them
/// up: `thesis` (B = I in the solid, 0 in the fluid, the initial jump smoothed over
/// ε = epsilon-cells·h), `thesis-sharp` (the same with the thesis' sharp nodal jump),
/// `blended` (Sugiyama et al.: σ_s = H_ε(φ) G (B − I), ε = epsilon-cells·h, B relaxed to I in
/// the fluid over one Δt).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FormulationName {
    #[default]
    Thesis,
    ThesisSharp,
    Blended,
}

impl FormulationName {
    /// By the name used in scene files and on the command line.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "thesis" => Some(Self::Thesis),
            "thesis-sharp" => Some(Self::ThesisSharp),
            "blended" => Some(Self::Blended),
            _ => None,
        }
    }

    /// The solver's formulation and the width of the initial B transition, for the
    /// smoothing width `epsilon` (blended H_ε), the initial-B width `initial_b_width` of
    /// `thesis` (0 for `thesis-sharp`: the thesis' nodal jump) and the step `dt` (B relaxes
    /// to I in the fluid within about one step, module doc of `eulerfsi::elastic`).
    pub fn setup(self, epsilon: f64, initial_b_width: f64, dt: f64) -> (Formulation, f64) {
        match self {
            Self::Thesis => (Formulation::Thesis, initial_b_width),
            Self::ThesisSharp => (Formulation::Thesis, 0.0),
            Self::Blended => (
                Formulation::Blended {
                    epsilon,
                    relax_time: dt,
                },
                initial_b_width,
            ),
        }
    }
}

fn one() -> f64 {
    1.0
}

/// The equations a scene solves.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    NavierStokes,
    Stokes,
    /// Navier–Stokes with elastic particles on the same mesh: u, p, B, φ (SPEC §1).
    Elastic,
}

/// A formula as written: a string, or a plain number.
#[derive(Debug, Clone, PartialEq)]
pub struct Expr(pub String);

impl<'de> Deserialize<'de> for Expr {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Expr;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a formula (a string such as \"4*y*(1-y)\") or a number")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Expr, E> {
                Ok(Expr(v.to_string()))
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Expr, E> {
                Ok(Expr(format!("{v:?}")))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Expr, E> {
                Ok(Expr(format!("{v}.0")))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Expr, E> {
                Ok(Expr(format!("{v}.0")))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", deny_unknown_fields, rename_all = "kebab-case")]
pub enum BoundaryTable {
    /// u = (u[0], u[1]) given by formulas in x, y, t.
    Dirichlet { u: [Expr; 2] },
    /// u = 0.
    NoSlip,
    /// The natural outflow condition of the viscous form.
    DoNothing,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(tag = "type", deny_unknown_fields, rename_all = "kebab-case")]
pub enum InitialTable {
    /// u = 0 (the Dirichlet values set on the boundary).
    #[default]
    Rest,
    /// u(x, y, t₀) by formulas.
    Formula { u: [Expr; 2] },
    /// The steady flow with the boundary data at t₀, solved first.
    Steady,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SchemeName {
    Be,
    Cn,
    Fs,
    Theta,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct TimeTable {
    pub scheme: SchemeName,
    /// θ of `scheme = "theta"`, in [½, 1].
    pub theta: Option<f64>,
    pub dt: f64,
    #[serde(default)]
    pub t_start: f64,
    pub t_end: f64,
    pub adaptive: Option<AdaptiveTable>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct AdaptiveTable {
    pub dt_min: Option<f64>,
    pub dt_max: Option<f64>,
    pub grow: Option<f64>,
    pub shrink: Option<f64>,
    pub fast_iterations: Option<usize>,
    pub slow_iterations: Option<usize>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct NewtonTable {
    #[serde(default = "NewtonTable::default_max_iterations")]
    pub max_iterations: usize,
    #[serde(default = "NewtonTable::default_abs_tol")]
    pub abs_tol: f64,
    #[serde(default = "NewtonTable::default_rel_tol")]
    pub rel_tol: f64,
    #[serde(default = "NewtonTable::default_max_halvings")]
    pub max_halvings: usize,
    #[serde(default = "NewtonTable::default_linear_solver")]
    pub linear_solver: String,
    /// Keep the factorisation (across time steps too) while ‖R‖ contracts by this factor
    /// per iteration; 0 = exact Newton (a fresh Jacobian every iteration).
    #[serde(default)]
    pub jacobian_reuse: f64,
}

impl NewtonTable {
    fn default_max_iterations() -> usize {
        eulerfsi::newton::NewtonSettings::default().max_iterations
    }
    fn default_abs_tol() -> f64 {
        eulerfsi::newton::NewtonSettings::default().abs_tol
    }
    fn default_rel_tol() -> f64 {
        eulerfsi::newton::NewtonSettings::default().rel_tol
    }
    fn default_max_halvings() -> usize {
        eulerfsi::newton::NewtonSettings::default().max_halvings
    }
    fn default_linear_solver() -> String {
        "faer+sc".into()
    }
}

impl Default for NewtonTable {
    fn default() -> Self {
        Self {
            max_iterations: Self::default_max_iterations(),
            abs_tol: Self::default_abs_tol(),
            rel_tol: Self::default_rel_tol(),
            max_halvings: Self::default_max_halvings(),
            linear_solver: Self::default_linear_solver(),
            jacobian_reuse: 0.0,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct OutputTable {
    /// VTK every N steps (default 1 when `dt` is not given).
    pub every: Option<usize>,
    /// VTK at this interval of simulated time.
    pub dt: Option<f64>,
    #[serde(default = "OutputTable::default_fields")]
    pub fields: Vec<OutputFieldName>,
    /// false: no VTK files, only the time series.
    #[serde(default = "yes")]
    pub vtk: bool,
}

fn yes() -> bool {
    true
}

impl OutputTable {
    fn default_fields() -> Vec<OutputFieldName> {
        vec![OutputFieldName::Velocity, OutputFieldName::Pressure]
    }
}

impl Default for OutputTable {
    fn default() -> Self {
        Self {
            every: None,
            dt: None,
            fields: Self::default_fields(),
            vtk: true,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutputFieldName {
    /// (u₁, u₂, 0) at the Q2 nodes.
    Velocity,
    /// p as cell data (centre value) and averaged at the nodes.
    Pressure,
    /// |u| at the Q2 nodes.
    Speed,
    /// The left Cauchy–Green tensor as point data B11, B12, B22 (elastic model).
    #[serde(rename = "B")]
    B,
    /// The level set φ at the Q2 nodes (elastic model; negative in the solid).
    #[serde(rename = "phi")]
    Phi,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", deny_unknown_fields, rename_all = "kebab-case")]
pub enum DiagnosticTable {
    /// The force on a boundary part (volume formulation), optionally as coefficients.
    Force {
        boundary: String,
        #[serde(default = "DiagnosticTable::force_columns")]
        columns: [String; 2],
        coefficient: Option<CoefficientTable>,
    },
    /// p(from) − p(to).
    PressureDifference {
        #[serde(default = "DiagnosticTable::dp_name")]
        name: String,
        from: [f64; 2],
        to: [f64; 2],
    },
    /// A field (u1, u2, p, speed) at a point.
    Probe {
        name: String,
        field: ProbeField,
        at: [f64; 2],
    },
    /// ‖u_h − u‖_L2 against an exact velocity given by formulas.
    L2Error { name: String, u: [Expr; 2] },
    /// The solids' shape (elastic model): [`SHAPE_COLUMNS`].
    Shape {},
}

/// The columns of `type = "shape"`: the solid area ∫ H(−φ), its error in % against π Σ r²,
/// the centroid, the Taylor deformation D = (L − B)/(L + B) of the longest closed interface
/// curve and its largest radius deviation from the first solid's radius.
pub const SHAPE_COLUMNS: [&str; 6] = ["area", "area_err_pct", "cx", "cy", "taylor_d", "radius_dev"];

impl DiagnosticTable {
    fn force_columns() -> [String; 2] {
        ["fx".into(), "fy".into()]
    }
    fn dp_name() -> String {
        "dp".into()
    }

    /// The CSV columns this diagnostic fills.
    pub fn columns(&self) -> Vec<String> {
        match self {
            DiagnosticTable::Force { columns, .. } => columns.to_vec(),
            DiagnosticTable::PressureDifference { name, .. }
            | DiagnosticTable::Probe { name, .. }
            | DiagnosticTable::L2Error { name, .. } => vec![name.clone()],
            DiagnosticTable::Shape {} => SHAPE_COLUMNS.map(String::from).to_vec(),
        }
    }
}

/// Force coefficients C = 2F/(ρ Ū² L).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct CoefficientTable {
    pub u_mean: Expr,
    pub length: Expr,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProbeField {
    U1,
    U2,
    P,
    Speed,
}

// ---------------------------------------------------------------------------------------
// The checked, compiled scene

/// A boundary condition with its formulas compiled.
#[derive(Debug, Clone)]
pub enum BoundaryCondition {
    Dirichlet(VectorFormula),
    DoNothing,
}

/// An initial state with its formulas compiled.
#[derive(Debug, Clone)]
pub enum InitialState {
    Rest,
    Formula(VectorFormula),
    Steady,
}

/// A diagnostic, checked against the mesh and with its formulas compiled.
#[derive(Debug, Clone)]
pub enum Diagnostic {
    Force {
        /// Index of the boundary part in the mesh.
        part: usize,
        columns: [String; 2],
        /// The factor 2/(ρ Ū² L), or 1 for the plain force.
        scale: f64,
    },
    PressureDifference {
        name: String,
        from: [f64; 2],
        to: [f64; 2],
    },
    Probe {
        name: String,
        field: ProbeField,
        at: [f64; 2],
    },
    L2Error {
        name: String,
        exact: VectorFormula,
    },
    Shape,
}

/// The elastic model of a scene, checked (`model = "elastic"`).
#[derive(Debug, Clone)]
pub struct ElasticModel {
    pub shear_modulus: f64,
    pub formulation: FormulationName,
    pub epsilon_cells: f64,
    pub disks: Vec<Disk>,
    pub stabilisation: Stabilisation,
    pub reinitialisation: Reinitialisation,
}

/// The time stepping of an unsteady scene.
#[derive(Debug, Clone)]
pub struct TimeStepping {
    pub scheme: TimeScheme,
    pub dt: f64,
    pub t_start: f64,
    pub t_end: f64,
    pub adaptive: Option<eulerfsi::step_control::StepControl>,
}

/// A scene ready to run.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Short name (file stem), used for the output files.
    pub name: String,
    /// Where it came from, for messages.
    pub source: String,
    pub file: SceneFile,
    pub coarse_mesh: QuadMesh,
    /// One condition per boundary part of the mesh, in the mesh's order.
    pub boundary: Vec<(String, BoundaryCondition)>,
    pub initial: InitialState,
    pub time: Option<TimeStepping>,
    pub diagnostics: Vec<Diagnostic>,
    /// `Some` for `model = "elastic"`.
    pub elastic: Option<ElasticModel>,
}

impl Scene {
    pub fn is_steady(&self) -> bool {
        self.time.is_none()
    }
    pub fn level(&self) -> usize {
        self.file.level
    }
    /// All diagnostic columns in order.
    pub fn diagnostic_columns(&self) -> Vec<String> {
        self.file
            .diagnostics
            .iter()
            .flat_map(DiagnosticTable::columns)
            .collect()
    }
}

/// Finds a scene by built-in name or path and loads it with the overrides `sets`
/// (`key=value`, TOML value syntax).
pub fn resolve(name_or_path: &str, sets: &[String]) -> Result<Scene, SceneError> {
    if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
        return load_str(text, name, &format!("{name}.toml (built in)"), None, sets);
    }
    let path = Path::new(name_or_path);
    if path.exists() {
        return load_path(path, sets);
    }
    Err(SceneError::Unknown {
        name: name_or_path.to_string(),
        builtin: BUILTIN.map(|(n, _)| n).join(", "),
    })
}

/// Loads a scene file from disk.
pub fn load_path(path: &Path, sets: &[String]) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
        file: file.clone(),
        source,
    })?;
    let name = path
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
    load_str(&text, &name, &file, path.parent(), sets)
}

/// Parses, applies the overrides, checks and compiles a scene. `dir` resolves relative
/// paths (the Gmsh file) in the scene.
pub fn load_str(
    text: &str,
    name: &str,
    source: &str,
    dir: Option<&Path>,
    sets: &[String],
) -> Result<Scene, SceneError> {
    let mut table: toml::Table = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map_or((0, 0), |s| line_column(text, s.start));
        SceneError::Syntax {
            file: source.to_string(),
            line,
            column,
            message: one_line(e.message()),
        }
    })?;
    for arg in sets {
        apply_override(&mut table, arg)?;
    }
    let file: SceneFile = serde_path_to_error::deserialize(toml::Value::Table(table))
        .map_err(|e| schema_error(source, e))?;
    compile(file, name, source, dir)
}

/// toml's messages can span lines; errors here are one line.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, column)
}

/// serde's messages with the key made explicit: "missing field `dt`" at `time` becomes
/// `time.dt: missing required key`, an unknown field becomes `<path>.<field>: unknown key`.
fn schema_error(file: &str, e: serde_path_to_error::Error<toml::de::Error>) -> SceneError {
    let path = e.path().to_string();
    let message = e.inner().message().trim().to_string();
    let join = |field: &str| {
        if path == "." || path.is_empty() {
            field.to_string()
        } else {
            format!("{path}.{field}")
        }
    };
    let quoted = |s: &str| s.split('`').nth(1).map(str::to_string);
    let (key, message) = if let Some(rest) = message.strip_prefix("missing field ") {
        match quoted(rest) {
            Some(f) => (join(&f), "missing required key".to_string()),
            None => (path.clone(), message.clone()),
        }
    } else if let Some(rest) = message.strip_prefix("unknown field ") {
        let expected = rest
            .split_once(", expected ")
            .map(|(_, e)| format!("; expected {e}"))
            .unwrap_or_else(|| "; this table takes no keys".to_string());
        match quoted(rest) {
            // the path already ends with the unknown key
            Some(f) if path == f || path.ends_with(&format!(".{f}")) => {
                (path.clone(), format!("unknown key{expected}"))
            }
            Some(f) => (join(&f), format!("unknown key{expected}")),
            None => (path.clone(), message.clone()),
        }
    } else if let Some(rest) = message.strip_prefix("unknown variant ") {
        let expected = rest.split_once(", expected ").map_or("", |(_, e)| e);
        // the tagged tables ([boundary.X], [initial], [[diagnostics]]) report the table
        let tagged = (path.starts_with("boundary.") && path.matches('.').count() == 1)
            || path == "initial"
            || (path.starts_with("diagnostics[") && path.ends_with(']'));
        let path = if tagged {
            format!("{path}.type")
        } else {
            path.clone()
        };
        let what = match path.rsplit('.').next().unwrap_or("") {
            "scheme" => "scheme",
            "model" => "model",
            "type" => "type",
            "geometry" => "geometry",
            "viscous" => "viscous form",
            "formulation" => "formulation",
            "stabilisation" => "stabilisation",
            "reinitialisation" => "reinitialisation",
            _ => "value",
        };
        (
            path.clone(),
            format!(
                "unknown {what} {}; expected {}",
                quoted(rest).map_or_else(|| rest.to_string(), |v| format!("\"{v}\"")),
                expected.replace('`', "")
            ),
        )
    } else {
        let readable = message
            .replace("expected f64", "expected a number")
            .replace("expected usize", "expected a whole number ≥ 0")
            .replace("expected a boolean", "expected true or false");
        (path.clone(), readable)
    };
    let key = if key == "." || key.is_empty() {
        "(top level)".to_string()
    } else {
        key
    };
    SceneError::Invalid {
        file: file.to_string(),
        key,
        message,
    }
}

/// `key.path=value`: the value in TOML syntax (`0.005`, `"cn"`, `[1, 2]`); a bare word
/// such as `cn` is taken as a string.
pub fn apply_override(table: &mut toml::Table, arg: &str) -> Result<(), SceneError> {
    let bad = |message: String| SceneError::Override {
        arg: arg.to_string(),
        message,
    };
    let (key, raw) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected key=value, e.g. time.dt=0.005".into()))?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(bad(format!("`{key}` is not a dotted key such as time.dt")));
    }
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").expect("parsed the key v"),
        Err(_)
            if !raw.is_empty()
                && raw
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_".contains(c)) =>
        {
            toml::Value::String(raw.to_string())
        }
        Err(e) => {
            return Err(bad(format!(
                "`{raw}` is not a TOML value ({})",
                one_line(e.message())
            )))
        }
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = table;
    for (i, part) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = t
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => {
                return Err(bad(format!(
                    "`{}` is not a table, so `{key}` cannot be set",
                    parts[..=i].join(".")
                )))
            }
        };
    }
    t.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

fn invalid(file: &str, key: impl Into<String>, message: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        file: file.to_string(),
        key: key.into(),
        message: message.into(),
    }
}

fn compile(
    file: SceneFile,
    name: &str,
    source: &str,
    dir: Option<&Path>,
) -> Result<Scene, SceneError> {
    let bad = |key: &str, message: String| invalid(source, key, message);
    let formula_error = |key: String, e: FormulaError| invalid(source, key, e.to_string());
    let params = &file.parameters;
    for p in params.keys() {
        if formula::COORDINATES.contains(&p.as_str()) || p == "pi" {
            return Err(bad(
                &format!("parameters.{p}"),
                format!("`{p}` is reserved (x, y, t and pi have fixed meanings)"),
            ));
        }
    }
    let vector = |key: &str, u: &[Expr; 2]| -> Result<VectorFormula, SceneError> {
        let c = |i: usize| {
            Formula::compile(&u[i].0, params).map_err(|e| formula_error(format!("{key}[{i}]"), e))
        };
        Ok(VectorFormula([c(0)?, c(1)?]))
    };
    let constant = |key: &str, e: &Expr| {
        Formula::constant(&e.0, params).map_err(|err| formula_error(key.to_string(), err))
    };

    if file.level > 8 {
        return Err(bad(
            "level",
            format!(
                "level {} is beyond what this machine can hold (at most 8)",
                file.level
            ),
        ));
    }
    let physics = &file.physics;
    if !(physics.nu > 0.0 && physics.nu.is_finite()) {
        return Err(bad(
            "physics.nu",
            format!("must be positive, got {}", physics.nu),
        ));
    }
    if !(physics.rho > 0.0 && physics.rho.is_finite()) {
        return Err(bad(
            "physics.rho",
            format!("must be positive, got {}", physics.rho),
        ));
    }

    let coarse_mesh = build_mesh(&file.mesh, source, dir)?;
    let parts: Vec<&str> = coarse_mesh
        .boundary_parts
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    for key in file.boundary.keys() {
        if !parts.contains(&key.as_str()) {
            return Err(bad(
                &format!("boundary.{key}"),
                format!(
                    "the mesh has no boundary part \"{key}\"; it has: {}",
                    parts.join(", ")
                ),
            ));
        }
    }
    let mut boundary = Vec::new();
    for part in &parts {
        let key = format!("boundary.{part}");
        let bc = match file.boundary.get(*part) {
            None => {
                return Err(bad(
                    &key,
                    format!(
                        "missing condition for boundary part \"{part}\"; every part ({}) needs one",
                        parts.join(", ")
                    ),
                ))
            }
            Some(BoundaryTable::Dirichlet { u }) => {
                BoundaryCondition::Dirichlet(vector(&format!("{key}.u"), u)?)
            }
            Some(BoundaryTable::NoSlip) => {
                BoundaryCondition::Dirichlet(vector(&key, &[Expr("0".into()), Expr("0".into())])?)
            }
            Some(BoundaryTable::DoNothing) => BoundaryCondition::DoNothing,
        };
        boundary.push((part.to_string(), bc));
    }

    let initial = match &file.initial {
        InitialTable::Rest => InitialState::Rest,
        InitialTable::Formula { u } => InitialState::Formula(vector("initial.u", u)?),
        InitialTable::Steady => InitialState::Steady,
    };

    let time = match &file.time {
        None => {
            if !matches!(file.initial, InitialTable::Rest) {
                return Err(bad(
                    "initial",
                    "a steady scene (no [time] table) has no initial state; remove [initial] or add [time]".into(),
                ));
            }
            None
        }
        Some(t) => Some(time_stepping(t, source)?),
    };
    let elastic = elastic_model(&file, source)?;

    let part_index = |key: &str, b: &str| {
        coarse_mesh.boundary_part(b).ok_or_else(|| {
            bad(
                key,
                format!(
                    "the mesh has no boundary part \"{b}\"; it has: {}",
                    parts.join(", ")
                ),
            )
        })
    };
    let mut diagnostics = Vec::new();
    let mut seen: Vec<String> = Vec::new();
    for (i, d) in file.diagnostics.iter().enumerate() {
        let key = format!("diagnostics[{i}]");
        for c in d.columns() {
            if seen.contains(&c) || ["t", "step", "dt", "newton_iters"].contains(&c.as_str()) {
                return Err(bad(
                    &key,
                    format!(
                        "column name \"{c}\" is used twice (t, step, dt, newton_iters are taken)"
                    ),
                ));
            }
            seen.push(c);
        }
        diagnostics.push(match d {
            DiagnosticTable::Force {
                boundary,
                columns,
                coefficient,
            } => {
                let part = part_index(&format!("{key}.boundary"), boundary)?;
                let scale = match coefficient {
                    None => 1.0,
                    Some(c) => {
                        let u = constant(&format!("{key}.coefficient.u-mean"), &c.u_mean)?;
                        let l = constant(&format!("{key}.coefficient.length"), &c.length)?;
                        if !(u > 0.0 && l > 0.0) {
                            return Err(bad(
                                &format!("{key}.coefficient"),
                                format!("u-mean and length must be positive, got {u} and {l}"),
                            ));
                        }
                        2.0 / (physics.rho * u * u * l)
                    }
                };
                Diagnostic::Force {
                    part,
                    columns: columns.clone(),
                    scale,
                }
            }
            DiagnosticTable::PressureDifference { name, from, to } => {
                Diagnostic::PressureDifference {
                    name: name.clone(),
                    from: *from,
                    to: *to,
                }
            }
            DiagnosticTable::Probe { name, field, at } => Diagnostic::Probe {
                name: name.clone(),
                field: *field,
                at: *at,
            },
            DiagnosticTable::L2Error { name, u } => Diagnostic::L2Error {
                name: name.clone(),
                exact: vector(&format!("{key}.u"), u)?,
            },
            DiagnosticTable::Shape {} if elastic.is_none() => {
                return Err(bad(
                    &format!("{key}.type"),
                    "\"shape\" measures the solids of model \"elastic\"; this scene has none"
                        .into(),
                ))
            }
            DiagnosticTable::Shape {} => Diagnostic::Shape,
        });
    }

    let out = &file.output;
    if elastic.is_none() {
        for (i, f) in out.fields.iter().enumerate() {
            if matches!(f, OutputFieldName::B | OutputFieldName::Phi) {
                let which = if *f == OutputFieldName::B { "B" } else { "phi" };
                return Err(bad(
                    &format!("output.fields[{i}]"),
                    format!("\"{which}\" is a field of model \"elastic\"; this scene has none"),
                ));
            }
        }
    }
    if out.every.is_some() && out.dt.is_some() {
        return Err(bad(
            "output",
            "give `every` (steps) or `dt` (time), not both".into(),
        ));
    }
    if out.every == Some(0) {
        return Err(bad("output.every", "must be at least 1".into()));
    }
    if let Some(d) = out.dt {
        if !(d > 0.0 && d.is_finite()) {
            return Err(bad("output.dt", format!("must be positive, got {d}")));
        }
    }
    if eulerfsi::linsolve::solver_by_name(
        file.newton
            .linear_solver
            .strip_suffix("+sc")
            .unwrap_or(&file.newton.linear_solver),
    )
    .is_err()
    {
        return Err(bad(
            "newton.linear-solver",
            format!(
                "unknown linear solver \"{}\"; expected one of {} (optionally with +sc)",
                file.newton.linear_solver,
                eulerfsi::linsolve::available_solvers().join(", ")
            ),
        ));
    }

    Ok(Scene {
        name: name.to_string(),
        source: source.to_string(),
        coarse_mesh,
        boundary,
        initial,
        time,
        diagnostics,
        elastic,
        file,
    })
}

/// The elastic model's keys: required and checked for `model = "elastic"`, rejected for
/// the flow models (they would be silently ignored there).
fn elastic_model(file: &SceneFile, source: &str) -> Result<Option<ElasticModel>, SceneError> {
    let bad = |key: &str, message: String| invalid(source, key, message);
    let physics = &file.physics;
    if physics.model != Model::Elastic {
        let model = if physics.model == Model::Stokes {
            "stokes"
        } else {
            "navier-stokes"
        };
        let stray = [
            ("physics.shear-modulus", physics.shear_modulus.is_some()),
            ("physics.formulation", physics.formulation.is_some()),
            ("physics.epsilon-cells", physics.epsilon_cells.is_some()),
            ("solid", !file.solid.is_empty()),
            ("level-set", file.level_set.is_some()),
        ];
        if let Some((key, _)) = stray.iter().find(|(_, present)| *present) {
            return Err(bad(
                key,
                format!("only model \"elastic\" takes this; the scene's model is \"{model}\""),
            ));
        }
        return Ok(None);
    }
    let g = physics.shear_modulus.ok_or_else(|| {
        bad(
            "physics.shear-modulus",
            "missing required key (model \"elastic\" needs G of the solid)".into(),
        )
    })?;
    if !(g > 0.0 && g.is_finite()) {
        return Err(bad(
            "physics.shear-modulus",
            format!("must be positive, got {g}"),
        ));
    }
    let epsilon_cells = physics.epsilon_cells.unwrap_or(1.5);
    if !(epsilon_cells > 0.0 && epsilon_cells.is_finite()) {
        return Err(bad(
            "physics.epsilon-cells",
            format!("must be positive, got {epsilon_cells}"),
        ));
    }
    if file.solid.is_empty() {
        return Err(bad(
            "solid",
            "model \"elastic\" needs at least one [[solid]] with centre = [x, y] and radius".into(),
        ));
    }
    let mut disks = Vec::new();
    for (i, s) in file.solid.iter().enumerate() {
        if !(s.radius > 0.0 && s.radius.is_finite()) {
            return Err(bad(
                &format!("solid[{i}].radius"),
                format!("must be positive, got {}", s.radius),
            ));
        }
        if !s.centre.iter().all(|c| c.is_finite()) {
            return Err(bad(
                &format!("solid[{i}].centre"),
                format!("must be finite, got {:?}", s.centre),
            ));
        }
        disks.push(Disk {
            centre: s.centre,
            radius: s.radius,
        });
    }
    let Some(time) = &file.time else {
        return Err(bad(
            "time",
            "missing required table (model \"elastic\" is unsteady: give scheme, dt, t-end)".into(),
        ));
    };
    if time.adaptive.is_some() {
        return Err(bad(
            "time.adaptive",
            "model \"elastic\" runs with a fixed dt; remove [time.adaptive]".into(),
        ));
    }
    if !matches!(file.initial, InitialTable::Rest) {
        return Err(bad(
            "initial",
            "model \"elastic\" starts at rest with B = I in the solids; remove [initial]".into(),
        ));
    }
    for (i, d) in file.diagnostics.iter().enumerate() {
        if matches!(d, DiagnosticTable::Force { .. }) {
            return Err(bad(
                &format!("diagnostics[{i}].type"),
                "\"force\" is the volume force of the flow models; model \"elastic\" does not have it"
                    .into(),
            ));
        }
    }
    let ls = file.level_set.clone().unwrap_or_default();
    // every parameter belongs to one method: a stray one is a mistake, not a default
    let only = |key: &str, present: bool, wanted: bool, method: &str| {
        if present && !wanted {
            Err(bad(
                &format!("level-set.{key}"),
                format!("only {method} takes {key}"),
            ))
        } else {
            Ok(())
        }
    };
    let positive = |key: &str, v: f64| {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(bad(
                &format!("level-set.{key}"),
                format!("must be positive, got {v}"),
            ))
        }
    };
    only(
        "delta",
        ls.delta.is_some(),
        ls.stabilisation == StabilisationName::Supg,
        "stabilisation \"supg\"",
    )?;
    let stabilisation = match ls.stabilisation {
        StabilisationName::Galerkin => Stabilisation::Galerkin,
        StabilisationName::Supg => Stabilisation::Supg {
            delta: positive("delta", ls.delta.unwrap_or(1.0))?,
        },
    };
    let r = ls.reinitialisation;
    only(
        "subdivisions",
        ls.subdivisions.is_some(),
        r == ReinitialisationName::BruteForce,
        "reinitialisation \"brute-force\"",
    )?;
    only(
        "band",
        ls.band.is_some(),
        r == ReinitialisationName::Clipping,
        "reinitialisation \"clipping\"",
    )?;
    only(
        "lambda",
        ls.lambda.is_some(),
        r == ReinitialisationName::Implicit,
        "reinitialisation \"implicit\"",
    )?;
    let reinitialisation = match r {
        ReinitialisationName::None => Reinitialisation::None,
        ReinitialisationName::BruteForce => {
            let subdivisions = ls.subdivisions.unwrap_or(8);
            if subdivisions == 0 {
                return Err(bad("level-set.subdivisions", "must be at least 1".into()));
            }
            Reinitialisation::BruteForce { subdivisions }
        }
        ReinitialisationName::Clipping => Reinitialisation::Clipping {
            band: positive("band", ls.band.unwrap_or(0.2))?,
        },
        ReinitialisationName::Implicit => {
            let lambda = ls.lambda.unwrap_or(0.01);
            if !(lambda >= 0.0 && lambda.is_finite()) {
                return Err(bad(
                    "level-set.lambda",
                    format!("must be ≥ 0, got {lambda}"),
                ));
            }
            Reinitialisation::Implicit { lambda }
        }
    };
    Ok(Some(ElasticModel {
        shear_modulus: g,
        formulation: physics.formulation.unwrap_or_default(),
        epsilon_cells,
        disks,
        stabilisation,
        reinitialisation,
    }))
}

fn time_stepping(t: &TimeTable, source: &str) -> Result<TimeStepping, SceneError> {
    let bad = |key: &str, message: String| invalid(source, key, message);
    let scheme = match (t.scheme, t.theta) {
        (SchemeName::Be, None) => TimeScheme::BackwardEuler,
        (SchemeName::Cn, None) => TimeScheme::CrankNicolson,
        (SchemeName::Fs, None) => TimeScheme::FractionalStep,
        (SchemeName::Theta, Some(th)) if (0.5..=1.0).contains(&th) => TimeScheme::Theta(th),
        (SchemeName::Theta, Some(th)) => {
            return Err(bad("time.theta", format!("must be in [0.5, 1], got {th}")))
        }
        (SchemeName::Theta, None) => {
            return Err(bad(
                "time.theta",
                "missing required key (scheme \"theta\" needs theta)".into(),
            ))
        }
        (_, Some(_)) => {
            return Err(bad(
                "time.theta",
                "only scheme \"theta\" takes theta".into(),
            ))
        }
    };
    if !(t.dt > 0.0 && t.dt.is_finite()) {
        return Err(bad("time.dt", format!("must be positive, got {}", t.dt)));
    }
    if !(t.t_end > t.t_start && t.t_end.is_finite() && t.t_start.is_finite()) {
        return Err(bad(
            "time.t-end",
            format!("must be after t-start ({}), got {}", t.t_start, t.t_end),
        ));
    }
    let adaptive = match &t.adaptive {
        None => None,
        Some(a) => {
            let d = eulerfsi::step_control::StepControl::default();
            let c = eulerfsi::step_control::StepControl {
                dt_min: a.dt_min.unwrap_or(t.dt * 1e-3),
                dt_max: a.dt_max.unwrap_or(t.dt * 10.0),
                grow: a.grow.unwrap_or(d.grow),
                shrink: a.shrink.unwrap_or(d.shrink),
                fast_iterations: a.fast_iterations.unwrap_or(d.fast_iterations),
                slow_iterations: a.slow_iterations.unwrap_or(d.slow_iterations),
            };
            c.validate()
                .map_err(|e| bad("time.adaptive", e.to_string()))?;
            Some(c)
        }
    };
    Ok(TimeStepping {
        scheme,
        dt: t.dt,
        t_start: t.t_start,
        t_end: t.t_end,
        adaptive,
    })
}

fn build_mesh(m: &MeshTable, source: &str, dir: Option<&Path>) -> Result<QuadMesh, SceneError> {
    let bad = |key: &str, message: String| invalid(source, key, message);
    let need = |key: &str, what: &str, v: bool| {
        if v {
            Ok(())
        } else {
            Err(bad(
                &format!("mesh.{key}"),
                format!("missing required key for {what}"),
            ))
        }
    };
    let unused = |keys: &[(&str, bool)], what: &str| {
        for (k, present) in keys {
            if *present {
                return Err(bad(&format!("mesh.{k}"), format!("not used by {what}")));
            }
        }
        Ok(())
    };
    let geometry_error = |e: eulerfsi::geometries::GeometryError| bad("mesh", e.to_string());
    let all = [
        ("x", m.x.is_some()),
        ("y", m.y.is_some()),
        ("cells", m.cells.is_some()),
        ("r-inner", m.r_inner.is_some()),
        ("r-outer", m.r_outer.is_some()),
    ];
    match (m.geometry, &m.gmsh) {
        (Some(_), Some(_)) => Err(bad(
            "mesh",
            "give `geometry` or `gmsh`, not both".into(),
        )),
        (None, None) => Err(bad(
            "mesh.geometry",
            "missing required key; expected geometry = \"unit-square\" | \"rectangle\" | \"annulus\" | \"dfg-channel\", or gmsh = \"file.msh\"".into(),
        )),
        (None, Some(file)) => {
            unused(&all, "a Gmsh mesh")?;
            let path: PathBuf = match dir {
                Some(d) if Path::new(file).is_relative() => d.join(file),
                _ => PathBuf::from(file),
            };
            eulerfsi::gmsh::read_msh(&path).map_err(|e| bad("mesh.gmsh", e.to_string()))
        }
        (Some(GeometryKind::UnitSquare), None) => {
            unused(&all, "geometry \"unit-square\"")?;
            Ok(QuadMesh::unit_square(0))
        }
        (Some(GeometryKind::DfgChannel), None) => {
            unused(&all, "geometry \"dfg-channel\"")?;
            eulerfsi::geometries::dfg_channel().map_err(|e| bad("mesh", e.to_string()))
        }
        (Some(GeometryKind::Rectangle), None) => {
            let what = "geometry \"rectangle\"";
            need("x", what, m.x.is_some())?;
            need("y", what, m.y.is_some())?;
            unused(&all[3..], what)?;
            let (x, y) = (m.x.unwrap(), m.y.unwrap());
            let [nx, ny] = m.cells.unwrap_or([1, 1]);
            eulerfsi::geometries::rectangle(x[0], x[1], y[0], y[1], nx, ny)
                .map_err(geometry_error)
        }
        (Some(GeometryKind::Annulus), None) => {
            let what = "geometry \"annulus\"";
            need("r-inner", what, m.r_inner.is_some())?;
            need("r-outer", what, m.r_outer.is_some())?;
            unused(&all[..2], what)?;
            let [nt, nr] = m.cells.unwrap_or([8, 1]);
            eulerfsi::geometries::annulus(m.r_inner.unwrap(), m.r_outer.unwrap(), nt, nr)
                .map_err(geometry_error)
        }
    }
}

/// The lines of `eulerfsi scenes`: name, steady/unsteady, level, description.
pub fn list_builtin() -> Vec<(String, bool, usize, String)> {
    BUILTIN
        .iter()
        .map(|(name, _)| match resolve(name, &[]) {
            Ok(s) => (
                name.to_string(),
                s.is_steady(),
                s.level(),
                s.file.description.clone(),
            ),
            Err(e) => (name.to_string(), true, 0, format!("BROKEN: {e}")),
        })
        .collect()
}
