//! Scene files: a flow problem described in TOML, checked and compiled here, run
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
//! periodic = ["left", "right"]   # optional: two parts identified by a translation (every
//!                                #   field periodic; they take no [boundary] entry)
//!
//! [mesh.curves]                  # gmsh only: exact curves of physical groups, used at
//! cylinder = { circle = { centre = [1, 0.5], radius = 0.2 } }   # every level (boundary
//! wall = { line = { from = [0, 0], to = [2, 0] } }             # nodes and nearby cells)
//!
//! [physics]
//! model = "navier-stokes"        # or "stokes", or "elastic" (below)
//! nu = 0.1                       # kinematic viscosity
//! rho = 1                        # density: scales the reported pressures and forces
//! viscous = "gradient"           # or "symmetric" (2ν D(u):D(v))
//!
//! # model = "elastic" (SPEC §1) also takes:
//! #   shear-modulus = 4            # G of the neo-Hookean solid (required)
//! #   formulation = "thesis"       # | "thesis-sharp" | "blended"
//! #   epsilon-cells = 1.5          # smoothing width in cells (ε = epsilon-cells·h)
//! #   stress = "deviatoric"        # | "full" (the thesis' G·B in the momentum equation)
//! #   relax-time = 0.2             # blended: B → I in the fluid beyond ε (| "none")
//! #   b-stabilisation = "galerkin" # | "supg" | "streamline-diffusion" (b-delta = 1)
//! # and needs at least one
//! # [[solid]]
//! # centre = [0, 0]
//! # radius = 0.5
//! # with an optional
//! # [level-set]                    # stabilisation = "galerkin" | "supg" (delta = 1)
//! # reinitialisation = "none"      # | "brute-force" (subdivisions = 8) | "fast-brute-force"
//! #                                #   (subdivisions = 8) | "fast-marching" (subdivisions = 8)
//! #                                #   | "clipping" (band = 0.2) | "implicit" (lambda = 0.01)
//! # every = 1                      # post-step methods: reinitialise every k-th sub-step, or
//! # gradient-band = [0.5, 2.0]     #   when |∇φ| on the interface leaves [a, b] (0 < a < 1 < b)
//! # area-correction = "none"       # | "global": φ shifted so the total solid area stays the
//! #                                #   initial one, after each reinitialisation
//!
//! [body-force]                   # optional, flow models: f(x, y, t) per unit mass
//! f = ["1", "0"]
//!
//! [parameters]                   # names usable in every formula
//! Um = 1.5
//!
//! [boundary]                     # one entry per boundary part of the mesh
//! left = { type = "dirichlet", u = ["4*Um*y*(1-y)", "0"] }   # formulas in x, y, t
//! top = { type = "no-slip" }
//! right = { type = "do-nothing" }
//!
//! [initial]                      # type = rest | formula (u = [..]) | steady | checkpoint (file)
//! type = "rest"
//!
//! [time]                         # no [time] table: a steady scene
//! scheme = "fs"                  # be | cn | fs | theta (with theta = 0.6)
//! dt = 0.01
//! t-end = 1.0
//! rannacher-at = [0]             # optional: steps starting at data jumps (cn: 2 BE half steps)
//! [time.adaptive]                # optional: dt-min, dt-max, grow, shrink,
//! dt-min = 1e-4                  #   fast-iterations, slow-iterations
//!
//! [newton]                       # max-iterations, abs-tol, rel-tol, max-halvings,
//! max-iterations = 25            #   linear-solver, jacobian-reuse (0.3: keep the LU while ‖R‖ drops 3×),
//!                                #   krylov (e.g. 20: FGMRES on the kept LU instead of refactorising,
//!                                #   up to 20 iterations; with jacobian-reuse: chord steps first;
//!                                #   default 0 = off), krylov-refresh (5: refactorise for the next
//!                                #   step after an FGMRES solve of more iterations), extrapolate
//!                                #   (true or 1–3: start from the polynomial through the last states),
//!                                #   chord-limit (5: a fresh LU after a step of more chord steps)
//!
//! [output]
//! every = 10                     # VTK every N steps, or dt = 0.1 (time between outputs)
//! fields = ["velocity", "pressure", "speed"]
//!
//! [[diagnostics]]                # columns of the CSV/JSON time series
//! type = "force"                 # force | pressure-difference | probe | l2-error | shape
//!                                #   | solids (each solid's shape, and min_gap)
//! boundary = "cylinder"
//! columns = ["cd", "cl"]
//! coefficient = { u-mean = "2*Um/3", length = 0.1 }   # C = 2F/(ρ Ū² L)
//! ```
//!
//! Every error names the file, the key (dotted path) and what was expected.

pub mod checkpoint;
pub mod corners;
pub mod formula;
pub mod run;
pub mod validate;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::solid::level_set::redistance::{AreaCorrection, ReinitSchedule, Trigger};
use eulerfsi::solid::level_set::{Disk, Reinitialisation, Stabilisation};
use eulerfsi::time::scheme::TimeScheme;
use serde::{Deserialize, Deserializer};

use formula::{Formula, FormulaError, VectorFormula};

/// The scenes shipped with the binary (`harness/scenes/*.toml`).
pub const BUILTIN: [(&str, &str); 10] = [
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
    (
        "couette-race",
        include_str!("../../scenes/couette-race.toml"),
    ),
    (
        "two-balls-shear",
        include_str!("../../scenes/two-balls-shear.toml"),
    ),
    (
        "two-balls-shear-periodic",
        include_str!("../../scenes/two-balls-shear-periodic.toml"),
    ),
    (
        "two-balls-roll-over",
        include_str!("../../scenes/two-balls-roll-over.toml"),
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
    /// Every boundary part's velocity condition (the flow and elastic models; the
    /// transport model has none).
    #[serde(default)]
    pub boundary: BTreeMap<String, BoundaryTable>,
    /// `model = "transport"`: the given velocity u(x, y, t).
    pub velocity: Option<VelocityTable>,
    /// `[body-force]`: a force per unit mass in the momentum equation (the flow models).
    pub body_force: Option<BodyForceTable>,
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

/// `[velocity]` of `model = "transport"`: u = (u[0], u[1]) by formulas in x, y, t.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct VelocityTable {
    pub u: [Expr; 2],
}

/// `[body-force]`: f = (f[0], f[1]) per unit mass by formulas in x, y, t (what drives a
/// periodic channel, which has no inflow).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct BodyForceTable {
    pub f: [Expr; 2],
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
    /// Post-step methods and the area correction: every k-th sub-step.
    pub every: Option<usize>,
    /// Post-step methods and the area correction: when |∇φ| on the interface leaves [a, b].
    pub gradient_band: Option<[f64; 2]>,
    /// `"none"` or `"global"` (the total area of the solids held at its initial value).
    #[serde(default)]
    pub area_correction: AreaCorrectionName,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AreaCorrectionName {
    #[default]
    None,
    Global,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StabilisationName {
    #[default]
    Galerkin,
    Supg,
    StreamlineDiffusion,
}

impl StabilisationName {
    /// The solver's stabilisation with parameter δ.
    pub fn with_delta(self, delta: f64) -> Stabilisation {
        match self {
            Self::Galerkin => Stabilisation::Galerkin,
            Self::Supg => Stabilisation::Supg { delta },
            Self::StreamlineDiffusion => Stabilisation::StreamlineDiffusion { delta },
        }
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReinitialisationName {
    #[default]
    None,
    BruteForce,
    FastBruteForce,
    FastMarching,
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
    /// `[mesh.curves]`: exact curves attached to physical groups of a Gmsh mesh, by name.
    #[serde(default)]
    pub curves: BTreeMap<String, CurveTable>,
    /// Two boundary parts identified by a translation (`eulerfsi::fem::periodic`): every
    /// field periodic between them; they take no boundary condition.
    pub periodic: Option<[String; 2]>,
}

/// One entry of `[mesh.curves]`: `{ circle = { centre, radius } }` or
/// `{ line = { from, to } }`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub enum CurveTable {
    Circle(CircleTable),
    Line(LineTable),
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleTable {
    pub centre: [f64; 2],
    pub radius: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineTable {
    pub from: [f64; 2],
    pub to: [f64; 2],
}

impl CurveTable {
    pub fn curve(&self) -> eulerfsi::fem::mesh::Curve {
        match self {
            Self::Circle(c) => eulerfsi::fem::mesh::Curve::Circle {
                centre: c.centre,
                radius: c.radius,
            },
            Self::Line(l) => eulerfsi::fem::mesh::Curve::Line {
                from: l.from,
                to: l.to,
            },
        }
    }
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
    /// Required by the flow and elastic models; the transport model has no fluid.
    pub nu: Option<f64>,
    #[serde(default)]
    pub viscous: ViscousForm,
    /// G of the neo-Hookean solid (`model = "elastic"` only).
    pub shear_modulus: Option<f64>,
    /// `model = "elastic"` only; default thesis.
    pub formulation: Option<FormulationName>,
    /// Width of the smoothed transitions in cells (`model = "elastic"` only; default 1.5).
    pub epsilon_cells: Option<f64>,
    /// How the solid stress enters the momentum equation (`model = "elastic"` only).
    pub stress: Option<StressName>,
    /// `blended` only: the fluid relaxation time τ_r, or "none".
    pub relax_time: Option<RelaxTime>,
    /// Stabilisation of the B equation (`model = "elastic"` only; default galerkin).
    pub b_stabilisation: Option<StabilisationName>,
    /// δ of the B stabilisation (default 1).
    pub b_delta: Option<f64>,
}

/// `physics.stress`: [`eulerfsi::solid::elastic::StressForm`].
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StressName {
    Deviatoric,
    Full,
}

/// `physics.relax-time`: a positive time or "none".
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum RelaxTime {
    Time(f64),
    Word(NoRelaxation),
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoRelaxation {
    None,
}

pub use crate::setups::formulation::FormulationName;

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
    /// The level set φ alone, carried by a given velocity (`[velocity]`): no pressure, no
    /// flow (thesis §3.2).
    Transport,
}

impl Model {
    pub fn name(self) -> &'static str {
        match self {
            Model::NavierStokes => "navier-stokes",
            Model::Stokes => "stokes",
            Model::Elastic => "elastic",
            Model::Transport => "transport",
        }
    }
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
    /// u = 0. (`{}`: a struct variant, so that a stray key such as `u` is an error.)
    NoSlip {},
    /// The natural outflow condition of the viscous form.
    DoNothing {},
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", deny_unknown_fields, rename_all = "kebab-case")]
pub enum InitialTable {
    /// u = 0 (the Dirichlet values set on the boundary). (`{}`: a struct variant, so that a
    /// stray key is an error.)
    Rest {},
    /// u(x, y, t₀) by formulas.
    Formula { u: [Expr; 2] },
    /// The steady flow with the boundary data at t₀, solved first (by exact Newton), after
    /// the steady flows at the viscosities of `continuation` (largest first) when Newton
    /// from rest would not converge at the scene's ν.
    Steady {
        #[serde(default)]
        continuation: Vec<f64>,
    },
    /// The state a run saved (`NAME.checkpoint`, [`checkpoint`]), path relative to the
    /// scene file: the run continues from its time.
    Checkpoint { file: String },
}

impl Default for InitialTable {
    fn default() -> Self {
        Self::Rest {}
    }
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
    /// Times at which the data jump (e.g. walls that start or stop): the step starting
    /// there is two backward Euler half steps (Rannacher's start-up) when the scheme is cn.
    #[serde(default)]
    pub rannacher_at: Vec<f64>,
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
    /// Krylov acceleration (default 0 = off): Newton steps solve the current Jacobian by FGMRES
    /// preconditioned by the kept factorisation, refactorising when FGMRES needs more than
    /// this many iterations; 0 = off (exact Newton, or chord steps with `jacobian-reuse`).
    /// With `jacobian-reuse` too, chord steps come first while they contract by that
    /// factor, and FGMRES replaces the refactorisation after a change of Δt (the
    /// Fractional-Step-θ sub-steps keep the factorisation, scaled, with or without Krylov).
    #[serde(default = "NewtonTable::default_krylov")]
    pub krylov: usize,
    /// With `krylov`: refactorise before the next Newton step when FGMRES needed more than
    /// this many iterations (default 5, [`eulerfsi::newton::KrylovSettings`]); at most
    /// `krylov`. Where a factorisation costs tens of FGMRES iterations (the elastic scenes
    /// from level 5 on) a bound near `krylov` keeps it longer.
    pub krylov_refresh: Option<usize>,
    /// Start each step's Newton from the extrapolation of the last states (the flow models;
    /// the last sub-step states for Fractional-Step-θ): `true` or 1 the linear one through
    /// the last two, 2 and 3 the quadratic and cubic through the last three and four
    /// (`TimeState::extrapolation_degree`), `false` or 0 none.
    #[serde(default, deserialize_with = "extrapolation_degree")]
    pub extrapolate: usize,
    /// With `jacobian-reuse`: a time step that took more than this many chord steps leaves
    /// its factorisation for a fresh one at the next step (`NewtonSettings::chord_limit`);
    /// not given: renewed by the contraction test alone.
    pub chord_limit: Option<usize>,
}

/// The highest degree `newton.extrapolate` accepts.
pub const MAX_EXTRAPOLATION_DEGREE: usize = 3;

/// `newton.extrapolate`: a flag (`true` = degree 1) or the degree itself.
fn extrapolation_degree<'de, D: Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = usize;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(
                f,
                "true, false or an extrapolation degree 0..={MAX_EXTRAPOLATION_DEGREE}"
            )
        }
        fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<usize, E> {
            Ok(usize::from(v))
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<usize, E> {
            match u64::try_from(v) {
                Ok(d) => self.visit_u64(d),
                Err(_) => Err(E::invalid_value(serde::de::Unexpected::Signed(v), &self)),
            }
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<usize, E> {
            match usize::try_from(v) {
                Ok(d) if d <= MAX_EXTRAPOLATION_DEGREE => Ok(d),
                _ => Err(E::invalid_value(serde::de::Unexpected::Unsigned(v), &self)),
            }
        }
    }
    d.deserialize_any(V)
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
    /// Off by default: on the dfg-2d2 scene at level 1 (t ≤ 2, Δt = 0.01, jacobian-reuse
    /// 0.5, a loaded machine) Krylov 20 made Crank–Nicolson slower (21.2 s against 16.3 s)
    /// and Fractional-Step-θ only a little faster (41.6 s against 46.6 s): the chord steps
    /// on the factorisation of the other sub-step keep contracting, so FGMRES rarely takes
    /// over (measured before the sub-steps shared a scaled factorisation). The elastic
    /// scenes gain from it from level 5 on (cylinder-shear to t = 12: level 5 21.5 s
    /// against 72.3 s), but it changes Newton's iterates, and the stability map's Newton
    /// failures were measured without it, so the default keeps every scene as it was.
    fn default_krylov() -> usize {
        0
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
            krylov: Self::default_krylov(),
            krylov_refresh: None,
            extrapolate: 0,
            chord_limit: None,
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
    /// Each solid's shape ([`eulerfsi::solid::solids`]): [`SOLID_COLUMNS`] with the
    /// solid's number (1, 2, … in the order of `[[solid]]`), then [`SOLIDS_TAIL_COLUMNS`]:
    /// `min_gap`, the closest approach of two disks' interfaces, `curves`, the closed
    /// interface curves found (more than the disks: stray pieces of solid), |∇φ| on the
    /// interface and the reinitialisations' count and cost.
    Solids {},
}

/// The columns of `type = "solids"` per solid, suffixed `_1`, `_2`, …: its area, centroid,
/// Taylor deformation (second moments) and largest radius deviation from its own radius.
pub const SOLID_COLUMNS: [&str; 5] = ["area", "cx", "cy", "taylor_d", "radius_dev"];

/// The columns of `type = "solids"` after the per-solid ones: the closest approach of two
/// interfaces, the closed curves, the range of |∇φ| on the interface (segment midpoints),
/// and the post-step reinitialisations so far with their seconds (SPEC §3; thesis §3.3).
pub const SOLIDS_TAIL_COLUMNS: [&str; 6] = [
    "min_gap",
    "curves",
    "grad_min",
    "grad_max",
    "reinit_calls",
    "reinit_s",
];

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
            DiagnosticTable::Solids {} => Vec::new(),
        }
    }

    /// The CSV columns with `solids` solids in the scene (`type = "solids"` has a group
    /// per solid).
    pub fn columns_with(&self, solids: usize) -> Vec<String> {
        match self {
            DiagnosticTable::Solids {} => {
                let mut out: Vec<String> = (1..=solids)
                    .flat_map(|i| SOLID_COLUMNS.map(|c| format!("{c}_{i}")))
                    .collect();
                out.extend(SOLIDS_TAIL_COLUMNS.map(String::from));
                out
            }
            _ => self.columns(),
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
    /// The steady flow, after the steady flows at these viscosities (a continuation).
    Steady {
        continuation: Vec<f64>,
    },
    /// A checkpoint file (resolved against the scene's folder; it exists).
    Checkpoint(PathBuf),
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
    Solids,
}

/// The elastic model of a scene, checked (`model = "elastic"`).
#[derive(Debug, Clone)]
pub struct ElasticModel {
    pub shear_modulus: f64,
    pub formulation: FormulationName,
    pub epsilon_cells: f64,
    pub stress_form: eulerfsi::solid::elastic::StressForm,
    /// `blended`'s fluid relaxation time (None: no relaxation).
    pub relax_time: Option<f64>,
    pub b_stabilisation: Stabilisation,
    pub disks: Vec<Disk>,
    pub stabilisation: Stabilisation,
    pub reinitialisation: Reinitialisation,
    pub reinit_schedule: ReinitSchedule,
}

/// The transport model of a scene, checked (`model = "transport"`).
#[derive(Debug, Clone)]
pub struct TransportModel {
    pub velocity: VectorFormula,
    pub disks: Vec<Disk>,
    pub stabilisation: Stabilisation,
    pub reinitialisation: Reinitialisation,
    pub reinit_schedule: ReinitSchedule,
}

/// The time stepping of an unsteady scene.
#[derive(Debug, Clone)]
pub struct TimeStepping {
    pub scheme: TimeScheme,
    pub dt: f64,
    pub t_start: f64,
    pub t_end: f64,
    pub adaptive: Option<eulerfsi::time::step_control::StepControl>,
    /// `[time] rannacher-at`: the steps that start at these times use Rannacher's start-up.
    pub discontinuities: Vec<f64>,
}

/// A scene ready to run.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Short name (file stem), used for the output files.
    pub name: String,
    /// Where it came from, for messages.
    pub source: String,
    /// The scene file on disk (None: built in), which a run must never overwrite.
    pub path: Option<PathBuf>,
    /// What the user should know but that does not stop the run (boundary parts whose
    /// data disagree at a shared node, [`corners`]); `eulerfsi run` prints them.
    pub warnings: Vec<String>,
    pub file: SceneFile,
    pub coarse_mesh: QuadMesh,
    /// One condition per boundary part of the mesh, in the mesh's order.
    pub boundary: Vec<(String, BoundaryCondition)>,
    pub initial: InitialState,
    pub time: Option<TimeStepping>,
    pub diagnostics: Vec<Diagnostic>,
    /// `Some` for `model = "elastic"`.
    pub elastic: Option<ElasticModel>,
    /// `Some` for `model = "transport"`.
    pub transport: Option<TransportModel>,
    /// ν (0 for the transport model, which has no fluid).
    pub nu: f64,
    /// `[body-force]` (flow models).
    pub body_force: Option<VectorFormula>,
}

impl Scene {
    pub fn is_steady(&self) -> bool {
        self.time.is_none()
    }
    pub fn level(&self) -> usize {
        self.file.level
    }
    /// All diagnostic columns in order; `force_t` (the time the forces of a step belong
    /// to, `eulerfsi::flow::steady::forces`) before the first force.
    pub fn diagnostic_columns(&self) -> Vec<String> {
        let mut out = Vec::new();
        for d in &self.file.diagnostics {
            if matches!(d, DiagnosticTable::Force { .. }) && !out.iter().any(|c| c == "force_t") {
                out.push("force_t".to_string());
            }
            out.extend(d.columns_with(self.file.solid.len()));
        }
        out
    }

    /// The solids of the elastic or transport model (none for the flow models).
    pub fn disks(&self) -> &[Disk] {
        match (&self.elastic, &self.transport) {
            (Some(m), _) => &m.disks,
            (_, Some(m)) => &m.disks,
            _ => &[],
        }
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
    let mut scene = load_str(&text, &name, &file, path.parent(), sets)?;
    scene.path = Some(path.to_path_buf());
    Ok(scene)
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
            .unwrap_or_else(|| "; this type takes no keys besides `type`".to_string());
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

    // the size first: a coarse mesh or a level that cannot fit is refused before the
    // coarse mesh is built
    if let Some(cells) = validate::coarse_cells(&file.mesh) {
        validate::check_size(&file, source, cells)?;
    }
    let physics = &file.physics;
    let is_transport = physics.model == Model::Transport;
    let nu = match (physics.nu, is_transport) {
        (Some(_), true) => {
            return Err(bad(
                "physics.nu",
                "model \"transport\" has no fluid; remove nu".into(),
            ))
        }
        (None, true) => 0.0,
        (None, false) => {
            return Err(bad(
                "physics.nu",
                format!(
                    "missing required key (model \"{}\" needs the viscosity)",
                    physics.model.name()
                ),
            ))
        }
        (Some(nu), false) if nu > 0.0 && nu.is_finite() => nu,
        (Some(nu), false) => {
            return Err(bad("physics.nu", format!("must be positive, got {nu}")));
        }
    };
    if !(physics.rho > 0.0 && physics.rho.is_finite()) {
        return Err(bad(
            "physics.rho",
            format!("must be positive, got {}", physics.rho),
        ));
    }

    let mut coarse_mesh = build_mesh(&file.mesh, source, dir)?;
    validate::check_size(&file, source, coarse_mesh.n_cells() as f64)?;
    if let Some([a, b]) = &file.mesh.periodic {
        coarse_mesh
            .set_periodic(a, b)
            .map_err(|e| bad("mesh.periodic", e.to_string()))?;
    }
    let body_force = match &file.body_force {
        None => None,
        Some(_) if !matches!(physics.model, Model::NavierStokes | Model::Stokes) => {
            return Err(bad(
                "body-force",
                format!(
                    "only the flow models (\"stokes\", \"navier-stokes\") take a body force; the scene's model is \"{}\"",
                    physics.model.name()
                ),
            ))
        }
        Some(f) => Some(vector("body-force.f", &f.f)?),
    };
    let parts: Vec<&str> = coarse_mesh
        .boundary_parts
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    let periodic_part = |name: &str| {
        coarse_mesh
            .boundary_part(name)
            .is_some_and(|i| coarse_mesh.is_periodic_part(i))
    };
    for key in file.boundary.keys() {
        if periodic_part(key) {
            return Err(bad(
                &format!("boundary.{key}"),
                format!("part \"{key}\" is periodic (mesh.periodic): it takes no condition"),
            ));
        }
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
    if is_transport && !file.boundary.is_empty() {
        return Err(bad(
            "boundary",
            "model \"transport\" has no velocity conditions: φ is held where [velocity] enters the domain; remove [boundary]".into(),
        ));
    }
    let mut boundary = Vec::new();
    for part in parts.iter().filter(|p| !is_transport && !periodic_part(p)) {
        let key = format!("boundary.{part}");
        let bc = match file.boundary.get(*part) {
            None => {
                return Err(bad(
                    &key,
                    format!(
                        "missing condition for boundary part \"{part}\"; every part ({}) needs one",
                        parts
                            .iter()
                            .filter(|p| !periodic_part(p))
                            .copied()
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ))
            }
            Some(BoundaryTable::Dirichlet { u }) => {
                BoundaryCondition::Dirichlet(vector(&format!("{key}.u"), u)?)
            }
            Some(BoundaryTable::NoSlip {}) => {
                BoundaryCondition::Dirichlet(vector(&key, &[Expr("0".into()), Expr("0".into())])?)
            }
            Some(BoundaryTable::DoNothing {}) => BoundaryCondition::DoNothing,
        };
        boundary.push((part.to_string(), bc));
    }

    let initial = match &file.initial {
        InitialTable::Rest {} => InitialState::Rest,
        InitialTable::Formula { u } => InitialState::Formula(vector("initial.u", u)?),
        InitialTable::Steady { continuation } => {
            if let Some((i, nu)) = continuation
                .iter()
                .enumerate()
                .find(|(_, nu)| !(**nu > 0.0 && nu.is_finite()))
            {
                return Err(bad(
                    &format!("initial.continuation[{i}]"),
                    format!("must be a positive viscosity, got {nu}"),
                ));
            }
            InitialState::Steady {
                continuation: continuation.clone(),
            }
        }
        InitialTable::Checkpoint { file } => {
            let path = dir.map_or_else(|| PathBuf::from(file), |d| d.join(file));
            if !path.is_file() {
                return Err(bad(
                    "initial.file",
                    format!("no checkpoint file {}", path.display()),
                ));
            }
            InitialState::Checkpoint(path)
        }
    };

    let time = match &file.time {
        None => {
            if !matches!(file.initial, InitialTable::Rest {}) {
                return Err(bad(
                    "initial",
                    "a steady scene (no [time] table) has no initial state; remove [initial] or add [time]".into(),
                ));
            }
            None
        }
        Some(t) => Some(time_stepping(t, source)?),
    };
    if file.newton.extrapolate > 0 && !matches!(physics.model, Model::NavierStokes | Model::Stokes)
    {
        return Err(bad(
            "newton.extrapolate",
            format!(
                "only the flow models extrapolate the start of a step; the scene's model is \"{}\"",
                physics.model.name()
            ),
        ));
    }
    let elastic = elastic_model(&file, source)?;
    let transport = transport_model(&file, source, &vector)?;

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
        for c in d.columns_with(file.solid.len()) {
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
        if transport.is_some()
            && !matches!(d, DiagnosticTable::Shape {} | DiagnosticTable::Solids {})
        {
            return Err(bad(
                &format!("{key}.type"),
                "model \"transport\" has only the \"shape\" and \"solids\" diagnostics (no flow to measure)".into(),
            ));
        }
        diagnostics.push(match d {
            DiagnosticTable::Force {
                boundary,
                columns,
                coefficient,
            } => {
                let part = part_index(&format!("{key}.boundary"), boundary)?;
                if coarse_mesh.is_periodic_part(part) {
                    return Err(bad(
                        &format!("{key}.boundary"),
                        format!("part \"{boundary}\" is periodic: no force acts on it"),
                    ));
                }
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
            DiagnosticTable::Shape {} if elastic.is_none() && transport.is_none() => {
                return Err(bad(
                    &format!("{key}.type"),
                    "\"shape\" measures the solids of model \"elastic\" or \"transport\"; this scene has none"
                        .into(),
                ))
            }
            DiagnosticTable::Shape {} => Diagnostic::Shape,
            DiagnosticTable::Solids {} if elastic.is_none() && transport.is_none() => {
                return Err(bad(
                    &format!("{key}.type"),
                    "\"solids\" measures the solids of model \"elastic\" or \"transport\"; this scene has none"
                        .into(),
                ))
            }
            DiagnosticTable::Solids {} => Diagnostic::Solids,
        });
    }

    let out = &file.output;
    if let Some(i) = out
        .fields
        .iter()
        .position(|f| transport.is_some() && *f != OutputFieldName::Phi)
    {
        return Err(bad(
            &format!("output.fields[{i}]"),
            "model \"transport\" writes only \"phi\"".into(),
        ));
    }
    if elastic.is_none() && transport.is_none() {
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
    let solver = &file.newton.linear_solver;
    let multigrid = eulerfsi::linsolve::multigrid::NAMES.contains(&solver.as_str());
    if !multigrid
        && eulerfsi::linsolve::solver_by_name(solver.strip_suffix("+sc").unwrap_or(solver)).is_err()
    {
        return Err(bad(
            "newton.linear-solver",
            format!(
                "unknown linear solver \"{}\"; expected one of {} (the LU back ends optionally \
                 with +sc)",
                file.newton.linear_solver,
                eulerfsi::linsolve::available_solvers().join(", ")
            ),
        ));
    }

    let scene = Scene {
        name: name.to_string(),
        source: source.to_string(),
        path: None,
        warnings: Vec::new(),
        coarse_mesh,
        boundary,
        initial,
        time,
        diagnostics,
        elastic,
        transport,
        nu,
        body_force,
        file,
    };
    validate::check_scene(&scene)?;
    let mut scene = scene;
    let t0 = scene.time.as_ref().map_or(0.0, |t| t.t_start);
    scene.warnings = corners::disagreements(&scene, t0);
    Ok(scene)
}

/// The elastic model's keys: required and checked for `model = "elastic"`, rejected for
/// the flow models (they would be silently ignored there).
fn elastic_model(file: &SceneFile, source: &str) -> Result<Option<ElasticModel>, SceneError> {
    let bad = |key: &str, message: String| invalid(source, key, message);
    let physics = &file.physics;
    if physics.model != Model::Elastic {
        let model = physics.model.name();
        let transport = physics.model == Model::Transport;
        let stray = [
            ("physics.shear-modulus", physics.shear_modulus.is_some()),
            ("physics.formulation", physics.formulation.is_some()),
            ("physics.epsilon-cells", physics.epsilon_cells.is_some()),
            ("physics.stress", physics.stress.is_some()),
            ("physics.relax-time", physics.relax_time.is_some()),
            ("physics.b-stabilisation", physics.b_stabilisation.is_some()),
            ("physics.b-delta", physics.b_delta.is_some()),
            ("solid", !file.solid.is_empty() && !transport),
            ("level-set", file.level_set.is_some() && !transport),
        ];
        if let Some((key, _)) = stray.iter().find(|(_, present)| *present) {
            let takers = if key.starts_with("physics") {
                "model \"elastic\" takes"
            } else {
                "models \"elastic\" and \"transport\" take"
            };
            return Err(bad(
                key,
                format!("only {takers} this; the scene's model is \"{model}\""),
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
    // G = 0 is allowed: the control run of a sweep (the disk is then a passive fluid
    // region, B still transported)
    if !(g >= 0.0 && g.is_finite()) {
        return Err(bad(
            "physics.shear-modulus",
            format!("must be ≥ 0 (0: no elastic stress, the control run), got {g}"),
        ));
    }
    let epsilon_cells = physics.epsilon_cells.unwrap_or(1.5);
    if !(epsilon_cells > 0.0 && epsilon_cells.is_finite()) {
        return Err(bad(
            "physics.epsilon-cells",
            format!("must be positive, got {epsilon_cells}"),
        ));
    }
    let formulation = physics.formulation.unwrap_or_default();
    let relax_time = match physics.relax_time {
        _ if formulation != FormulationName::Blended => {
            if physics.relax_time.is_some() {
                return Err(bad(
                    "physics.relax-time",
                    format!(
                        "only formulation \"blended\" relaxes B in the fluid; this scene's is \"{}\"",
                        formulation.name()
                    ),
                ));
            }
            None
        }
        None => crate::setups::formulation::DEFAULT_RELAX_TIME,
        Some(RelaxTime::Word(NoRelaxation::None)) => None,
        Some(RelaxTime::Time(t)) if t > 0.0 && t.is_finite() => Some(t),
        Some(RelaxTime::Time(t)) => {
            return Err(bad(
                "physics.relax-time",
                format!("must be a positive time or \"none\", got {t}"),
            ))
        }
    };
    let b_name = physics.b_stabilisation.unwrap_or_default();
    if physics.b_delta.is_some() && b_name == StabilisationName::Galerkin {
        return Err(bad(
            "physics.b-delta",
            "only b-stabilisation \"supg\" or \"streamline-diffusion\" takes b-delta".into(),
        ));
    }
    let b_delta = physics.b_delta.unwrap_or(1.0);
    if !(b_delta > 0.0 && b_delta.is_finite()) {
        return Err(bad(
            "physics.b-delta",
            format!("must be positive, got {b_delta}"),
        ));
    }
    let b_stabilisation = b_name.with_delta(b_delta);
    let stress_form = match physics.stress {
        None | Some(StressName::Deviatoric) => eulerfsi::solid::elastic::StressForm::Deviatoric,
        Some(StressName::Full) => eulerfsi::solid::elastic::StressForm::Full,
    };
    let disks = solid_disks(file, source)?;
    unsteady_from_rest(file, source)?;
    for (i, d) in file.diagnostics.iter().enumerate() {
        if matches!(d, DiagnosticTable::Force { .. }) {
            return Err(bad(
                &format!("diagnostics[{i}].type"),
                "\"force\" is the volume force of the flow models; model \"elastic\" does not have it"
                    .into(),
            ));
        }
    }
    let (stabilisation, reinitialisation, reinit_schedule) = level_set_methods(file, source)?;
    Ok(Some(ElasticModel {
        shear_modulus: g,
        formulation,
        epsilon_cells,
        stress_form,
        relax_time,
        b_stabilisation,
        disks,
        stabilisation,
        reinitialisation,
        reinit_schedule,
    }))
}

/// The `[[solid]]` disks (at least one) of the elastic and transport models.
fn solid_disks(file: &SceneFile, source: &str) -> Result<Vec<Disk>, SceneError> {
    let bad = |key: &str, message: String| invalid(source, key, message);
    if file.solid.is_empty() {
        return Err(bad(
            "solid",
            format!(
                "model \"{}\" needs at least one [[solid]] with centre = [x, y] and radius",
                file.physics.model.name()
            ),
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
    Ok(disks)
}

/// The elastic and transport models are unsteady and start from their solids' initial
/// state: `[time]` is required and `[initial]` has nothing to say.
fn unsteady_from_rest(file: &SceneFile, source: &str) -> Result<(), SceneError> {
    let model = file.physics.model.name();
    if file.time.is_none() {
        return Err(invalid(
            source,
            "time",
            format!(
                "missing required table (model \"{model}\" is unsteady: give scheme, dt, t-end)"
            ),
        ));
    }
    if !matches!(
        file.initial,
        InitialTable::Rest {} | InitialTable::Checkpoint { .. }
    ) {
        return Err(invalid(
            source,
            "initial",
            format!(
                "model \"{model}\" starts from its solids (φ the distance to the disks, B = I in them) or from a checkpoint; [initial] takes only type = \"checkpoint\""
            ),
        ));
    }
    Ok(())
}

/// The `[level-set]` methods (thesis ch. 3): stabilisation and reinitialisation, every
/// parameter checked to belong to the method chosen.
fn level_set_methods(
    file: &SceneFile,
    source: &str,
) -> Result<(Stabilisation, Reinitialisation, ReinitSchedule), SceneError> {
    let bad = |key: &str, message: String| invalid(source, key, message);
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
        ls.stabilisation != StabilisationName::Galerkin,
        "stabilisation \"supg\" or \"streamline-diffusion\"",
    )?;
    let stabilisation = match ls.stabilisation {
        StabilisationName::Galerkin => Stabilisation::Galerkin,
        other => other.with_delta(positive("delta", ls.delta.unwrap_or(1.0))?),
    };
    let r = ls.reinitialisation;
    only(
        "subdivisions",
        ls.subdivisions.is_some(),
        matches!(
            r,
            ReinitialisationName::BruteForce
                | ReinitialisationName::FastBruteForce
                | ReinitialisationName::FastMarching
        ),
        "reinitialisation \"brute-force\", \"fast-brute-force\" or \"fast-marching\"",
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
        ReinitialisationName::BruteForce
        | ReinitialisationName::FastBruteForce
        | ReinitialisationName::FastMarching => {
            let subdivisions = ls.subdivisions.unwrap_or(8);
            if subdivisions == 0 {
                return Err(bad("level-set.subdivisions", "must be at least 1".into()));
            }
            match r {
                ReinitialisationName::BruteForce => Reinitialisation::BruteForce { subdivisions },
                ReinitialisationName::FastBruteForce => {
                    Reinitialisation::FastBruteForce { subdivisions }
                }
                _ => Reinitialisation::FastMarching { subdivisions },
            }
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
    // when: only a post-step method or an area correction has a schedule
    let area_correction = match ls.area_correction {
        AreaCorrectionName::None => AreaCorrection::None,
        AreaCorrectionName::Global => AreaCorrection::Global,
    };
    let post_step = !matches!(
        r,
        ReinitialisationName::None | ReinitialisationName::Implicit
    ) || area_correction != AreaCorrection::None;
    let scheduled_by = "a post-step reinitialisation (\"brute-force\", \"fast-brute-force\", \"fast-marching\", \"clipping\") or area-correction = \"global\"";
    only("every", ls.every.is_some(), post_step, scheduled_by)?;
    only(
        "gradient-band",
        ls.gradient_band.is_some(),
        post_step,
        scheduled_by,
    )?;
    let trigger = match (ls.every, ls.gradient_band) {
        (Some(_), Some(_)) => {
            return Err(bad(
                "level-set.gradient-band",
                "give either every = k or gradient-band = [a, b], not both".into(),
            ))
        }
        (Some(k), None) => {
            if k == 0 {
                return Err(bad(
                    "level-set.every",
                    "must be a whole number ≥ 1 (reinitialise every k-th sub-step)".into(),
                ));
            }
            Trigger::Every { k }
        }
        (None, Some([lo, hi])) => {
            if !(lo > 0.0 && lo < 1.0 && hi > 1.0 && hi.is_finite()) {
                return Err(bad(
                    "level-set.gradient-band",
                    format!("must be [a, b] with 0 < a < 1 < b, got [{lo}, {hi}]"),
                ));
            }
            Trigger::GradientBand { lo, hi }
        }
        (None, None) => Trigger::Every { k: 1 },
    };
    let schedule = ReinitSchedule {
        trigger,
        area_correction,
    };
    Ok((stabilisation, reinitialisation, schedule))
}

/// Compiles a vector formula given at a key (the scene's parameters already bound).
type VectorCompiler<'a> = dyn Fn(&str, &[Expr; 2]) -> Result<VectorFormula, SceneError> + 'a;

/// The transport model's keys (`model = "transport"`): the velocity formulas, the disks
/// and the level-set methods; `[velocity]` is rejected for the other models.
fn transport_model(
    file: &SceneFile,
    source: &str,
    vector: &VectorCompiler,
) -> Result<Option<TransportModel>, SceneError> {
    if file.physics.model != Model::Transport {
        if file.velocity.is_some() {
            return Err(invalid(
                source,
                "velocity",
                format!(
                    "only model \"transport\" takes a given velocity; the scene's model is \"{}\"",
                    file.physics.model.name()
                ),
            ));
        }
        return Ok(None);
    }
    let velocity = file.velocity.as_ref().ok_or_else(|| {
        invalid(
            source,
            "velocity",
            "missing required table (model \"transport\" needs u = [\"u1(x, y, t)\", \"u2(x, y, t)\"])",
        )
    })?;
    let disks = solid_disks(file, source)?;
    unsteady_from_rest(file, source)?;
    let (stabilisation, reinitialisation, reinit_schedule) = level_set_methods(file, source)?;
    Ok(Some(TransportModel {
        velocity: vector("velocity.u", &velocity.u)?,
        disks,
        stabilisation,
        reinitialisation,
        reinit_schedule,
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
            let d = eulerfsi::time::step_control::StepControl::default();
            let c = eulerfsi::time::step_control::StepControl {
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
    for (i, &at) in t.rannacher_at.iter().enumerate() {
        if !(at.is_finite() && at >= t.t_start && at < t.t_end) {
            return Err(bad(
                &format!("time.rannacher-at[{i}]"),
                format!(
                    "must be a time in [t-start, t-end) = [{}, {}), got {at}",
                    t.t_start, t.t_end
                ),
            ));
        }
    }
    Ok(TimeStepping {
        scheme,
        dt: t.dt,
        t_start: t.t_start,
        t_end: t.t_end,
        adaptive,
        discontinuities: t.rannacher_at.clone(),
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
    let geometry_error =
        |e: eulerfsi::fem::coarse_meshes::GeometryError| bad("mesh", e.to_string());
    let all = [
        ("x", m.x.is_some()),
        ("y", m.y.is_some()),
        ("cells", m.cells.is_some()),
        ("r-inner", m.r_inner.is_some()),
        ("r-outer", m.r_outer.is_some()),
    ];
    if m.geometry.is_some() && !m.curves.is_empty() {
        return Err(bad(
            "mesh.curves",
            "only for a Gmsh mesh (gmsh = \"file.msh\"); the built-in geometries carry their exact curves".into(),
        ));
    }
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
            let mut mesh =
                eulerfsi::io::gmsh::read_msh(&path).map_err(|e| bad("mesh.gmsh", e.to_string()))?;
            // Each curve is checked against the nodes of its group before it is attached
            // (`QuadMesh::attach_curve`): a wrong centre or radius is an error, not a mesh
            // whose boundary cells were dragged onto another circle.
            for (name, c) in &m.curves {
                mesh.attach_curve(name, c.curve()).map_err(|e| {
                    bad(&format!("mesh.curves.{name}"), format!("{}: {e}", path.display()))
                })?;
            }
            Ok(mesh)
        }
        (Some(GeometryKind::UnitSquare), None) => {
            unused(&all, "geometry \"unit-square\"")?;
            Ok(QuadMesh::unit_square(0))
        }
        (Some(GeometryKind::DfgChannel), None) => {
            unused(&all, "geometry \"dfg-channel\"")?;
            eulerfsi::fem::coarse_meshes::dfg_channel().map_err(|e| bad("mesh", e.to_string()))
        }
        (Some(GeometryKind::Rectangle), None) => {
            let what = "geometry \"rectangle\"";
            need("x", what, m.x.is_some())?;
            need("y", what, m.y.is_some())?;
            unused(&all[3..], what)?;
            let (x, y) = (m.x.unwrap(), m.y.unwrap());
            let [nx, ny] = m.cells.unwrap_or([1, 1]);
            eulerfsi::fem::coarse_meshes::rectangle(x[0], x[1], y[0], y[1], nx, ny)
                .map_err(geometry_error)
        }
        (Some(GeometryKind::Annulus), None) => {
            let what = "geometry \"annulus\"";
            need("r-inner", what, m.r_inner.is_some())?;
            need("r-outer", what, m.r_outer.is_some())?;
            unused(&all[..2], what)?;
            let [nt, nr] = m.cells.unwrap_or([8, 1]);
            eulerfsi::fem::coarse_meshes::annulus(m.r_inner.unwrap(), m.r_outer.unwrap(), nt, nr)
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
