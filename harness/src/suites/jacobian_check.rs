//! Suite `jacobian-check`: the analytic Jacobian of the fluid–elastic θ-step
//! against the central finite-difference Jacobian the thesis builds (eq. (2.8.4)),
//!
//! ```text
//!   [∂F/∂X]_ij ≈ (F_i(X + α e_j) − F_i(X − α e_j)) / 2α,
//! ```
//!
//! block by block (u, p, B, φ), on a small mesh with a deformed state: the cylinder-shear
//! scene (SPEC §4) advanced a few Crank–Nicolson steps, plus a smooth perturbation so that
//! no term vanishes by symmetry. Constrained rows (Dirichlet, the identity rows of the
//! assembly) are excluded; α_j = 10⁻⁶ max(1, |X_j|).

use eulerfsi::linsolve::faer_lu::FaerLu;
use eulerfsi::solid::fluid_solid::FluidSolidState;
use eulerfsi::sparse::CscMatrix;
use serde::Serialize;
use serde_json::json;

use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{HarnessError, Levels};
use crate::progress::Progress;
use crate::results::{Bound, Meta, SuiteResult};
use crate::setups::cylinder_shear::{CylinderShear, CylinderShearConfig};

/// The bound of the issue: max |J_analytic − J_fd| / max |J_analytic| per block.
pub const TOLERANCE: f64 = 1e-6;

/// Field groups of the Newton system, by field name.
fn group_of(name: &str) -> &'static str {
    match name {
        "u1" | "u2" => "u",
        "p" => "p",
        "B11" | "B12" | "B22" => "B",
        _ => "phi",
    }
}

/// A θ-step of the cylinder-shear scene at a deformed state.
pub struct DeformedStep {
    pub scene: CylinderShear,
    /// The state after 3 steps; `state.x` is the smoothly perturbed point of evaluation.
    pub state: FluidSolidState,
    /// The state before the step (the unperturbed one).
    pub old: Vec<f64>,
    /// The analytic Jacobian at `state.x`.
    pub jacobian: CscMatrix,
}

/// The assembled θ-step Jacobian of the cylinder-shear scene at `level` after 3 steps, at a
/// smoothly perturbed state.
pub fn deformed_jacobian(level: usize, formulation: &str) -> Result<DeformedStep, HarnessError> {
    deformed_jacobian_of(&CylinderShearConfig {
        level,
        formulation: formulation.into(),
        ..CylinderShearConfig::default()
    })
}

/// [`deformed_jacobian`] for any settings of the scene (e.g. a stabilised B equation).
pub fn deformed_jacobian_of(cfg: &CylinderShearConfig) -> Result<DeformedStep, HarnessError> {
    let scene = CylinderShear::new(cfg)?;
    let problem = scene.problem();
    let mut state = problem.start(&scene.mesh, 0.0)?;
    let mut lu = FaerLu::new();
    for _ in 0..3 {
        scene.step(&problem, &mut state, &mut lu)?;
    }
    let old = state.base.x.clone();
    for i in 0..old.len() {
        if !state.base.assembler().is_constrained(i) {
            state.base.x[i] += 0.05 * ((i as f64) * 0.37).sin();
        }
    }
    let kernel = problem.kernel(cfg.dt, 0.5);
    let asm = state.base.assembler();
    let mut r = vec![0.0; asm.n_dofs()];
    let mut jacobian = asm.new_matrix();
    asm.residual_and_jacobian_with_old(&kernel, &state.base.x, &old, &mut r, &mut jacobian);
    drop(problem);
    Ok(DeformedStep {
        scene,
        state,
        old,
        jacobian,
    })
}

/// The model variants checked beside the defaults: every term with a Jacobian of its own.
fn variants() -> Vec<CylinderShearConfig> {
    let d = CylinderShearConfig::default();
    vec![
        d.clone(),
        CylinderShearConfig {
            b_stabilisation: eulerfsi::solid::level_set::Stabilisation::Supg { delta: 1.0 },
            ..d.clone()
        },
        CylinderShearConfig {
            b_stabilisation: eulerfsi::solid::level_set::Stabilisation::StreamlineDiffusion {
                delta: 1.0,
            },
            viscous: eulerfsi::flow::navier_stokes::ViscousForm::Gradient,
            ..d.clone()
        },
        CylinderShearConfig {
            stress_form: eulerfsi::solid::elastic::StressForm::Full,
            ..d
        },
    ]
}

/// One block (rows-columns field groups) of one formulation and model variant.
#[derive(Debug, Clone, Serialize)]
pub struct JacobianRow {
    pub formulation: String,
    pub variant: String,
    /// `u-p`: rows of the u equations, columns of p.
    pub block: String,
    /// Unknowns of the system.
    pub n: usize,
    pub max_abs_entry: f64,
    pub max_abs_diff: f64,
    /// max |J − J_fd| / max |J| in the block.
    pub rel_diff: f64,
}

pub fn run(level: usize) -> Result<SuiteResult, HarnessError> {
    let mut result = SuiteResult::new("jacobian-check");
    let mut worst: f64 = 0.0;
    let cases: Vec<CylinderShearConfig> = ["thesis", "blended"]
        .into_iter()
        .flat_map(|f| {
            variants().into_iter().map(move |v| CylinderShearConfig {
                level,
                formulation: f.into(),
                ..v
            })
        })
        .collect();
    let pb = Progress::new("jacobian-check", cases.len() as u64);
    for cfg in cases {
        let formulation = cfg.formulation.clone();
        let variant = super::area_table::variant_label(&cfg);
        pb.set_message(format!("{formulation} {variant}"));
        let step = deformed_jacobian_of(&cfg)?;
        let problem = step.scene.problem();
        let kernel = problem.kernel(step.scene.cfg.dt, 0.5);
        let (x, old) = (&step.state.base.x, &step.old);
        let asm = step.state.base.assembler();
        let dofs = &asm.dofs;
        let n = dofs.n_dofs;
        let dense_analytic = step.jacobian.to_dense();
        let groups: Vec<&str> = (0..n)
            .map(|i| {
                let f = dofs
                    .fields
                    .iter()
                    .find(|f| i >= f.offset && i < f.offset + f.len)
                    .expect("every dof is in a field");
                group_of(f.name)
            })
            .collect();
        let names: Vec<&str> = {
            let mut v: Vec<&str> = dofs.fields.iter().map(|f| group_of(f.name)).collect();
            v.dedup();
            v
        };
        // [row group][col group] = (max |diff|, max |J|)
        let mut stats = vec![vec![(0.0f64, 0.0f64); names.len()]; names.len()];
        let gi = |g: &str| names.iter().position(|n| *n == g).unwrap();
        let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
        let mut xp = x.clone();
        for j in 0..n {
            if asm.is_constrained(j) {
                continue;
            }
            let alpha = 1e-6 * x[j].abs().max(1.0);
            xp[j] = x[j] + alpha;
            asm.residual_with_old(&kernel, &xp, old, &mut rp);
            xp[j] = x[j] - alpha;
            asm.residual_with_old(&kernel, &xp, old, &mut rm);
            xp[j] = x[j];
            let cg = gi(groups[j]);
            for i in 0..n {
                if asm.is_constrained(i) {
                    continue;
                }
                let fd = (rp[i] - rm[i]) / (2.0 * alpha);
                let an = dense_analytic[i][j];
                let s = &mut stats[gi(groups[i])][cg];
                s.0 = s.0.max((fd - an).abs());
                s.1 = s.1.max(an.abs());
            }
        }
        for (a, ra) in names.iter().enumerate() {
            for (b, cb) in names.iter().enumerate() {
                let (diff, size) = stats[a][b];
                if size == 0.0 && diff == 0.0 {
                    continue; // a block that is structurally zero (e.g. p–p, p–B)
                }
                let rel = if size > 0.0 {
                    diff / size
                } else {
                    f64::INFINITY
                };
                worst = worst.max(rel);
                result.push_row(&JacobianRow {
                    formulation: formulation.clone(),
                    variant: variant.clone(),
                    block: format!("{ra}-{cb}"),
                    n,
                    max_abs_entry: size,
                    max_abs_diff: diff,
                    rel_diff: rel,
                });
            }
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    result.summary.insert("max_rel_diff".into(), json!(worst));
    result.set_meta(Meta {
        key_columns: vec!["formulation", "variant", "block"],
        error_columns: vec!["rel_diff".into()],
        time_columns: Vec::new(),
        title: "Jacobian check: analytic against central differences (thesis eq. 2.8.4)".into(),
        description: format!(
            "The cylinder-shear scene at level {level} after 3 Crank–Nicolson steps of Δt = \
             0.1, plus a smooth perturbation of every free dof; the θ-step residual of the \
             full model (u, p, B, and φ for `blended`) differentiated by central differences \
             with α_j = 1e-6·max(1, |X_j|), compared per block (rows-columns) with the \
             assembled analytic Jacobian, for the default model and its variants (`variant`: \
             SUPG or streamline-diffusion B, the gradient viscous form, the full stress). \
             `rel_diff` = max |J − J_fd| / max |J| in the block; \
             the issue's bound is {TOLERANCE:e}."
        ),
        ..Meta::default()
    });
    result.set_bounds(bounds(&result));
    Ok(result)
}

/// The ceiling on the largest relative difference of any block.
pub fn bounds(_: &SuiteResult) -> Vec<Bound> {
    vec![Bound::ceiling("max_rel_diff", json!(TOLERANCE))]
}

/// Suite `jacobian-check`.
pub struct JacobianCheck;

impl Suite for JacobianCheck {
    fn name(&self) -> &'static str {
        "jacobian-check"
    }
    fn description(&self) -> &'static str {
        "the analytic fluid–elastic Jacobian against central differences, block by block"
    }
    /// Level 2 in every profile (the finite-difference Jacobian costs n residuals).
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        vec![SuiteOptions::on(Levels { first: 2, last: 2 }, plan)]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        run(o.levels.map(|l| l.last).unwrap_or(2))
    }
    fn bounds(&self, r: &SuiteResult) -> Vec<Bound> {
        bounds(r)
    }
}
