//! Several solids per scene (`type = "solids"`), the two-particle scenes of thesis §4.2
//! (couette-race, two-balls-shear, its periodic variant and our roll-over variant) and G = 0
//! as a control run.

use eulerfsi_harness::scene::resolve;
use eulerfsi_tests::run_quietly;

/// G = 0 is a valid shear modulus (the control run of a sweep: no elastic stress); a
/// negative one is a one-line error; a body force is for the flow models only.
#[test]
fn zero_shear_modulus_is_allowed_and_a_negative_one_is_not() {
    let s = resolve("cylinder-shear", &["physics.shear-modulus=0".into()]).unwrap();
    assert_eq!(s.elastic.unwrap().shear_modulus, 0.0);
    let e = resolve("cylinder-shear", &["physics.shear-modulus=-1".into()])
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("cylinder-shear.toml (built in): physics.shear-modulus: must be ≥ 0"),
        "{e}"
    );
    let e = resolve(
        "cylinder-shear",
        &["body-force={ f = [\"1\", \"0\"] }".into()],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("body-force: only the flow models"), "{e}");
}

/// Both two-balls-shear variants run a few steps at level 2 with a group of columns per
/// disk: the two disks are found (two curves), each near its start, and the periodic
/// variant has fewer unknowns (one side's nodes are the other's).
#[test]
fn the_two_balls_scenes_report_each_disk() {
    let mut ndofs = Vec::new();
    for name in ["two-balls-shear", "two-balls-shear-periodic"] {
        let scene = resolve(
            name,
            &[
                "level=2".into(),
                "time.t-end=0.3".into(),
                "time.rannacher-at=[0]".into(),
                "output.vtk=false".into(),
            ],
        )
        .unwrap();
        let out =
            std::env::temp_dir().join(format!("eulerfsi-particles-{}-{name}", std::process::id()));
        let summary = run_quietly(&scene, &out);
        assert!(summary.failure.is_none(), "{name}: {:?}", summary.failure);
        let last: std::collections::HashMap<String, f64> = summary.last.into_iter().collect();
        assert_eq!(last["curves"], 2.0, "{name}");
        for (i, start) in [(1, [-0.75, 0.2]), (2, [0.75, -0.2])] {
            let (cx, cy) = (last[&format!("cx_{i}")], last[&format!("cy_{i}")]);
            assert!(
                (cx - start[0]).hypot(cy - start[1]) < 0.1,
                "{name}: disk {i} at ({cx}, {cy})"
            );
            assert!(last[&format!("area_{i}")] > 0.0);
        }
        assert!(last["min_gap"] > 0.5, "{name}: {}", last["min_gap"]);
        ndofs.push(summary.ndof);
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(ndofs[1] < ndofs[0], "{ndofs:?}");
}

/// `two-balls-roll-over` (our periodic variant in which the disks meet): while the walls
/// move (t ≤ 4) the upper disk rolls over the lower one, so the centroids' x order swaps,
/// through the periodic sides without losing either disk. Level 2 (r = h) suffices for the
/// kinematics; the shape recovery to T is judged by the suite from level 3 on.
#[test]
fn the_roll_over_scene_swaps_the_centroids_x_order() {
    let scene = resolve(
        "two-balls-roll-over",
        &[
            "level=2".into(),
            "time.t-end=3.5".into(),
            "time.rannacher-at=[0]".into(),
            "output.vtk=false".into(),
        ],
    )
    .unwrap();
    let out = std::env::temp_dir().join(format!("eulerfsi-roll-over-{}", std::process::id()));
    let summary = run_quietly(&scene, &out);
    // the interface curves at the output times (output.dt = 1) and of the last state, two
    // closed curves each
    let text = std::fs::read_to_string(out.join("two-balls-roll-over-interfaces.json")).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let snapshots = doc["snapshots"].as_array().unwrap();
    let times: Vec<f64> = snapshots.iter().map(|s| s["t"].as_f64().unwrap()).collect();
    assert_eq!(times, [0.0, 1.0, 2.0, 3.0, 3.5], "{times:?}");
    for s in snapshots {
        assert_eq!(s["curves"].as_array().unwrap().len(), 2, "t = {}", s["t"]);
    }
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    let last: std::collections::HashMap<String, f64> = summary.last.into_iter().collect();
    assert_eq!(last["curves"], 2.0);
    // started at x = −0.45 (upper) and 0.45 (lower)
    assert!(
        last["cx_1"] > last["cx_2"] + 0.1,
        "no roll-over: cx = {} and {}",
        last["cx_1"],
        last["cx_2"]
    );
    assert!(
        last["cy_1"] > last["cy_2"],
        "{} {}",
        last["cy_1"],
        last["cy_2"]
    );
}
