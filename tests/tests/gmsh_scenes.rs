//! Scenes on Gmsh meshes with curved boundaries: `[mesh.curves]` attaches an exact curve to
//! a physical group, bad entries are one-line errors naming the scene file, the key and the
//! mesh file, and a Gmsh DFG channel gives the built-in channel's drag.
//!
//! The meshes are written by Gmsh 4.15 (solver/tests/data/gmsh/generate.py).

use std::path::PathBuf;

use eulerfsi::fem::mesh::Curve;
use eulerfsi_harness::scene::run::{run, RunOptions};
use eulerfsi_harness::scene::{load_str, Scene, BUILTIN};

fn data() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../solver/tests/data/gmsh"
    ))
}

fn load(text: &str) -> Result<Scene, String> {
    load_str(text, "g", "g.toml", Some(&data()), &[]).map_err(|e| e.to_string())
}

/// Stokes flow past the hole of the Gmsh holed rectangle, second order, binary 4.1.
const HOLED: &str = r#"
description = "flow past a hole"
level = 1
[mesh]
gmsh = "holed_rectangle_r0_o2_v4.1_binary.msh"
[mesh.curves]
cylinder = { circle = { centre = [1, 0.5], radius = 0.2 } }
[physics]
model = "stokes"
nu = 1
[boundary]
inflow = { type = "dirichlet", u = ["y*(1-y)", "0"] }
wall = { type = "no-slip" }
cylinder = { type = "no-slip" }
outflow = { type = "do-nothing" }
"#;

#[test]
fn a_curve_key_attaches_the_exact_circle_to_the_physical_group() {
    let scene = load(HOLED).unwrap_or_else(|e| panic!("{e}"));
    let mesh = &scene.coarse_mesh;
    let cylinder = mesh.boundary_part("cylinder").unwrap();
    assert_eq!(
        mesh.boundary_parts[cylinder].curve,
        Curve::Circle {
            centre: [1.0, 0.5],
            radius: 0.2
        }
    );
    let wall = mesh.boundary_part("wall").unwrap();
    assert_eq!(mesh.boundary_parts[wall].curve, Curve::Straight);
    let line = HOLED.replace(
        "cylinder = { circle",
        "inflow = { line = { from = [0, 0], to = [0, 1] } }\ncylinder = { circle",
    );
    let scene = load(&line).unwrap_or_else(|e| panic!("{e}"));
    let inflow = scene.coarse_mesh.boundary_part("inflow").unwrap();
    assert_eq!(
        scene.coarse_mesh.boundary_parts[inflow].curve,
        Curve::Line {
            from: [0.0, 0.0],
            to: [0.0, 1.0]
        }
    );
}

#[test]
fn bad_curve_keys_are_one_line_errors_naming_the_files_and_the_key() {
    let msh = data().join("holed_rectangle_r0_o2_v4.1_binary.msh");
    let msh = msh.display();
    let circle = "cylinder = { circle = { centre = [1, 0.5], radius = 0.2 } }";
    let cases = [
        (
            circle.replace("cylinder", "hole"),
            format!("g.toml: mesh.curves.hole: {msh}: the mesh has no boundary part \"hole\"; it has: cylinder, wall, inflow, outflow"),
        ),
        (
            circle.replace("0.2 }", "0.25 }"),
            format!("g.toml: mesh.curves.cylinder: {msh}: the node (1.1414213562373094, 0.3585786437626905) of boundary part \"cylinder\" is 5.000e-2 from the curve; expected the curve through the part's nodes (within 1.035e-4, 1e-3 of the part's shortest edge)"),
        ),
        (
            circle.replace("[1, 0.5]", "[1.1, 0.5]"),
            format!("g.toml: mesh.curves.cylinder: {msh}: the node"),
        ),
        (
            circle.replace("0.2 }", "-0.2 }"),
            format!("g.toml: mesh.curves.cylinder: {msh}: the radius must be a positive finite number, got -0.2"),
        ),
        (
            circle.replace("0.2 }", "nan }"),
            format!("g.toml: mesh.curves.cylinder: {msh}: the radius must be a positive finite number, got NaN"),
        ),
        (
            circle.replace("[1, 0.5]", "[inf, 0.5]"),
            format!("g.toml: mesh.curves.cylinder: {msh}: the centre must be finite, got [inf, 0.5]"),
        ),
        (
            "inflow = { line = { from = [0, 0], to = [0, 0] } }".into(),
            format!("g.toml: mesh.curves.inflow: {msh}: `from` and `to` must be two different points, got [0.0, 0.0] twice"),
        ),
        (
            circle.replace("circle", "ellipse"),
            "g.toml: mesh.curves.cylinder: unknown value \"ellipse\"; expected circle or line".into(),
        ),
        (
            circle.replace("radius", "diameter"),
            "g.toml: mesh.curves.cylinder.circle.diameter: unknown key".into(),
        ),
        (
            circle.replace("radius = 0.2", "radius = \"0.2\""),
            "g.toml: mesh.curves.cylinder.circle.radius: invalid type".into(),
        ),
    ];
    for (entry, expected) in cases {
        let text = HOLED.replace(circle, &entry);
        let e = load(&text).expect_err(&entry);
        assert!(!e.contains('\n'), "not one line: {e}");
        assert!(
            e.starts_with(&expected),
            "{entry}:\n  got      {e}\n  expected {expected}"
        );
    }
    // a built-in geometry carries its curves
    let builtin = HOLED.replace(
        "gmsh = \"holed_rectangle_r0_o2_v4.1_binary.msh\"",
        "geometry = \"unit-square\"",
    );
    let e = load(&builtin).unwrap_err();
    assert!(
        e.starts_with("g.toml: mesh.curves: only for a Gmsh mesh"),
        "{e}"
    );
}

/// The built-in dfg-2d1 scene on another mesh, at `level`.
fn dfg_scene(mesh: &str, level: usize) -> Scene {
    let text = BUILTIN.iter().find(|(n, _)| *n == "dfg-2d1").unwrap().1;
    let text = text.replace("geometry = \"dfg-channel\"", mesh);
    load_str(
        &text,
        "gmsh-dfg",
        "gmsh-dfg.toml",
        Some(&data()),
        &[format!("level={level}")],
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn drag(scene: &Scene) -> f64 {
    let out = std::env::temp_dir().join(format!("eulerfsi-gmsh-dfg-{}", std::process::id()));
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
    s.last.iter().find(|(k, _)| k == "cd").unwrap().1
}

/// DFG 2D-1 on a channel meshed by Gmsh (160 cells like the built-in one, but its own
/// nodes: uniform box sides, Gmsh's transfinite placement) at level 2 (28,704 unknowns):
/// its C_D is the built-in channel's to 1e-4, with the exact circle attached to the
/// "cylinder" group and with the file's second-order nodes alone. Measured: 8.9e-6 and
/// 3.8e-5 (at level 3: 5.5e-7 and 2.9e-5, the latter the quadratic cylinder's own C_D).
/// The first-order file without the circle, a 16-gon, is 1.3e-2 off: what the import gave
/// before curved boundaries were followed.
#[test]
fn a_gmsh_dfg_channel_gives_the_built_in_drag() {
    let level = 2;
    let builtin = eulerfsi_harness::suites::dfg::solve_level(level, &Default::default())
        .unwrap()
        .cd;
    let circle =
        "\n[mesh.curves]\ncylinder = { circle = { centre = [0.2, 0.2], radius = 0.05 } }\n";
    let rel = |cd: f64| ((cd - builtin) / builtin).abs();
    let with_circle = drag(&dfg_scene(
        &format!("gmsh = \"dfg_channel_o1_v4.1_ascii.msh\"{circle}"),
        level,
    ));
    assert!(
        rel(with_circle) < 1e-4,
        "first order + circle: C_D = {with_circle}, built-in {builtin} (relative {:.3e})",
        rel(with_circle)
    );
    let second_order = drag(&dfg_scene(
        "gmsh = \"dfg_channel_o2_v4.1_ascii.msh\"",
        level,
    ));
    assert!(
        rel(second_order) < 1e-4,
        "second order: C_D = {second_order}, built-in {builtin} (relative {:.3e})",
        rel(second_order)
    );
    let polygon = drag(&dfg_scene(
        "gmsh = \"dfg_channel_o1_v4.1_ascii.msh\"",
        level,
    ));
    assert!(
        rel(polygon) > 1e-3,
        "first order without the circle: C_D = {polygon} is the built-in's {builtin}?"
    );
}
