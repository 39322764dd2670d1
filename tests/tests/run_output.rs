//! What `eulerfsi run` leaves and what a scene means where it could be read two ways: the
//! last VTK of a failed run is its last accepted step, the output folder of an earlier run
//! is cleared of that run's files only (never through a symlink, never the scene file),
//! and the nodes two boundary parts share take a value that does not depend on the parts'
//! order.

use std::path::{Path, PathBuf};

use eulerfsi_harness::cli::{run_scene, RunArgs};
use eulerfsi_harness::scene::run::{run, RunOptions};
use eulerfsi_harness::scene::{load_path, load_str, resolve};
use eulerfsi_tests::vtu::{read_pvd, read_vtu, VtuFile};

fn scratch_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("eulerfsi-output-{}-{test}", std::process::id()));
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

/// The value of point array `name` (component `k`) at the point nearest `p`.
fn nodal(v: &VtuFile, name: &str, k: usize, p: [f64; 2]) -> f64 {
    let a = v.point_array(name).unwrap();
    let i = (0..v.points.len())
        .min_by(|&i, &j| {
            let d = |i: usize| (v.points[i][0] - p[0]).hypot(v.points[i][1] - p[1]);
            d(i).total_cmp(&d(j))
        })
        .unwrap();
    assert!(
        (v.points[i][0] - p[0]).hypot(v.points[i][1] - p[1]) < 1e-12,
        "{p:?} is a node"
    );
    a.values[a.components * i + k]
}

/// A lid whose speed grows like 400 t², Newton capped at 3 iterations: FS steps 1–4 pass,
/// step 5 fails in one of its sub-steps. VTK only at the start and at the end: the final
/// dataset must be the state of step 4 at t = 0.2 (the CSV's last row), not the failed
/// iterate at a sub-step time.
#[test]
fn the_last_vtk_of_a_failed_run_is_the_last_accepted_step() {
    let dir = scratch_dir("failed");
    let text = r#"
level = 2
[mesh]
geometry = "unit-square"
[physics]
model = "navier-stokes"
nu = 0.001
[boundary]
top = { type = "dirichlet", u = ["400*t^2*16*x^2*(1-x)^2", "0"] }
left = { type = "no-slip" }
right = { type = "no-slip" }
bottom = { type = "no-slip" }
[time]
scheme = "fs"
dt = 0.05
t-end = 1
[newton]
max-iterations = 3
[output]
every = 100
[[diagnostics]]
type = "probe"
name = "u1"
field = "u1"
at = [0.5, 0.75]
"#;
    let scene = load_str(text, "fail", "fail.toml", None, &[]).unwrap();
    let out = dir.join("out");
    let summary = run(&scene, &options(&out)).unwrap();
    assert!(summary
        .failure
        .as_deref()
        .unwrap()
        .starts_with("step 5 from t = 0.2"));
    assert_eq!((summary.steps, summary.t), (4, 0.2));
    let csv = std::fs::read_to_string(out.join("fail.csv")).unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!((last[0], last[1]), (0.2, 4.0));
    let pvd = read_pvd(out.join("fail.pvd")).unwrap();
    assert_eq!(pvd.len(), 2, "{pvd:?}");
    assert_eq!(pvd[1].0, 0.2, "the time of the last accepted step");
    let vtu = read_vtu(out.join(&pvd[1].1)).unwrap();
    let u1 = nodal(&vtu, "velocity", 0, [0.5, 0.75]);
    assert!(
        (u1 - last[4]).abs() <= 1e-12 * last[4].abs(),
        "VTK u1 = {u1}, the CSV's = {}",
        last[4]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The built-in steady Navier–Stokes channel capped at one Newton iteration fails; the run's summary
/// still counts the iteration, the factorisation and the time it spent (a failed solve's
/// cost is part of the run's cost, as it is for a failed time step).
#[test]
fn a_failed_steady_solve_counts_its_work() {
    let dir = scratch_dir("steady-failed");
    let sets = ["level=2", "newton.max-iterations=1", "output.vtk=false"].map(String::from);
    let scene = resolve("channel", &sets).unwrap();
    let summary = run(&scene, &options(&dir.join("out"))).unwrap();
    let failure = summary
        .failure
        .as_deref()
        .expect("one iteration cannot converge");
    assert!(failure.starts_with("steady solve failed"), "{failure}");
    assert_eq!(summary.newton_iterations, 1, "{failure}");
    assert_eq!(summary.factorisations, 1, "{failure}");
    assert!(
        summary.factor_s > 0.0,
        "the factorisation's time is counted"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

const SMALL: &str = r#"
level = 1
[mesh]
geometry = "unit-square"
[physics]
model = "stokes"
nu = 1
[boundary]
top = { type = "dirichlet", u = ["16*x^2*(1-x)^2", "0"] }
left = { type = "no-slip" }
right = { type = "no-slip" }
bottom = { type = "no-slip" }
[time]
scheme = "be"
dt = 0.1
t-end = 0.4
[output]
every = 1
"#;

/// A second run into the folder of the first: the first run's five `.vtu` files are gone
/// (the second writes two), other files stay, a symlink named like one of the run's files
/// is replaced without writing through it, and a run that would write over its own scene
/// file is refused before anything is written.
#[test]
fn a_second_run_clears_its_old_files_and_never_follows_a_symlink_or_overwrites_the_scene() {
    let dir = scratch_dir("rerun");
    let scene_path = dir.join("s.toml");
    std::fs::write(&scene_path, SMALL).unwrap();
    let out = dir.join("out");
    let scene = load_path(&scene_path, &[]).unwrap();
    run(&scene, &options(&out)).unwrap();
    let count_vtu = || {
        std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().ends_with(".vtu"))
            .count()
    };
    assert_eq!(count_vtu(), 5);
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let target = dir.join("precious.txt");
    std::fs::write(&target, "do not touch").unwrap();
    std::fs::remove_file(out.join("s.csv")).unwrap();
    std::os::unix::fs::symlink(&target, out.join("s.csv")).unwrap();

    let scene = load_path(&scene_path, &["time.t-end=0.1".into()]).unwrap();
    run(&scene, &options(&out)).unwrap();
    assert_eq!(
        count_vtu(),
        2,
        "steps 0 and 1 only: the old ones are removed"
    );
    assert_eq!(read_pvd(out.join("s.pvd")).unwrap().len(), 2);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "do not touch");
    assert!(!out.join("s.csv").symlink_metadata().unwrap().is_symlink());
    assert!(std::fs::read_to_string(out.join("s.csv"))
        .unwrap()
        .starts_with("t,step"));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );

    // a scene named s.json in the output folder: the series s.json would overwrite it
    let json_scene = out.join("s.json");
    std::fs::write(&json_scene, SMALL).unwrap();
    let e = run_scene(&RunArgs {
        scene: json_scene.display().to_string(),
        level: None,
        out: Some(out.clone()),
        set: vec![],
        verbose: false,
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("which is the scene file"), "{e}");
    assert!(!e.contains('\n'), "{e}");
    assert_eq!(std::fs::read_to_string(&json_scene).unwrap(), SMALL);
    assert_eq!(count_vtu(), 2, "nothing removed by the refused run");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The cavity as one would write it: lid u = (1, 0), the sides no-slip. The corners belong
/// to the lid and to a side; the no-slip sides win at both, so the flow is mirror-symmetric
/// about x = ½ (u₁(x, y) = u₁(1 − x, y), u₂(x, y) = −u₂(1 − x, y)) to round-off, and the
/// scene warns that the parts disagree there. Stated the other way round (the sides listed
/// first, the lid last) the answer is the same.
#[test]
fn the_cavity_corners_take_the_walls_value_and_the_flow_is_symmetric() {
    let dir = scratch_dir("cavity");
    let text = r#"
level = 3
[mesh]
geometry = "unit-square"
[physics]
model = "stokes"
nu = 1
[boundary]
top = { type = "dirichlet", u = ["1", "0"] }
left = { type = "no-slip" }
right = { type = "no-slip" }
bottom = { type = "no-slip" }
"#;
    let scene = load_str(text, "cavity", "cavity.toml", None, &[]).unwrap();
    assert_eq!(scene.warnings.len(), 2, "{:?}", scene.warnings);
    assert!(
        scene.warnings.iter().any(
            |w| w.contains("shared node (0, 1)") && w.contains("no-slip wall's (0, 0) is used")
        ),
        "{:?}",
        scene.warnings
    );
    let out = dir.join("out");
    run(&scene, &options(&out)).unwrap();
    let vtu = read_vtu(out.join("cavity_00000.vtu")).unwrap();
    let u = vtu.point_array("velocity").unwrap();
    let scale = u.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale >= 1.0, "the lid moves: {scale}");
    let mut worst = 0.0f64;
    for (i, p) in vtu.points.iter().enumerate() {
        let j = (0..vtu.points.len())
            .find(|&j| {
                (vtu.points[j][0] - (1.0 - p[0])).abs() < 1e-12
                    && (vtu.points[j][1] - p[1]).abs() < 1e-12
            })
            .expect("the mirror node exists");
        worst = worst
            .max((u.values[3 * i] - u.values[3 * j]).abs())
            .max((u.values[3 * i + 1] + u.values[3 * j + 1]).abs());
    }
    assert!(worst <= 1e-10 * scale, "asymmetry {worst:e}");
    for corner in [[0.0, 1.0], [1.0, 1.0]] {
        assert_eq!(nodal(&vtu, "velocity", 0, corner), 0.0, "{corner:?}");
    }
    // the parts in the other order in the file: the same answer, bit for bit
    let reordered = text.replace("top = { type = \"dirichlet\", u = [\"1\", \"0\"] }\n", "")
        + "top = { type = \"dirichlet\", u = [\"1\", \"0\"] }\n";
    let scene2 = load_str(&reordered, "cavity", "cavity.toml", None, &[]).unwrap();
    let out2 = dir.join("out2");
    run(&scene2, &options(&out2)).unwrap();
    let vtu2 = read_vtu(out2.join("cavity_00000.vtu")).unwrap();
    assert_eq!(vtu2.point_array("velocity").unwrap().values, u.values);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two moving parts that disagree at their shared node take the mean there: a lid
/// u = (1, 0) and a right wall u = (0, 1) give (½, ½) at (1, 1).
#[test]
fn two_moving_parts_meet_at_the_mean_of_their_data() {
    let dir = scratch_dir("mean");
    let text = r#"
level = 1
[mesh]
geometry = "unit-square"
[physics]
model = "stokes"
nu = 1
[boundary]
top = { type = "dirichlet", u = ["1", "0"] }
right = { type = "dirichlet", u = ["0", "1"] }
left = { type = "no-slip" }
bottom = { type = "do-nothing" }
"#;
    let scene = load_str(text, "mean", "mean.toml", None, &[]).unwrap();
    let w: Vec<&String> = scene
        .warnings
        .iter()
        .filter(|w| w.contains("(1, 1)"))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", scene.warnings);
    assert!(w[0].contains("the mean (0.5, 0.5) is used"), "{}", w[0]);
    let out = dir.join("out");
    run(&scene, &options(&out)).unwrap();
    let vtu = read_vtu(out.join("mean_00000.vtu")).unwrap();
    assert_eq!(nodal(&vtu, "velocity", 0, [1.0, 1.0]), 0.5);
    assert_eq!(nodal(&vtu, "velocity", 1, [1.0, 1.0]), 0.5);
    let _ = std::fs::remove_dir_all(&dir);
}
