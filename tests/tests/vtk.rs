//! The VTK files eulerfsi writes, read back (`eulerfsi_tests::vtu`; the ASCII file also by
//! vtkio, an independent parser): the points are the Q2 nodes, the cells
//! biquadratic quadrilaterals in VTK's node order, the Q2 fields exact, the P1disc pressure
//! as cell data and nodal averages; ASCII and inline base64 alike; the `.pvd` complete
//! after every step.

use std::path::PathBuf;

use eulerfsi::fem::dofmap::{DofMap, Field, FieldSet};
use eulerfsi::fem::mesh::{signed_area, QuadMesh};
use eulerfsi::io::vtk::{
    write_vtu, write_vtu_with, Encoding, OutputField, PvdWriter, VTK_BIQUADRATIC_QUAD,
};
use eulerfsi_tests::vtu::{read_pvd, read_vtu, read_vtu_ascii, read_vtu_independently, VtuFile};

/// A fresh, empty folder for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("eulerfsi-vtk-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A biquadratic function (in Q2 on straight-sided parallelograms only, so on the distorted
/// mesh it is just interpolated at the nodes) and a linear pressure.
fn f(p: [f64; 2]) -> f64 {
    1.0 + 2.0 * p[0] - 0.7 * p[1] + 3.0 * p[0] * p[1] + p[0] * p[0] * p[1] * p[1]
        - 0.3 * p[1] * p[1]
}
fn g(p: [f64; 2]) -> f64 {
    (3.0 * p[0]).sin() * p[1]
}
const P: [f64; 3] = [0.25, -1.5, 2.0];
fn pressure(p: [f64; 2]) -> f64 {
    P[0] + P[1] * p[0] + P[2] * p[1]
}

fn setup() -> (QuadMesh, DofMap, Vec<f64>) {
    let mesh = QuadMesh::distorted_unit_square(2);
    let dofs = DofMap::new(&mesh, &FieldSet::flow());
    let mut x = vec![0.0; dofs.n_dofs];
    let (u1, u2, p) = (
        dofs.offset(Field::U1),
        dofs.offset(Field::U2),
        dofs.offset(Field::P),
    );
    for (i, &c) in dofs.q2_coords.iter().enumerate() {
        x[u1 + i] = f(c);
        x[u2 + i] = g(c);
    }
    for c in 0..dofs.n_cells {
        let xc = mesh.cell_geometry(c)[8];
        x[p + 3 * c] = pressure(xc);
        x[p + 3 * c + 1] = P[1];
        x[p + 3 * c + 2] = P[2];
    }
    (mesh, dofs, x)
}

fn fields() -> Vec<OutputField> {
    let mut v = vec![
        OutputField::q2("u1"),
        OutputField::q2_vector("velocity", "u1", "u2"),
    ];
    v.extend(OutputField::p1_both("p"));
    v
}

fn check(file: &VtuFile, mesh: &QuadMesh, dofs: &DofMap, x: &[f64]) {
    let (np, nc) = (dofs.n_q2_nodes, mesh.n_cells());
    assert_eq!(file.points.len(), np);
    assert_eq!(file.types, vec![VTK_BIQUADRATIC_QUAD; nc]);
    assert_eq!(file.offsets.len(), nc);
    assert_eq!(file.connectivity.len(), 9 * nc);
    for c in 0..nc {
        let pts: Vec<[f64; 2]> = file
            .cell_points(c)
            .iter()
            .map(|&i| [file.points[i][0], file.points[i][1]])
            .collect();
        // exactly the Q2 geometry nodes of the cell, in order
        assert_eq!(pts, mesh.cell_geometry(c).to_vec());
        // VTK's order, checked on its own terms: corners counter-clockwise, then the
        // midpoints of the edges 0-1, 1-2, 2-3, 3-0 (the distorted mesh has straight edges),
        // then the centre
        let corners = [pts[0], pts[1], pts[2], pts[3]];
        assert!(signed_area(&corners) > 0.0);
        for k in 0..4 {
            let (a, b, m) = (pts[k], pts[(k + 1) % 4], pts[4 + k]);
            for d in 0..2 {
                assert!((m[d] - 0.5 * (a[d] + b[d])).abs() < 1e-15);
            }
        }
    }
    for (i, pt) in file.points.iter().enumerate() {
        assert_eq!(pt[2], 0.0);
        assert_eq!([pt[0], pt[1]], dofs.q2_coords[i]);
    }
    let u1 = file.point_array("u1").unwrap();
    assert_eq!(u1.components, 1);
    assert_eq!(u1.values, x[..np].to_vec(), "Q2 values read back exactly");
    let vel = file.point_array("velocity").unwrap();
    assert_eq!(vel.components, 3);
    for (i, &c) in dofs.q2_coords.iter().enumerate() {
        assert_eq!(vel.values[3 * i], f(c));
        assert_eq!(vel.values[3 * i + 1], g(c));
        assert_eq!(vel.values[3 * i + 2], 0.0);
        // a linear pressure is continuous, so the nodal average reproduces it
        let pn = file.point_array("p").unwrap().values[i];
        assert!((pn - pressure(c)).abs() < 1e-14, "{pn} vs {}", pressure(c));
    }
    let pc = file.cell_array("p_cell_centre").unwrap();
    assert_eq!(pc.components, 1);
    // one name per view: `p` is the point data (nodal average), the cell data has its own
    assert!(file.cell_array("p").is_none() && file.point_array("p_cell_centre").is_none());
    for c in 0..nc {
        assert_eq!(pc.values[c], pressure(mesh.cell_geometry(c)[8]));
    }
}

#[test]
fn q2_fields_round_trip_through_an_ascii_vtu() {
    let (mesh, dofs, x) = setup();
    let dir = scratch("ascii");
    let path = dir.join("flow.vtu");
    write_vtu(&path, &mesh, &dofs, &x, &fields()).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("format=\"ascii\"") && !text.contains("format=\"binary\""));
    check(&read_vtu_ascii(&path).unwrap(), &mesh, &dofs, &x);
    // and the same file by vtkio, an independent parser
    check(&read_vtu_independently(&path).unwrap(), &mesh, &dofs, &x);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn q2_fields_round_trip_through_a_base64_vtu() {
    let (mesh, dofs, x) = setup();
    let dir = scratch("base64");
    let path = dir.join("flow.vtu");
    write_vtu_with(&path, &mesh, &dofs, &x, &fields(), Encoding::Base64).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("header_type=\"UInt64\""));
    assert!(!text.contains("format=\"ascii\""));
    assert!(
        read_vtu_ascii(&path).is_err(),
        "binary refused by the ASCII reader"
    );
    check(&read_vtu(&path).unwrap(), &mesh, &dofs, &x);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn pvd_lists_the_steps_after_each_one() {
    let (mesh, dofs, x) = setup();
    let dir = scratch("pvd");
    let pvd_path = dir.join("run.pvd");
    let mut pvd = PvdWriter::new(&pvd_path).unwrap();
    assert_eq!(read_pvd(&pvd_path).unwrap(), vec![]);
    let times = [0.0, 0.1, 0.2];
    for (k, &t) in times.iter().enumerate() {
        let vtu = pvd
            .write_step(t, &mesh, &dofs, &x, &[OutputField::q2("u1")])
            .unwrap();
        assert_eq!(vtu, dir.join(format!("run_{k:05}.vtu")));
        // the collection on disk is complete after every step
        let listed = read_pvd(&pvd_path).unwrap();
        assert_eq!(listed.len(), k + 1);
        assert_eq!(listed[k], (t, format!("run_{k:05}.vtu")));
        assert_eq!(read_vtu(&vtu).unwrap().points.len(), dofs.n_q2_nodes);
    }
    assert_eq!(pvd.entries().len(), 3);
    // a file written elsewhere is listed by the path given
    pvd.add(0.3, "/elsewhere/x.vtu").unwrap();
    assert_eq!(read_pvd(&pvd_path).unwrap()[3].1, "/elsewhere/x.vtu");
    assert!(!dir.join("run.pvd.tmp").exists());
    std::fs::remove_dir_all(dir).unwrap();
}
