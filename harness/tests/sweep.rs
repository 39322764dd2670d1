//! `eulerfsi sweep` end to end: a planned command runs its cell, `sweep run -j 2` runs a
//! tiny grid as child processes and merges one row per cell, a cell with a huge Δt records
//! why it failed, and the report renders the merged map.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_eulerfsi");

fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("eulerfsi-sweep-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn eulerfsi(args: &[&str], dir: &Path) -> (i32, String, String) {
    let out = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The tiny grid: cylinder-shear at level 3 to t = 2.4 (the walls stop at 2), G ∈ {0, 4},
/// Δt ∈ {0.2, 1.2}: four cells.
const GRID: [&str; 12] = [
    "--scene",
    "cylinder-shear",
    "--level",
    "3",
    "--formulation",
    "thesis",
    "--G",
    "0,4",
    "--dt",
    "0.2,1.2",
    "--t-end",
    "2.4",
];

#[test]
fn a_tiny_grid_runs_as_processes_and_merges_one_row_per_cell() {
    let dir = scratch("run");
    let out = dir.join("cells");
    let out_s = out.display().to_string();

    // the plan: one line per cell, each a command that runs its cell
    let mut plan_args = vec!["sweep", "plan", "stability-map", "--v-wall", "0.5,4"];
    plan_args.extend(GRID);
    plan_args.extend(["--out", &out_s]);
    let (code, plan, err) = eulerfsi(&plan_args, &dir);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = plan.lines().collect();
    assert_eq!(lines.len(), 8, "{plan}");
    assert!(lines
        .iter()
        .all(|l| l.contains(" sweep cell stability-map ")));
    // the first planned command, run by a shell as xargs or a job array would
    let status = Command::new("sh")
        .arg("-c")
        .arg(lines[0])
        .current_dir(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    let first: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(first.len(), 1, "{first:?}");

    // the grid run here, two processes at a time; the cell run above is kept
    let mut run_args = vec![
        "sweep",
        "run",
        "stability-map",
        "-j",
        "2",
        "--v-wall",
        "0.5,4",
    ];
    run_args.extend(GRID);
    run_args.extend(["--out", &out_s]);
    let (code, _, err) = eulerfsi(&run_args, &dir);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("1 of 8 cells have their result"), "{err}");
    assert!(err.contains("[7/7]"), "{err}");
    let merged: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("stability-map.json")).unwrap())
            .unwrap();
    let rows = merged["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    for r in rows {
        for k in [
            "scene",
            "dt",
            "G",
            "v_wall",
            "level",
            "formulation",
            "reinit",
            "t_reached",
            "failure",
            "wall_s",
        ] {
            assert!(r.get(k).is_some(), "{k} missing in {r}");
        }
    }
    let cell = |g: f64, v: f64, dt: f64| {
        rows.iter()
            .find(|r| r["G"] == g && r["v_wall"] == v && r["dt"] == dt)
            .unwrap()
    };
    // the gentle cells run to the end
    for g in [0.0, 4.0] {
        let r = cell(g, 0.5, 0.2);
        assert_eq!(r["failure"], "", "{r}");
        assert!((r["t_reached"].as_f64().unwrap() - 2.4).abs() < 1e-9, "{r}");
    }
    // a fast wall with a huge step loses area (or Newton): it stops early and says why
    let r = cell(4.0, 4.0, 1.2);
    let reason = r["reason"].as_str().unwrap();
    assert!(!reason.is_empty(), "{r}");
    assert!(r["failure"].as_str().unwrap().starts_with(reason), "{r}");
    assert!(r["t_reached"].as_f64().unwrap() < 2.4, "{r}");

    // merge by hand gives the same rows; the report renders the map from it
    let merged_path = dir.join("merged.json").display().to_string();
    let (code, _, err) = eulerfsi(
        &[
            "sweep",
            "merge",
            "stability-map",
            &out_s,
            "--json",
            &merged_path,
        ],
        &dir,
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.starts_with("8 cells:"), "{err}");
    let report = dir.join("report").display().to_string();
    let (code, _, err) = eulerfsi(
        &[
            "report",
            "--from",
            &merged_path,
            // a folder of cells merges into the same suite's result without doubling rows
            "--with",
            &out_s,
            "--out",
            &report,
            "--baseline",
            &merged_path,
        ],
        &dir,
    );
    assert_eq!(code, 0, "{err}");
    let md = std::fs::read_to_string(dir.join("report/README.md")).unwrap();
    assert!(md.contains("Stability map"), "{md}");
    assert!(md.contains("largest v_wall to T"), "{md}");
    let table_rows = md
        .lines()
        .filter(|l| l.starts_with("| cylinder-shear | 3 |"))
        .count();
    assert_eq!(table_rows, 8, "{md}");
    let svg = std::fs::read_to_string(dir.join("report/plots/stability-map-cylinder-shear-L3.svg"))
        .unwrap();
    assert!(svg.contains("ran to T"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_sweep_options_are_refused_with_exit_2() {
    let dir = scratch("bad");
    for (args, key) in [
        (vec!["sweep", "plan", "area-table"], "unknown sweep"),
        (vec!["sweep", "plan", "stability-map", "--dt", "0"], "--dt:"),
        (
            vec!["sweep", "plan", "stability-map", "--level", "x"],
            "--level:",
        ),
        (
            vec!["sweep", "run", "stability-map", "-j", "0", "--out", "x"],
            "--jobs",
        ),
        (
            vec![
                "sweep",
                "cell",
                "stability-map",
                "--scene",
                "cylinder-shear",
                "--dt",
                "0.1",
                "--G",
                "4",
                "--v-wall",
                "0.5",
                "--level",
                "2",
                "--formulation",
                "nope",
            ],
            "--formulation:",
        ),
    ] {
        let (code, _, err) = eulerfsi(&args, &dir);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(key), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
