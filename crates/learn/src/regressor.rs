//! A network wrapped in its input and output scalers, predicting in the
//! units of the data.

use crate::data::Dataset;
#[cfg(any(doc, feature = "serde"))]
use crate::error::Error;
use crate::error::Result;
use crate::mlp::{Activation, Init, Mlp, Scratch};
use phalanx_math::na::DMatrix;
use phalanx_math::{MinMaxScaler, check};

/// Input scaler, network and output scaler: `y = outᵀ⁻¹(net(in(x)))`, the
/// structure MATLAB builds around every `feedforwardnet` (Eq. (11) of
/// the extra-fingers paper and its inverse).
///
/// ```
/// use phalanx_learn::{Activation, Dataset, Init, LevenbergMarquardt, Regressor, Split, Trainer};
/// // y = 3x + 10, learned by a linear 1-1 network.
/// let data = Dataset::new(1, 1, vec![0.0, 1.0, 2.0, 3.0], vec![10.0, 13.0, 16.0, 19.0])?;
/// let mut model = Regressor::new(&data, &[], &[Activation::Purelin], Init::NguyenWidrow { seed: 0 })?;
/// LevenbergMarquardt::default().train(&mut model, &data, &Split::all(data.len())?)?;
/// let y = model.predict(&[10.0])?;
/// assert!((y[0] - 40.0).abs() < 1e-6);
/// # Ok::<(), phalanx_learn::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "RegressorData"))]
pub struct Regressor {
    input: MinMaxScaler,
    output: MinMaxScaler,
    net: Mlp,
}

/// Goodness of fit of a regressor on a set of samples, all outputs pooled,
/// in the units of the targets.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Scores {
    /// Samples scored.
    pub samples: usize,
    /// Mean squared error per target value, Eq. (8) of the extra-fingers paper.
    pub mse: f64,
    /// Sum of squared errors, Eq. (9) of the extra-fingers paper.
    pub sse: f64,
    /// `1 − sqrt(SSE / Σ y²)`, Eq. (10) of the extra-fingers paper; `None` when every target is 0.
    pub fit_r: Option<f64>,
    /// Pearson's r, the R of MATLAB's regression plot; `None` when targets
    /// or predictions are constant (e.g. a single sample).
    pub pearson_r: Option<f64>,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    Regressor as RegressorData {
        input: MinMaxScaler,
        output: MinMaxScaler,
        net: Mlp,
    }
    load(d) => Self::from_parts(d.input, d.net, d.output);
}

/// Saved as versioned JSON through [`phalanx_math::Persist`]; floats are
/// written so that a load reads back the very same bits.
#[cfg(feature = "serde")]
impl phalanx_math::JsonFormat for Regressor {
    const FORMAT: &'static str = "phalanx-learn/Regressor";
    const VERSION: u32 = 1;
}

impl Regressor {
    /// A regressor for `data`: scalers fitted to all of `data` onto
    /// [−1, 1] (MATLAB configures `mapminmax` on the whole set before
    /// dividing it), and a network with the given hidden layer sizes and
    /// one activation per hidden layer plus one for the output layer.
    ///
    /// # Errors
    ///
    /// As [`Mlp::new`], and scaler errors for degenerate data.
    pub fn new(
        data: &Dataset,
        hidden: &[usize],
        activations: &[Activation],
        init: Init,
    ) -> Result<Self> {
        let mut sizes = Vec::with_capacity(hidden.len() + 2);
        sizes.push(data.inputs());
        sizes.extend_from_slice(hidden);
        sizes.push(data.outputs());
        let net = Mlp::new(&sizes, activations, init)?;
        let fit = |cols, buffer: &[f64]| {
            MinMaxScaler::fit(&DMatrix::from_row_slice(data.len(), cols, buffer))
        };
        let input = fit(data.inputs(), data.input_buffer())?;
        let output = fit(data.outputs(), data.target_buffer())?;
        Ok(Self { input, output, net })
    }

    /// MATLAB's `fitnet(hidden)` for `data`: one tansig hidden layer of
    /// `hidden` neurons, a purelin output layer, Nguyen–Widrow weights
    /// from `seed`. (The extra-fingers paper's own network, Table 2, is
    /// linear in both layers: [`Regressor::new`] with two
    /// [`Activation::Purelin`].)
    ///
    /// ```
    /// use phalanx_learn::{Activation, Dataset, Regressor};
    /// let data = Dataset::new(1, 1, vec![0.0, 1.0, 2.0], vec![1.0, 3.0, 2.0])?;
    /// let model = Regressor::fitnet(&data, 5, 1)?;
    /// let layers = model.net().layers();
    /// assert_eq!((layers[0].outputs(), layers[1].outputs()), (5, 1));
    /// assert_eq!(layers[0].activation(), Activation::Tansig);
    /// assert_eq!(layers[1].activation(), Activation::Purelin);
    /// # Ok::<(), phalanx_learn::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// As [`Regressor::new`].
    pub fn fitnet(data: &Dataset, hidden: usize, seed: u64) -> Result<Self> {
        Self::new(
            data,
            &[hidden],
            &[Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed },
        )
    }

    /// A regressor from its parts.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] when the scalers do not match the network's
    /// input and output counts.
    pub fn from_parts(input: MinMaxScaler, net: Mlp, output: MinMaxScaler) -> Result<Self> {
        for (what, expected, got) in [
            ("input scaler features", net.inputs(), input.features()),
            ("output scaler features", net.outputs(), output.features()),
        ] {
            check::same_len(what, expected, got)?;
        }
        Ok(Self { input, output, net })
    }

    /// The network, which works in scaled units.
    pub fn net(&self) -> &Mlp {
        &self.net
    }

    /// The network, mutable (to set weights from elsewhere).
    pub fn net_mut(&mut self) -> &mut Mlp {
        &mut self.net
    }

    /// The scaler of the inputs.
    pub fn input_scaler(&self) -> &MinMaxScaler {
        &self.input
    }

    /// The scaler of the targets (its reverse maps network outputs back).
    pub fn output_scaler(&self) -> &MinMaxScaler {
        &self.output
    }

    /// Inputs per sample.
    pub fn inputs(&self) -> usize {
        self.net.inputs()
    }

    /// Outputs per sample.
    pub fn outputs(&self) -> usize {
        self.net.outputs()
    }

    /// Buffers for [`Regressor::predict_into`].
    pub fn scratch(&self) -> Scratch {
        self.net.scratch()
    }

    /// Prediction for one sample, in target units, without allocating.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for wrong lengths, [`Error::NonFinite`] for
    /// NaN or infinite inputs.
    #[inline]
    pub fn predict_into(
        &self,
        input: &[f64],
        output: &mut [f64],
        work: &mut Scratch,
    ) -> Result<()> {
        self.net.check_call(input, output, work)?;
        let scaled = work.input_mut(input.len());
        scaled.copy_from_slice(input);
        self.input.apply(scaled)?;
        self.net.forward_in_place(work);
        output.copy_from_slice(work.output(output.len()));
        self.output.reverse(output)?;
        Ok(())
    }

    /// Prediction for one sample, in target units.
    ///
    /// # Errors
    ///
    /// As [`Regressor::predict_into`].
    pub fn predict(&self, input: &[f64]) -> Result<Vec<f64>> {
        let mut out = vec![0.0; self.outputs()];
        self.predict_into(input, &mut out, &mut self.scratch())?;
        Ok(out)
    }

    /// Predictions for every row of `data`, row-major.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] when `data` has other input or output
    /// counts than the regressor.
    pub fn predict_dataset(&self, data: &Dataset) -> Result<Vec<f64>> {
        self.check_dataset(data)?;
        let m = self.outputs();
        let mut out = vec![0.0; data.len() * m];
        let mut work = self.scratch();
        for (i, row) in out.chunks_mut(m).enumerate() {
            self.predict_into(data.input(i), row, &mut work)?;
        }
        Ok(out)
    }

    /// Scores on the rows `indices` of `data`.
    ///
    /// # Errors
    ///
    /// As [`Regressor::predict_dataset`], and [`Error::Empty`] or
    /// [`Error::LengthMismatch`] for bad indices.
    pub fn scores(&self, data: &Dataset, indices: &[usize]) -> Result<Scores> {
        let subset = data.subset(indices)?;
        let predicted = self.predict_dataset(&subset)?;
        let targets = subset.target_buffer();
        Ok(Scores {
            samples: subset.len(),
            mse: phalanx_math::mse(targets, &predicted)?,
            sse: phalanx_math::sse(targets, &predicted)?,
            fit_r: phalanx_math::fit_r(targets, &predicted).ok(),
            pearson_r: phalanx_math::pearson_r(targets, &predicted).ok(),
        })
    }

    pub(crate) fn check_dataset(&self, data: &Dataset) -> Result<()> {
        for (what, expected, got) in [
            ("data set inputs", self.inputs(), data.inputs()),
            ("data set outputs", self.outputs(), data.outputs()),
        ] {
            check::same_len(what, expected, got)?;
        }
        Ok(())
    }

    /// Per output, the factor from a network (scaled) error to an error in
    /// target units: `(x_max − x_min) / 2` for the default range.
    pub(crate) fn output_units(&self) -> Result<Vec<f64>> {
        let m = self.outputs();
        let mut zero = vec![0.0; m];
        let mut one = vec![1.0; m];
        self.output.reverse(&mut zero)?;
        self.output.reverse(&mut one)?;
        Ok(one.iter().zip(&zero).map(|(a, b)| a - b).collect())
    }

    /// Scales every row of `data` into network units: `(inputs, targets)`,
    /// row-major.
    pub(crate) fn scale_dataset(&self, data: &Dataset) -> Result<(Vec<f64>, Vec<f64>)> {
        self.check_dataset(data)?;
        let mut x = data.input_buffer().to_vec();
        let mut y = data.target_buffer().to_vec();
        for row in x.chunks_mut(self.inputs()) {
            self.input.apply(row)?;
        }
        for row in y.chunks_mut(self.outputs()) {
            self.output.apply(row)?;
        }
        Ok((x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn data() -> Dataset {
        Dataset::from_rows(
            2,
            2,
            &[
                [0.0, 10.0, 5.0, -1.0],
                [4.0, 30.0, 7.0, 1.0],
                [2.0, 20.0, 9.0, 3.0],
            ],
        )
        .unwrap()
    }

    #[test]
    fn predicts_in_target_units() {
        let d = data();
        let model = Regressor::fitnet(&d, 3, 4).unwrap();
        // By hand: scale, run the net, unscale.
        let mut x = d.input(1).to_vec();
        model.input_scaler().apply(&mut x).unwrap();
        assert_relative_eq!(x[0], 1.0);
        let mut y = [0.0; 2];
        model
            .net()
            .predict_into(&x, &mut y, &mut model.scratch())
            .unwrap();
        model.output_scaler().reverse(&mut y).unwrap();
        let got = model.predict(d.input(1)).unwrap();
        assert_relative_eq!(got.as_slice(), &y[..], epsilon = 1e-12);
        // Output units: targets span 4 and 4, so one scaled unit is 2.
        assert_relative_eq!(
            model.output_units().unwrap().as_slice(),
            &[2.0, 2.0][..],
            epsilon = 1e-12
        );
    }

    #[cfg(feature = "serde")]
    #[test]
    fn json_round_trip_is_bit_exact_and_checked() {
        let d = data();
        let model = Regressor::fitnet(&d, 3, 4).unwrap();
        use phalanx_math::{Error as FileError, JsonFormat};
        let json = model.to_json().unwrap();
        let back = Regressor::from_json(&json).unwrap();
        assert_eq!(back, model);
        let bits = |m: &Regressor| {
            m.net()
                .parameters()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&model));
        // Another version, a truncated layer and garbage are errors.
        let v2 = json.replacen("\"format_version\": 1", "\"format_version\": 2", 1);
        assert!(matches!(
            Regressor::from_json(&v2),
            Err(FileError::FormatVersion {
                found: 2,
                expected: 1,
                ..
            })
        ));
        let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
        value["data"]["net"]["layers"][0]["weights"]
            .as_array_mut()
            .unwrap()
            .pop();
        assert!(matches!(
            Regressor::from_json(&value.to_string()),
            Err(FileError::Parse(_))
        ));
        assert!(matches!(
            Regressor::from_json("{"),
            Err(FileError::Parse(_))
        ));
        // Through a file, bit for bit.
        use phalanx_math::Persist;
        let path = std::env::temp_dir().join(format!("phalanx-net-{}.json", std::process::id()));
        model.save(&path).unwrap();
        let loaded = Regressor::load(&path).unwrap();
        assert_eq!(bits(&loaded), bits(&model));
        assert_eq!(loaded, model);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn rejects_mismatched_parts_and_data() {
        let d = data();
        let model = Regressor::fitnet(&d, 3, 4).unwrap();
        let other = Dataset::from_rows(1, 1, &[[0.0, 1.0], [1.0, 2.0]]).unwrap();
        assert!(matches!(
            model.predict_dataset(&other),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            model.predict(&[f64::NAN, 0.0]),
            Err(Error::NonFinite { .. })
        ));
        let net = Mlp::new(
            &[3, 2],
            &[Activation::Purelin],
            Init::NguyenWidrow { seed: 0 },
        )
        .unwrap();
        assert!(
            Regressor::from_parts(
                model.input_scaler().clone(),
                net,
                model.output_scaler().clone()
            )
            .is_err()
        );
    }
}
