//! The one problem abstraction: the unknowns each model has (decided from the model, "model
//! no more than a scene needs", SPEC §2), the scene and the suite computing the same forces
//! by the solver's one rule, the adaptive Δt for every model, and the transport model.

use std::path::PathBuf;

use eulerfsi::fem::dofmap::Field;
use eulerfsi_harness::scene::run::{run, RunOptions};
use eulerfsi_harness::scene::{load_str, resolve};
use eulerfsi_harness::suites::cylinder_shear::{CylinderShear, CylinderShearConfig};

fn scratch_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("eulerfsi-problem-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn options(out: &std::path::Path) -> RunOptions {
    RunOptions {
        out: out.to_path_buf(),
        progress: false,
        verbose: false,
    }
}

/// The rows of a run's JSON time series as (column → value) maps.
fn series(json: &std::path::Path) -> Vec<serde_json::Map<String, serde_json::Value>> {
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    doc["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_object().unwrap().clone())
        .collect()
}

/// N_Q2 = (2^(L+1)+1)² and NEL = 4^L on a square of 2^L × 2^L cells.
fn q2_nodes_and_cells(level: u32) -> (usize, usize) {
    let n = (1usize << (level + 1)) + 1;
    (n * n, 1usize << (2 * level))
}

/// A Stokes scene has exactly the flow's unknowns, 2·N_Q2 + 3·NEL; the elastic `thesis`
/// formulation keeps φ out of the Newton system (5·N_Q2 + 3·NEL unknowns, 6·N_Q2 + 3·NEL in
/// the model, thesis Table 4.1), `blended` has it in (6·N_Q2 + 3·NEL); the transport model
/// has φ alone, N_Q2.
#[test]
fn each_model_has_exactly_the_unknowns_it_needs() {
    let level = 3;
    let (nq2, nel) = q2_nodes_and_cells(level);
    let stokes = resolve("lid-cavity", &["physics.model=\"stokes\"".into()]).unwrap();
    let mesh = stokes.coarse_mesh.refined(stokes.level());
    let (cells, nodes) = (mesh.n_cells(), {
        let d = eulerfsi::fem::dofmap::DofMap::new(&mesh, &eulerfsi::fem::dofmap::FieldSet::flow());
        d.n_q2_nodes
    });
    let out = scratch_dir("stokes");
    let summary = run(&stokes, &options(&out)).unwrap();
    assert_eq!(summary.ndof, 2 * nodes + 3 * cells, "Stokes scene");
    let _ = std::fs::remove_dir_all(&out);

    for (formulation, in_newton, in_model) in [
        ("thesis", 5 * nq2 + 3 * nel, 6 * nq2 + 3 * nel),
        ("blended", 6 * nq2 + 3 * nel, 6 * nq2 + 3 * nel),
    ] {
        let cfg = CylinderShearConfig {
            level: level as usize,
            formulation: formulation.into(),
            ..CylinderShearConfig::default()
        };
        let scene = CylinderShear::new(&cfg).unwrap();
        let state = scene.problem().start(&scene.mesh, 0.0).unwrap();
        assert_eq!(
            state.base.disc.n_dofs(),
            in_newton,
            "{formulation}: Newton system"
        );
        assert_eq!(state.n_model_dofs(), in_model, "{formulation}: model");
        assert_eq!(
            state.dofs().get(Field::Phi).is_some(),
            formulation == "blended",
            "{formulation}: φ in the Newton system"
        );
        assert!(state.dofs().get(Field::P).is_some() && state.dofs().get(Field::B12).is_some());
    }

    let transport = load_str(
        ROTATION,
        "rotation",
        "rotation.toml",
        None,
        &["level=3".into()],
    )
    .unwrap();
    let out = scratch_dir("transport-count");
    let summary = run(&transport, &options(&out)).unwrap();
    assert_eq!(summary.ndof, nq2, "transport: φ alone");
    let _ = std::fs::remove_dir_all(&out);
}

/// A disk r = 0.25 at (0.4, 0) turned once about the origin by u = 2π(−y, x) on [−1, 1]².
const ROTATION: &str = r#"
description = "rigid rotation of a disk, level set alone"
level = 4
[mesh]
geometry = "rectangle"
x = [-1, 1]
y = [-1, 1]
[physics]
model = "transport"
[velocity]
u = ["-2*pi*y", "2*pi*x"]
[[solid]]
centre = [0.4, 0]
radius = 0.25
[time]
scheme = "cn"
dt = 0.015625
t-end = 1
[output]
every = 16
fields = ["phi"]
[[diagnostics]]
type = "shape"
"#;

/// The transport model runs on its own (no pressure, no flow): the disk comes back after one
/// turn with its area to 0.3 % (level 4, 64 CN steps, Galerkin; the solver's test shows the
/// same φ as the standalone transport), and one Newton iteration per step (linear).
#[test]
fn a_transport_scene_turns_a_disk_once_and_reports_its_area() {
    let scene = load_str(ROTATION, "rotation", "rotation.toml", None, &[]).unwrap();
    let out = scratch_dir("rotation");
    let summary = run(&scene, &options(&out)).unwrap();
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    assert_eq!(summary.steps, 64);
    assert!(
        summary.newton_iterations <= 64,
        "{}",
        summary.newton_iterations
    );
    let rows = series(&summary.json);
    let (first, last) = (&rows[0], rows.last().unwrap());
    let area = |r: &serde_json::Map<String, serde_json::Value>| r["area"].as_f64().unwrap();
    let change = (area(last) - area(first)) / area(first);
    assert!(change.abs() < 3e-3, "area change {change}");
    assert!((last["t"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!((last["cx"].as_f64().unwrap() - 0.4).abs() < 1e-2);
    let _ = std::fs::remove_dir_all(&out);
}

/// `[time.adaptive]` for the elastic model (the thesis' Newton-driven Δt, §2.8): the run
/// reaches its end with steps that change size, and the Δt history is the `dt` column.
#[test]
fn an_elastic_scene_runs_with_the_adaptive_time_step() {
    let scene = resolve(
        "cylinder-shear",
        &[
            "level=3".into(),
            "time.t-end=1.0".into(),
            "time.dt=0.05".into(),
            "time.adaptive={ dt-min = 0.01, dt-max = 0.2, fast-iterations = 3, slow-iterations = 5 }"
                .into(),
            "output.vtk=false".into(),
        ],
    )
    .unwrap();
    let out = scratch_dir("elastic-adaptive");
    let summary = run(&scene, &options(&out)).unwrap();
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    let rows = series(&summary.json);
    let dts: Vec<f64> = rows[1..]
        .iter()
        .map(|r| r["dt"].as_f64().unwrap())
        .collect();
    let total: f64 = dts.iter().sum();
    assert!(
        (total - 1.0).abs() < 1e-9,
        "the steps add up to t-end: {dts:?}"
    );
    assert!(
        dts.iter().any(|&d| (d - 0.05).abs() > 1e-12),
        "the step size changed: {dts:?}"
    );
    assert_eq!(rows.last().unwrap()["t"].as_f64().unwrap(), 1.0);
    let _ = std::fs::remove_dir_all(&out);
}

/// The dfg-2d2 scene and the dfg-2d2 suite compute the same forces (the solver's rule:
/// the step's own residual, at tⁿ + θk) from the same start: every C_D and C_L sample of
/// level 1 (7,312 unknowns), Δt = 0.02, and the C_D,max, C_L,max and period of the last
/// period, to round-off. The lift oscillates with a period near the benchmark's (St ∈
/// [0.295, 0.305] on fine levels; this coarse mesh gives ≈ 0.28) and an amplitude of the
/// right order; the published intervals are checked on finer levels by the suite.
#[test]
fn the_dfg_2d2_scene_gives_the_suites_forces() {
    use eulerfsi_harness::suites::dfg_2d2::{solve_level, PeriodMonitor, ShedConfig, T_KICK};
    let cfg = ShedConfig {
        t_max: 2.5,
        periodic_tol: 1e-2,
        ..ShedConfig::new(1, 0.02)
    };
    let suite = solve_level(&cfg).expect("level 1 steps");
    assert!(suite.periods >= 3, "only {} periods of C_L", suite.periods);
    assert!(
        (0.25..0.33).contains(&suite.strouhal),
        "St = {}",
        suite.strouhal
    );
    assert!(
        (0.3..1.5).contains(&suite.cl_max),
        "C_L,max = {}",
        suite.cl_max
    );
    assert!(
        (2.5..3.6).contains(&suite.cd_max),
        "C_D,max = {}",
        suite.cd_max
    );
    let scene = resolve(
        "dfg-2d2",
        &[
            "level=1".into(),
            "time.dt=0.02".into(),
            format!("time.t-end={}", suite.t_end),
            "output.vtk=false".into(),
        ],
    )
    .unwrap();
    let out = scratch_dir("dfg-2d2");
    let summary = run(&scene, &options(&out)).unwrap();
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    let rows = series(&summary.json);
    let samples: Vec<(f64, f64, f64)> = rows[1..]
        .iter()
        .map(|r| {
            let v = |c: &str| r[c].as_f64().unwrap();
            (v("force_t"), v("cd"), v("cl"))
        })
        .collect();
    assert_eq!(samples.len(), suite.series.len());
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-3);
    for (s, t) in samples.iter().zip(&suite.series) {
        assert!((s.0 - t.0).abs() < 1e-12, "times {s:?} vs {t:?}");
        assert!(
            rel(s.1, t.1) < 1e-9 && rel(s.2, t.2) < 1e-9,
            "{s:?} vs {t:?}"
        );
    }
    let mut monitor = PeriodMonitor::default();
    for &(t, cd, cl) in samples.iter().filter(|s| s.0 > T_KICK) {
        monitor.push(t, cd, cl);
    }
    let last = *monitor.periods.last().expect("a full period");
    assert!(
        rel(last.cd_max, suite.cd_max) < 1e-9,
        "{} vs {}",
        last.cd_max,
        suite.cd_max
    );
    assert!(
        rel(last.cl_max, suite.cl_max) < 1e-9,
        "{} vs {}",
        last.cl_max,
        suite.cl_max
    );
    let st = 0.1 / (last.length * 1.0);
    assert!(rel(st, suite.strouhal) < 1e-9, "{st} vs {}", suite.strouhal);
    let _ = std::fs::remove_dir_all(&out);
}
