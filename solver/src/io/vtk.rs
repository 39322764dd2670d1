//! VTK output that ParaView opens: XML UnstructuredGrid files (`.vtu`) with the Q2 fields on
//! biquadratic quadrilaterals, and a `.pvd` collection of the time steps.
//!
//! Format references: "VTK File Formats" (VTK User's Guide, the XML section: `VTKFile`,
//! `UnstructuredGrid`, `Piece`, `PointData`/`CellData`, `Points`, `Cells` with the arrays
//! `connectivity`, `offsets`, `types`; `format="ascii"` or `"binary"` = inline base64 with a
//! byte-count header of `header_type`), and the cell-type list there, where
//! `VTK_BIQUADRATIC_QUAD = 28`. Its node order (`vtkBiQuadraticQuad`): "ids 0-3 define the
//! four corner vertices of the quad; ids 4-7 define the midedge nodes (0,1), (1,2), (2,3),
//! (3,0) and 8 defines the face center node", which is exactly the Q2 local order of
//! [`crate::fem::element::Q2_NODES`], so a cell's Q2 nodes are written as they are.
//!
//! Why biquadratic cells: the points are the Q2 nodes (`DofMap::q2_coords`), so every Q2
//! field is written without loss and ParaView interpolates it with the same biquadratic
//! shape functions (raise "Nonlinear Subdivision Level" in ParaView to see the curvature).
//!
//! The P1disc pressure is discontinuous and has no nodal values. It is written as cell data
//! (its value at the cell centre, the first of its three dofs) and, for smooth pictures, as
//! point data: at each Q2 node the average of the P1 polynomials of the cells around it.
//!
//! ASCII (the default) uses the shortest decimal form that reads back to the same `f64`,
//! so files are diffable and lossless. Non-finite values are written as `nan`/`inf`, which
//! VTK's ASCII reader does not accept; use [`Encoding::Base64`] where they must survive.

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use crate::fem::dofmap::{DofMap, FieldKind};
use crate::fem::mesh::QuadMesh;

/// VTK's cell type for the 9-node biquadratic quadrilateral.
pub const VTK_BIQUADRATIC_QUAD: u8 = 28;

/// What to write for one output array.
#[derive(Debug, Clone, PartialEq)]
pub enum FieldSource {
    /// A Q2 field of the dof map, written as scalar point data.
    Q2Scalar(String),
    /// Two Q2 fields as the x and y components of a vector, written as 3-component point
    /// data with z = 0 (ParaView's glyphs and stream tracers want 3 components).
    Q2Vector([String; 2]),
    /// A P1disc field's value at each cell centre (its first dof), as cell data.
    P1DiscCentre(String),
    /// A P1disc field at the Q2 nodes, the average over the adjacent cells of each cell's
    /// linear polynomial evaluated at the node, as point data.
    P1DiscNodal(String),
    /// Precomputed point data (one tuple of `components` values per Q2 node), e.g. a
    /// derived quantity such as the speed.
    Point { components: usize, values: Vec<f64> },
    /// Precomputed cell data (one tuple of `components` values per cell).
    Cell { components: usize, values: Vec<f64> },
}

/// One named array of a `.vtu` file. Build with the constructors; [`OutputField::named`]
/// changes the name shown in ParaView.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputField {
    pub name: String,
    pub source: FieldSource,
}

impl OutputField {
    /// The Q2 field `field` as point data named after it.
    pub fn q2(field: &str) -> Self {
        Self {
            name: field.into(),
            source: FieldSource::Q2Scalar(field.into()),
        }
    }

    /// The vector `(x, y, 0)` of the Q2 fields `x` and `y`, e.g.
    /// `OutputField::q2_vector("velocity", "u1", "u2")`.
    pub fn q2_vector(name: &str, x: &str, y: &str) -> Self {
        Self {
            name: name.into(),
            source: FieldSource::Q2Vector([x.into(), y.into()]),
        }
    }

    /// The P1disc field `field` at the cell centres, as cell data named
    /// `<field>_cell_centre`: one constant per cell, what ParaView draws as flat cells.
    pub fn p1_centre(field: &str) -> Self {
        Self {
            name: format!("{field}_cell_centre"),
            source: FieldSource::P1DiscCentre(field.into()),
        }
    }

    /// The P1disc field `field` averaged at the Q2 nodes (over the cells around each node),
    /// as point data named after the field: the continuous view ParaView interpolates, and
    /// the one a user asking for `p` means. The names of the two views differ, so that
    /// ParaView's colour menu never shows two arrays called `p`.
    pub fn p1_nodal(field: &str) -> Self {
        Self {
            name: field.into(),
            source: FieldSource::P1DiscNodal(field.into()),
        }
    }

    /// Both pressure views: [`Self::p1_centre`] (cell data `p_cell_centre`) and
    /// [`Self::p1_nodal`] (point data `p`).
    pub fn p1_both(field: &str) -> [Self; 2] {
        [Self::p1_centre(field), Self::p1_nodal(field)]
    }

    /// Precomputed point data on the Q2 nodes.
    pub fn point_data(name: &str, components: usize, values: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            source: FieldSource::Point { components, values },
        }
    }

    /// Precomputed cell data.
    pub fn cell_data(name: &str, components: usize, values: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            source: FieldSource::Cell { components, values },
        }
    }

    /// The same array under another name.
    pub fn named(mut self, name: &str) -> Self {
        self.name = name.into();
        self
    }
}

/// How the data arrays are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding {
    /// Text: readable, diffable, lossless (shortest round-trip decimals).
    #[default]
    Ascii,
    /// VTK's inline "binary": little-endian values in base64, each array preceded by its
    /// byte count as a base64-encoded UInt64 (encoded separately, as VTK's own writer does).
    /// About 2.5 times smaller than ASCII for `f64` data.
    Base64,
}

/// Writes the solution `x` (laid out by `dofs`) on `mesh` as an ASCII `.vtu` file.
pub fn write_vtu(
    path: impl AsRef<Path>,
    mesh: &QuadMesh,
    dofs: &DofMap,
    x: &[f64],
    fields: &[OutputField],
) -> io::Result<()> {
    write_vtu_with(path, mesh, dofs, x, fields, Encoding::Ascii)
}

/// [`write_vtu`] with a choice of encoding.
pub fn write_vtu_with(
    path: impl AsRef<Path>,
    mesh: &QuadMesh,
    dofs: &DofMap,
    x: &[f64],
    fields: &[OutputField],
    encoding: Encoding,
) -> io::Result<()> {
    let text = vtu_string(mesh, dofs, x, fields, encoding)?;
    std::fs::write(path, text)
}

/// A caller-supplied array, checked to hold `components` values per entity (`count` of them).
fn precomputed(
    name: &str,
    components: usize,
    values: &[f64],
    count: usize,
    kind: &str,
    entity: &str,
) -> io::Result<Array> {
    if components == 0 || values.len() != components * count {
        return Err(invalid(format!(
            "{kind} data `{name}` has {} values, expected {components} per {entity} ({count} {entity}s)",
            values.len()
        )));
    }
    Ok(Array {
        name: name.to_string(),
        components,
        values: values.to_vec(),
    })
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// An evaluated output array.
struct Array {
    name: String,
    components: usize,
    values: Vec<f64>,
}

/// The `.vtu` document as a string (what [`write_vtu_with`] writes).
pub fn vtu_string(
    mesh: &QuadMesh,
    dofs: &DofMap,
    x: &[f64],
    fields: &[OutputField],
    encoding: Encoding,
) -> io::Result<String> {
    if x.len() != dofs.n_dofs {
        return Err(invalid(format!(
            "solution vector has {} entries, the dof map {}",
            x.len(),
            dofs.n_dofs
        )));
    }
    if mesh.n_cells() != dofs.n_cells {
        return Err(invalid(format!(
            "mesh has {} cells, the dof map {}",
            mesh.n_cells(),
            dofs.n_cells
        )));
    }
    let np = dofs.n_q2_nodes;
    let nc = dofs.n_cells;
    let field_of = |name: &str, kind: FieldKind| {
        let f = dofs.field(name).ok_or_else(|| {
            let known: Vec<&str> = dofs.fields.iter().map(|f| f.name).collect();
            invalid(format!(
                "no field `{name}` in the dof map (fields: {})",
                known.join(", ")
            ))
        })?;
        if f.kind != kind {
            return Err(invalid(format!(
                "field `{name}` is {:?}, expected {kind:?} for this output",
                f.kind
            )));
        }
        Ok(&x[f.offset..f.offset + f.len])
    };
    let mut point_arrays = Vec::new();
    let mut cell_arrays = Vec::new();
    for out in fields {
        let (target, array) = match &out.source {
            FieldSource::Q2Scalar(f) => (
                &mut point_arrays,
                Array {
                    name: out.name.clone(),
                    components: 1,
                    values: field_of(f, FieldKind::Q2)?.to_vec(),
                },
            ),
            FieldSource::Q2Vector([a, b]) => {
                let (a, b) = (field_of(a, FieldKind::Q2)?, field_of(b, FieldKind::Q2)?);
                let mut values = Vec::with_capacity(3 * np);
                for i in 0..np {
                    values.extend_from_slice(&[a[i], b[i], 0.0]);
                }
                let array = Array {
                    name: out.name.clone(),
                    components: 3,
                    values,
                };
                (&mut point_arrays, array)
            }
            FieldSource::P1DiscCentre(f) => {
                let p = field_of(f, FieldKind::P1Disc)?;
                let array = Array {
                    name: out.name.clone(),
                    components: 1,
                    values: (0..nc).map(|c| p[3 * c]).collect(),
                };
                (&mut cell_arrays, array)
            }
            FieldSource::P1DiscNodal(f) => {
                let p = field_of(f, FieldKind::P1Disc)?;
                let array = Array {
                    name: out.name.clone(),
                    components: 1,
                    values: crate::fem::probe::p1disc_at_nodes(mesh, dofs, p),
                };
                (&mut point_arrays, array)
            }
            FieldSource::Point { components, values } => (
                &mut point_arrays,
                precomputed(&out.name, *components, values, np, "point", "Q2 node")?,
            ),
            FieldSource::Cell { components, values } => (
                &mut cell_arrays,
                precomputed(&out.name, *components, values, nc, "cell", "cell")?,
            ),
        };
        target.push(array);
    }

    // A periodic mesh is written with the nodes of both sides of a pair, each at its own
    // position (every cell drawn where it is), the identified ones carrying the same values.
    let (np, point_coords, cell_nodes) = match &dofs.periodic {
        None => (np, &dofs.q2_coords, &dofs.cell_q2_nodes),
        Some(natural) => {
            for a in &mut point_arrays {
                let n = a.components;
                a.values = natural
                    .node_of
                    .iter()
                    .flat_map(|&node| a.values[n * node..n * (node + 1)].to_vec())
                    .collect();
            }
            (natural.coords.len(), &natural.coords, &natural.cell_nodes)
        }
    };
    let mut s = String::with_capacity(64 * np + 256);
    let header_type = match encoding {
        Encoding::Ascii => "",
        Encoding::Base64 => " header_type=\"UInt64\"",
    };
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\"{header_type}>"
    );
    let _ = writeln!(s, "  <UnstructuredGrid>");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\">"
    );
    for (tag, arrays) in [("PointData", &point_arrays), ("CellData", &cell_arrays)] {
        let _ = writeln!(s, "      <{tag}>");
        for a in arrays.iter() {
            write_f64_array(&mut s, Some(&a.name), a.components, &a.values, encoding);
        }
        let _ = writeln!(s, "      </{tag}>");
    }
    let _ = writeln!(s, "      <Points>");
    let points: Vec<f64> = point_coords
        .iter()
        .flat_map(|p| [p[0], p[1], 0.0])
        .collect();
    write_f64_array(&mut s, None, 3, &points, encoding);
    let _ = writeln!(s, "      </Points>");
    let _ = writeln!(s, "      <Cells>");
    let connectivity: Vec<i64> = cell_nodes
        .iter()
        .flat_map(|c| c.iter().map(|&n| n as i64))
        .collect();
    let offsets: Vec<i64> = (1..=nc).map(|c| 9 * c as i64).collect();
    write_int_array(&mut s, "connectivity", &connectivity, 9, encoding);
    write_int_array(&mut s, "offsets", &offsets, 12, encoding);
    write_types_array(&mut s, nc, encoding);
    let _ = writeln!(s, "      </Cells>");
    let _ = writeln!(s, "    </Piece>");
    let _ = writeln!(s, "  </UnstructuredGrid>");
    let _ = writeln!(s, "</VTKFile>");
    Ok(s)
}

/// Shortest decimal that parses back to the same `f64`, in plain notation where that is
/// short and in exponent notation otherwise.
fn fmt_f64(out: &mut String, v: f64) {
    let a = v.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) || !v.is_finite() {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

fn data_array_open(
    s: &mut String,
    ty: &str,
    name: Option<&str>,
    components: usize,
    encoding: Encoding,
) {
    let _ = write!(s, "        <DataArray type=\"{ty}\"");
    if let Some(name) = name {
        let _ = write!(s, " Name=\"{}\"", xml_escape(name));
    }
    if components != 1 {
        let _ = write!(s, " NumberOfComponents=\"{components}\"");
    }
    let format = match encoding {
        Encoding::Ascii => "ascii",
        Encoding::Base64 => "binary",
    };
    let _ = writeln!(s, " format=\"{format}\">");
}

fn write_f64_array(
    s: &mut String,
    name: Option<&str>,
    components: usize,
    values: &[f64],
    encoding: Encoding,
) {
    data_array_open(s, "Float64", name, components, encoding);
    match encoding {
        Encoding::Ascii => {
            let per_line = if components == 1 { 6 } else { components };
            for chunk in values.chunks(per_line) {
                s.push_str("         ");
                for v in chunk {
                    s.push(' ');
                    fmt_f64(s, *v);
                }
                s.push('\n');
            }
        }
        Encoding::Base64 => {
            let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            push_base64_block(s, &bytes);
        }
    }
    let _ = writeln!(s, "        </DataArray>");
}

fn write_int_array(s: &mut String, name: &str, values: &[i64], per_line: usize, enc: Encoding) {
    data_array_open(s, "Int64", Some(name), 1, enc);
    match enc {
        Encoding::Ascii => {
            for chunk in values.chunks(per_line) {
                s.push_str("         ");
                for v in chunk {
                    let _ = write!(s, " {v}");
                }
                s.push('\n');
            }
        }
        Encoding::Base64 => {
            let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            push_base64_block(s, &bytes);
        }
    }
    let _ = writeln!(s, "        </DataArray>");
}

fn write_types_array(s: &mut String, n_cells: usize, enc: Encoding) {
    data_array_open(s, "UInt8", Some("types"), 1, enc);
    match enc {
        Encoding::Ascii => {
            for chunk in (0..n_cells).collect::<Vec<_>>().chunks(20) {
                s.push_str("         ");
                for _ in chunk {
                    let _ = write!(s, " {VTK_BIQUADRATIC_QUAD}");
                }
                s.push('\n');
            }
        }
        Encoding::Base64 => push_base64_block(s, &vec![VTK_BIQUADRATIC_QUAD; n_cells]),
    }
    let _ = writeln!(s, "        </DataArray>");
}

/// One inline binary block: base64(UInt64 byte count) followed by base64(bytes).
fn push_base64_block(s: &mut String, bytes: &[u8]) {
    s.push_str("          ");
    base64_encode(&(bytes.len() as u64).to_le_bytes(), s);
    base64_encode(bytes, s);
    s.push('\n');
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 (RFC 4648, with padding), appended to `out`.
fn base64_encode(bytes: &[u8], out: &mut String) {
    out.reserve(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(B64[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(ch),
        }
    }
    out
}

// ---------------------------------------------------------------------------------------
// .pvd collections

/// A ParaView `.pvd` collection (time → `.vtu` file), rewritten after every added step so
/// that a run stopped early still leaves a valid collection of what it wrote. The file is
/// replaced atomically (written beside it, then renamed), so even a kill during the write
/// leaves the previous version.
#[derive(Debug, Clone)]
pub struct PvdWriter {
    path: PathBuf,
    entries: Vec<(f64, String)>,
    encoding: Encoding,
}

impl PvdWriter {
    /// Starts the collection at `path` (its folder must exist) and writes it, empty.
    pub fn new(path: impl AsRef<Path>) -> io::Result<Self> {
        let w = Self {
            path: path.as_ref().to_path_buf(),
            entries: Vec::new(),
            encoding: Encoding::Ascii,
        };
        w.write()?;
        Ok(w)
    }

    /// The encoding [`Self::write_step`] uses for its `.vtu` files.
    pub fn with_encoding(mut self, encoding: Encoding) -> Self {
        self.encoding = encoding;
        self
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The steps so far: time and the file name as stored in the collection.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Adds the already written file `vtu` at `time` and rewrites the collection. A file
    /// inside the collection's folder is stored relative to it (so the folder can be moved),
    /// any other path as given.
    pub fn add(&mut self, time: f64, vtu: impl AsRef<Path>) -> io::Result<()> {
        let vtu = vtu.as_ref();
        let dir = self.dir();
        let rel = match vtu.strip_prefix(&dir) {
            Ok(r) if !dir.as_os_str().is_empty() => r,
            _ => vtu,
        };
        self.entries
            .push((time, rel.to_string_lossy().replace('\\', "/")));
        self.write()
    }

    /// Writes the solution at `time` as `<stem>_<step:05>.vtu` beside the collection and adds
    /// it; returns the path of the new file.
    pub fn write_step(
        &mut self,
        time: f64,
        mesh: &QuadMesh,
        dofs: &DofMap,
        x: &[f64],
        fields: &[OutputField],
    ) -> io::Result<PathBuf> {
        let stem = self
            .path
            .file_stem()
            .map_or_else(|| "step".into(), |s| s.to_string_lossy().into_owned());
        let vtu = self
            .dir()
            .join(format!("{stem}_{:05}.vtu", self.entries.len()));
        write_vtu_with(&vtu, mesh, dofs, x, fields, self.encoding)?;
        self.add(time, &vtu)?;
        Ok(vtu)
    }

    fn dir(&self) -> PathBuf {
        self.path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }

    fn write(&self) -> io::Result<()> {
        let mut s = String::new();
        let _ = writeln!(s, "<?xml version=\"1.0\"?>");
        let _ = writeln!(
            s,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        );
        let _ = writeln!(s, "  <Collection>");
        for (t, file) in &self.entries {
            let mut ts = String::new();
            fmt_f64(&mut ts, *t);
            let _ = writeln!(
                s,
                "    <DataSet timestep=\"{ts}\" group=\"\" part=\"0\" file=\"{}\"/>",
                xml_escape(file)
            );
        }
        let _ = writeln!(s, "  </Collection>");
        let _ = writeln!(s, "</VTKFile>");
        let mut tmp = self.path.clone().into_os_string();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        std::fs::write(&tmp, s)?;
        std::fs::rename(&tmp, &self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A biquadratic function (in Q2 on straight-sided parallelograms only, so on the
    /// distorted mesh it is just interpolated at the nodes) and a linear pressure.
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
        let dofs = DofMap::new(&mesh, &crate::fem::dofmap::FieldSet::flow());
        let mut x = vec![0.0; dofs.n_dofs];
        let (u1, u2, p) = (&dofs.fields[0], &dofs.fields[1], &dofs.fields[2]);
        for (i, &c) in dofs.q2_coords.iter().enumerate() {
            x[u1.offset + i] = f(c);
            x[u2.offset + i] = g(c);
        }
        for c in 0..dofs.n_cells {
            let xc = mesh.cell_geometry(c)[8];
            x[p.offset + 3 * c] = pressure(xc);
            x[p.offset + 3 * c + 1] = P[1];
            x[p.offset + 3 * c + 2] = P[2];
        }
        (mesh, dofs, x)
    }

    #[test]
    fn base64_matches_the_rfc_4648_examples() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            let mut s = String::new();
            base64_encode(plain.as_bytes(), &mut s);
            assert_eq!(s, coded);
        }
    }

    #[test]
    fn bad_output_requests_are_errors() {
        let (mesh, dofs, x) = setup();
        let text = |f: &[OutputField]| vtu_string(&mesh, &dofs, &x, f, Encoding::Ascii);
        let e = text(&[OutputField::q2("phi")]).unwrap_err();
        assert!(e.to_string().contains("no field `phi`"), "{e}");
        let e = text(&[OutputField::q2("p")]).unwrap_err();
        assert!(e.to_string().contains("expected Q2"), "{e}");
        let e = text(&[OutputField::p1_centre("u1")]).unwrap_err();
        assert!(e.to_string().contains("expected P1Disc"), "{e}");
        let e = text(&[OutputField::cell_data("id", 1, vec![0.0; 3])]).unwrap_err();
        assert!(e.to_string().contains("per cell"), "{e}");
        let e = vtu_string(&mesh, &dofs, &x[1..], &[], Encoding::Ascii).unwrap_err();
        assert!(e.to_string().contains("solution vector"), "{e}");
        // Precomputed arrays of the right size are fine.
        let id: Vec<f64> = (0..mesh.n_cells()).map(|c| c as f64).collect();
        let s = text(&[OutputField::cell_data("cell id", 1, id).named("cell <id>")]).unwrap();
        assert!(s.contains("Name=\"cell &lt;id&gt;\""));
    }

    #[test]
    fn ascii_numbers_are_shortest_round_trip() {
        for v in [0.0, 0.1, -2.5e-9, 1e300, 123456.789, 1.0 / 3.0, -0.0] {
            let mut s = String::new();
            fmt_f64(&mut s, v);
            assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
        }
    }
}
