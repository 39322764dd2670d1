//! Scene files and `eulerfsi run`: the built-in scenes parse, bad files give
//! one-line errors naming file and key, `--set` overrides, a small unsteady run writes
//! .vtu/.pvd/CSV/JSON that read back, and a run that fails keeps its output.

use std::path::PathBuf;

use eulerfsi::time::scheme::TimeScheme;
use eulerfsi_harness::cli::{run_scene, RunArgs, EXIT_RUN_FAILED};
use eulerfsi_harness::scene::run::{run, RunOptions};
use eulerfsi_harness::scene::{list_builtin, load_str, resolve, Scene, BUILTIN};
use eulerfsi_tests::vtu::{read_pvd, read_vtu};

fn scratch_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("eulerfsi-scenes-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A small valid scene to break in the error tests.
const GOOD: &str = r#"
description = "test"
level = 1
[mesh]
geometry = "unit-square"
[physics]
model = "navier-stokes"
nu = 0.01
[boundary]
top = { type = "dirichlet", u = ["16*x^2*(1-x)^2", "0"] }
left = { type = "no-slip" }
right = { type = "no-slip" }
bottom = { type = "no-slip" }
[time]
scheme = "be"
dt = 0.1
t-end = 0.3
"#;

fn load(text: &str) -> Result<Scene, String> {
    load_str(text, "x", "scenes/x.toml", None, &[]).map_err(|e| e.to_string())
}

fn error_of(text: &str) -> String {
    let e = load(text).expect_err("the scene must be rejected");
    assert!(!e.contains('\n'), "not one line: {e}");
    e
}

#[test]
fn every_builtin_scene_parses_and_is_listed() {
    for (name, _) in BUILTIN {
        let s = resolve(name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.name, name);
        assert!(!s.file.description.is_empty(), "{name} has no description");
    }
    let listed = list_builtin();
    assert_eq!(listed.len(), BUILTIN.len());
    for (name, _, _, description) in &listed {
        assert!(!description.starts_with("BROKEN"), "{name}: {description}");
    }
    let steady: Vec<&str> = listed
        .iter()
        .filter(|r| r.1)
        .map(|r| r.0.as_str())
        .collect();
    assert_eq!(steady, ["dfg-2d1", "channel"]);
    assert!(load(GOOD).is_ok());
}

#[test]
fn bad_scene_files_name_the_file_and_the_key() {
    let cases = [
        (
            GOOD.replace("nu = 0.01", "nu = 0.01\nmu = 2"),
            "scenes/x.toml: physics.mu: unknown key; expected one of `model`, `rho`, `nu`, `viscous`, `shear-modulus`, `formulation`, `epsilon-cells`, `stress`, `relax-time`, `b-stabilisation`, `b-delta`",
        ),
        (
            GOOD.replace("dt = 0.1", "dt = \"fast\""),
            "scenes/x.toml: time.dt: invalid type: string \"fast\", expected a number",
        ),
        (
            GOOD.replace("scheme = \"be\"", "scheme = \"rk4\""),
            "scenes/x.toml: time.scheme: unknown scheme \"rk4\"; expected one of be, cn, fs, theta",
        ),
        (
            GOOD.replace("16*x^2*(1-x)^2", "16*x^2*(1-x"),
            "scenes/x.toml: boundary.top.u[0]: formula `16*x^2*(1-x` is not valid: parentheses mismatch",
        ),
        (
            GOOD.replace("16*x^2", "16*z^2"),
            "scenes/x.toml: boundary.top.u[0]: formula `16*z^2*(1-x)^2` uses `z`, which is not defined; it may use x, y, t, pi",
        ),
        (
            GOOD.replace("left = ", "west = "),
            "scenes/x.toml: boundary.west: the mesh has no boundary part \"west\"; it has: bottom, right, top, left",
        ),
        (
            GOOD.replace("t-end = 0.3", ""),
            "scenes/x.toml: time.t-end: missing required key",
        ),
        (
            GOOD.replace("[physics]\nmodel = \"navier-stokes\"\n", "[physics]\n"),
            "scenes/x.toml: physics.model: missing required key",
        ),
        (
            GOOD.replace("bottom = { type = \"no-slip\" }", ""),
            "scenes/x.toml: boundary.bottom: missing condition for boundary part \"bottom\"; every part (bottom, right, top, left) needs one",
        ),
        (
            GOOD.replace("level = 1", "level = [1"),
            "scenes/x.toml:4:1: not valid TOML: invalid array; expected `]`",
        ),
        (
            GOOD.replace("type = \"no-slip\" }\nright", "type = \"slip\" }\nright"),
            "scenes/x.toml: boundary.left.type: unknown type \"slip\"; expected one of dirichlet, no-slip, do-nothing",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(error_of(&text), expected);
    }
    // a parameter used in a formula, and one that must be a constant
    let with_param = GOOD
        .replace("[boundary]", "[parameters]\nU = 2\n[boundary]")
        .replace("16*x^2*(1-x)^2", "U*16*x^2*(1-x)^2");
    assert!(load(&with_param).is_ok());
}

/// `newton.extrapolate` takes a flag (true = the linear extrapolation) or the degree 0–3,
/// and names the allowed values otherwise.
#[test]
fn newton_extrapolate_takes_a_flag_or_a_degree() {
    let with = |v: &str| GOOD.replace("[time]", &format!("[newton]\nextrapolate = {v}\n[time]"));
    for (v, degree) in [("true", 1), ("false", 0), ("0", 0), ("2", 2), ("3", 3)] {
        let s = load(&with(v)).unwrap_or_else(|e| panic!("extrapolate = {v}: {e}"));
        assert_eq!(s.file.newton.extrapolate, degree, "extrapolate = {v}");
    }
    for v in ["4", "-1", "\"quadratic\""] {
        let e = error_of(&with(v));
        assert!(
            e.starts_with("scenes/x.toml: newton.extrapolate: ")
                && e.ends_with("expected true, false or an extrapolation degree 0..=3"),
            "extrapolate = {v}: {e}"
        );
    }
}

#[test]
fn set_overrides_keys_and_names_bad_ones() {
    let s = resolve(
        "lid-cavity",
        &[
            "time.dt=0.005".into(),
            "time.scheme=cn".into(),
            "level=1".into(),
            "physics.nu=0.1".into(),
        ],
    )
    .unwrap();
    let t = s.time.as_ref().unwrap();
    assert_eq!(t.dt, 0.005);
    assert_eq!(t.scheme, TimeScheme::CrankNicolson);
    assert_eq!(s.level(), 1);
    assert_eq!((s.file.physics.nu, s.nu), (Some(0.1), 0.1));
    let err = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        resolve("lid-cavity", &sets).unwrap_err().to_string()
    };
    assert_eq!(
        err(&["time.scheme=rk4"]),
        "lid-cavity.toml (built in): time.scheme: unknown scheme \"rk4\"; expected one of be, cn, fs, theta"
    );
    assert_eq!(
        err(&["time.dtt=3"]),
        "lid-cavity.toml (built in): time.dtt: unknown key; expected one of `scheme`, `theta`, `dt`, `t-start`, `t-end`, `adaptive`, `rannacher-at`"
    );
    assert_eq!(
        err(&["level.x=3"]),
        "--set level.x=3: `level` is not a table, so `level.x` cannot be set"
    );
    assert_eq!(
        err(&["time.dt"]),
        "--set time.dt: expected key=value, e.g. time.dt=0.005"
    );
    assert!(resolve("no-such-scene", &[])
        .unwrap_err()
        .to_string()
        .starts_with("unknown scene `no-such-scene`"));
}

#[test]
fn a_small_unsteady_run_writes_files_that_read_back() {
    let out = scratch_dir("cavity");
    let scene = resolve(
        "lid-cavity",
        &[
            "level=1".into(),
            "time.t-end=0.3".into(),
            // a fixed step: dt-max = dt
            "time.adaptive.dt-max=0.1".into(),
            "output.every=1".into(),
        ],
    )
    .unwrap();
    let summary = run(
        &scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
            verbose: false,
        },
    )
    .unwrap();
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    assert_eq!(summary.steps, 3);
    assert_eq!(summary.t, 0.3);

    let pvd = read_pvd(out.join("lid-cavity.pvd")).unwrap();
    let times: Vec<f64> = pvd.iter().map(|(t, _)| *t).collect();
    assert_eq!(times.len(), 4);
    assert!((times[3] - 0.3).abs() < 1e-12, "{times:?}");
    let last = read_vtu(out.join(&pvd[3].1)).unwrap();
    let velocity = last.point_array("velocity").expect("velocity written");
    assert_eq!(velocity.components, 3);
    assert!(last.cell_array("p_cell_centre").is_some());
    // the lid moves the fluid: a non-zero velocity somewhere inside
    assert!(velocity.values.iter().any(|v| v.abs() > 1e-3));

    let csv = std::fs::read_to_string(out.join("lid-cavity.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "t,step,dt,newton_iters,u1_centre,u2_centre");
    assert_eq!(lines.len(), 5);
    let last_row: Vec<f64> = lines[4].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(last_row[1], 3.0);
    assert!(last_row[3] >= 1.0, "Newton iterations counted");
    assert!(last_row[4].is_finite());

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("lid-cavity.json")).unwrap())
            .unwrap();
    assert_eq!(json["status"], "complete");
    assert_eq!(json["rows"].as_array().unwrap().len(), 4);
    assert_eq!(json["rows"][3]["step"], 3);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_steady_scene_solves_once_and_reproduces_poiseuille() {
    let out = scratch_dir("channel");
    let scene = resolve("channel", &["level=1".into()]).unwrap();
    let summary = run(
        &scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
            verbose: false,
        },
    )
    .unwrap();
    assert!(summary.failure.is_none());
    let value = |c: &str| summary.last.iter().find(|(k, _)| k == c).unwrap().1;
    // Q2/P1 contains the Poiseuille solution: exact to round-off, Δp = 8 ν Um · 2
    assert!(value("err_u_l2") < 1e-10, "{}", value("err_u_l2"));
    assert!((value("dp") - 1.6).abs() < 1e-9, "{}", value("dp"));
    assert_eq!(read_pvd(out.join("channel.pvd")).unwrap().len(), 1);
    let _ = std::fs::remove_dir_all(&out);
}

/// The lid is still for 4 steps (nothing to solve), then jumps to a speed that Newton cannot
/// handle in 4 iterations on this mesh: the run stops at step 5 with exit code 3, and the
/// collection and the time series hold steps 0–4.
#[test]
fn a_failing_run_exits_3_and_keeps_its_output_up_to_the_last_good_step() {
    let dir = scratch_dir("fail");
    std::fs::create_dir_all(&dir).unwrap();
    let text = GOOD
        .replace("16*x^2*(1-x)^2", "16*x^2*(1-x)^2*1000*((t-0.45) max 0)")
        .replace("t-end = 0.3", "t-end = 2.0\n[newton]\nmax-iterations = 4");
    let path = dir.join("jump.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let code = run_scene(&RunArgs {
        scene: path.display().to_string(),
        level: None,
        out: Some(out.clone()),
        set: vec![],
        verbose: false,
    })
    .unwrap();
    assert_eq!(
        format!("{code:?}"),
        format!("{:?}", std::process::ExitCode::from(EXIT_RUN_FAILED))
    );
    let pvd = read_pvd(out.join("jump.pvd")).unwrap();
    assert_eq!(pvd.len(), 5);
    for (_, f) in &pvd {
        assert!(read_vtu(out.join(f)).is_ok(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("jump.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 5);
    assert!(csv.lines().last().unwrap().starts_with("4e-1,4,"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("jump.json")).unwrap()).unwrap();
    assert_eq!(json["status"], "failed");
    assert!(json["failure"]
        .as_str()
        .unwrap()
        .starts_with("step 5 from t = 0.4"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The annotated scene in README.md is a valid scene.
#[test]
fn the_readme_example_scene_parses() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let start = readme
        .find("A scene file, annotated:")
        .expect("README has the annotated scene");
    let body = &readme[start..];
    let open = body.find("```toml\n").unwrap() + "```toml\n".len();
    let close = open + body[open..].find("```").unwrap();
    let scene = load_str(&body[open..close], "readme", "README.md", None, &[])
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(scene.time.as_ref().unwrap().adaptive.is_some());
    assert_eq!(scene.diagnostic_columns(), ["dp", "err_u"]);
}

/// `gmsh = "file.msh"` is read relative to the scene file; its physical groups are the
/// boundary names.
#[test]
fn a_gmsh_mesh_is_found_beside_the_scene_file() {
    let dir = scratch_dir("gmsh");
    std::fs::create_dir_all(&dir).unwrap();
    let msh = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../solver/tests/data/square_2x2_v41.msh"
    );
    std::fs::copy(msh, dir.join("square.msh")).unwrap();
    let text = GOOD.replace("geometry = \"unit-square\"", "gmsh = \"square.msh\"");
    let path = dir.join("sq.toml");
    std::fs::write(&path, &text).unwrap();
    let scene = resolve(path.to_str().unwrap(), &[]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.coarse_mesh.n_cells(), 4);
    let missing = text.replace("square.msh", "nowhere.msh");
    std::fs::write(&path, &missing).unwrap();
    let e = resolve(path.to_str().unwrap(), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains(": mesh.gmsh: "), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn run_quiet(scene: &Scene, test: &str) -> eulerfsi_harness::scene::run::RunSummary {
    let out = scratch_dir(test);
    let s = run(
        scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
            verbose: false,
        },
    )
    .unwrap();
    let _ = std::fs::remove_dir_all(&out);
    s
}

fn column(s: &eulerfsi_harness::scene::run::RunSummary, c: &str) -> f64 {
    s.last.iter().find(|(k, _)| k == c).unwrap().1
}

/// The scene's force and pressure diagnostics are the DFG suite's: same mesh, same
/// volume formulation, same probes. The suite's Newton starts as the scene's does, from zero
/// (not from the coarser level's solution), so that both take the same iterates: C_L, small
/// against C_D, moves by more than 1e-8 relative within Newton's tolerance.
#[test]
fn the_dfg_2d1_scene_gives_the_suites_values() {
    let scene = resolve("dfg-2d1", &["level=1".into()]).unwrap();
    let s = run_quiet(&scene, "dfg");
    let cfg = eulerfsi_harness::suites::dfg::Dfg1Config {
        nested: false,
        ..Default::default()
    };
    let v = eulerfsi_harness::suites::dfg::solve_level(1, &cfg).unwrap();
    for (c, reference) in [("cd", v.cd), ("cl", v.cl), ("dp", v.dp)] {
        let ours = column(&s, c);
        assert!(
            ((ours - reference) / reference).abs() < 1e-8,
            "{c}: scene {ours}, suite {reference}"
        );
    }
    assert_eq!(s.ndof, v.ndof);
}

/// The equations are solved in kinematic form: ρ scales the reported pressure, not the flow.
#[test]
fn rho_scales_the_reported_pressure_only() {
    let base = run_quiet(&resolve("channel", &["level=1".into()]).unwrap(), "rho1");
    let heavy = run_quiet(
        &resolve("channel", &["level=1".into(), "physics.rho=2".into()]).unwrap(),
        "rho2",
    );
    assert!((column(&heavy, "dp") - 2.0 * column(&base, "dp")).abs() < 1e-9);
    assert!(column(&heavy, "err_u_l2") < 1e-10);
}

// ---------------------------------------------------------------------------------------
// The elastic model

/// A small valid elastic scene to break in the error tests.
const ELASTIC: &str = r#"
description = "elastic test"
level = 1
[mesh]
geometry = "rectangle"
x = [-1, 1]
y = [-1, 1]
[physics]
model = "elastic"
nu = 1
viscous = "symmetric"
shear-modulus = 4
[[solid]]
centre = [0, 0]
radius = 0.5
[boundary]
top = { type = "dirichlet", u = ["0.5", "0"] }
bottom = { type = "dirichlet", u = ["-0.5", "0"] }
left = { type = "do-nothing" }
right = { type = "do-nothing" }
[time]
scheme = "cn"
dt = 0.1
t-end = 0.2
[[diagnostics]]
type = "shape"
"#;

#[test]
fn the_cylinder_shear_scene_is_spec_section_4() {
    let s = resolve("cylinder-shear", &[]).unwrap();
    assert!(list_builtin()
        .iter()
        .any(|r| r.0 == "cylinder-shear" && !r.1));
    assert_eq!(s.level(), 4);
    let model = s.elastic.as_ref().expect("an elastic scene");
    assert_eq!(model.shear_modulus, 4.0);
    assert_eq!(model.disks.len(), 1);
    assert_eq!(
        (model.disks[0].centre, model.disks[0].radius),
        ([0.0, 0.0], 0.5)
    );
    let t = s.time.as_ref().unwrap();
    assert_eq!(
        (t.scheme, t.dt, t.t_end),
        (TimeScheme::CrankNicolson, 0.1, 12.0)
    );
    assert_eq!(
        s.diagnostic_columns(),
        eulerfsi_harness::scene::SHAPE_COLUMNS.map(String::from)
    );
    // level L is the 2^L × 2^L mesh of the suite
    let mesh = s.coarse_mesh.refined(3);
    assert_eq!(mesh.n_cells(), 64);
    assert_eq!(
        mesh.vertices,
        eulerfsi::fem::mesh::QuadMesh::square_pm1(3).vertices
    );
    // the walls move with ±0.5 up to t = 2 (the step ending there included) and rest after
    let wall = |part: &str, t: f64| {
        let (_, bc) = s.boundary.iter().find(|(n, _)| n == part).unwrap();
        match bc {
            eulerfsi_harness::scene::BoundaryCondition::Dirichlet(g) => g.eval([0.3, 1.0], t),
            _ => panic!("{part} is a wall"),
        }
    };
    for (t, top) in [
        (0.0, 0.5),
        (1.9, 0.5),
        (2.0, 0.5),
        (2.0 + 1e-12, 0.5),
        (2.1, 0.0),
        (12.0, 0.0),
    ] {
        assert_eq!(wall("top", t), [top, 0.0], "t = {t}");
        assert_eq!(wall("bottom", t), [-top, 0.0], "t = {t}");
    }
}

/// The scene's shape columns are the `area-table` suite's time series, step for step (the
/// same model set-up through the scene file).
#[test]
fn a_short_cylinder_shear_run_writes_the_shape_and_matches_the_suite() {
    let out = scratch_dir("shear");
    let scene = resolve(
        "cylinder-shear",
        &["level=2".into(), "time.t-end=0.3".into()],
    )
    .unwrap();
    let summary = run(
        &scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
            verbose: false,
        },
    )
    .unwrap();
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    assert_eq!((summary.steps, summary.t), (3, 0.3));
    // thesis Table 4.1: NDOF = 6 N_Q2 + 3 NEL (φ counted), N_Q2 = 9², NEL = 16
    assert_eq!(summary.ndof, 6 * 81 + 3 * 16);

    let csv = std::fs::read_to_string(out.join("cylinder-shear.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "t,step,dt,newton_iters,area,area_err_pct,cx,cy,taylor_d,radius_dev"
    );
    assert_eq!(lines.len(), 1 + 4);
    let rows: Vec<Vec<f64>> = lines[1..]
        .iter()
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let suite = eulerfsi_harness::suites::area_table::run_shear(
        &eulerfsi_harness::suites::cylinder_shear::CylinderShearConfig {
            level: 2,
            t_end: 0.3,
            ..Default::default()
        },
        None,
    )
    .unwrap();
    assert_eq!(suite.samples.len(), rows.len());
    let exact = std::f64::consts::PI * 0.25;
    for (row, s) in rows.iter().zip(&suite.samples) {
        assert!((row[0] - s.t).abs() < 1e-12);
        assert!((row[4] - s.area).abs() < 1e-12, "{} vs {}", row[4], s.area);
        assert!((row[5] - 100.0 * (s.area - exact) / exact).abs() < 1e-9);
        assert!((row[8] - s.taylor_d).abs() < 1e-10);
        assert!((row[9] - s.radius_deviation).abs() < 1e-10);
    }
    // the walls shear the disk: it deforms from round
    assert!(
        rows[3][8] > 10.0 * rows[0][8].abs().max(1e-6),
        "{:?}",
        rows[3]
    );

    let pvd = read_pvd(out.join("cylinder-shear.pvd")).unwrap();
    // every 10 steps: t = 0, and the final state
    let times: Vec<f64> = pvd.iter().map(|(t, _)| *t).collect();
    assert_eq!(times, [0.0, 0.3]);
    let first = read_vtu(out.join(&pvd[0].1)).unwrap();
    let phi = first.point_array("phi").expect("phi written");
    let b11 = first.point_array("B11").expect("B written");
    assert!(first.point_array("B12").is_some() && first.point_array("B22").is_some());
    assert!(first.point_array("velocity").is_some() && first.cell_array("p_cell_centre").is_some());
    // B = I deep in the solid (φ < −ε), 0 far out in the fluid (thesis formulation)
    for (f, b) in phi.values.iter().zip(&b11.values) {
        if *f < -0.8 {
            assert!((b - 1.0).abs() < 1e-12, "φ = {f}, B11 = {b}");
        }
        if *f > 0.8 {
            assert!(b.abs() < 1e-12, "φ = {f}, B11 = {b}");
        }
    }
    assert!(phi.values.iter().any(|v| *v < 0.0) && phi.values.iter().any(|v| *v > 0.0));

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("cylinder-shear.json")).unwrap())
            .unwrap();
    assert_eq!(json["status"], "complete");
    assert_eq!(json["rows"].as_array().unwrap().len(), 4);
    assert_eq!(json["rows"][3]["area"].as_f64().unwrap(), rows[3][4]);
    let _ = std::fs::remove_dir_all(&out);
}

/// `blended` carries φ in the Newton vector; the runner writes it all the same.
#[test]
fn the_blended_formulation_runs_from_a_scene() {
    let out = scratch_dir("blended");
    let scene = load_str(
        ELASTIC,
        "blended",
        "x.toml",
        None,
        &[
            "physics.formulation=blended".into(),
            r#"output.fields=["velocity", "B", "phi"]"#.into(),
        ],
    )
    .unwrap();
    let summary = run(
        &scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
            verbose: false,
        },
    )
    .unwrap();
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    let pvd = read_pvd(out.join("blended.pvd")).unwrap();
    let last = read_vtu(out.join(&pvd.last().unwrap().1)).unwrap();
    assert!(last.point_array("phi").is_some() && last.point_array("B11").is_some());
    let _ = std::fs::remove_dir_all(&out);
}

/// The pressure written for ParaView is the physical one, p = p̃ + ½ G tr S: a disk at rest
/// (walls at rest, `thesis`, sharp B = I inside, 0 outside) has p̃ = 0 exactly and p = G = 4
/// in the cells well inside the solid, 0 well outside.
#[test]
fn the_elastic_pressure_output_is_the_physical_pressure() {
    let out = scratch_dir("elastic-pressure");
    let scene = load_str(
        ELASTIC,
        "rest",
        "x.toml",
        None,
        &[
            "level=3".into(),
            "physics.formulation=\"thesis-sharp\"".into(),
            r#"boundary.top={ type = "no-slip" }"#.into(),
            r#"boundary.bottom={ type = "no-slip" }"#.into(),
            r#"output.fields=["pressure"]"#.into(),
        ],
    )
    .unwrap();
    let summary = run(
        &scene,
        &RunOptions {
            out: out.clone(),
            progress: false,
            verbose: false,
        },
    )
    .unwrap();
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    let pvd = read_pvd(out.join("rest.pvd")).unwrap();
    let last = read_vtu(out.join(&pvd.last().unwrap().1)).unwrap();
    let p = last.cell_array("p_cell_centre").expect("cell pressure");
    let (mut inside, mut outside) = (0, 0);
    for c in 0..last.types.len() {
        let pts = last.cell_points(c);
        let centre = last.points[pts[8]];
        let r = centre[0].hypot(centre[1]);
        if r < 0.3 {
            assert!(
                (p.values[c] - 4.0).abs() < 1e-12,
                "cell at r = {r}: p = {}",
                p.values[c]
            );
            inside += 1;
        } else if r > 0.7 {
            assert!(
                p.values[c].abs() < 1e-12,
                "cell at r = {r}: p = {}",
                p.values[c]
            );
            outside += 1;
        }
    }
    assert!(inside > 0 && outside > 0);
    assert!(last.point_array("p").is_some());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_elastic_inputs_name_the_key() {
    assert!(load(ELASTIC).is_ok());
    let cases = [
        (
            ELASTIC.replace("[[solid]]\ncentre = [0, 0]\nradius = 0.5\n", ""),
            "scenes/x.toml: solid: model \"elastic\" needs at least one [[solid]] with centre = [x, y] and radius",
        ),
        (
            ELASTIC.replace("shear-modulus = 4", "shear-modulus = 4\nformulation = \"oldroyd\""),
            "scenes/x.toml: physics.formulation: unknown formulation \"oldroyd\"; expected one of thesis, thesis-sharp, blended",
        ),
        (
            ELASTIC.replace("shear-modulus = 4\n", ""),
            "scenes/x.toml: physics.shear-modulus: missing required key (model \"elastic\" needs G of the solid)",
        ),
        (
            ELASTIC.replace("radius = 0.5", "radius = -0.5"),
            "scenes/x.toml: solid[0].radius: must be positive, got -0.5",
        ),
        (
            ELASTIC.replace("[[diagnostics]]", "[level-set]\nreinitialisation = \"clipping\"\nlambda = 1\n[[diagnostics]]"),
            "scenes/x.toml: level-set.lambda: only reinitialisation \"implicit\" takes lambda",
        ),
        (
            ELASTIC.replace("[[diagnostics]]", "[level-set]\nreinitialisation = \"redistance\"\n[[diagnostics]]"),
            "scenes/x.toml: level-set.reinitialisation: unknown reinitialisation \"redistance\"; expected one of none, brute-force, fast-brute-force, fast-marching, clipping, implicit",
        ),
        (
            ELASTIC.replace("radius = 0.5", "radius = 0.5\nradii = 1"),
            "scenes/x.toml: solid[0].radii: unknown key; expected `centre` or `radius`",
        ),
        (
            GOOD.replace("nu = 0.01", "nu = 0.01\nshear-modulus = 4"),
            "scenes/x.toml: physics.shear-modulus: only model \"elastic\" takes this; the scene's model is \"navier-stokes\"",
        ),
        (
            format!("{GOOD}[[diagnostics]]\ntype = \"shape\"\n"),
            "scenes/x.toml: diagnostics[0].type: \"shape\" measures the solids of model \"elastic\" or \"transport\"; this scene has none",
        ),
        (
            format!("{GOOD}[output]\nfields = [\"velocity\", \"phi\"]\n"),
            "scenes/x.toml: output.fields[1]: \"phi\" is a field of model \"elastic\"; this scene has none",
        ),
        (
            format!("{GOOD}[[solid]]\ncentre = [0.5, 0.5]\nradius = 0.1\n"),
            "scenes/x.toml: solid: only models \"elastic\" and \"transport\" take this; the scene's model is \"navier-stokes\"",
        ),
        (
            ELASTIC.replace("shear-modulus = 4", "shear-modulus = 4\nrelax-time = 0.5"),
            "scenes/x.toml: physics.relax-time: only formulation \"blended\" relaxes B in the fluid; this scene's is \"thesis\"",
        ),
        (
            ELASTIC.replace("shear-modulus = 4", "shear-modulus = 4\nformulation = \"blended\"\nrelax-time = -1"),
            "scenes/x.toml: physics.relax-time: must be a positive time or \"none\", got -1",
        ),
        (
            ELASTIC.replace("shear-modulus = 4", "shear-modulus = 4\nb-delta = 0.5"),
            "scenes/x.toml: physics.b-delta: only b-stabilisation \"supg\" or \"streamline-diffusion\" takes b-delta",
        ),
        (
            ELASTIC.replace("shear-modulus = 4", "shear-modulus = 4\nstress = \"isotropic\""),
            "scenes/x.toml: physics.stress: unknown value \"isotropic\"; expected deviatoric or full",
        ),
        (
            ELASTIC.replace("t-end = 0.2", "t-end = 0.2\nrannacher-at = [0.5]"),
            "scenes/x.toml: time.rannacher-at[0]: must be a time in [t-start, t-end) = [0, 0.2), got 0.5",
        ),
        (
            GOOD.replace("nu = 0.01", "nu = 0.01\nstress = \"full\""),
            "scenes/x.toml: physics.stress: only model \"elastic\" takes this; the scene's model is \"navier-stokes\"",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(error_of(&text), expected);
    }
    // the model's choices with their parameters
    for physics in [
        "formulation = \"blended\"\nrelax-time = 0.5",
        "formulation = \"blended\"\nrelax-time = \"none\"",
        "stress = \"full\"",
        "b-stabilisation = \"supg\"\nb-delta = 0.5",
        "b-stabilisation = \"streamline-diffusion\"",
    ] {
        let text = ELASTIC.replace(
            "shear-modulus = 4",
            &format!("shear-modulus = 4\n{physics}"),
        );
        assert!(load(&text).is_ok(), "{physics}: {:?}", load(&text).err());
    }
    // the level-set methods with their parameters
    for (table, ok) in [
        ("stabilisation = \"supg\"\ndelta = 0.5", true),
        ("reinitialisation = \"brute-force\"\nsubdivisions = 4", true),
        ("reinitialisation = \"implicit\"\nlambda = 0.01", true),
        ("reinitialisation = \"clipping\"\nband = 0.2", true),
        (
            "stabilisation = \"streamline-diffusion\"\ndelta = 0.5",
            true,
        ),
        ("delta = 0.5", false),
    ] {
        let text = ELASTIC.replace(
            "[[diagnostics]]",
            &format!("[level-set]\n{table}\n[[diagnostics]]"),
        );
        assert_eq!(load(&text).is_ok(), ok, "{table}: {:?}", load(&text).err());
    }
}
