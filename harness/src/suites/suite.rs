//! What every suite is to the rest of the harness: the [`Suite`] trait, the options of one
//! run ([`SuiteOptions`], filled by `eulerfsi verify` from its command line or by a report
//! profile), and the report profiles ([`Profile`], [`ReportPlan`]).

use eulerfsi::newton::{JacobianUpdate, KrylovSettings};
use std::io;
use std::path::Path;

use eulerfsi::fem::coarse_meshes::DfgChannelMesh;
use eulerfsi::fem::element::PressureBasis;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::solid::elastic::StressForm;
use eulerfsi::solid::level_set::Stabilisation;
use eulerfsi::time::scheme::TimeScheme;

use crate::common::{HarnessError, Levels};
use crate::plots::loglog::convergence_plots;
use crate::plots::PlotFile;
use crate::results::{Bound, SuiteResult};
use crate::setups::cylinder_shear::CylinderShearConfig;
use crate::setups::unit_square::MeshKind;

/// A verification suite: how it runs, what it judges, how the report shows it.
pub trait Suite: Sync {
    /// The name of `eulerfsi verify NAME` and of the result (`SuiteResult::suite`).
    fn name(&self) -> &'static str;

    /// One line: what the suite checks.
    fn description(&self) -> &'static str;

    /// The runs of a report profile, merged in this order ([`Suite::merge`]) into the
    /// suite's one result. Every profile runs every suite.
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions>;

    /// One run; the result carries the suite's bounds ([`Suite::bounds`]).
    fn run(&self, options: &SuiteOptions) -> Result<SuiteResult, HarnessError>;

    /// The floors and ceilings on the summary of `result` (the rates and errors judged).
    fn bounds(&self, result: &SuiteResult) -> Vec<Bound>;

    /// Adds `other` (another run of this suite: other levels, steps or model variants) to
    /// `into`; `false` if this suite's runs cannot be merged. The bounds are set again by
    /// the caller.
    fn merge(&self, into: &mut SuiteResult, other: &SuiteResult) -> bool {
        let _ = (into, other);
        false
    }

    /// Results derived from this suite's, shown after it (the speed against NGSolve of
    /// `mms-stokes`).
    fn companions(&self, result: &SuiteResult) -> Result<Vec<SuiteResult>, HarnessError> {
        let _ = result;
        Ok(Vec::new())
    }

    /// The suite's own table(s) in the report, instead of the convergence tables.
    fn markdown(&self, result: &SuiteResult) -> Option<String> {
        let _ = result;
        None
    }

    /// The suite's figures in `dir`, file names starting with `stem`; by default the two
    /// log–log convergence plots (where the suite declares an h column).
    fn plots(&self, result: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
        convergence_plots(result, dir, stem)
    }

    /// Whether `--mesh` and `--pressure-basis` apply (the MMS suites).
    fn takes_mesh_options(&self) -> bool {
        false
    }
}

/// The options of one run; `None` or empty means the suite's default.
#[derive(Debug, Clone, PartialEq)]
pub struct SuiteOptions {
    pub levels: Option<Levels>,
    /// Timing repeats per level (median and spread are reported).
    pub repeats: usize,
    /// The linear solver by name (`common::make_solver`).
    pub solver: String,
    /// Gauss points per direction in assembly.
    pub quadrature: usize,
    /// Meshes of the MMS suites.
    pub meshes: Vec<MeshKind>,
    /// P1disc pressure bases of the MMS suites.
    pub pressure_bases: Vec<PressureBasis>,
    pub verbose: bool,
    /// Formulations of the elastic suites (thesis, thesis-sharp, blended).
    pub formulations: Vec<String>,
    /// Time steps of the unsteady suites (dfg-2d2, area-table).
    pub dts: Vec<f64>,
    /// Newton keeps the factorisation while ‖R‖ contracts by this factor; 0: exact Newton.
    pub jacobian_reuse: Option<f64>,
    /// Krylov acceleration of the DFG suites: FGMRES on the kept factorisation, at most this
    /// many iterations before a refactorisation (None or 0: none).
    pub krylov: Option<usize>,
    /// dfg-2d2: the degree of the extrapolation Newton starts each step from (None: the
    /// suite's, 1).
    pub extrapolation_degree: Option<usize>,
    /// dfg-2d2: renew the factorisation after a time step with more chord steps than this
    /// (`NewtonSettings::chord_limit`; None: the contraction test alone).
    pub chord_limit: Option<usize>,
    /// The elastic model's settings that differ from the cylinder-shear defaults.
    pub elastic: ElasticOptions,
    /// Coarse mesh of the DFG suites.
    pub dfg_mesh: Option<DfgChannelMesh>,
    /// dfg-2d1: nested iteration (Newton on each level from the prolongated solution of the
    /// coarser one).
    pub nested: bool,
    /// The report profile that asked for this run (None: `eulerfsi verify`); the
    /// stability map runs the profile's grid.
    pub profile: Option<Profile>,
}

impl Default for SuiteOptions {
    fn default() -> Self {
        Self {
            levels: None,
            repeats: 3,
            solver: "faer+sc".into(),
            quadrature: eulerfsi::flow::navier_stokes::GAUSS_POINTS,
            meshes: Vec::new(),
            pressure_bases: Vec::new(),
            verbose: false,
            formulations: Vec::new(),
            dts: Vec::new(),
            jacobian_reuse: None,
            krylov: None,
            extrapolation_degree: None,
            chord_limit: None,
            elastic: ElasticOptions::default(),
            dfg_mesh: None,
            nested: true,
            profile: None,
        }
    }
}

/// Settings of the elastic model (SPEC §1, §4) other than the cylinder-shear scene's
/// defaults; `None`: the default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ElasticOptions {
    /// The fluid relaxation time of `blended` (`Some(None)`: no relaxation).
    pub relax_time: Option<Option<f64>>,
    pub stress_form: Option<StressForm>,
    pub b_stabilisation: Option<Stabilisation>,
    pub viscous: Option<ViscousForm>,
    pub t_end: Option<f64>,
    pub newton_tol: Option<f64>,
    pub scheme: Option<TimeScheme>,
}

impl SuiteOptions {
    /// A run on `levels` with the given repeats and solver, everything else by default.
    pub fn on(levels: Levels, plan: &ReportPlan) -> Self {
        Self {
            levels: Some(levels),
            repeats: plan.repeats,
            solver: plan.solver.clone(),
            verbose: plan.verbose,
            profile: Some(plan.profile),
            ..Self::default()
        }
    }

    /// Newton's Jacobian update from `jacobian_reuse` and `krylov` (the suite's `default`
    /// where neither is given; with both, chord steps come first, then FGMRES).
    pub fn jacobian_update(&self, default: JacobianUpdate) -> JacobianUpdate {
        let chord = |r: f64| (r > 0.0).then_some(r);
        match (self.jacobian_reuse, self.krylov) {
            (reuse, Some(n)) if n > 0 => JacobianUpdate::Krylov(KrylovSettings {
                max_iterations: n,
                // a suite's chord default is kept unless the reuse is given
                chord: match (reuse, default) {
                    (Some(r), _) => chord(r),
                    (None, JacobianUpdate::WhileContracting { contraction }) => Some(contraction),
                    (None, _) => None,
                },
                ..KrylovSettings::default()
            }),
            (Some(r), _) if r > 0.0 => JacobianUpdate::WhileContracting { contraction: r },
            (Some(_), _) => JacobianUpdate::EveryStep,
            (None, _) => default,
        }
    }

    /// The cylinder-shear settings of the elastic suites (every option not given keeps the
    /// scene's default, SPEC §4); level, formulation and Δt are set per run.
    pub fn elastic_model(&self) -> CylinderShearConfig {
        let d = CylinderShearConfig::default();
        let e = &self.elastic;
        CylinderShearConfig {
            solver: self.solver.clone(),
            verbose: self.verbose,
            jacobian_reuse: self.jacobian_reuse.unwrap_or(d.jacobian_reuse),
            t_end: e.t_end.unwrap_or(d.t_end),
            newton_tol: e.newton_tol.unwrap_or(d.newton_tol),
            scheme: e.scheme.unwrap_or(d.scheme),
            relax_time: e.relax_time.unwrap_or(d.relax_time),
            stress_form: e.stress_form.unwrap_or(d.stress_form),
            viscous: e.viscous.unwrap_or(d.viscous),
            b_stabilisation: e.b_stabilisation.unwrap_or(d.b_stabilisation),
            ..d
        }
    }
}

/// A report profile: which levels every suite runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// Every suite on low levels: minutes (`eulerfsi report`).
    Quick,
    /// The full set: hours (`eulerfsi report --profile nightly`, updates `reports/`).
    Nightly,
}

impl Profile {
    pub const ALL: [Profile; 2] = [Profile::Quick, Profile::Nightly];

    pub fn name(self) -> &'static str {
        match self {
            Profile::Quick => "quick",
            Profile::Nightly => "nightly",
        }
    }

    /// Where the profile writes its report by default: the quick one into the build
    /// directory (untracked), the nightly one over the committed `reports/`.
    pub fn default_out(self) -> &'static str {
        match self {
            Profile::Quick => "target/report",
            Profile::Nightly => "reports",
        }
    }
}

impl std::str::FromStr for Profile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s.trim())
            .ok_or_else(|| format!("unknown profile `{s}`; expected quick or nightly"))
    }
}

impl std::fmt::Display for Profile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A profile with the knobs the command line may turn: the finest MMS level (which also
/// caps `lu-crosscheck` and `dfg-2d1`), the finest area-table level, timing repeats, the
/// linear solver of the MMS suites.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportPlan {
    pub profile: Profile,
    pub max_level: usize,
    pub area_max_level: usize,
    pub repeats: usize,
    pub solver: String,
    pub verbose: bool,
}

impl ReportPlan {
    /// The profile's own levels and repeats.
    pub fn new(profile: Profile) -> Self {
        let (max_level, area_max_level, repeats) = match profile {
            Profile::Quick => (4, 3, 1),
            Profile::Nightly => (7, 6, 3),
        };
        Self {
            profile,
            max_level,
            area_max_level,
            repeats,
            solver: "faer+sc".into(),
            verbose: false,
        }
    }

    pub fn is_quick(&self) -> bool {
        self.profile == Profile::Quick
    }
}
