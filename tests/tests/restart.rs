//! Restart from a checkpoint: a run stopped half-way (between two steps, as a stop signal
//! stops it) and continued from its `NAME.checkpoint` by `[initial] type = "checkpoint"`
//! ends bit-identical to the run that was not stopped: the CSV byte for byte (every value
//! is written in its shortest round-trip form, so equal text is equal bits), the final
//! state's every unknown, time, the stepper's carried data and the kept Jacobian. Also what
//! a checkpoint of another scene gives: a one-line error naming `initial.file`.

use std::path::{Path, PathBuf};

use eulerfsi::solid::fluid_solid::SavedFluidSolidState;
use eulerfsi::time::stepper::{LastSubstep, SavedTimeState};
use eulerfsi_harness::scene::checkpoint::{self, Body};
use eulerfsi_harness::scene::run::{run, run_stopping_after, RunOptions, RunSummary};
use eulerfsi_harness::scene::{load_str, resolve, Scene};
use serde::Deserialize;

/// The runs of these tests one at a time: METIS (the default LU's ordering) keeps its random
/// generator in a process-wide static (GKlib's `random.c`), so two orderings computed at once
/// in one process may differ, and with them the rounding of the LU; one run at a time is
/// reproducible to the bit, as `eulerfsi run` is.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn scratch_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("eulerfsi-restart-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn options(out: &Path) -> RunOptions {
    RunOptions {
        out: out.to_path_buf(),
        progress: false,
        verbose: false,
    }
}

/// The serialised [`SavedTimeState`] without the timings: what must be bit-identical.
#[derive(Deserialize)]
struct TimeBits {
    x: Vec<f64>,
    t: f64,
    steps: usize,
    previous: Option<(Vec<f64>, f64)>,
    last_substep: Option<LastSubstep>,
}

impl TimeBits {
    fn bits(&self) -> Vec<u64> {
        let mut v: Vec<u64> = self.x.iter().map(|x| x.to_bits()).collect();
        v.push(self.t.to_bits());
        v.push(self.steps as u64);
        if let Some((p, k)) = &self.previous {
            v.extend(p.iter().map(|x| x.to_bits()));
            v.push(k.to_bits());
        }
        if let Some(s) = &self.last_substep {
            v.extend([s.k, s.theta, s.t_old].map(f64::to_bits));
            v.extend(s.x_old.iter().map(|x| x.to_bits()));
        }
        v
    }
}

#[derive(Deserialize)]
struct FluidSolidBits {
    base: TimeBits,
    phi_passive: Option<Vec<f64>>,
    inflow_nodes: Vec<usize>,
}

/// The bits of a checkpoint's state and kept Jacobian, and whether it keeps one.
fn state_bits(path: &Path, elastic: bool) -> (Vec<u64>, bool) {
    let loaded = checkpoint::read(path).unwrap();
    let (mut bits, jacobian) = if elastic {
        let b: Body<FluidSolidBits> = loaded.body().unwrap();
        let mut v = b.state.base.bits();
        v.extend(b.state.phi_passive.iter().flatten().map(|x| x.to_bits()));
        v.extend(b.state.inflow_nodes.iter().map(|&n| n as u64));
        (v, b.jacobian)
    } else {
        let b: Body<TimeBits> = loaded.body().unwrap();
        (b.state.bits(), b.jacobian)
    };
    let kept = jacobian.is_some();
    if let Some(j) = jacobian {
        bits.extend([j.k, j.theta].map(f64::to_bits));
        bits.extend(j.values.iter().map(|x| x.to_bits()));
    }
    (bits, kept)
}

fn status(out: &Path, name: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join(format!("{name}.json"))).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The scene continued from `ckpt` (the override as `--set` gives it).
fn from_checkpoint(load: &dyn Fn(&[String]) -> Scene, ckpt: &Path) -> Scene {
    load(&[
        "initial.type=\"checkpoint\"".into(),
        format!("initial.file={:?}", ckpt.display().to_string()),
    ])
}

/// Runs the scene whole, stopped after `stop` steps, and continued from that checkpoint;
/// asserts the continued run ends bit-identical to the whole one. Returns the directory,
/// the stopped run's checkpoint and the whole run's summary.
fn restart_is_bit_identical(
    test: &str,
    load: &dyn Fn(&[String]) -> Scene,
    stop: usize,
    elastic: bool,
) -> (PathBuf, PathBuf, RunSummary) {
    let dir = scratch_dir(test);
    let scene = load(&[]);
    let name = scene.name.clone();
    let whole = run(&scene, &options(&dir.join("whole"))).unwrap();
    assert!(whole.failure.is_none(), "{:?}", whole.failure);
    assert!(whole.steps > stop + 2, "{} steps", whole.steps);

    let stopped = run_stopping_after(&scene, &options(&dir.join("stopped")), stop).unwrap();
    assert_eq!(stopped.steps, stop);
    assert_eq!(status(&dir.join("stopped"), &name)["status"], "stopped");
    let ckpt = dir.join("stopped").join(format!("{name}.checkpoint"));

    let continued = from_checkpoint(load, &ckpt);
    let again = run(&continued, &options(&dir.join("continued"))).unwrap();
    assert!(again.failure.is_none(), "{:?}", again.failure);
    assert_eq!((again.steps, again.t), (whole.steps, whole.t));
    let json = status(&dir.join("continued"), &name);
    assert_eq!(json["status"], "complete");
    assert_eq!(json["restarted_from"]["steps"], stop);

    let csv =
        |run: &str| std::fs::read_to_string(dir.join(run).join(format!("{name}.csv"))).unwrap();
    assert_eq!(
        csv("whole").lines().count(),
        whole.steps + 2,
        "a row per step"
    );
    assert_eq!(csv("continued"), csv("whole"), "every CSV value");
    let (a, kept) = state_bits(
        &dir.join("whole").join(format!("{name}.checkpoint")),
        elastic,
    );
    let (b, _) = state_bits(
        &dir.join("continued").join(format!("{name}.checkpoint")),
        elastic,
    );
    assert_eq!(a.len(), b.len());
    assert!(a == b, "the final states differ");
    eprintln!("{test}: {} steps, stopped after {stop}, final state of {} values bit-identical (kept Jacobian: {kept})", whole.steps, a.len());
    (dir, ckpt, whole)
}

/// A channel whose inflow pulses: every step has a new solution.
const PULSING_CHANNEL: &str = r#"
level = 2
[mesh]
geometry = "rectangle"
x = [0, 4]
y = [0, 1]
cells = [4, 1]
[physics]
model = "navier-stokes"
nu = 0.02
[boundary]
left = { type = "dirichlet", u = ["4*y*(1-y)*(1+0.5*sin(3*t))", "0"] }
bottom = { type = "no-slip" }
top = { type = "no-slip" }
right = { type = "do-nothing" }
[time]
scheme = "cn"
dt = 0.05
t-end = 0.6
[newton]
jacobian-reuse = 0.5
[[diagnostics]]
type = "probe"
name = "u1c"
field = "u1"
at = [2, 0.5]
[[diagnostics]]
type = "pressure-difference"
name = "dp"
from = [1, 0.5]
to = [3, 0.5]
"#;

fn channel(extra: &'static [&'static str]) -> impl Fn(&[String]) -> Scene {
    move |sets: &[String]| {
        let mut all: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        all.extend(sets.iter().cloned());
        load_str(PULSING_CHANNEL, "channel", "channel.toml", None, &all).unwrap()
    }
}

/// Crank–Nicolson with the Jacobian kept across steps (reuse 0.5): the restarted run
/// factors the checkpoint's Jacobian first. Without that matrix (the restart refactoring at
/// the new state) the rows differ from the restart on, within Newton's tolerance.
#[test]
fn a_cn_flow_restarted_half_way_ends_bit_identical() {
    let _serial = one_at_a_time();
    let load = channel(&["output.every=4"]);
    let (dir, ckpt, whole) = restart_is_bit_identical("cn", &load, 5, false);
    // the same checkpoint without its Jacobian: the first step after it assembles a fresh one
    let loaded = checkpoint::read(&ckpt).unwrap();
    let mut body: Body<SavedTimeState> = loaded.body().unwrap();
    assert!(
        body.jacobian.is_some(),
        "the CN checkpoint keeps the Jacobian"
    );
    body.jacobian = None;
    let bare = dir.join("bare.checkpoint");
    checkpoint::write(&bare, &loaded.header, &body).unwrap();
    let scene = from_checkpoint(&load, &bare);
    let out = dir.join("bare");
    run(&scene, &options(&out)).unwrap();
    let rows = |p: &Path| -> Vec<Vec<f64>> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    let a = rows(&dir.join("whole/channel.csv"));
    let b = rows(&out.join("channel.csv"));
    let mut worst: f64 = 0.0;
    for (ra, rb) in a.iter().zip(&b) {
        for c in [4, 5] {
            worst = worst.max((ra[c] - rb[c]).abs() / ra[c].abs().max(1e-300));
        }
    }
    eprintln!(
        "cn: restart without the kept Jacobian: largest relative change of u1c, dp over {} rows: {worst:.3e}",
        whole.steps + 1
    );
    assert!(worst > 0.0, "the kept Jacobian changes the iterates");
    assert!(
        worst < 1e-6,
        "but only within Newton's tolerance: {worst:e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Exact Newton and Fractional-Step-θ (three sub-steps): nothing to keep but the state.
#[test]
fn an_fs_flow_with_exact_newton_restarted_half_way_ends_bit_identical() {
    let _serial = one_at_a_time();
    let load = channel(&[
        "time.scheme=\"fs\"",
        "newton.jacobian-reuse=0",
        "output.every=4",
    ]);
    let (dir, ckpt, _) = restart_is_bit_identical("fs", &load, 4, false);
    let body: Body<SavedTimeState> = checkpoint::read(&ckpt).unwrap().body().unwrap();
    assert!(body.jacobian.is_none(), "exact Newton keeps no Jacobian");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Fractional-Step-θ with chord steps: one factorisation serves the sub-steps of every
/// (kᵢ, θᵢ), scaled (`newton::OperatorScaling`), so the checkpoint keeps it with the operator
/// it was made for, and the scaling of the next sub-step is derived again from the two.
#[test]
fn an_fs_flow_with_its_kept_jacobian_restarted_half_way_ends_bit_identical() {
    let _serial = one_at_a_time();
    let load = channel(&["time.scheme=\"fs\"", "output.every=4"]);
    let (dir, ckpt, _) = restart_is_bit_identical("fs-chord", &load, 4, false);
    let body: Body<SavedTimeState> = checkpoint::read(&ckpt).unwrap().body().unwrap();
    assert!(
        body.jacobian.is_some(),
        "the FS checkpoint with chord steps keeps the Jacobian"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `[time.adaptive]`: the step size of the next step (the controller's proposal) and the
/// next output time of `[output] dt` come from the checkpoint.
#[test]
fn an_adaptive_flow_restarted_half_way_ends_bit_identical() {
    let _serial = one_at_a_time();
    let load = channel(&[
        "time.adaptive.dt-min=1e-3",
        "time.adaptive.dt-max=0.2",
        "time.adaptive.fast-iterations=10",
        "time.adaptive.slow-iterations=14",
        "time.dt=0.02",
        "output.dt=0.1",
        "newton.extrapolate=true",
    ]);
    let (dir, ckpt, _) = restart_is_bit_identical("adaptive", &load, 4, false);
    let body: Body<SavedTimeState> = checkpoint::read(&ckpt).unwrap().body().unwrap();
    let rows = &body.rows;
    let dts: Vec<f64> = rows.iter().skip(1).map(|r| r[2]).collect();
    assert!(
        dts.windows(2).any(|w| w[0] != w[1]),
        "the step size changed before the stop: {dts:?}"
    );
    assert!(body.next_output.is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The elastic model (cylinder shear, `thesis` formulation: φ beside the Newton system,
/// inflow nodes, the Jacobian kept with reuse 0.3) at level 3.
#[test]
fn cylinder_shear_restarted_half_way_ends_bit_identical() {
    let _serial = one_at_a_time();
    let load = |sets: &[String]| {
        let mut all: Vec<String> = ["level=3", "time.t-end=1.0", "output.every=4"]
            .map(String::from)
            .to_vec();
        all.extend(sets.iter().cloned());
        resolve("cylinder-shear", &all).unwrap()
    };
    let (dir, ckpt, _) = restart_is_bit_identical("elastic", &load, 5, true);
    let body: Body<SavedFluidSolidState> = checkpoint::read(&ckpt).unwrap().body().unwrap();
    assert!(body.jacobian.is_some(), "reuse 0.3 keeps the Jacobian");
    assert!(body.state.n_passive().is_some(), "φ beside the system");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A checkpoint of another scene, level, mesh, model or field set, or no checkpoint at all:
/// one line naming `initial.file` and what differs, before the output folder is touched.
#[test]
fn a_checkpoint_of_another_scene_is_refused() {
    let _serial = one_at_a_time();
    let dir = scratch_dir("refused");
    let load = channel(&["output.every=4"]);
    let stopped = dir.join("stopped");
    run_stopping_after(&load(&[]), &options(&stopped), 2).unwrap();
    let ckpt = stopped.join("channel.checkpoint");

    let missing = load_str(
        PULSING_CHANNEL,
        "channel",
        "channel.toml",
        Some(&dir),
        &[
            "initial.type=\"checkpoint\"".into(),
            "initial.file=\"nowhere.checkpoint\"".into(),
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(
        missing.contains("initial.file") && missing.contains("no checkpoint file"),
        "{missing}"
    );

    let refused = |extra: &[&str], ckpt: &Path| -> String {
        let mut sets: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        sets.push("initial.type=\"checkpoint\"".into());
        sets.push(format!("initial.file={:?}", ckpt.display().to_string()));
        let scene = load_str(PULSING_CHANNEL, "channel", "channel.toml", None, &sets).unwrap();
        let out = dir.join("out");
        let e = run(&scene, &options(&out)).unwrap_err().to_string();
        assert!(!e.contains('\n'), "one line: {e}");
        assert!(e.contains("initial.file"), "{e}");
        e
    };
    let e = refused(&["level=3"], &ckpt);
    assert!(
        e.contains("a checkpoint of level 2, the scene's level is 3"),
        "{e}"
    );
    let e = refused(&["mesh.cells=[8, 2]", "level=1"], &ckpt);
    assert!(e.contains("of level 2"), "{e}");
    let e = refused(&["mesh.x=[0, 5]"], &ckpt);
    assert!(e.contains("a checkpoint of another mesh"), "{e}");
    let e = refused(&["physics.model=\"stokes\""], &ckpt);
    assert!(
        e.contains("a checkpoint of model \"navier-stokes\", the scene's model is \"stokes\""),
        "{e}"
    );
    // not a checkpoint
    let e = refused(&[], &stopped.join("channel.csv"));
    assert!(e.contains("not an eulerfsi checkpoint"), "{e}");
    // an elastic checkpoint for the flow scene
    let elastic = resolve("cylinder-shear", &["level=2".into()]).unwrap();
    run_stopping_after(&elastic, &options(&dir.join("elastic")), 1).unwrap();
    let e = refused(&[], &dir.join("elastic/cylinder-shear.checkpoint"));
    assert!(e.contains("model \"elastic (thesis)\""), "{e}");
    // these were refused before the output folder was made
    assert!(!dir.join("out").exists());
    // the same header with other field names (as a checkpoint of another model version):
    // found once the state is built, after the output folder is made
    let loaded = checkpoint::read(&ckpt).unwrap();
    let body: Body<SavedTimeState> = loaded.body().unwrap();
    let mut header = loaded.header.clone();
    header.fields = vec!["u1".into(), "u2".into()];
    let other = dir.join("fields.checkpoint");
    checkpoint::write(&other, &header, &body).unwrap();
    let e = refused(&[], &other);
    assert!(
        e.contains("a checkpoint of the fields [u1, u2], the scene's are [u1, u2, p]"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
