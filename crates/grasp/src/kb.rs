//! Knowledge bases of grasp records: which pattern a hand closed on which
//! object (Appendix C of the InMoov thesis).

use crate::error::{Error, Result};
use phalanx_math::{Deg, Finger, Hand, Limits, Order, Persist};
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// The feature columns of the CSV, in the order of Appendix C of the InMoov thesis.
const FEATURE_COLUMNS: [&str; 6] = [
    "label",
    "shape",
    "source",
    "diameter_mm",
    "height_mm",
    "location_in",
];

/// The pattern columns of the CSV, in the order of Appendix C of the InMoov thesis
/// (index first, thumb last), with the appendix's names.
const PATTERN_COLUMNS: [(Finger, &str); 5] = [
    (Finger::Index, "index_deg"),
    (Finger::Middle, "middle_deg"),
    (Finger::Ring, "ring_deg"),
    (Finger::Little, "pinky_deg"),
    (Finger::Thumb, "thumb_deg"),
];

/// The optional last column of the CSV: Appendix C's "Orientation".
const ORIENTATION_COLUMN: &str = "orientation_deg";

/// The finger order of a pattern on disk: Appendix C of the InMoov thesis.
pub const CSV_ORDER: Order = Order::AppendixC;

/// The limits of a base read without any: a servo's 0..180°.
// 0..180 is ordered.
#[allow(clippy::expect_used)]
fn servo_travel() -> Hand<Limits<Deg>> {
    Hand::splat(Limits::same(Deg(0.0), Deg(180.0)).expect("ordered"))
}

/// Object shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeClass {
    /// A cylinder (C1…C5 of the InMoov thesis).
    Cylinder,
    /// A sphere (S1).
    Sphere,
    /// Anything else (the apple).
    Other,
}

/// How a grasp pattern was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PatternSource {
    /// Servo sliders in the GUI.
    Manual,
    /// The flex glove.
    Glove,
}

/// What the base knows of an object: the inputs of the thesis network.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectFeatures {
    /// Diameter or width, mm.
    pub diameter_mm: f64,
    /// Height, mm.
    pub height_mm: f64,
    /// Location of the object along the hand's Z axis, inches.
    pub location_in: f64,
}

impl ObjectFeatures {
    /// As an input vector `[diameter, height, location]`.
    pub fn to_array(&self) -> [f64; 3] {
        [self.diameter_mm, self.height_mm, self.location_in]
    }
}

/// One grasp: an object, the servo angle of each finger, and where the
/// record came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspRecord {
    /// Object label (C1-M, S1-G, G-apple…).
    pub label: String,
    /// Object shape.
    pub shape: ShapeClass,
    /// Manual or glove.
    pub source: PatternSource,
    /// The object's size and place.
    pub object: ObjectFeatures,
    /// The servo angle of each finger.
    pub pattern: Hand<Deg>,
    /// Appendix C's last column, "Orientation" (80 in every row of the InMoov thesis
    /// but S1-M, where it is blank). The thesis does not say what it
    /// measures; it is carried, not used.
    #[serde(default)]
    pub orientation_deg: Option<f64>,
}

impl GraspRecord {
    /// The first column holding a bad value, and why, for a base whose
    /// servos travel over `limits`.
    fn problem(&self, limits: &Hand<Limits<Deg>>) -> Option<(&'static str, &'static str)> {
        let o = &self.object;
        let dims = [
            ("diameter_mm", o.diameter_mm),
            ("height_mm", o.height_mm),
            ("location_in", o.location_in),
        ];
        if let Some((c, _)) = dims.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return Some((c, "must be a finite, non-negative number"));
        }
        if self.orientation_deg.is_some_and(|o| !o.is_finite()) {
            return Some((ORIENTATION_COLUMN, "must be a finite number or blank"));
        }
        PATTERN_COLUMNS
            .into_iter()
            .find(|&(f, _)| {
                let (lo, hi) = limits[f].mechanical();
                !(self.pattern[f].0.is_finite() && lo <= self.pattern[f] && self.pattern[f] <= hi)
            })
            .map(|(_, c)| (c, "must be a servo angle inside the servo's travel"))
    }
}

/// A set of grasp records, and the servo limits of the hand that made
/// them (predictions are clamped to their electrical range; every record
/// lies inside their mechanical range).
///
/// On disk the base is CSV with the columns of Appendix C of the InMoov thesis, in its
/// order; columns are found by header name. CSV does not hold limits: a
/// base read from CSV has a servo's 0..180°, until
/// [`KnowledgeBase::with_servo_limits`] sets the hand's own.
///
/// ```
/// use phalanx_grasp::KnowledgeBase;
/// use phalanx_math::Deg;
/// let kb = phalanx_grasp::presets::inmoov::knowledge_base();
/// assert_eq!(kb.len(), 28);
/// let c1 = &kb.records()[0];
/// assert_eq!((c1.label.as_str(), c1.object.diameter_mm, c1.pattern.index), ("C1-M", 51.5, Deg(53.0)));
/// let back = KnowledgeBase::from_csv(&kb.to_csv()?)?.with_servo_limits(*kb.servo_limits())?;
/// assert_eq!(back, kb);
/// # Ok::<(), phalanx_grasp::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "KbData")]
pub struct KnowledgeBase {
    records: Vec<GraspRecord>,
    servo_limits: Hand<Limits<Deg>>,
}

phalanx_math::checked_serde! {
    KnowledgeBase as KbData {
        records: Vec<GraspRecord>,
        servo_limits: Hand<Limits<Deg>>,
    }
    load(d) => Self::new(d.records)?.with_servo_limits(d.servo_limits);
}

impl Default for KnowledgeBase {
    fn default() -> Self {
        Self {
            records: Vec::new(),
            servo_limits: servo_travel(),
        }
    }
}

fn bad_record(row: usize, (column, message): (&str, &str)) -> Error {
    Error::BadRow {
        row: row as u64 + 1,
        column: column.into(),
        message: message.into(),
    }
}

impl KnowledgeBase {
    /// A base from records, each checked like a CSV row, for servos that
    /// travel 0..180°.
    ///
    /// # Errors
    ///
    /// [`Error::BadRow`] for the first record with a bad value.
    pub fn new(records: Vec<GraspRecord>) -> Result<Self> {
        let mut kb = Self::default();
        for r in records {
            kb.push(r)?;
        }
        Ok(kb)
    }

    /// The same records for a hand with `limits`.
    ///
    /// # Errors
    ///
    /// [`Error::BadRow`] for a record outside the mechanical limits.
    pub fn with_servo_limits(mut self, limits: Hand<Limits<Deg>>) -> Result<Self> {
        if let Some((k, p)) = self
            .records
            .iter()
            .enumerate()
            .find_map(|(k, r)| r.problem(&limits).map(|p| (k, p)))
        {
            return Err(bad_record(k, p));
        }
        self.servo_limits = limits;
        Ok(self)
    }

    /// Reads CSV with the header `label,shape,source,diameter_mm,height_mm,
    /// location_in,index_deg,middle_deg,ring_deg,pinky_deg,thumb_deg` and,
    /// optionally, `orientation_deg` (a blank field, or no such column,
    /// is no orientation).
    ///
    /// # Errors
    ///
    /// [`Error::BadRow`] naming the data row (from 1) and the column of the
    /// first field that does not parse or is out of range, or a row with
    /// another number of fields than the header (a comma decimal would
    /// otherwise shift every value after it); [`Error::Csv`] for
    /// unreadable CSV or a column missing or named twice. Columns may
    /// come in any order; extra columns are ignored.
    ///
    /// ```
    /// use phalanx_grasp::KnowledgeBase;
    /// let csv = "label,shape,source,diameter_mm,height_mm,location_in,index_deg,middle_deg,ring_deg,pinky_deg,thumb_deg\n\
    ///            C1-M,cylinder,manual,60,120,2,90,90,90,90,45\n";
    /// let kb = KnowledgeBase::from_csv(csv)?;
    /// assert_eq!(kb.records().len(), 1);
    /// let bad = csv.replace(",60,", ",sixty,");
    /// assert!(KnowledgeBase::from_csv(&bad).unwrap_err().to_string().contains("row 1"));
    /// # Ok::<(), phalanx_grasp::Error>(())
    /// ```
    pub fn from_csv(text: &str) -> Result<Self> {
        Self::from_reader(text.as_bytes())
    }

    /// Writes the base as CSV with the header of [`KnowledgeBase::from_csv`],
    /// columns in the order of Appendix C.
    ///
    /// # Errors
    ///
    /// [`Error::Csv`] if writing fails.
    pub fn to_csv(&self) -> Result<String> {
        let mut out = Vec::new();
        self.to_writer(&mut out)?;
        String::from_utf8(out).map_err(|e| Error::Csv(e.to_string()))
    }

    fn read_csv<R: Read>(reader: R) -> Result<Self> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(reader);
        let headers = reader
            .headers()
            .map_err(|e| Error::Csv(e.to_string()))?
            .clone();
        let position = |name: &str| {
            let mut at = headers.iter().enumerate().filter(|(_, h)| *h == name);
            match (at.next(), at.next()) {
                (Some((i, _)), None) => Ok(i),
                (None, _) => Err(Error::Csv(format!("missing column {name}"))),
                (Some(_), Some(_)) => Err(Error::Csv(format!("column {name} is named twice"))),
            }
        };
        let features: Vec<usize> = FEATURE_COLUMNS
            .iter()
            .map(|c| position(c))
            .collect::<Result<_>>()?;
        let angles: Vec<usize> = PATTERN_COLUMNS
            .iter()
            .map(|(_, c)| position(c))
            .collect::<Result<_>>()?;
        let orientation = match position(ORIENTATION_COLUMN) {
            Ok(i) => Some(i),
            Err(_) if !headers.iter().any(|h| h == ORIENTATION_COLUMN) => None,
            Err(e) => return Err(e),
        };
        let mut kb = Self::default();
        for (k, row) in reader.records().enumerate() {
            let row_number = k as u64 + 1;
            let row = row.map_err(|e| match e.kind() {
                csv::ErrorKind::UnequalLengths {
                    expected_len, len, ..
                } => Error::BadRow {
                    row: row_number,
                    column: String::new(),
                    message: format!("{len} fields where the header has {expected_len}"),
                },
                _ => Error::Csv(e.to_string()),
            })?;
            let bad = |column: &str, message: String| Error::BadRow {
                row: row_number,
                column: column.into(),
                message,
            };
            let field = |index: usize, column: &str| -> Result<&str> {
                row.get(index)
                    .ok_or_else(|| bad(column, "missing field".into()))
            };
            let number = |index: usize, column: &str| -> Result<f64> {
                let f = field(index, column)?;
                f.parse::<f64>()
                    .map_err(|_| bad(column, format!("{f:?} is not a number")))
            };
            let feature = |c: usize| number(features[c], FEATURE_COLUMNS[c]);
            let shape = match field(features[1], "shape")? {
                "cylinder" => ShapeClass::Cylinder,
                "sphere" => ShapeClass::Sphere,
                "other" => ShapeClass::Other,
                f => {
                    return Err(bad(
                        "shape",
                        format!("{f:?} is not cylinder, sphere or other"),
                    ));
                }
            };
            let source = match field(features[2], "source")? {
                "manual" => PatternSource::Manual,
                "glove" => PatternSource::Glove,
                f => return Err(bad("source", format!("{f:?} is not manual or glove"))),
            };
            let mut pattern = Hand::splat(Deg(0.0));
            for (&index, &(finger, column)) in angles.iter().zip(&PATTERN_COLUMNS) {
                pattern[finger] = Deg(number(index, column)?);
            }
            let record = GraspRecord {
                label: field(features[0], "label")?.to_string(),
                shape,
                source,
                object: ObjectFeatures {
                    diameter_mm: feature(3)?,
                    height_mm: feature(4)?,
                    location_in: feature(5)?,
                },
                pattern,
                orientation_deg: match orientation {
                    Some(i) if !field(i, ORIENTATION_COLUMN)?.is_empty() => {
                        Some(number(i, ORIENTATION_COLUMN)?)
                    }
                    _ => None,
                },
            };
            kb.push(record)?;
        }
        Ok(kb)
    }

    fn write_csv<W: Write>(&self, writer: W) -> Result<()> {
        let csv_error = |e: csv::Error| Error::Csv(e.to_string());
        let mut w = csv::Writer::from_writer(writer);
        let header = FEATURE_COLUMNS
            .into_iter()
            .chain(PATTERN_COLUMNS.map(|(_, c)| c))
            .chain([ORIENTATION_COLUMN]);
        w.write_record(header).map_err(csv_error)?;
        for r in &self.records {
            let text = |s: &str| s.to_string();
            let shape = match r.shape {
                ShapeClass::Cylinder => "cylinder",
                ShapeClass::Sphere => "sphere",
                ShapeClass::Other => "other",
            };
            let source = match r.source {
                PatternSource::Manual => "manual",
                PatternSource::Glove => "glove",
            };
            let o = &r.object;
            let fields = [text(&r.label), text(shape), text(source)]
                .into_iter()
                .chain([o.diameter_mm, o.height_mm, o.location_in].map(|v| v.to_string()))
                .chain(PATTERN_COLUMNS.map(|(f, _)| r.pattern[f].0.to_string()))
                .chain([r.orientation_deg.map_or(String::new(), |o| o.to_string())]);
            w.write_record(fields).map_err(csv_error)?;
        }
        w.flush().map_err(|e| Error::Csv(e.to_string()))
    }

    /// The records.
    pub fn records(&self) -> &[GraspRecord] {
        &self.records
    }

    /// The servo limits of the hand the records belong to.
    pub fn servo_limits(&self) -> &Hand<Limits<Deg>> {
        &self.servo_limits
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether there are no records.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Adds a record (checked).
    ///
    /// # Errors
    ///
    /// [`Error::BadRow`] for a bad value.
    pub fn push(&mut self, record: GraspRecord) -> Result<()> {
        if let Some(p) = record.problem(&self.servo_limits) {
            return Err(bad_record(self.records.len(), p));
        }
        self.records.push(record);
        Ok(())
    }

    /// The records `indices` as a new base, with the same limits.
    pub fn subset(&self, indices: &[usize]) -> Self {
        Self {
            records: indices
                .iter()
                .filter_map(|&i| self.records.get(i).cloned())
                .collect(),
            servo_limits: self.servo_limits,
        }
    }

    /// The records as a learning problem: the three features in
    /// (`diameter_mm`, `height_mm`, `location_in`), the five angles out in
    /// the order of Appendix C (`index_deg` .. `thumb_deg`), the layout of
    /// the thesis's network.
    ///
    /// # Errors
    ///
    /// [`Error::Learn`] for an empty base.
    pub fn dataset(&self) -> Result<phalanx_learn::Dataset> {
        let rows: Vec<[f64; 8]> = self
            .records
            .iter()
            .map(|r| {
                let (x, y) = (r.object.to_array(), r.pattern.to_order(CSV_ORDER));
                [x[0], x[1], x[2], y[0].0, y[1].0, y[2].0, y[3].0, y[4].0]
            })
            .collect();
        let outputs = PATTERN_COLUMNS.map(|(_, c)| c);
        Ok(phalanx_learn::Dataset::from_rows(3, 5, &rows)?
            .with_names(&FEATURE_COLUMNS[3..], &outputs)?)
    }

    /// Per feature `(min, max)` over the records: the ranges a model of this
    /// base has seen.
    pub fn feature_ranges(&self) -> [(f64, f64); 3] {
        let mut r = [(f64::INFINITY, f64::NEG_INFINITY); 3];
        for rec in &self.records {
            for (range, v) in r.iter_mut().zip(rec.object.to_array()) {
                *range = (range.0.min(v), range.1.max(v));
            }
        }
        r
    }
}

/// The base on disk: CSV with the columns of Appendix C (no limits; a
/// loaded base has a servo's 0..180° until
/// [`KnowledgeBase::with_servo_limits`]).
impl Persist for KnowledgeBase {
    type Error = Error;

    fn to_writer<W: Write>(&self, writer: W) -> Result<()> {
        self.write_csv(writer)
    }

    fn from_reader<R: Read>(reader: R) -> Result<Self> {
        Self::read_csv(reader)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "label,shape,source,diameter_mm,height_mm,location_in,index_deg,middle_deg,ring_deg,pinky_deg,thumb_deg\n";

    #[test]
    fn the_reader_loses_nothing_silently() {
        let row = "C1-M,cylinder,manual,51.5,60,6,53,105,85,30,70\n";
        assert_eq!(
            KnowledgeBase::from_csv(&format!("{HEADER}{row}"))
                .unwrap()
                .len(),
            1
        );
        // Before, a comma decimal (51,5) made an extra field, which was
        // accepted and shifted every value after it.
        let comma = "C1-M,cylinder,manual,51,5,60,6,53,105,85,30,70\n";
        assert!(matches!(
            KnowledgeBase::from_csv(&format!("{HEADER}{comma}")),
            Err(Error::BadRow { row: 1, ref message, .. }) if message.contains("12 fields")
        ));
        let twice = HEADER.replace("ring_deg", "index_deg");
        assert!(matches!(
            KnowledgeBase::from_csv(&format!("{twice}{row}")),
            Err(Error::Csv(_))
        ));
        assert_eq!(
            KnowledgeBase::from_csv(&format!("\u{feff}{HEADER}{row}"))
                .unwrap()
                .len(),
            1
        );
        // An empty base writes a header that reads back as an empty base.
        let empty = KnowledgeBase::default();
        assert_eq!(
            KnowledgeBase::from_csv(&empty.to_csv().unwrap()).unwrap(),
            empty
        );
    }

    #[test]
    fn appendix_c_as_recorded() {
        let kb = crate::presets::inmoov::knowledge_base();
        assert_eq!(kb.len(), 28);
        let apple = kb.records().iter().find(|r| r.label == "G-apple").unwrap();
        assert_eq!(
            (apple.shape, apple.source),
            (ShapeClass::Other, PatternSource::Glove)
        );
        assert_eq!(
            apple.pattern,
            Hand::from_order(CSV_ORDER, [109.0, 140.0, 91.0, 0.0, 43.0]).map(Deg)
        );
        assert_eq!(apple.pattern.thumb, Deg(43.0));
        let c5 = kb.records().iter().find(|r| r.label == "C5-M").unwrap();
        assert_eq!(c5.object.diameter_mm, 44.4);
        assert_eq!(
            kb.records()
                .iter()
                .filter(|r| r.source == PatternSource::Glove)
                .count(),
            13
        );
        let ranges = kb.feature_ranges();
        assert_eq!(ranges[0], (35.5, 79.1));
        assert_eq!(ranges[2], (5.5, 9.5));
    }

    #[test]
    fn bad_rows_name_row_and_column() {
        let text = format!(
            "{HEADER}C1,cylinder,manual,51.5,197,5.5,53,105,85,30,70\nC2,cube,manual,40,202,5.5,1,2,3,4,5\n"
        );
        match KnowledgeBase::from_csv(&text) {
            Err(Error::BadRow { row, column, .. }) => {
                assert_eq!((row, column.as_str()), (2, "shape"))
            }
            other => panic!("{other:?}"),
        }
        let text = format!("{HEADER}C1,cylinder,manual,51.5,tall,5.5,53,105,85,30,70\n");
        assert!(
            matches!(KnowledgeBase::from_csv(&text), Err(Error::BadRow { row: 1, ref column, .. }) if column == "height_mm")
        );
        let text = format!("{HEADER}C1,cylinder,manual,51.5,197,5.5,53,205,85,30,70\n");
        assert!(
            matches!(KnowledgeBase::from_csv(&text), Err(Error::BadRow { row: 1, ref column, .. }) if column == "middle_deg")
        );
        let text = format!("{HEADER}C1,cylinder,manual,51.5,197\n");
        assert!(matches!(
            KnowledgeBase::from_csv(&text),
            Err(Error::BadRow { row: 1, .. })
        ));
    }

    #[test]
    fn appendix_c_orientation_is_80_but_blank_for_s1_m() {
        let kb = crate::presets::inmoov::knowledge_base();
        for r in kb.records() {
            let want = if r.label == "S1-M" { None } else { Some(80.0) };
            assert_eq!(r.orientation_deg, want, "{}", r.label);
        }
        let bad = format!(
            "{}{}",
            HEADER.replace('\n', ",orientation_deg\n"),
            "C1,cylinder,manual,51.5,197,5.5,53,105,85,30,70,up\n"
        );
        assert!(matches!(
            KnowledgeBase::from_csv(&bad),
            Err(Error::BadRow { row: 1, ref column, .. }) if column == "orientation_deg"
        ));
        let nan = bad.replace(",up", ",NaN");
        assert!(KnowledgeBase::from_csv(&nan).is_err());
    }

    #[test]
    fn csv_round_trip() {
        let kb = crate::presets::inmoov::knowledge_base();
        let text = kb.to_csv().unwrap();
        assert!(text.starts_with(HEADER.trim_end()), "{text}");
        assert!(text.lines().next().unwrap().ends_with(",orientation_deg"));
        let back = KnowledgeBase::from_csv(&text).unwrap();
        assert_eq!(back.records(), kb.records());
        // Columns are found by name: a file with the thumb first reads the same.
        let swapped = "label,shape,source,thumb_deg,diameter_mm,height_mm,location_in,index_deg,middle_deg,ring_deg,pinky_deg\n\
                       C1,cylinder,manual,70,51.5,197,5.5,53,105,85,30\n";
        let one = KnowledgeBase::from_csv(swapped).unwrap();
        assert_eq!(one.records()[0].pattern, kb.records()[0].pattern);
        assert_eq!(
            one.records()[0].orientation_deg,
            None,
            "no column, no orientation"
        );
        // Records outside the hand's servo travel are refused.
        let narrow = Hand::splat(Limits::same(Deg(0.0), Deg(60.0)).unwrap());
        assert!(matches!(
            back.with_servo_limits(narrow),
            Err(Error::BadRow { row: 1, .. })
        ));
    }

    #[test]
    fn csv_file_round_trip_is_exact() {
        let kb = crate::presets::inmoov::knowledge_base();
        let path = std::env::temp_dir().join(format!("phalanx-kb-{}.csv", std::process::id()));
        kb.save(&path).unwrap();
        let back = KnowledgeBase::load(&path).unwrap();
        assert_eq!(back.records(), kb.records());
        std::fs::remove_file(&path).unwrap();
        assert!(matches!(KnowledgeBase::load(&path), Err(Error::Math(_))));
    }

    #[test]
    fn json_round_trip_keeps_limits_and_checks_them() {
        let kb = crate::presets::inmoov::knowledge_base();
        let json = serde_json::to_string(&kb).unwrap();
        let back: KnowledgeBase = serde_json::from_str(&json).unwrap();
        assert_eq!(back, kb);
        let bad = json.replacen("53.0", "500.0", 1);
        assert!(serde_json::from_str::<KnowledgeBase>(&bad).is_err());
    }
}
