//! Data sets and the ways to divide them: random and block splits by ratio
//! (MATLAB `dividerand`, `divideblock`), k-fold and leave-one-out.

use crate::error::{Error, Result};
use phalanx_math::check;
use phalanx_math::persist::write_atomically;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use std::io::{Read, Write};
use std::path::Path;

/// Samples of a regression problem: `len` rows of `inputs` values and of
/// `outputs` target values, stored row-major.
///
/// ```
/// use phalanx_learn::Dataset;
/// // Two flex readings → one angle, three samples.
/// let data = Dataset::new(2, 1, vec![100.0, 90.0, 200.0, 180.0, 300.0, 270.0], vec![0.0, 45.0, 90.0])?;
/// assert_eq!(data.len(), 3);
/// assert_eq!(data.input(1), &[200.0, 180.0]);
/// # Ok::<(), phalanx_learn::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    inputs: usize,
    outputs: usize,
    x: Vec<f64>,
    y: Vec<f64>,
    /// Column names, inputs then outputs (`x1`.., `y1`.. unless named).
    names: Vec<String>,
}

/// Most values a [`Dataset`] holds (inputs and targets together): 2^28,
/// 2 GiB of `f64`. Sizes from files and callers are checked against it
/// before anything is allocated.
pub const MAX_DATASET_VALUES: usize = 1 << 28;

/// Most row indices a split or a set of folds holds in all: 2^28 (2 GiB
/// of `usize`). Leave-one-out of `n` samples holds `n²`, so it stops near
/// sixteen thousand samples; use [`k_fold`] beyond.
pub const MAX_SPLIT_INDICES: usize = 1 << 28;

impl Dataset {
    /// A data set from row-major input and target buffers.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for zero inputs or outputs,
    /// [`Error::Empty`] without samples, [`Error::LengthMismatch`] when the
    /// buffers do not hold whole rows of the same count,
    /// [`Error::NonFinite`] for NaN or infinite values.
    pub fn new(inputs: usize, outputs: usize, x: Vec<f64>, y: Vec<f64>) -> Result<Self> {
        if inputs == 0 || outputs == 0 {
            return Err(Error::InvalidParameter {
                name: "inputs/outputs",
                value: 0.0,
                reason: "a data set needs at least one input and one output column",
            });
        }
        if x.is_empty() {
            return Err(Error::Empty { what: "data set" });
        }
        if !x.len().is_multiple_of(inputs) {
            return Err(Error::LengthMismatch {
                what: "input buffer (multiple of the input count)",
                expected: x.len().div_ceil(inputs) * inputs,
                got: x.len(),
            });
        }
        check::size(
            "data set values",
            &[x.len().saturating_add(y.len())],
            MAX_DATASET_VALUES,
        )?;
        let len = x.len() / inputs;
        // Both factors are bounded by the buffers, so the product is too.
        check::same_len("target buffer", len.saturating_mul(outputs), y.len())?;
        check::all_finite("inputs", x.iter().copied())?;
        check::all_finite("targets", y.iter().copied())?;
        let names = (1..=inputs)
            .map(|k| format!("x{k}"))
            .chain((1..=outputs).map(|k| format!("y{k}")))
            .collect();
        Ok(Self {
            inputs,
            outputs,
            x,
            y,
            names,
        })
    }

    /// The same samples with named columns (their units in the names, as
    /// `diameter_mm`), as CSV headers carry them.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] unless there is one name per input and per
    /// output.
    pub fn with_names(mut self, inputs: &[&str], outputs: &[&str]) -> Result<Self> {
        for (what, expected, got) in [
            ("input column names", self.inputs, inputs.len()),
            ("output column names", self.outputs, outputs.len()),
        ] {
            check::same_len(what, expected, got)?;
        }
        self.names = inputs
            .iter()
            .chain(outputs)
            .map(|n| n.to_string())
            .collect();
        Ok(self)
    }

    /// Names of the input columns, then of the output columns.
    pub fn names(&self) -> (&[String], &[String]) {
        self.names.split_at(self.inputs)
    }

    /// A data set from rows of `inputs + outputs` values each (inputs
    /// first), the layout of a CSV table such as
    /// the InMoov knowledge base's numeric columns (Appendix C of the
    /// InMoov thesis).
    ///
    /// # Errors
    ///
    /// As [`Dataset::new`]; a row of the wrong length is a
    /// [`Error::LengthMismatch`].
    pub fn from_rows<R: AsRef<[f64]>>(inputs: usize, outputs: usize, rows: &[R]) -> Result<Self> {
        let width = inputs.saturating_add(outputs);
        check::size("data set values", &[rows.len(), width], MAX_DATASET_VALUES)?;
        let mut x = Vec::with_capacity(rows.len() * inputs);
        let mut y = Vec::with_capacity(rows.len() * outputs);
        for row in rows {
            let row = row.as_ref();
            check::same_len("row", width, row.len())?;
            x.extend_from_slice(&row[..inputs]);
            y.extend_from_slice(&row[inputs..]);
        }
        Self::new(inputs, outputs, x, y)
    }

    /// A data set from CSV text: see [`Dataset::from_reader`].
    ///
    /// ```
    /// use phalanx_learn::Dataset;
    /// let text = "angle_deg,flex_adc,note\n0,300,flat\n90,620,bent\n";
    /// let d = Dataset::from_csv(text, &["flex_adc"], &["angle_deg"])?;
    /// assert_eq!((d.input(1), d.target(1)), (&[620.0][..], &[90.0][..]));
    /// # Ok::<(), phalanx_learn::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// As [`Dataset::from_reader`].
    pub fn from_csv(text: &str, inputs: &[&str], outputs: &[&str]) -> Result<Self> {
        Self::from_reader(text.as_bytes(), inputs, outputs)
    }

    /// Reads CSV whose first row names the columns, taking the `inputs`
    /// and `outputs` columns by name (in the order given; other columns are
    /// ignored). Lines starting with `#` are comments; a UTF-8 byte-order
    /// mark before the header is skipped.
    ///
    /// # Errors
    ///
    /// [`Error::Csv`] naming the line and column of a missing or repeated
    /// column, a row with another number of fields than the header, or a
    /// field that is not a finite number; [`Error::TooLarge`] past
    /// [`MAX_DATASET_VALUES`]; the errors of [`Dataset::new`].
    pub fn from_reader<R: Read>(reader: R, inputs: &[&str], outputs: &[&str]) -> Result<Self> {
        let bad = |line: u64, column: &str, message: String| Error::Csv {
            line,
            column: column.to_string(),
            message,
        };
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(reader);
        let header = reader
            .headers()
            .map_err(|e| bad(1, "", e.to_string()))?
            .clone();
        let wanted: Vec<(&str, usize)> = inputs
            .iter()
            .chain(outputs)
            .map(|&name| {
                let mut at = header.iter().enumerate().filter(|(_, h)| *h == name);
                match (at.next(), at.next()) {
                    (Some((i, _)), None) => Ok((name, i)),
                    (None, _) => Err(bad(1, name, "no such column in the header".into())),
                    (Some(_), Some(_)) => {
                        Err(bad(1, name, "the header names this column twice".into()))
                    }
                }
            })
            .collect::<Result<_>>()?;
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for row in reader.records() {
            check::size(
                "data set values",
                &[x.len() + y.len() + wanted.len()],
                MAX_DATASET_VALUES,
            )?;
            let row = row.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                bad(line, "", e.to_string())
            })?;
            let line = row.position().map_or(0, |p| p.line());
            for (k, &(name, i)) in wanted.iter().enumerate() {
                let field = row.get(i).unwrap_or("");
                let value = field
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(line, name, format!("{field:?} is not a finite number")))?;
                if k < inputs.len() { &mut x } else { &mut y }.push(value);
            }
        }
        Self::new(inputs.len(), outputs.len(), x, y)?.with_names(inputs, outputs)
    }

    /// Writes the samples as CSV: a header of the column names, then one
    /// row per sample, inputs first; floats read back bit for bit.
    ///
    /// # Errors
    ///
    /// [`Error::Csv`] when the writer fails.
    pub fn to_writer<W: Write>(&self, writer: W) -> Result<()> {
        let bad = |e: &dyn std::fmt::Display| Error::Csv {
            line: 0,
            column: String::new(),
            message: e.to_string(),
        };
        let mut w = csv::Writer::from_writer(writer);
        w.write_record(&self.names).map_err(|e| bad(&e))?;
        for i in 0..self.len() {
            let row = self.input(i).iter().chain(self.target(i));
            w.write_record(row.map(|v| v.to_string()))
                .map_err(|e| bad(&e))?;
        }
        w.flush().map_err(|e| bad(&e))
    }

    /// Saves as CSV ([`Dataset::to_writer`]), crash-safely: see
    /// [`phalanx_math::persist::write_atomically`].
    ///
    /// # Errors
    ///
    /// File errors, as [`Error::Math`].
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        write_atomically(path.as_ref(), |file| self.to_writer(file))
    }

    /// Loads CSV from `path`, as [`Dataset::from_reader`].
    ///
    /// # Errors
    ///
    /// File errors, as [`Error::Math`]; the errors of
    /// [`Dataset::from_reader`].
    pub fn load(path: impl AsRef<Path>, inputs: &[&str], outputs: &[&str]) -> Result<Self> {
        let path = path.as_ref();
        let file = std::fs::File::open(path)
            .map_err(|e| phalanx_math::Error::Io(format!("{}: {e}", path.display())))?;
        Self::from_reader(std::io::BufReader::new(file), inputs, outputs)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.x.len() / self.inputs
    }

    /// Always false: a data set has at least one sample.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Values per input row.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Values per target row.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// Input row `i`.
    ///
    /// # Panics
    ///
    /// If `i >= len()`, like slice indexing.
    pub fn input(&self, i: usize) -> &[f64] {
        &self.x[i * self.inputs..(i + 1) * self.inputs]
    }

    /// Target row `i`.
    ///
    /// # Panics
    ///
    /// If `i >= len()`, like slice indexing.
    pub fn target(&self, i: usize) -> &[f64] {
        &self.y[i * self.outputs..(i + 1) * self.outputs]
    }

    /// All inputs, row-major.
    pub fn input_buffer(&self) -> &[f64] {
        &self.x
    }

    /// All targets, row-major.
    pub fn target_buffer(&self) -> &[f64] {
        &self.y
    }

    /// The rows `indices` as a new data set.
    ///
    /// # Errors
    ///
    /// [`Error::Empty`] for no indices, [`Error::LengthMismatch`] for an
    /// index past the end.
    pub fn subset(&self, indices: &[usize]) -> Result<Self> {
        check_indices(indices, self.len())?;
        let x = indices
            .iter()
            .flat_map(|&i| self.input(i))
            .copied()
            .collect();
        let y = indices
            .iter()
            .flat_map(|&i| self.target(i))
            .copied()
            .collect();
        Ok(Self {
            names: self.names.clone(),
            ..Self::new(self.inputs, self.outputs, x, y)?
        })
    }

    /// The mean squared error that no function of the inputs can beat:
    /// rows with identical inputs but different targets can at best be
    /// predicted by their mean. Averaged over every target value, like
    /// [`phalanx_math::mse`].
    ///
    /// ```
    /// use phalanx_learn::Dataset;
    /// // Same input, targets 0 and 2: the best prediction is 1, MSE 1.
    /// let d = Dataset::new(1, 1, vec![5.0, 5.0], vec![0.0, 2.0])?;
    /// assert_eq!(d.irreducible_mse(), 1.0);
    /// # Ok::<(), phalanx_learn::Error>(())
    /// ```
    pub fn irreducible_mse(&self) -> f64 {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by(|&a, &b| {
            self.input(a)
                .partial_cmp(self.input(b))
                .unwrap_or(core::cmp::Ordering::Equal)
        });
        let mut total = 0.0;
        let mut start = 0;
        while start < order.len() {
            let mut end = start + 1;
            while end < order.len() && self.input(order[end]) == self.input(order[start]) {
                end += 1;
            }
            let group = &order[start..end];
            for j in 0..self.outputs {
                let mean =
                    group.iter().map(|&i| self.target(i)[j]).sum::<f64>() / group.len() as f64;
                total += group
                    .iter()
                    .map(|&i| (self.target(i)[j] - mean).powi(2))
                    .sum::<f64>();
            }
            start = end;
        }
        total / self.y.len() as f64
    }
}

fn check_indices(indices: &[usize], len: usize) -> Result<()> {
    if indices.is_empty() {
        return Err(Error::Empty { what: "index set" });
    }
    match indices.iter().find(|&&i| i >= len) {
        Some(&i) => Err(Error::LengthMismatch {
            what: "sample index (must be below the sample count)",
            expected: len,
            got: i,
        }),
        None => Ok(()),
    }
}

/// Fractions of the samples for training, validation and test. They are
/// normalised by their sum, as MATLAB does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ratios {
    /// Share of the training set.
    pub train: f64,
    /// Share of the validation set (early stopping).
    pub validation: f64,
    /// Share of the test set (reported only).
    pub test: f64,
}

impl Default for Ratios {
    /// 70/15/15, MATLAB's default and Table 2 of the extra-fingers paper.
    fn default() -> Self {
        Self {
            train: 0.70,
            validation: 0.15,
            test: 0.15,
        }
    }
}

impl Ratios {
    /// Sample counts for `n` samples, as MATLAB computes them: validation
    /// and test rounded (half away from zero), training the rest.
    fn counts(self, n: usize) -> Result<(usize, usize, usize)> {
        check::size("split indices", &[n], MAX_SPLIT_INDICES)?;
        let Self {
            train,
            validation,
            test,
        } = self;
        for (name, value) in [
            ("train ratio", train),
            ("validation ratio", validation),
            ("test ratio", test),
        ] {
            // Bounded, so that their sum is finite.
            if !(value.abs() <= check::MAX_MAGNITUDE && value >= 0.0) {
                return Err(Error::InvalidParameter {
                    name,
                    value,
                    reason: "ratios must be non-negative and at most 1e100",
                });
            }
        }
        let total = train + validation + test;
        if total <= 0.0 || train <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "train ratio",
                value: train,
                reason: "the training share must be positive",
            });
        }
        let n_val = (validation / total * n as f64).round() as usize;
        let n_test = (test / total * n as f64).round() as usize;
        let n_train = n.saturating_sub(n_val + n_test);
        if n_train == 0 {
            return Err(Error::Empty {
                what: "training set",
            });
        }
        Ok((n_train, n_val, n_test))
    }
}

/// Sample indices of the training, validation and test sets.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Split {
    /// Rows the weights are fitted to.
    pub train: Vec<usize>,
    /// Rows watched for early stopping; may be empty.
    pub validation: Vec<usize>,
    /// Rows only reported; may be empty.
    pub test: Vec<usize>,
}

impl Split {
    /// Every sample for training, none held out (MATLAB `dividetrain`).
    ///
    /// # Errors
    ///
    /// [`Error::Empty`] for `n = 0`.
    pub fn all(n: usize) -> Result<Self> {
        if n == 0 {
            return Err(Error::Empty { what: "data set" });
        }
        check::size("split indices", &[n], MAX_SPLIT_INDICES)?;
        Ok(Self {
            train: (0..n).collect(),
            validation: Vec::new(),
            test: Vec::new(),
        })
    }

    /// A random split of `n` samples by `ratios` (MATLAB `dividerand`),
    /// reproducible from `seed`. Each set is sorted.
    ///
    /// ```
    /// use phalanx_learn::{Ratios, Split};
    /// // The 30 samples of the extra-fingers paper, 70/15/15.
    /// let s = Split::random(30, Ratios::default(), 7)?;
    /// assert_eq!((s.train.len(), s.validation.len(), s.test.len()), (20, 5, 5));
    /// assert_eq!(s, Split::random(30, Ratios::default(), 7)?);
    /// # Ok::<(), phalanx_learn::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for negative ratios, ratios beyond
    /// ±[`check::MAX_MAGNITUDE`] (their sum would overflow) or a zero
    /// training share, [`Error::Empty`] when the training set would be
    /// empty.
    pub fn random(n: usize, ratios: Ratios, seed: u64) -> Result<Self> {
        let (n_train, n_val, _) = ratios.counts(n)?;
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        let mut split = Self::from_order(&order, n_train, n_val);
        for set in [&mut split.train, &mut split.validation, &mut split.test] {
            set.sort_unstable();
        }
        Ok(split)
    }

    /// Consecutive blocks in sample order: training first, then
    /// validation, then test (MATLAB `divideblock`).
    ///
    /// # Errors
    ///
    /// As [`Split::random`].
    pub fn block(n: usize, ratios: Ratios) -> Result<Self> {
        let (n_train, n_val, _) = ratios.counts(n)?;
        let order: Vec<usize> = (0..n).collect();
        Ok(Self::from_order(&order, n_train, n_val))
    }

    fn from_order(order: &[usize], n_train: usize, n_val: usize) -> Self {
        Self {
            train: order[..n_train].to_vec(),
            validation: order[n_train..n_train + n_val].to_vec(),
            test: order[n_train + n_val..].to_vec(),
        }
    }
}

/// One fold of a cross-validation: fit on `train`, score on `test`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fold {
    /// Rows to fit.
    pub train: Vec<usize>,
    /// Rows held out.
    pub test: Vec<usize>,
}

/// `k` folds of a shuffled order (seeded); fold sizes differ by at most one
/// and every sample is held out exactly once.
///
/// # Errors
///
/// [`Error::InvalidParameter`] unless `2 ≤ k ≤ n`, [`Error::TooLarge`]
/// past [`MAX_SPLIT_INDICES`] indices in all (`k · n`).
pub fn k_fold(n: usize, k: usize, seed: u64) -> Result<Vec<Fold>> {
    if k < 2 || k > n {
        return Err(Error::InvalidParameter {
            name: "k",
            value: k as f64,
            reason: "need 2 <= k <= number of samples",
        });
    }
    check::size("fold indices", &[k, n], MAX_SPLIT_INDICES)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    Ok((0..k)
        .map(|f| {
            let (start, end) = (f * n / k, (f + 1) * n / k);
            let mut test = order[start..end].to_vec();
            let mut train: Vec<usize> = order[..start]
                .iter()
                .chain(&order[end..])
                .copied()
                .collect();
            test.sort_unstable();
            train.sort_unstable();
            Fold { train, test }
        })
        .collect())
}

/// `n` folds, each holding out one sample, in sample order.
///
/// # Errors
///
/// [`Error::InvalidParameter`] for fewer than two samples,
/// [`Error::TooLarge`] past [`MAX_SPLIT_INDICES`] indices in all (`n²`).
pub fn leave_one_out(n: usize) -> Result<Vec<Fold>> {
    if n < 2 {
        return Err(Error::InvalidParameter {
            name: "samples",
            value: n as f64,
            reason: "leave-one-out needs at least two samples",
        });
    }
    check::size("fold indices", &[n, n], MAX_SPLIT_INDICES)?;
    Ok((0..n)
        .map(|i| Fold {
            train: (0..n).filter(|&j| j != i).collect(),
            test: vec![i],
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_headers_are_explicit_and_nothing_is_lost() {
        // A byte-order mark before the header is not part of the first name.
        let d = Dataset::from_csv("\u{feff}a,b\n1,2\n3,4\n", &["a"], &["b"]).unwrap();
        assert_eq!(d.len(), 2);
        // A first row that fails to parse is an error at its line, not a
        // second header.
        let typo = Dataset::from_csv("a,b\n1,x\n3,4\n", &["a"], &["b"]);
        assert!(matches!(typo, Err(Error::Csv { line: 2, ref column, .. }) if column == "b"));
        // Ragged rows and repeated columns are errors.
        assert!(matches!(
            Dataset::from_csv("a,b\n1,2,3\n", &["a"], &["b"]),
            Err(Error::Csv { line: 2, .. })
        ));
        assert!(matches!(
            Dataset::from_csv("a,a,b\n1,2,3\n", &["a"], &["b"]),
            Err(Error::Csv { line: 1, .. })
        ));
    }

    #[test]
    fn sizes_are_checked_before_allocating() {
        // Before, n² indices for n = 10⁶ aborted the process.
        assert!(matches!(
            leave_one_out(1_000_000),
            Err(Error::TooLarge { .. })
        ));
        assert!(matches!(
            k_fold(usize::MAX, 3, 0),
            Err(Error::TooLarge { .. })
        ));
        assert!(matches!(
            Split::all(usize::MAX),
            Err(Error::TooLarge { .. })
        ));
        assert!(matches!(
            Split::random(usize::MAX, Ratios::default(), 0),
            Err(Error::TooLarge { .. })
        ));
        let rows: [[f64; 0]; 2] = [[], []];
        assert!(Dataset::from_rows(usize::MAX, 2, &rows).is_err());
        assert!(Dataset::new(1, usize::MAX, vec![1.0], vec![1.0]).is_err());
    }
    use proptest::prelude::*;

    #[test]
    fn dataset_rejects_bad_input() {
        assert!(matches!(
            Dataset::new(2, 1, vec![], vec![]),
            Err(Error::Empty { .. })
        ));
        assert!(matches!(
            Dataset::new(2, 1, vec![1.0; 3], vec![0.0]),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            Dataset::new(2, 1, vec![1.0; 4], vec![0.0]),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            Dataset::new(1, 1, vec![1.0, 2.0], vec![0.0, f64::NAN]),
            Err(Error::NonFinite {
                what: "targets",
                index: 1,
                ..
            })
        ));
        assert!(Dataset::new(0, 1, vec![1.0], vec![1.0]).is_err());
        assert!(Dataset::from_rows(1, 1, &[[1.0, 2.0, 3.0]]).is_err());
    }

    #[test]
    fn csv_columns_by_name_with_line_and_column_errors() {
        let text = "# recorded 2026-12-17\nnote,y_deg,x_adc\nflat,0,300\nbent,90.5,620\n";
        let d = Dataset::from_csv(text, &["x_adc"], &["y_deg"]).unwrap();
        assert_eq!(d.input_buffer(), &[300.0, 620.0]);
        assert_eq!(d.target_buffer(), &[0.0, 90.5]);
        assert_eq!(d.names().0, ["x_adc".to_string()]);
        let missing = Dataset::from_csv(text, &["x_adc"], &["z_deg"]);
        assert!(
            matches!(missing, Err(Error::Csv { line: 1, ref column, .. }) if column == "z_deg")
        );
        let bad = "x_adc,y_deg\n300,0\n620,ninety\n";
        assert!(matches!(
            Dataset::from_csv(bad, &["x_adc"], &["y_deg"]),
            Err(Error::Csv { line: 3, ref column, .. }) if column == "y_deg"
        ));
        let nan = "x_adc,y_deg\nNaN,0\n";
        assert!(matches!(
            Dataset::from_csv(nan, &["x_adc"], &["y_deg"]),
            Err(Error::Csv { line: 2, ref column, .. }) if column == "x_adc"
        ));
        let short = "x_adc,y_deg\n300\n";
        assert!(Dataset::from_csv(short, &["x_adc"], &["y_deg"]).is_err());
        assert!(Dataset::from_csv("x_adc,y_deg\n", &["x_adc"], &["y_deg"]).is_err());
    }

    #[test]
    fn csv_file_round_trip_is_bit_exact() {
        let d = Dataset::new(
            2,
            1,
            vec![0.1 + 0.2, 1e-300, -3.5, 7.0],
            vec![1.0 / 3.0, 2.0],
        )
        .unwrap()
        .with_names(&["a_mm", "b_mm"], &["c_deg"])
        .unwrap();
        let path = std::env::temp_dir().join(format!("phalanx-data-{}.csv", std::process::id()));
        d.save(&path).unwrap();
        let back = Dataset::load(&path, &["a_mm", "b_mm"], &["c_deg"]).unwrap();
        assert_eq!(back, d);
        std::fs::remove_file(&path).unwrap();
        assert!(matches!(
            Dataset::load(&path, &["a_mm"], &["c_deg"]),
            Err(Error::Math(phalanx_math::Error::Io(_)))
        ));
        assert!(d.clone().with_names(&["a"], &["c"]).is_err());
    }

    #[test]
    fn irreducible_error_groups_equal_inputs() {
        // Inputs (1,1) twice with targets 0 and 4 → residual 2² + 2² = 8;
        // input (2,2) alone → 0. Over 3 rows × 1 output: 8/3.
        let d =
            Dataset::from_rows(2, 1, &[[1.0, 1.0, 0.0], [2.0, 2.0, 9.0], [1.0, 1.0, 4.0]]).unwrap();
        assert!((d.irreducible_mse() - 8.0 / 3.0).abs() < 1e-15);
        let sub = d.subset(&[0, 1]).unwrap();
        assert_eq!(sub.irreducible_mse(), 0.0);
        assert!(d.subset(&[3]).is_err());
    }

    #[test]
    fn matlab_counts() {
        // dividerand(30, .7, .15, .15): round(4.5) = 5 for val and test.
        assert_eq!(Ratios::default().counts(30).unwrap(), (20, 5, 5));
        assert_eq!(Ratios::default().counts(28).unwrap(), (20, 4, 4));
        let block = Split::block(10, Ratios::default()).unwrap();
        assert_eq!(block.train, (0..6).collect::<Vec<_>>());
        assert_eq!(block.validation, vec![6, 7]);
        assert_eq!(block.test, vec![8, 9]);
        let bad = Ratios {
            validation: -0.1,
            ..Ratios::default()
        };
        assert!(Split::random(10, bad, 0).is_err());
        // Each finite, but their sum overflows: 1e308 / inf would hold
        // nothing out and train on everything.
        let huge = Ratios {
            train: 1e308,
            validation: 1e308,
            test: 1e308,
        };
        assert!(matches!(
            Split::random(10, huge, 0),
            Err(Error::InvalidParameter { value, .. }) if value == 1e308
        ));
        let large = Ratios {
            train: 2e99,
            validation: 1e99,
            test: 1e99,
        };
        assert_eq!(large.counts(8).unwrap(), (4, 2, 2));
    }

    #[test]
    fn seeds_change_the_split() {
        let a = Split::random(30, Ratios::default(), 1).unwrap();
        let b = Split::random(30, Ratios::default(), 2).unwrap();
        assert_ne!(a, b);
    }

    #[test]
    fn leave_one_out_holds_each_sample_out_once() {
        let folds = leave_one_out(4).unwrap();
        assert_eq!(folds.len(), 4);
        assert_eq!(folds[2].test, vec![2]);
        assert_eq!(folds[2].train, vec![0, 1, 3]);
        assert!(leave_one_out(1).is_err());
        assert!(k_fold(5, 1, 0).is_err());
        assert!(k_fold(5, 6, 0).is_err());
    }

    proptest! {
        #[test]
        fn random_split_is_a_partition(n in 3usize..200, seed in any::<u64>(), t in 0.1f64..1.0, v in 0.0f64..0.5, s in 0.0f64..0.5) {
            let ratios = Ratios { train: t, validation: v, test: s };
            prop_assume!(ratios.counts(n).is_ok());
            let split = Split::random(n, ratios, seed).unwrap();
            let mut all: Vec<usize> = split.train.iter().chain(&split.validation).chain(&split.test).copied().collect();
            all.sort_unstable();
            prop_assert_eq!(all, (0..n).collect::<Vec<_>>());
        }

        #[test]
        fn k_fold_holds_each_sample_out_once(n in 2usize..100, k in 2usize..10, seed in any::<u64>()) {
            prop_assume!(k <= n);
            let folds = k_fold(n, k, seed).unwrap();
            let mut held: Vec<usize> = folds.iter().flat_map(|f| f.test.clone()).collect();
            held.sort_unstable();
            prop_assert_eq!(held, (0..n).collect::<Vec<_>>());
            for f in &folds {
                prop_assert_eq!(f.train.len() + f.test.len(), n);
                prop_assert!(f.test.len() >= n / k && f.test.len() <= n.div_ceil(k));
            }
        }
    }
}
