//! The `eulerfsi` binary on bad input: every case is refused before anything runs, with
//! exit code 2 and one line naming the key (no panic, no abort, no hang); a closed stdout
//! ends quietly, a full disk is an error; SIGINT/SIGTERM finish the files of a run.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_eulerfsi");

/// A small valid scene that the cases break.
const GOOD: &str = r#"
level = 1
[mesh]
geometry = "unit-square"
[physics]
model = "navier-stokes"
nu = 0.01
[parameters]
U = 1.0
[boundary]
top = { type = "dirichlet", u = ["U*16*x^2*(1-x)^2", "0"] }
left = { type = "no-slip" }
right = { type = "no-slip" }
bottom = { type = "no-slip" }
[time]
scheme = "be"
dt = 0.1
t-end = 0.3
[[diagnostics]]
type = "probe"
name = "u1"
field = "u1"
at = [0.5, 0.5]
"#;

/// The DFG channel with a force diagnostic, for the coefficient cases.
const FORCES: &str = r#"
level = 0
[mesh]
geometry = "dfg-channel"
[physics]
model = "stokes"
nu = 0.001
[boundary]
inflow = { type = "dirichlet", u = ["4*0.3*y*(0.41-y)/0.41^2", "0"] }
outflow = { type = "do-nothing" }
wall = { type = "no-slip" }
cylinder = { type = "no-slip" }
[[diagnostics]]
type = "force"
boundary = "cylinder"
coefficient = { u-mean = "0.2", length = "0.1" }
"#;

fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("eulerfsi-bad-input-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the binary with a deadline: (exit code, stdout, stderr, seconds). A case that
/// would hang is killed and fails the test.
fn eulerfsi(args: &[&str], dir: &Path, deadline: Duration) -> (Option<i32>, String, String, f64) {
    let start = Instant::now();
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let (mut out, mut err) = (String::new(), String::new());
            child
                .stdout
                .take()
                .unwrap()
                .read_to_string(&mut out)
                .unwrap();
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code(), out, err, start.elapsed().as_secs_f64());
        }
        if start.elapsed() > deadline {
            let _ = child.kill();
            panic!("eulerfsi {args:?} did not finish within {deadline:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A refused case: exit 2, no panic, one line `error: FILE: KEY: …` containing `key`.
fn assert_refused(what: &str, args: &[&str], dir: &Path, key: &str) {
    let (code, _, err, secs) = eulerfsi(args, dir, Duration::from_secs(20));
    assert!(!err.contains("panicked"), "{what}: panicked: {err}");
    assert_eq!(code, Some(2), "{what}: exit code {code:?}, stderr: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{what}: not one line: {err}");
    assert!(lines[0].starts_with("error: "), "{what}: {err}");
    assert!(
        lines[0].contains(key),
        "{what}: the key `{key}` is not named: {err}"
    );
    assert!(secs < 2.0, "{what}: took {secs:.2} s to refuse");
}

/// The fuzz table: mutated scene files (text replaced, or a `--set`) and the key each
/// error must name.
#[test]
fn mutated_scene_files_are_refused_with_the_key_named() {
    let dir = scratch("fuzz");
    let cases: Vec<(&str, String, Vec<&str>, &str)> = vec![
        // (what, scene text, extra arguments, key named)
        (
            "huge coarse mesh",
            GOOD.replace(
                "geometry = \"unit-square\"",
                "geometry = \"rectangle\"\nx = [0, 1]\ny = [0, 1]\ncells = [100000, 100000]",
            ),
            vec![],
            "mesh.cells",
        ),
        (
            "level 10",
            GOOD.replace("level = 1", "level = 10"),
            vec![],
            "level",
        ),
        (
            "level 1e18",
            GOOD.replace("level = 1", "level = 1000000000000000000"),
            vec![],
            "level",
        ),
        (
            "dt 1e300",
            GOOD.replace("dt = 0.1", "dt = 1e300"),
            vec![],
            "time.dt",
        ),
        (
            "t-end 1e300",
            GOOD.replace("t-end = 0.3", "t-end = 1e300"),
            vec![],
            "time.t-end",
        ),
        (
            "t-end inf",
            GOOD.replace("t-end = 0.3", "t-end = inf"),
            vec![],
            "time.t-end",
        ),
        (
            "abs-tol 1e300",
            GOOD.to_string(),
            vec!["--set", "newton.abs-tol=1e300"],
            "newton.abs-tol",
        ),
        (
            "abs-tol nan",
            GOOD.to_string(),
            vec!["--set", "newton.abs-tol=nan"],
            "newton.abs-tol",
        ),
        (
            "rel-tol nan",
            GOOD.to_string(),
            vec!["--set", "newton.rel-tol=nan"],
            "newton.rel-tol",
        ),
        (
            "jacobian-reuse 1",
            GOOD.to_string(),
            vec!["--set", "newton.jacobian-reuse=1"],
            "newton.jacobian-reuse",
        ),
        (
            "jacobian-reuse -0.5",
            GOOD.to_string(),
            vec!["--set", "newton.jacobian-reuse=-0.5"],
            "newton.jacobian-reuse",
        ),
        (
            "chord-limit 0",
            GOOD.to_string(),
            vec![
                "--set",
                "newton.jacobian-reuse=0.5",
                "--set",
                "newton.chord-limit=0",
            ],
            "newton.chord-limit",
        ),
        (
            "chord-limit without chord steps",
            GOOD.to_string(),
            vec![
                "--set",
                "newton.jacobian-reuse=0",
                "--set",
                "newton.chord-limit=5",
            ],
            "newton.chord-limit",
        ),
        (
            "max-iterations 0",
            GOOD.to_string(),
            vec!["--set", "newton.max-iterations=0"],
            "newton.max-iterations",
        ),
        (
            "max-halvings 1000",
            GOOD.to_string(),
            vec!["--set", "newton.max-halvings=1000"],
            "newton.max-halvings",
        ),
        (
            "no-slip with u",
            GOOD.replace(
                "left = { type = \"no-slip\" }",
                "left = { type = \"no-slip\", u = [\"1\", \"0\"] }",
            ),
            vec![],
            "boundary.left.u",
        ),
        (
            "do-nothing with u",
            GOOD.replace(
                "right = { type = \"no-slip\" }",
                "right = { type = \"do-nothing\", u = [\"1\", \"0\"] }",
            ),
            vec![],
            "boundary.right.u",
        ),
        (
            "rest with u",
            GOOD.replace(
                "[time]",
                "[initial]\ntype = \"rest\"\nu = [\"1\", \"0\"]\n[time]",
            ),
            vec![],
            "initial.u",
        ),
        (
            "formula 1/0",
            GOOD.replace("U*16*x^2*(1-x)^2", "1/0"),
            vec![],
            "boundary.top.u[0]: formula \"1/0\" is not finite at",
        ),
        (
            "formula sqrt(-1)",
            GOOD.replace("\"0\"] }\nleft", "\"sqrt(-1)\"] }\nleft"),
            vec![],
            "boundary.top.u[1]",
        ),
        (
            "formula exp(1000)",
            GOOD.replace("U*16*x^2*(1-x)^2", "exp(1000)"),
            vec![],
            "boundary.top.u[0]",
        ),
        (
            "formula 1/x on the left",
            GOOD.replace(
                "left = { type = \"no-slip\" }",
                "left = { type = \"dirichlet\", u = [\"0\", \"1/x\"] }",
            ),
            vec![],
            "boundary.left.u[1]",
        ),
        (
            "parameter nan",
            GOOD.replace("U = 1.0", "U = nan"),
            vec![],
            "parameters.U",
        ),
        (
            "parameter inf",
            GOOD.replace("U = 1.0", "U = inf"),
            vec![],
            "parameters.U",
        ),
        (
            "initial formula 1/0",
            GOOD.replace(
                "[time]",
                "[initial]\ntype = \"formula\"\nu = [\"1/0\", \"0\"]\n[time]",
            ),
            vec![],
            "initial.u[0]",
        ),
        (
            "adaptive dt-min > dt",
            GOOD.replace("t-end = 0.3", "t-end = 0.3\n[time.adaptive]\ndt-min = 0.2"),
            vec![],
            "time.adaptive",
        ),
        (
            "adaptive dt-max < dt",
            GOOD.replace(
                "t-end = 0.3",
                "t-end = 0.3\n[time.adaptive]\ndt-max = 0.05\ndt-min = 0.01",
            ),
            vec![],
            "time.adaptive",
        ),
        (
            "column name with a comma",
            GOOD.replace("name = \"u1\"", "name = \"u1,u2\""),
            vec![],
            "diagnostics[0].name",
        ),
        (
            "column name with a newline",
            GOOD.replace("name = \"u1\"", "name = \"u1\\nx\""),
            vec![],
            "diagnostics[0].name",
        ),
        (
            "empty column name",
            GOOD.replace("name = \"u1\"", "name = \"\""),
            vec![],
            "diagnostics[0].name",
        ),
        (
            "column name taken",
            GOOD.replace("name = \"u1\"", "name = \"dt\""),
            vec![],
            "diagnostics[0]",
        ),
        (
            "probe outside",
            GOOD.replace("at = [0.5, 0.5]", "at = [2, 0.5]"),
            vec![],
            "diagnostics[0].at",
        ),
        (
            "length 1/0",
            FORCES.replace("length = \"0.1\"", "length = \"1/0\""),
            vec![],
            "diagnostics[0].coefficient",
        ),
        (
            "u-mean 1e-200",
            FORCES.replace("u-mean = \"0.2\"", "u-mean = \"1e-200\""),
            vec![],
            "diagnostics[0].coefficient",
        ),
        (
            "u-mean 0",
            FORCES.replace("u-mean = \"0.2\"", "u-mean = \"0\""),
            vec![],
            "diagnostics[0].coefficient",
        ),
        (
            "force column name with a space",
            FORCES.replace(
                "boundary = \"cylinder\"",
                "boundary = \"cylinder\"\ncolumns = [\"c d\", \"cl\"]",
            ),
            vec![],
            "diagnostics[0].columns[0]",
        ),
        (
            "nu nan",
            GOOD.replace("nu = 0.01", "nu = nan"),
            vec![],
            "physics.nu",
        ),
        (
            "unknown scheme",
            GOOD.replace("scheme = \"be\"", "scheme = \"rk4\""),
            vec![],
            "time.scheme",
        ),
        (
            "output every 0",
            GOOD.replace("[[diagnostics]]", "[output]\nevery = 0\n[[diagnostics]]"),
            vec![],
            "output.every",
        ),
        (
            "--set not a key",
            GOOD.to_string(),
            vec!["--set", "=3"],
            "--set",
        ),
        (
            "reinitialisation on a model without a level set",
            GOOD.replace(
                "[[diagnostics]]",
                "[level-set]\nreinitialisation = \"fast-marching\"\n[[diagnostics]]",
            ),
            vec![],
            "level-set",
        ),
    ];
    let elastic: Vec<(&str, Vec<&str>, &str)> = vec![
        (
            "solid outside the domain",
            vec!["--set", "solid=[{centre=[5,0],radius=0.5}]"],
            "solid[0]",
        ),
        (
            "solid crossing the boundary",
            vec!["--set", "solid=[{centre=[0.8,0],radius=0.5}]"],
            "solid[0]",
        ),
        (
            "overlapping solids",
            vec![
                "--set",
                "solid=[{centre=[0,0],radius=0.3},{centre=[0.4,0],radius=0.3}]",
            ],
            "solid[1]",
        ),
        ("elastic level 12", vec!["--level", "12"], "level"),
        (
            "unknown reinitialisation",
            vec!["--set", "level-set.reinitialisation=\"fast-sweeping-x\""],
            "level-set.reinitialisation",
        ),
        (
            "reinitialise every 0 steps",
            vec![
                "--set",
                "level-set.reinitialisation=\"fast-brute-force\"",
                "--set",
                "level-set.every=0",
            ],
            "level-set.every",
        ),
        (
            "|∇φ| band not around 1",
            vec![
                "--set",
                "level-set.reinitialisation=\"fast-marching\"",
                "--set",
                "level-set.gradient-band=[1.5, 2.0]",
            ],
            "level-set.gradient-band",
        ),
        (
            "both triggers",
            vec![
                "--set",
                "level-set.reinitialisation=\"brute-force\"",
                "--set",
                "level-set.every=2",
                "--set",
                "level-set.gradient-band=[0.5, 2.0]",
            ],
            "level-set.gradient-band",
        ),
        (
            "a trigger without a post-step method",
            vec!["--set", "level-set.every=3"],
            "level-set.every",
        ),
        (
            "unknown area correction",
            vec!["--set", "level-set.area-correction=\"per-disk\""],
            "level-set.area-correction",
        ),
    ];
    for (i, (what, text, extra, key)) in cases.iter().enumerate() {
        let file = format!("case{i}.toml");
        std::fs::write(dir.join(&file), text).unwrap();
        let mut args = vec!["run", file.as_str(), "--out", "out"];
        args.extend(extra.iter().copied());
        assert_refused(what, &args, &dir, key);
    }
    for (what, extra, key) in &elastic {
        let mut args = vec!["run", "cylinder-shear", "--out", "out"];
        args.extend(extra.iter().copied());
        assert_refused(what, &args, &dir, key);
    }
    // every case was refused before the output folder was made (a probe outside the mesh
    // too: it is located in the refined mesh first)
    assert!(!dir.join("out").exists(), "the output folder was made");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The command-line options of verify, export-matrix and compare.
#[test]
fn bad_options_are_refused_with_the_option_named() {
    let dir = scratch("options");
    let results = concat!(env!("CARGO_MANIFEST_DIR"), "/../reports/results");
    let cases: Vec<(&str, Vec<&str>, &str)> = vec![
        (
            "quadrature 0",
            vec![
                "verify",
                "mms-stokes",
                "--quadrature",
                "0",
                "--levels",
                "2..2",
            ],
            "--quadrature",
        ),
        (
            "mms level 10",
            vec!["verify", "mms-stokes", "--levels", "10"],
            "--levels",
        ),
        (
            "dfg level 9",
            vec!["verify", "dfg-2d1", "--levels", "9"],
            "--levels",
        ),
        (
            "dfg mesh max-dx 1e-9",
            vec!["verify", "dfg-2d1", "--dfg-mesh", "max-dx=1e-9"],
            "--dfg-mesh",
        ),
        (
            "dfg mesh per-side 1e9",
            vec![
                "verify",
                "dfg-2d1",
                "--dfg-mesh",
                "per-side=1000000000",
                "--levels",
                "1",
            ],
            "--dfg-mesh",
        ),
        (
            "jacobian reuse 2",
            vec![
                "verify",
                "dfg-2d1",
                "--jacobian-reuse",
                "2",
                "--levels",
                "1",
            ],
            "--jacobian-reuse",
        ),
        (
            "dt nan",
            vec!["verify", "dfg-2d2", "--dt", "nan", "--levels", "1"],
            "--dt",
        ),
        (
            "extrapolate 4",
            vec!["verify", "dfg-2d2", "--extrapolate", "4", "--levels", "1"],
            "--extrapolate",
        ),
        (
            "extrapolate on a steady suite",
            vec!["verify", "dfg-2d1", "--extrapolate", "2", "--levels", "1"],
            "--extrapolate",
        ),
        (
            "chord-limit 0",
            vec!["verify", "dfg-2d2", "--chord-limit", "0", "--levels", "1"],
            "--chord-limit",
        ),
        (
            "chord-limit on another suite",
            vec!["verify", "mms-ns", "--chord-limit", "5", "--levels", "1"],
            "--chord-limit",
        ),
        (
            "export level 20",
            vec!["export-matrix", "--level", "20", "--out", "a.mtx"],
            "--level",
        ),
        (
            "compare tolerance nan",
            vec!["compare", results, results, "--tolerance", "nan"],
            "--tolerance",
        ),
        (
            "compare tolerance -1",
            vec!["compare", results, results, "--tolerance=-1"],
            "--tolerance",
        ),
    ];
    for (what, args, key) in &cases {
        assert_refused(what, args, &dir, key);
    }
    assert!(!dir.join("a.mtx").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `eulerfsi scenes > /dev/full` is an error (exit 2, one line), not a panic; stdout closed
/// by its reader (`| head -1`) ends quietly with exit 0.
#[test]
fn a_full_disk_is_an_error_and_a_closed_pipe_ends_quietly() {
    let full = std::fs::File::options()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = Command::new(BIN)
        .arg("scenes")
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.starts_with("error: cannot write to stdout"), "{err}");

    // the reader closes the pipe before anything is written
    let mut child = Command::new(BIN)
        .arg("scenes")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "{err}");
}

/// SIGINT (130) and SIGTERM (143) stop a run between steps: the JSON says "interrupted",
/// the collection ends with the last step of the time series.
#[test]
fn a_stop_signal_finishes_the_files_and_exits_128_plus_the_signal() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let dir = scratch(&format!("signal-{signal}"));
        // many quick steps: the run is still going when the signal comes
        let text = GOOD
            .replace("t-end = 0.3", "t-end = 100000")
            .replace("dt = 0.1", "dt = 0.01")
            .replace("[[diagnostics]]", "[output]\nevery = 7\n[[diagnostics]]");
        std::fs::write(dir.join("long.toml"), text).unwrap();
        let mut child = Command::new(BIN)
            .args(["run", "long.toml", "--out", "out"])
            .current_dir(&dir)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let csv = dir.join("out/long.csv");
        let start = Instant::now();
        while std::fs::read_to_string(&csv).map_or(0, |s| s.lines().count()) < 12 {
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "the run did not start"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        let killed = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "SIG{signal} did not stop the run"
            );
            std::thread::sleep(Duration::from_millis(10));
        };
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert_eq!(status.code(), Some(code), "SIG{signal}: {err}");
        assert!(err.contains("interrupted"), "{err}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("out/long.json")).unwrap())
                .unwrap();
        assert_eq!(json["status"], "interrupted", "SIG{signal}");
        let rows = json["rows"].as_array().unwrap();
        let last_t = rows.last().unwrap()["t"].as_f64().unwrap();
        let csv = std::fs::read_to_string(&csv).unwrap();
        assert_eq!(csv.lines().count(), rows.len() + 1, "CSV and JSON agree");
        let pvd = std::fs::read_to_string(dir.join("out/long.pvd")).unwrap();
        let last_dataset = pvd.lines().rfind(|l| l.contains("<DataSet")).unwrap();
        let stamp = last_dataset
            .split('"')
            .nth(1)
            .unwrap()
            .parse::<f64>()
            .unwrap();
        assert_eq!(stamp, last_t, "the last VTK is the last step of the series");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
