//! Reading and writing clouds: PLY (ASCII and binary little-endian) and
//! XYZ text (`x y z` or `x y z nx ny nz` per line).
//!
//! PLY vertices need `x`, `y` and `z`; `nx ny nz` and `red green blue`
//! are read when all three are there. Elements after the vertices (faces
//! of a mesh) are ignored; elements before them are skipped when their
//! size is fixed. Counts are checked against [`MAX_POINTS`] and memory
//! grows with the data actually read, never with a count a header claims.

use crate::cloud::{MAX_POINTS, PointCloud};
use crate::error::{Error, Result};
use phalanx_math::na::{Point3, Vector3};
use std::io::{BufRead, Write};
use std::path::Path;

/// How [`PointCloud::write_ply`] encodes the vertices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyEncoding {
    /// Text, one vertex per line.
    Ascii,
    /// Little-endian binary, `double` coordinates and normals.
    BinaryLittleEndian,
}

/// Longest header or text line read, bytes.
const MAX_LINE: usize = 1 << 16;
/// Most header lines read.
const MAX_HEADER_LINES: usize = 10_000;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    fn read(self, b: &[u8]) -> f64 {
        let a = |n: usize| -> [u8; 8] {
            let mut out = [0u8; 8];
            out[..n].copy_from_slice(&b[..n]);
            out
        };
        match self {
            Self::I8 => f64::from(b[0] as i8),
            Self::U8 => f64::from(b[0]),
            Self::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Self::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Self::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Self::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Self::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Self::F64 => f64::from_le_bytes(a(8)),
        }
    }
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    /// `None` for a list property (variable size).
    properties: Vec<(String, Option<Scalar>)>,
}

#[derive(Debug)]
struct Header {
    binary: bool,
    elements: Vec<Element>,
    lines: usize,
}

fn parse_error(line: usize, message: impl Into<String>) -> Error {
    Error::Parse {
        format: "PLY",
        line,
        message: message.into(),
    }
}

/// One line, at most [`MAX_LINE`] bytes, without its end; `None` at the end.
fn read_line(r: &mut impl BufRead, format: &'static str, line: usize) -> Result<Option<String>> {
    let mut buf = Vec::new();
    let n = std::io::Read::take(&mut *r, MAX_LINE as u64 + 1).read_until(b'\n', &mut buf)?;
    if n == 0 {
        return Ok(None);
    }
    if buf.len() > MAX_LINE {
        return Err(Error::Parse {
            format,
            line,
            message: format!("line longer than {MAX_LINE} bytes"),
        });
    }
    while matches!(buf.last(), Some(b'\n' | b'\r')) {
        buf.pop();
    }
    String::from_utf8(buf).map(Some).map_err(|_| Error::Parse {
        format,
        line,
        message: "not UTF-8 text".into(),
    })
}

fn read_header(r: &mut impl BufRead) -> Result<Header> {
    let mut line = 0;
    let mut next = |r: &mut dyn BufRead| -> Result<String> {
        line += 1;
        if line > MAX_HEADER_LINES {
            return Err(parse_error(line, "header has no end_header"));
        }
        let mut r = r;
        read_line(&mut r, "PLY", line)?
            .ok_or_else(|| parse_error(line, "the file ends inside the header"))
    };
    if next(r)?.trim() != "ply" {
        return Err(parse_error(1, "not a PLY file (no `ply` magic)"));
    }
    let mut binary = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let text = next(r)?;
        let words: Vec<&str> = text.split_whitespace().collect();
        let at = elements.len() + 2;
        match words.as_slice() {
            ["end_header"] => break,
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["format", "ascii", _] => binary = Some(false),
            ["format", "binary_little_endian", _] => binary = Some(true),
            ["format", other, _] => {
                return Err(parse_error(
                    at,
                    format!("format {other} is not supported (ascii or binary_little_endian)"),
                ));
            }
            ["element", name, count] => {
                let count: usize = count
                    .parse()
                    .map_err(|_| parse_error(at, format!("element count {count:?}")))?;
                // Every element is read or skipped one by one: bound them all.
                if count > MAX_POINTS {
                    return Err(Error::TooLarge {
                        what: "PLY element",
                        requested: count as u128,
                        cap: MAX_POINTS,
                    });
                }
                elements.push(Element {
                    name: (*name).to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            ["property", "list", _, _, name] => elements
                .last_mut()
                .ok_or_else(|| parse_error(at, "property before any element"))?
                .properties
                .push(((*name).to_string(), None)),
            ["property", ty, name] => {
                let scalar = Scalar::parse(ty)
                    .ok_or_else(|| parse_error(at, format!("property type {ty:?}")))?;
                elements
                    .last_mut()
                    .ok_or_else(|| parse_error(at, "property before any element"))?
                    .properties
                    .push(((*name).to_string(), Some(scalar)));
            }
            _ => return Err(parse_error(at, format!("unknown header line {text:?}"))),
        }
    }
    Ok(Header {
        binary: binary.ok_or_else(|| parse_error(2, "no format line"))?,
        elements,
        lines: line,
    })
}

/// Where the fields of a vertex sit.
struct Layout {
    xyz: [usize; 3],
    normal: Option<[usize; 3]>,
    color: Option<[usize; 3]>,
    /// Byte offset and type of each property (binary).
    fields: Vec<(usize, Scalar)>,
    stride: usize,
}

fn layout(vertex: &Element, line: usize) -> Result<Layout> {
    let index = |name: &str| vertex.properties.iter().position(|p| p.0 == name);
    let three = |names: [&str; 3]| -> Option<[usize; 3]> {
        Some([index(names[0])?, index(names[1])?, index(names[2])?])
    };
    let xyz =
        three(["x", "y", "z"]).ok_or_else(|| parse_error(line, "vertices need x, y and z"))?;
    let mut fields = Vec::with_capacity(vertex.properties.len());
    let mut offset = 0;
    for (name, scalar) in &vertex.properties {
        let scalar = scalar
            .ok_or_else(|| parse_error(line, format!("list property {name:?} on vertices")))?;
        fields.push((offset, scalar));
        offset += scalar.size();
    }
    Ok(Layout {
        xyz,
        normal: three(["nx", "ny", "nz"]),
        color: three(["red", "green", "blue"]),
        fields,
        stride: offset,
    })
}

/// Accumulates vertices, dropping non-finite ones.
#[derive(Default)]
struct Sink {
    points: Vec<Point3<f64>>,
    normals: Vec<Vector3<f64>>,
    colors: Vec<[u8; 3]>,
    dropped: usize,
}

impl Sink {
    fn push(&mut self, values: &[f64], l: &Layout) {
        let get = |k: [usize; 3]| [values[k[0]], values[k[1]], values[k[2]]];
        let p = get(l.xyz);
        let n = l.normal.map(get);
        let finite = p.iter().chain(n.iter().flatten()).all(|v| v.is_finite());
        if !finite {
            self.dropped += 1;
            return;
        }
        self.points.push(Point3::from(p));
        if let Some(n) = n {
            let v = Vector3::from(n);
            let len = v.norm();
            // A zero normal (unset) becomes +z; one too long to measure is
            // scaled down first. Unit normals are kept bit for bit.
            self.normals.push(if !len.is_finite() {
                (v / v.amax()).normalize()
            } else if len > 1e-12 {
                v
            } else {
                Vector3::z()
            });
        }
        if let Some(c) = l.color.map(get) {
            self.colors
                .push(c.map(|v| v.clamp(0.0, 255.0).round() as u8));
        }
    }

    fn finish(self, l: &Layout) -> Result<(PointCloud, usize)> {
        let (mut cloud, _) = PointCloud::from_points(self.points);
        if l.normal.is_some() {
            cloud = cloud.with_normals(self.normals)?;
        }
        if l.color.is_some() {
            cloud = cloud.with_colors(self.colors)?;
        }
        Ok((cloud, self.dropped))
    }
}

impl PointCloud {
    /// Reads a PLY cloud; returns it and the number of vertices dropped
    /// for a non-finite coordinate or normal.
    ///
    /// ```
    /// use phalanx_perception::{PlyEncoding, PointCloud};
    /// let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 1\nnan 0 1\n";
    /// let (cloud, dropped) = PointCloud::read_ply(text.as_bytes())?;
    /// assert_eq!((cloud.len(), dropped), (1, 1));
    /// # Ok::<(), phalanx_perception::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::Parse`] naming the line for a malformed file, a
    /// big-endian one, or vertices without x, y, z; [`Error::TooLarge`]
    /// for more than [`MAX_POINTS`] vertices; [`Error::Io`] when reading
    /// fails.
    pub fn read_ply(mut r: impl BufRead) -> Result<(Self, usize)> {
        let header = read_header(&mut r)?;
        let Some(v) = header.elements.iter().position(|e| e.name == "vertex") else {
            return Err(parse_error(header.lines, "no vertex element"));
        };
        let vertex = &header.elements[v];
        let l = layout(vertex, header.lines)?;
        let mut sink = Sink::default();
        let mut values = vec![0.0; l.fields.len()];
        if header.binary {
            // Skip fixed-size elements before the vertices.
            for e in &header.elements[..v] {
                let mut size = 0usize;
                for (name, s) in &e.properties {
                    size += s
                        .ok_or_else(|| {
                            parse_error(
                                header.lines,
                                format!("list property {name:?} before the vertices"),
                            )
                        })?
                        .size();
                }
                let skip = (size as u128) * (e.count as u128);
                let copied = std::io::copy(
                    &mut std::io::Read::take(&mut r, u64::try_from(skip).unwrap_or(u64::MAX)),
                    &mut std::io::sink(),
                )?;
                if u128::from(copied) < skip {
                    return Err(parse_error(
                        0,
                        format!("the data ends inside element {:?}", e.name),
                    ));
                }
            }
            let mut record = vec![0u8; l.stride];
            for k in 0..vertex.count {
                r.read_exact(&mut record).map_err(|_| {
                    parse_error(
                        0,
                        format!("the data ends at vertex {k} of {}", vertex.count),
                    )
                })?;
                for (value, &(offset, s)) in values.iter_mut().zip(&l.fields) {
                    *value = s.read(&record[offset..]);
                }
                sink.push(&values, &l);
            }
        } else {
            let mut line = header.lines;
            for e in &header.elements[..v] {
                for _ in 0..e.count {
                    required_line(&mut r, &mut line)?;
                }
            }
            for _ in 0..vertex.count {
                let text = required_line(&mut r, &mut line)?;
                let mut words = text.split_whitespace();
                for value in values.iter_mut() {
                    let w = words
                        .next()
                        .ok_or_else(|| parse_error(line, "too few values on a vertex line"))?;
                    *value = w
                        .parse::<f64>()
                        .map_err(|_| parse_error(line, format!("{w:?} is not a number")))?;
                }
                sink.push(&values, &l);
            }
        }
        sink.finish(&l)
    }
}

/// The next data line of an ASCII PLY, counting lines.
fn required_line(r: &mut impl BufRead, line: &mut usize) -> Result<String> {
    *line += 1;
    read_line(r, "PLY", *line)?
        .ok_or_else(|| parse_error(*line, "the file ends before the last vertex"))
}

impl PointCloud {
    /// [`PointCloud::read_ply`] from a file.
    ///
    /// # Errors
    ///
    /// As [`PointCloud::read_ply`], and [`Error::Io`] naming the file.
    pub fn read_ply_file(path: impl AsRef<Path>) -> Result<(Self, usize)> {
        let path = path.as_ref();
        let file =
            std::fs::File::open(path).map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
        Self::read_ply(std::io::BufReader::new(file))
    }

    /// Writes the cloud as PLY: `double` coordinates (and normals), `uchar`
    /// colours.
    ///
    /// # Errors
    ///
    /// [`Error::Io`] when writing fails.
    pub fn write_ply(&self, mut w: impl Write, encoding: PlyEncoding) -> Result<()> {
        let format = match encoding {
            PlyEncoding::Ascii => "ascii",
            PlyEncoding::BinaryLittleEndian => "binary_little_endian",
        };
        writeln!(
            w,
            "ply\nformat {format} 1.0\ncomment written by phalanx-perception"
        )?;
        writeln!(w, "element vertex {}", self.len())?;
        for axis in ["x", "y", "z"] {
            writeln!(w, "property double {axis}")?;
        }
        if self.normals().is_some() {
            for axis in ["nx", "ny", "nz"] {
                writeln!(w, "property double {axis}")?;
            }
        }
        if self.colors().is_some() {
            for c in ["red", "green", "blue"] {
                writeln!(w, "property uchar {c}")?;
            }
        }
        writeln!(w, "end_header")?;
        for i in 0..self.len() {
            let p = self.points()[i];
            let n = self.normals().map(|n| n[i]);
            let c = self.colors().map(|c| c[i]);
            match encoding {
                PlyEncoding::Ascii => {
                    // `{:?}` prints the shortest text that reads back exactly.
                    write!(w, "{:?} {:?} {:?}", p.x, p.y, p.z)?;
                    if let Some(n) = n {
                        write!(w, " {:?} {:?} {:?}", n.x, n.y, n.z)?;
                    }
                    if let Some(c) = c {
                        write!(w, " {} {} {}", c[0], c[1], c[2])?;
                    }
                    writeln!(w)?;
                }
                PlyEncoding::BinaryLittleEndian => {
                    for v in p.iter().chain(n.iter().flat_map(|n| n.iter())) {
                        w.write_all(&v.to_le_bytes())?;
                    }
                    if let Some(c) = c {
                        w.write_all(&c)?;
                    }
                }
            }
        }
        w.flush()?;
        Ok(())
    }

    /// [`PointCloud::write_ply`] to a file, written whole to a temporary
    /// file first and renamed, so a crash never leaves half a cloud.
    ///
    /// # Errors
    ///
    /// [`Error::Io`] naming the file.
    pub fn write_ply_file(&self, path: impl AsRef<Path>, encoding: PlyEncoding) -> Result<()> {
        let path = path.as_ref();
        let io = |e: std::io::Error| Error::Io(format!("{}: {e}", path.display()));
        let tmp = path.with_extension("ply.part");
        {
            let file = std::fs::File::create(&tmp).map_err(io)?;
            let mut w = std::io::BufWriter::new(file);
            self.write_ply(&mut w, encoding)?;
            w.into_inner()
                .map_err(|e| io(e.into_error()))?
                .sync_all()
                .map_err(io)?;
        }
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Reads XYZ text: `x y z` per line, or `x y z nx ny nz` (every line
    /// alike); blank lines and lines starting with `#` are skipped. Returns
    /// the cloud and the number of lines dropped for non-finite values.
    ///
    /// # Errors
    ///
    /// [`Error::Parse`] naming the line; [`Error::TooLarge`] past
    /// [`MAX_POINTS`] lines; [`Error::Io`].
    pub fn read_xyz(mut r: impl BufRead) -> Result<(Self, usize)> {
        let mut line = 0;
        let mut columns = None;
        let layout_of = |n: usize| Layout {
            xyz: [0, 1, 2],
            normal: (n == 6).then_some([3, 4, 5]),
            color: None,
            fields: Vec::new(),
            stride: 0,
        };
        let mut sink = Sink::default();
        let mut values = Vec::with_capacity(6);
        while let Some(text) = read_line(&mut r, "XYZ", line + 1)? {
            line += 1;
            // Blank and comment lines count too, so an endless stream ends.
            if line > 2 * MAX_POINTS {
                return Err(Error::TooLarge {
                    what: "XYZ lines",
                    requested: line as u128,
                    cap: 2 * MAX_POINTS,
                });
            }
            let text = text.trim();
            if text.is_empty() || text.starts_with('#') {
                continue;
            }
            values.clear();
            for w in text.split_whitespace() {
                if values.len() == 6 {
                    return Err(Error::Parse {
                        format: "XYZ",
                        line,
                        message: "more than 6 values".into(),
                    });
                }
                values.push(w.parse::<f64>().map_err(|_| Error::Parse {
                    format: "XYZ",
                    line,
                    message: format!("{w:?} is not a number"),
                })?);
            }
            if !(values.len() == 3 || values.len() == 6)
                || columns.is_some_and(|c| c != values.len())
            {
                return Err(Error::Parse {
                    format: "XYZ",
                    line,
                    message: format!(
                        "{} values: every line needs 3 (x y z) or every line 6 (x y z nx ny nz)",
                        values.len()
                    ),
                });
            }
            columns = Some(values.len());
            if sink.points.len() + sink.dropped >= MAX_POINTS {
                return Err(Error::TooLarge {
                    what: "XYZ points",
                    requested: (MAX_POINTS + 1) as u128,
                    cap: MAX_POINTS,
                });
            }
            sink.push(&values, &layout_of(values.len()));
        }
        sink.finish(&layout_of(columns.unwrap_or(3)))
    }

    /// Writes XYZ text: `x y z` per point, with `nx ny nz` when the cloud
    /// has normals.
    ///
    /// # Errors
    ///
    /// [`Error::Io`].
    pub fn write_xyz(&self, mut w: impl Write) -> Result<()> {
        for (i, p) in self.points().iter().enumerate() {
            write!(w, "{:?} {:?} {:?}", p.x, p.y, p.z)?;
            if let Some(n) = self.normals().map(|n| n[i]) {
                write!(w, " {:?} {:?} {:?}", n.x, n.y, n.z)?;
            }
            writeln!(w)?;
        }
        w.flush()?;
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample() -> PointCloud {
        let (c, _) = PointCloud::from_points(vec![
            Point3::new(0.1, -0.2, 0.7),
            Point3::new(1e-9, 3.0, -4.5),
        ]);
        c.with_normals(vec![Vector3::z(), Vector3::new(1.0, 1.0, 0.0)])
            .unwrap()
            .with_colors(vec![[255, 0, 7], [1, 2, 3]])
            .unwrap()
    }

    #[test]
    fn round_trips_exactly_in_both_encodings() {
        for encoding in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian] {
            let mut bytes = Vec::new();
            sample().write_ply(&mut bytes, encoding).unwrap();
            let (back, dropped) = PointCloud::read_ply(bytes.as_slice()).unwrap();
            assert_eq!(dropped, 0);
            assert_eq!(back, sample(), "{encoding:?}");
        }
        let mut text = Vec::new();
        sample().write_xyz(&mut text).unwrap();
        let (back, _) = PointCloud::read_xyz(text.as_slice()).unwrap();
        assert_eq!(back.points(), sample().points());
        assert_eq!(back.normals(), sample().normals());
    }

    #[test]
    fn reads_float_binary_with_faces_after_the_vertices() {
        let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        for (p, c) in [
            ([1.0f32, 2.0, 3.0], [9u8, 8, 7]),
            ([f32::NAN, 0.0, 0.0], [0, 0, 0]),
        ] {
            for v in p {
                bytes.extend(v.to_le_bytes());
            }
            bytes.extend(c);
        }
        bytes.extend([3u8, 0, 0, 0, 0]);
        let (cloud, dropped) = PointCloud::read_ply(bytes.as_slice()).unwrap();
        assert_eq!((cloud.len(), dropped), (1, 1));
        assert_eq!(cloud.points()[0], Point3::new(1.0, 2.0, 3.0));
        assert_eq!(cloud.colors().unwrap(), &[[9, 8, 7]]);
    }

    #[test]
    fn malformed_files_name_the_problem() {
        let cases: [(&str, &str); 7] = [
            ("", "inside the header"),
            ("plx\n", "magic"),
            (
                "ply\nformat binary_big_endian 1.0\nend_header\n",
                "not supported",
            ),
            (
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n",
                "x, y and z",
            ),
            (
                "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n",
                "ends before",
            ),
            (
                "ply\nformat ascii 1.0\nelement vertex 99999999999\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
                "cap",
            ),
            (
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 zero 0\n",
                "not a number",
            ),
        ];
        for (text, expect) in cases {
            let err = PointCloud::read_ply(text.as_bytes())
                .unwrap_err()
                .to_string();
            assert!(err.contains(expect), "{text:?}: {err}");
        }
        // A binary file shorter than its header says.
        let short = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nend_header\n\0\0\0";
        assert!(
            PointCloud::read_ply(short.as_slice())
                .unwrap_err()
                .to_string()
                .contains("vertex 0 of 3")
        );
        assert!(PointCloud::read_xyz("1 2\n".as_bytes()).is_err());
        assert!(PointCloud::read_xyz("1 2 3\n1 2 3 0 0 1\n".as_bytes()).is_err());
        let (c, dropped) =
            PointCloud::read_xyz("# comment\n\n1 2 3\ninf 0 0\n".as_bytes()).unwrap();
        assert_eq!((c.len(), dropped), (1, 1));
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400), header in 0usize..3) {
            let heads: [&[u8]; 3] = [b"", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n"];
            let mut input = heads[header].to_vec();
            input.extend(&bytes);
            if let Ok((cloud, _)) = PointCloud::read_ply(input.as_slice()) {
                prop_assert!(cloud.points().iter().all(|p| p.iter().all(|v| v.is_finite())));
            }
            let _ = PointCloud::read_xyz(bytes.as_slice());
        }
    }
}
