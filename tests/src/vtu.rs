//! Reading back the VTK files eulerfsi writes, for the tests (it is not shipped in the
//! library): `.vtu` (VTK XML UnstructuredGrid as the writer produces it, ASCII or inline
//! base64 with the header encoded separately, as VTK's own writer does) and `.pvd`
//! collections. [`read_vtu_independently`] reads an ASCII `.vtu` with vtkio instead, so
//! that the files are also checked against someone else's parser (vtkio decodes inline
//! base64 as one stream and cannot read VTK's separately encoded header).

use std::io;
use std::path::Path;

/// A named data array read back from a `.vtu` file.
#[derive(Debug, Clone, PartialEq)]
pub struct VtuArray {
    pub name: String,
    pub components: usize,
    pub values: Vec<f64>,
}

/// The content of a `.vtu` file as this module writes it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VtuFile {
    pub points: Vec<[f64; 3]>,
    pub connectivity: Vec<usize>,
    pub offsets: Vec<usize>,
    pub types: Vec<u8>,
    pub point_data: Vec<VtuArray>,
    pub cell_data: Vec<VtuArray>,
}

impl VtuFile {
    pub fn point_array(&self, name: &str) -> Option<&VtuArray> {
        self.point_data.iter().find(|a| a.name == name)
    }

    pub fn cell_array(&self, name: &str) -> Option<&VtuArray> {
        self.cell_data.iter().find(|a| a.name == name)
    }

    /// The point indices of cell `c`.
    pub fn cell_points(&self, c: usize) -> &[usize] {
        let start = if c == 0 { 0 } else { self.offsets[c - 1] };
        &self.connectivity[start..self.offsets[c]]
    }
}

/// Reads a `.vtu` written in ASCII (the default of [`write_vtu`]); refuses binary arrays.
pub fn read_vtu_ascii(path: impl AsRef<Path>) -> io::Result<VtuFile> {
    read_vtu_impl(path.as_ref(), false)
}

/// Reads a `.vtu` with inline arrays, ASCII or base64 binary (uncompressed, as written by
/// [`write_vtu_with`]). Not a general VTK reader: no appended data, no compression.
pub fn read_vtu(path: impl AsRef<Path>) -> io::Result<VtuFile> {
    read_vtu_impl(path.as_ref(), true)
}

fn bad_data(path: &Path, msg: impl std::fmt::Display) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!("{}: {msg}", path.display()),
    )
}

/// Attributes of a start tag's text (`name="value" …`).
fn attributes(tag: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = tag;
    while let Some(eq) = rest.find('=') {
        let name = rest[..eq]
            .split_whitespace()
            .last()
            .unwrap_or("")
            .to_string();
        let after = rest[eq + 1..].trim_start();
        let Some(q) = after.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            break;
        };
        let body = &after[1..];
        let Some(end) = body.find(q) else { break };
        out.push((name, xml_unescape(&body[..end])));
        rest = &body[end + 1..];
    }
    out
}

fn attr<'a>(attrs: &'a [(String, String)], name: &str) -> Option<&'a str> {
    attrs
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_str())
}

fn read_vtu_impl(path: &Path, allow_binary: bool) -> io::Result<VtuFile> {
    let text = std::fs::read_to_string(path)?;
    let header_u64 = match text.find("<VTKFile") {
        Some(i) => {
            let end = text[i..].find('>').map_or(text.len(), |e| i + e);
            let attrs = attributes(&text[i + 8..end]);
            if attr(&attrs, "type") != Some("UnstructuredGrid") {
                return Err(bad_data(path, "not a VTK UnstructuredGrid file"));
            }
            if attr(&attrs, "compressor").is_some() {
                return Err(bad_data(path, "compressed data is not supported"));
            }
            attr(&attrs, "header_type") == Some("UInt64")
        }
        None => return Err(bad_data(path, "no <VTKFile> element")),
    };
    let mut file = VtuFile::default();
    let mut section = "";
    let mut pos = 0;
    while let Some(open) = text[pos..].find('<') {
        let start = pos + open + 1;
        let end = start
            + text[start..]
                .find('>')
                .ok_or_else(|| bad_data(path, "unterminated tag"))?;
        let tag = &text[start..end];
        pos = end + 1;
        let name = tag.split_whitespace().next().unwrap_or("");
        match name {
            "PointData" | "CellData" | "Points" | "Cells" | "FieldData" => section = name,
            "/PointData" | "/CellData" | "/Points" | "/Cells" | "/FieldData" => section = "",
            "DataArray" => {
                let attrs = attributes(&tag["DataArray".len()..]);
                let (content, after) = if tag.ends_with('/') {
                    ("", pos)
                } else {
                    let close = text[pos..]
                        .find("</DataArray>")
                        .ok_or_else(|| bad_data(path, "<DataArray> without </DataArray>"))?;
                    (&text[pos..pos + close], pos + close + "</DataArray>".len())
                };
                pos = after;
                let ty = attr(&attrs, "type").unwrap_or("Float64");
                let values = match attr(&attrs, "format").unwrap_or("ascii") {
                    "ascii" => content
                        .split_whitespace()
                        .map(|t| t.parse::<f64>())
                        .collect::<Result<Vec<_>, _>>()
                        .map_err(|e| bad_data(path, format!("bad number in ASCII data: {e}")))?,
                    "binary" if allow_binary => {
                        decode_binary(content, ty, header_u64).map_err(|e| bad_data(path, e))?
                    }
                    "binary" => return Err(bad_data(path, "binary array in a file read as ASCII")),
                    f => return Err(bad_data(path, format!("unsupported array format `{f}`"))),
                };
                let components: usize = attr(&attrs, "NumberOfComponents")
                    .unwrap_or("1")
                    .parse()
                    .map_err(|_| bad_data(path, "bad NumberOfComponents"))?;
                let array_name = attr(&attrs, "Name").unwrap_or("").to_string();
                let to_usize = |v: &[f64]| v.iter().map(|&x| x as usize).collect::<Vec<_>>();
                match (section, array_name.as_str()) {
                    ("Points", _) => {
                        if components != 3 || values.len() % 3 != 0 {
                            return Err(bad_data(path, "points need 3 components"));
                        }
                        file.points = values.chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
                    }
                    ("Cells", "connectivity") => file.connectivity = to_usize(&values),
                    ("Cells", "offsets") => file.offsets = to_usize(&values),
                    ("Cells", "types") => file.types = values.iter().map(|&v| v as u8).collect(),
                    ("PointData", _) | ("CellData", _) => {
                        let array = VtuArray {
                            name: array_name,
                            components,
                            values,
                        };
                        if section == "PointData" {
                            file.point_data.push(array);
                        } else {
                            file.cell_data.push(array);
                        }
                    }
                    _ => {}
                }
            }
            _ => {}
        }
    }
    Ok(file)
}

fn decode_binary(content: &str, ty: &str, header_u64: bool) -> Result<Vec<f64>, String> {
    let bytes = content.trim().as_bytes();
    let header_len: usize = if header_u64 { 8 } else { 4 };
    let header_chars = header_len.div_ceil(3) * 4;
    if bytes.len() < header_chars {
        return Err("binary array shorter than its header".into());
    }
    let (header, _) = base64_decode(&bytes[..header_chars])?;
    let n_bytes = if header_u64 {
        u64::from_le_bytes(header[..8].try_into().expect("8 bytes")) as usize
    } else {
        u32::from_le_bytes(header[..4].try_into().expect("4 bytes")) as usize
    };
    let (data, _) = base64_decode(&bytes[header_chars..])?;
    if data.len() != n_bytes {
        return Err(format!(
            "binary array holds {} bytes, its header says {n_bytes}",
            data.len()
        ));
    }
    macro_rules! conv {
        ($t:ty) => {{
            let chunks = data.chunks_exact(std::mem::size_of::<$t>());
            if !chunks.remainder().is_empty() {
                return Err(format!(
                    "{} bytes is not a whole number of {ty}",
                    data.len()
                ));
            }
            chunks
                .map(|c| <$t>::from_le_bytes(c.try_into().expect("chunk size")) as f64)
                .collect()
        }};
    }
    Ok(match ty {
        "Float64" => conv!(f64),
        "Float32" => conv!(f32),
        "Int64" => conv!(i64),
        "UInt64" => conv!(u64),
        "Int32" => conv!(i32),
        "UInt32" => conv!(u32),
        "Int16" => conv!(i16),
        "UInt16" => conv!(u16),
        "Int8" => conv!(i8),
        "UInt8" => conv!(u8),
        _ => return Err(format!("unsupported data type `{ty}`")),
    })
}

/// Reads the steps of a `.pvd` collection: `(timestep, file)` in file order.
pub fn read_pvd(path: impl AsRef<Path>) -> io::Result<Vec<(f64, String)>> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path)?;
    let mut out = Vec::new();
    let mut rest = text.as_str();
    while let Some(i) = rest.find("<DataSet") {
        let after = &rest[i + "<DataSet".len()..];
        let end = after
            .find('>')
            .ok_or_else(|| bad_data(path, "unterminated <DataSet>"))?;
        let attrs = attributes(&after[..end]);
        let t = attr(&attrs, "timestep")
            .unwrap_or("0")
            .parse::<f64>()
            .map_err(|_| bad_data(path, "bad timestep"))?;
        let f = attr(&attrs, "file").ok_or_else(|| bad_data(path, "<DataSet> without file"))?;
        out.push((t, f.to_string()));
        rest = &after[end..];
    }
    Ok(out)
}

/// Decodes standard base64, ignoring whitespace; stops at the first padding of a group and
/// returns the bytes and the number of input characters consumed (whole groups of 4).
fn base64_decode(text: &[u8]) -> Result<(Vec<u8>, usize), String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let mut group = [0u8; 4];
    let mut filled = 0;
    for (i, &ch) in text.iter().enumerate() {
        if ch.is_ascii_whitespace() {
            continue;
        }
        group[filled] = ch;
        filled += 1;
        if filled == 4 {
            filled = 0;
            let mut n = 0u32;
            let mut pad = 0;
            for &g in &group {
                let v = match g {
                    b'A'..=b'Z' => g - b'A',
                    b'a'..=b'z' => g - b'a' + 26,
                    b'0'..=b'9' => g - b'0' + 52,
                    b'+' => 62,
                    b'/' => 63,
                    b'=' => {
                        pad += 1;
                        0
                    }
                    _ => return Err(format!("invalid base64 character `{}`", g as char)),
                };
                n = (n << 6) | u32::from(v);
            }
            let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
            out.extend_from_slice(&bytes[..3 - pad.min(2)]);
            if pad > 0 {
                return Ok((out, i + 1));
            }
        }
    }
    if filled != 0 {
        return Err("base64 data length is not a multiple of 4".into());
    }
    Ok((out, text.len()))
}

fn xml_unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// An ASCII `.vtu` read by vtkio (an independent parser): points, cells and data arrays.
pub fn read_vtu_independently(path: impl AsRef<Path>) -> io::Result<VtuFile> {
    use vtkio::model::{Attribute, DataSet, Piece, VertexNumbers};
    let path = path.as_ref();
    let bad = |what: String| bad_data(path, what);
    let vtk = vtkio::Vtk::import(path).map_err(|e| bad(format!("{e:?}")))?;
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        return Err(bad("not an UnstructuredGrid".into()));
    };
    let Ok([Piece::Inline(piece)]) = <[Piece<_>; 1]>::try_from(pieces) else {
        return Err(bad("not one inline piece".into()));
    };
    let arrays = |attributes: Vec<Attribute>| -> io::Result<Vec<VtuArray>> {
        attributes
            .into_iter()
            .map(|a| match a {
                Attribute::DataArray(d) => Ok(VtuArray {
                    name: d.name,
                    components: d.elem.num_comp() as usize,
                    values: d
                        .data
                        .cast_into::<f64>()
                        .ok_or_else(|| bad("a data array that is not numbers".into()))?,
                }),
                Attribute::Field { name, .. } => Err(bad(format!("unexpected field {name}"))),
            })
            .collect()
    };
    let coords = piece
        .points
        .cast_into::<f64>()
        .ok_or_else(|| bad("points are not numbers".into()))?;
    let VertexNumbers::XML {
        connectivity,
        offsets,
    } = piece.cells.cell_verts
    else {
        return Err(bad("legacy cell numbering".into()));
    };
    Ok(VtuFile {
        points: coords.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
        connectivity: connectivity.into_iter().map(|v| v as usize).collect(),
        offsets: offsets.into_iter().map(|v| v as usize).collect(),
        types: piece.cells.types.iter().map(|t| *t as u8).collect(),
        point_data: arrays(piece.data.point)?,
        cell_data: arrays(piece.data.cell)?,
    })
}
