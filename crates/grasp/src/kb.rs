//! Knowledge bases of grasp records: which pattern a hand closed on which
//! object (Appendix C of 002_e7a614811c84d710.txt).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The CSV columns, in the order [`KnowledgeBase::to_csv`] writes them.
const COLUMNS: [&str; 11] = [
    "label",
    "shape",
    "source",
    "diameter_mm",
    "height_mm",
    "location_in",
    "index_deg",
    "middle_deg",
    "ring_deg",
    "pinky_deg",
    "thumb_deg",
];

/// Fingers of a grasp pattern, in the order of Appendix C of 002.
pub const FINGERS: [&str; 5] = ["index", "middle", "ring", "pinky", "thumb"];

/// Servo limits per finger, degrees: 0 to the final angle of Table 3.1
/// of 002 (index 130, middle 175, ring 130, pinky 90, thumb 90).
pub const INMOOV_SERVO_LIMITS_DEG: [(f64, f64); 5] = [
    (0.0, 130.0),
    (0.0, 175.0),
    (0.0, 130.0),
    (0.0, 90.0),
    (0.0, 90.0),
];

/// Acceptable angle error per finger in section 4.3 of 002, degrees
/// (±10 index, ±15 middle, ±10 ring, ±5 pinky, ±5 thumb).
pub const INMOOV_TOLERANCES_DEG: [f64; 5] = [10.0, 15.0, 10.0, 5.0, 5.0];

/// Object shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A cylinder (C1…C5 of 002).
    Cylinder,
    /// A sphere (S1).
    Sphere,
    /// Anything else (the apple).
    Other,
}

/// How a grasp pattern was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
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
/// record came from. Field names are the CSV columns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspRecord {
    /// Object label (C1-M, S1-G, G-apple…).
    pub label: String,
    /// Object shape.
    pub shape: Shape,
    /// Manual or glove.
    pub source: Source,
    /// Diameter or width, mm.
    pub diameter_mm: f64,
    /// Height, mm.
    pub height_mm: f64,
    /// Location along Z, inches.
    pub location_in: f64,
    /// Index servo, degrees.
    pub index_deg: f64,
    /// Middle servo, degrees.
    pub middle_deg: f64,
    /// Ring servo, degrees.
    pub ring_deg: f64,
    /// Pinky servo, degrees.
    pub pinky_deg: f64,
    /// Thumb servo, degrees.
    pub thumb_deg: f64,
}

impl GraspRecord {
    /// The object features.
    pub fn features(&self) -> ObjectFeatures {
        ObjectFeatures {
            diameter_mm: self.diameter_mm,
            height_mm: self.height_mm,
            location_in: self.location_in,
        }
    }

    /// The pattern, in [`FINGERS`] order.
    pub fn pattern_deg(&self) -> [f64; 5] {
        [
            self.index_deg,
            self.middle_deg,
            self.ring_deg,
            self.pinky_deg,
            self.thumb_deg,
        ]
    }

    /// The first column holding a bad value, and why.
    fn problem(&self) -> Option<(&'static str, &'static str)> {
        let dims = [
            ("diameter_mm", self.diameter_mm),
            ("height_mm", self.height_mm),
            ("location_in", self.location_in),
        ];
        if let Some((c, _)) = dims.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return Some((c, "must be a finite, non-negative number"));
        }
        let angles = [
            "index_deg",
            "middle_deg",
            "ring_deg",
            "pinky_deg",
            "thumb_deg",
        ]
        .into_iter()
        .zip(self.pattern_deg());
        angles
            .into_iter()
            .find(|(_, v)| !(v.is_finite() && (0.0..=180.0).contains(v)))
            .map(|(c, _)| (c, "must be a servo angle in 0..=180 degrees"))
    }
}

/// A set of grasp records.
///
/// ```
/// use phalanx_grasp::KnowledgeBase;
/// let kb = KnowledgeBase::inmoov();
/// assert_eq!(kb.len(), 28);
/// let c1 = &kb.records()[0];
/// assert_eq!((c1.label.as_str(), c1.diameter_mm, c1.index_deg), ("C1-M", 51.5, 53.0));
/// let back = KnowledgeBase::from_csv(&kb.to_csv()?)?;
/// assert_eq!(back, kb);
/// # Ok::<(), phalanx_grasp::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct KnowledgeBase {
    records: Vec<GraspRecord>,
}

impl KnowledgeBase {
    /// A base from records, each checked like a CSV row.
    ///
    /// # Errors
    ///
    /// [`Error::BadRow`] for the first record with a bad value.
    pub fn new(records: Vec<GraspRecord>) -> Result<Self> {
        for (k, r) in records.iter().enumerate() {
            if let Some((column, message)) = r.problem() {
                return Err(Error::BadRow {
                    row: k as u64 + 1,
                    column: column.into(),
                    message: message.into(),
                });
            }
        }
        Ok(Self { records })
    }

    /// The 28 records of Appendix C of 002 (also `data/knowledge_data.csv`
    /// of this repository), as recorded; row C5-M keeps the 44.4 mm its
    /// appendix gives where Table 4.1 says 49.4 mm.
    // The embedded table is fixed and tested, so it always parses.
    #[allow(clippy::expect_used)]
    pub fn inmoov() -> Self {
        Self::from_csv(include_str!("../../../data/knowledge_data.csv")).expect("Appendix C parses")
    }

    /// Reads CSV with the header `label,shape,source,diameter_mm,height_mm,
    /// location_in,index_deg,middle_deg,ring_deg,pinky_deg,thumb_deg`.
    ///
    /// # Errors
    ///
    /// [`Error::BadRow`] naming the data row (from 1) and the column of the
    /// first field that is missing, does not parse or is out of range;
    /// [`Error::Csv`] for unreadable CSV or a missing column. Columns may
    /// come in any order; extra columns are ignored.
    pub fn from_csv(text: &str) -> Result<Self> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(text.as_bytes());
        let headers = reader
            .headers()
            .map_err(|e| Error::Csv(e.to_string()))?
            .clone();
        let position = |name: &str| headers.iter().position(|h| h == name);
        let columns: Vec<usize> = COLUMNS
            .iter()
            .map(|c| position(c).ok_or_else(|| Error::Csv(format!("missing column {c}"))))
            .collect::<Result<_>>()?;
        let mut records = Vec::new();
        for (k, row) in reader.records().enumerate() {
            let row_number = k as u64 + 1;
            let row = row.map_err(|e| Error::Csv(e.to_string()))?;
            let field = |c: usize| -> Result<&str> {
                row.get(columns[c]).ok_or_else(|| Error::BadRow {
                    row: row_number,
                    column: COLUMNS[c].into(),
                    message: "missing field".into(),
                })
            };
            let bad = |c: usize, message: String| Error::BadRow {
                row: row_number,
                column: COLUMNS[c].into(),
                message,
            };
            let number = |c: usize| -> Result<f64> {
                let f = field(c)?;
                f.parse::<f64>()
                    .map_err(|_| bad(c, format!("{f:?} is not a number")))
            };
            let shape = match field(1)? {
                "cylinder" => Shape::Cylinder,
                "sphere" => Shape::Sphere,
                "other" => Shape::Other,
                f => return Err(bad(1, format!("{f:?} is not cylinder, sphere or other"))),
            };
            let source = match field(2)? {
                "manual" => Source::Manual,
                "glove" => Source::Glove,
                f => return Err(bad(2, format!("{f:?} is not manual or glove"))),
            };
            let record = GraspRecord {
                label: field(0)?.to_string(),
                shape,
                source,
                diameter_mm: number(3)?,
                height_mm: number(4)?,
                location_in: number(5)?,
                index_deg: number(6)?,
                middle_deg: number(7)?,
                ring_deg: number(8)?,
                pinky_deg: number(9)?,
                thumb_deg: number(10)?,
            };
            if let Some((column, message)) = record.problem() {
                return Err(Error::BadRow {
                    row: row_number,
                    column: column.into(),
                    message: message.into(),
                });
            }
            records.push(record);
        }
        Ok(Self { records })
    }

    /// Writes the base as CSV with the header of [`KnowledgeBase::from_csv`].
    ///
    /// # Errors
    ///
    /// [`Error::Csv`] if writing fails.
    pub fn to_csv(&self) -> Result<String> {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &self.records {
            w.serialize(r).map_err(|e| Error::Csv(e.to_string()))?;
        }
        let bytes = w.into_inner().map_err(|e| Error::Csv(e.to_string()))?;
        String::from_utf8(bytes).map_err(|e| Error::Csv(e.to_string()))
    }

    /// The records.
    pub fn records(&self) -> &[GraspRecord] {
        &self.records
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
        if let Some((column, message)) = record.problem() {
            return Err(Error::BadRow {
                row: self.records.len() as u64 + 1,
                column: column.into(),
                message: message.into(),
            });
        }
        self.records.push(record);
        Ok(())
    }

    /// The records `indices` as a new base.
    pub fn subset(&self, indices: &[usize]) -> Self {
        Self {
            records: indices
                .iter()
                .filter_map(|&i| self.records.get(i).cloned())
                .collect(),
        }
    }

    /// Per feature `(min, max)` over the records: the ranges a model of this
    /// base has seen.
    pub fn feature_ranges(&self) -> [(f64, f64); 3] {
        let mut r = [(f64::INFINITY, f64::NEG_INFINITY); 3];
        for rec in &self.records {
            for (range, v) in r.iter_mut().zip(rec.features().to_array()) {
                *range = (range.0.min(v), range.1.max(v));
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "label,shape,source,diameter_mm,height_mm,location_in,index_deg,middle_deg,ring_deg,pinky_deg,thumb_deg\n";

    #[test]
    fn appendix_c_as_recorded() {
        let kb = KnowledgeBase::inmoov();
        assert_eq!(kb.len(), 28);
        let apple = kb.records().iter().find(|r| r.label == "G-apple").unwrap();
        assert_eq!((apple.shape, apple.source), (Shape::Other, Source::Glove));
        assert_eq!(apple.pattern_deg(), [109.0, 140.0, 91.0, 0.0, 43.0]);
        let c5 = kb.records().iter().find(|r| r.label == "C5-M").unwrap();
        assert_eq!(c5.diameter_mm, 44.4);
        assert_eq!(
            kb.records()
                .iter()
                .filter(|r| r.source == Source::Glove)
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
    fn csv_round_trip() {
        let kb = KnowledgeBase::inmoov();
        let text = kb.to_csv().unwrap();
        assert!(text.starts_with(HEADER));
        assert_eq!(KnowledgeBase::from_csv(&text).unwrap(), kb);
    }
}
