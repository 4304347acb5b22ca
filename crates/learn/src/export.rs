//! Trained regressors for small targets: a single-precision copy, and
//! source code (a Rust module, a C header) holding the weights and the
//! forward pass. The extra-fingers paper runs its 2-5-6 network on an
//! Arduino Mega after converting every value from double to single.

use crate::error::{Error, Result};
use crate::mlp::Activation;
use crate::regressor::Regressor;
use core::fmt::Write;
use phalanx_math::MinMaxScaler;
use phalanx_math::check;

/// `x' = (x − offset) · gain + target_min` per feature, in f32.
#[derive(Debug, Clone, PartialEq)]
struct ScalerF32 {
    offset: Vec<f32>,
    gain: Vec<f32>,
    target_min: f32,
}

/// `values` narrowed to f32, if every one stays finite (|x| ≤ 3.4e38) and
/// no non-zero value that must stay non-zero (a gain) flushes to zero.
fn narrow(what: &'static str, values: &[f64]) -> Result<Vec<f32>> {
    let narrowed: Vec<f32> = values.iter().map(|&x| x as f32).collect();
    check::all_finite(what, narrowed.iter().map(|&x| f64::from(x)))?;
    Ok(narrowed)
}

impl ScalerF32 {
    fn new(s: &MinMaxScaler) -> Result<Self> {
        let (y_min, y_max) = s.target_range();
        let (offset, gain) = (0..s.features())
            .map(|j| {
                if s.is_passthrough(j) {
                    (y_min as f32, 1.0)
                } else {
                    let (lo, hi) = (s.x_min()[j], s.x_max()[j]);
                    (lo as f32, ((y_max - y_min) / (hi - lo)) as f32)
                }
            })
            .unzip::<_, _, Vec<f32>, Vec<f32>>();
        let widen = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
        let this = Self {
            offset: narrow("scaler offsets", &widen(&offset))?,
            gain: narrow("scaler gains", &widen(&gain))?,
            target_min: narrow("scaler target", &[y_min])?[0],
        };
        if let Some(j) = this.gain.iter().position(|&g| g == 0.0) {
            return Err(Error::InvalidParameter {
                name: "scaler gain",
                value: f64::from(this.gain[j]),
                reason: "flushes to zero in f32: the feature's range is too wide for single precision",
            });
        }
        Ok(this)
    }
}

#[derive(Debug, Clone, PartialEq)]
struct LayerF32 {
    inputs: usize,
    outputs: usize,
    weights: Vec<f32>,
    bias: Vec<f32>,
    activation: Activation,
}

/// A single-precision copy of a [`Regressor`] (see
/// [`Regressor::to_f32`]), for targets where f64 is slow or scarce.
#[derive(Debug, Clone, PartialEq)]
pub struct RegressorF32 {
    input: ScalerF32,
    layers: Vec<LayerF32>,
    output: ScalerF32,
}

/// Scratch buffers for [`RegressorF32::predict_into`].
#[derive(Debug, Clone)]
pub struct ScratchF32 {
    a: Vec<f32>,
    b: Vec<f32>,
}

impl RegressorF32 {
    /// Inputs per sample.
    pub fn inputs(&self) -> usize {
        self.layers[0].inputs
    }

    /// Outputs per sample.
    pub fn outputs(&self) -> usize {
        self.layers[self.layers.len() - 1].outputs
    }

    fn width(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.inputs.max(l.outputs))
            .max()
            .unwrap_or(0)
    }

    /// Buffers for this network.
    pub fn scratch(&self) -> ScratchF32 {
        ScratchF32 {
            a: vec![0.0; self.width()],
            b: vec![0.0; self.width()],
        }
    }

    /// Prediction for one sample in target units, without allocating.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for wrong lengths or scratch buffers of another
    /// network, [`Error::NonFinite`] for NaN or infinite inputs.
    #[inline]
    pub fn predict_into(
        &self,
        input: &[f32],
        output: &mut [f32],
        work: &mut ScratchF32,
    ) -> Result<()> {
        for (what, expected, got) in [
            ("input", self.inputs(), input.len()),
            ("output", self.outputs(), output.len()),
        ] {
            check::same_len(what, expected, got)?;
        }
        if work.a.len().min(work.b.len()) < self.width() {
            return Err(Error::LengthMismatch {
                what: "scratch buffers (of another network?)",
                expected: self.width(),
                got: work.a.len().min(work.b.len()),
            });
        }
        check::all_finite("input", input.iter().map(|&v| f64::from(v)))?;
        let s = &self.input;
        for (((a, &x), &o), &g) in work.a.iter_mut().zip(input).zip(&s.offset).zip(&s.gain) {
            *a = (x - o) * g + s.target_min;
        }
        for l in &self.layers {
            let (src, dst) = (&work.a[..l.inputs], &mut work.b[..l.outputs]);
            for ((d, row), &b) in dst
                .iter_mut()
                .zip(l.weights.chunks_exact(l.inputs))
                .zip(&l.bias)
            {
                *d = row.iter().zip(src).fold(b, |acc, (w, x)| acc + w * x);
            }
            match l.activation {
                Activation::Purelin => {}
                Activation::Tansig => dst
                    .iter_mut()
                    .for_each(|z| *z = crate::kernel::tanh::tanh_f32(*z)),
                Activation::Logsig => dst.iter_mut().for_each(|z| *z = 1.0 / (1.0 + (-*z).exp())),
                Activation::Relu => dst.iter_mut().for_each(|z| *z = z.max(0.0)),
            }
            core::mem::swap(&mut work.a, &mut work.b);
        }
        let s = &self.output;
        for (((y, &a), &o), &g) in output.iter_mut().zip(&work.a).zip(&s.offset).zip(&s.gain) {
            *y = (a - s.target_min) / g + o;
        }
        Ok(())
    }

    /// Prediction for one sample in target units.
    ///
    /// # Errors
    ///
    /// As [`RegressorF32::predict_into`].
    pub fn predict(&self, input: &[f32]) -> Result<Vec<f32>> {
        let mut out = vec![0.0; self.outputs()];
        self.predict_into(input, &mut out, &mut self.scratch())?;
        Ok(out)
    }
}

/// A float as the shortest literal that reads back as the same f32.
fn lit(v: f32) -> String {
    format!("{v:?}")
}

fn list(values: &[f32], suffix: &str) -> String {
    values
        .iter()
        .map(|&v| lit(v) + suffix)
        .collect::<Vec<_>>()
        .join(", ")
}

impl Regressor {
    /// A single-precision copy: every weight, bias and scaler constant
    /// rounded to f32.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a value beyond the range of f32 (it would
    /// become `inf`), [`Error::InvalidParameter`] for a scaler gain that
    /// flushes to zero.
    pub fn to_f32(&self) -> Result<RegressorF32> {
        Ok(RegressorF32 {
            input: ScalerF32::new(self.input_scaler())?,
            layers: self
                .net()
                .layers()
                .iter()
                .map(|l| {
                    Ok(LayerF32 {
                        inputs: l.inputs(),
                        outputs: l.outputs(),
                        weights: narrow("layer weights", l.weights())?,
                        bias: narrow("layer biases", l.bias())?,
                        activation: l.activation(),
                    })
                })
                .collect::<Result<_>>()?,
            output: ScalerF32::new(self.output_scaler())?,
        })
    }

    /// The f32 weights, scalers and forward pass as a Rust module (no
    /// dependencies; `tanh` and `exp` from std). Paste it into a file and
    /// call `predict(&[x1, x2])`.
    ///
    /// # Errors
    ///
    /// As [`Regressor::to_f32`]: generated code never holds `inf`.
    pub fn to_rust_module(&self) -> Result<String> {
        let f = self.to_f32()?;
        let mut s = String::new();
        let sizes = self.size_string();
        // Writing into a String cannot fail.
        let _ = writeln!(
            s,
            "//! A {sizes} network with its input and output scalers, in f32."
        );
        let _ = writeln!(
            s,
            "//! Generated by phalanx-learn; `predict` maps inputs to outputs in the units of the training data.\n"
        );
        let _ = writeln!(s, "pub const INPUTS: usize = {};", f.inputs());
        let _ = writeln!(s, "pub const OUTPUTS: usize = {};", f.outputs());
        for (name, sc) in [("IN", &f.input), ("OUT", &f.output)] {
            let n = sc.offset.len();
            let _ = writeln!(
                s,
                "pub const {name}_OFFSET: [f32; {n}] = [{}];",
                list(&sc.offset, "")
            );
            let _ = writeln!(
                s,
                "pub const {name}_GAIN: [f32; {n}] = [{}];",
                list(&sc.gain, "")
            );
            let _ = writeln!(
                s,
                "pub const {name}_TARGET_MIN: f32 = {};",
                lit(sc.target_min)
            );
        }
        for (k, l) in f.layers.iter().enumerate() {
            let rows: Vec<String> = l
                .weights
                .chunks(l.inputs)
                .map(|r| format!("[{}]", list(r, "")))
                .collect();
            let _ = writeln!(
                s,
                "pub const W{}: [[f32; {}]; {}] = [{}];",
                k + 1,
                l.inputs,
                l.outputs,
                rows.join(", ")
            );
            let _ = writeln!(
                s,
                "pub const B{}: [f32; {}] = [{}];",
                k + 1,
                l.outputs,
                list(&l.bias, "")
            );
        }
        let _ = writeln!(s, "\n#[allow(clippy::needless_range_loop)]");
        let _ = writeln!(
            s,
            "pub fn predict(input: &[f32; INPUTS]) -> [f32; OUTPUTS] {{"
        );
        let _ = writeln!(s, "    let mut a0 = [0.0f32; INPUTS];");
        let _ = writeln!(
            s,
            "    for j in 0..INPUTS {{ a0[j] = (input[j] - IN_OFFSET[j]) * IN_GAIN[j] + IN_TARGET_MIN; }}"
        );
        for (k, l) in f.layers.iter().enumerate() {
            let (n, i) = (k + 1, l.inputs);
            let act = match l.activation {
                Activation::Purelin => "z",
                Activation::Tansig => "z.tanh()",
                Activation::Logsig => "1.0 / (1.0 + (-z).exp())",
                Activation::Relu => "z.max(0.0)",
            };
            let _ = writeln!(s, "    let mut a{n} = [0.0f32; {}];", l.outputs);
            let _ = writeln!(
                s,
                "    for j in 0..{} {{ let mut z = B{n}[j]; for i in 0..{i} {{ z += W{n}[j][i] * a{k}[i]; }} a{n}[j] = {act}; }}",
                l.outputs
            );
        }
        let _ = writeln!(s, "    let mut out = [0.0f32; OUTPUTS];");
        let _ = writeln!(
            s,
            "    for j in 0..OUTPUTS {{ out[j] = (a{}[j] - OUT_TARGET_MIN) / OUT_GAIN[j] + OUT_OFFSET[j]; }}",
            f.layers.len()
        );
        let _ = writeln!(s, "    out\n}}");
        Ok(s)
    }

    /// The f32 weights, scalers and forward pass as a C99 header: constants
    /// `PREFIX_W1`… and `static inline void prefix_predict(const float *in,
    /// float *out)`, needing only `<math.h>`.
    ///
    /// # Errors
    ///
    /// [`Error::Parse`] unless `prefix` is a C identifier (letters, digits,
    /// `_`, not starting with a digit); as [`Regressor::to_f32`].
    pub fn to_c_header(&self, prefix: &str) -> Result<String> {
        let valid = prefix
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && prefix
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !valid {
            return Err(Error::Parse(format!("{prefix:?} is not a C identifier")));
        }
        let f = self.to_f32()?;
        let (up, low) = (prefix.to_ascii_uppercase(), prefix.to_ascii_lowercase());
        let mut s = String::new();
        let _ = writeln!(
            s,
            "/* A {} network with its input and output scalers, in float.",
            self.size_string()
        );
        let _ = writeln!(
            s,
            " * Generated by phalanx-learn; {low}_predict maps inputs to outputs in training units. */"
        );
        let _ = writeln!(
            s,
            "#ifndef {up}_NETWORK_H\n#define {up}_NETWORK_H\n\n#include <math.h>\n"
        );
        let _ = writeln!(
            s,
            "#define {up}_INPUTS {}\n#define {up}_OUTPUTS {}\n",
            f.inputs(),
            f.outputs()
        );
        for (name, sc) in [("IN", &f.input), ("OUT", &f.output)] {
            let n = sc.offset.len();
            let _ = writeln!(
                s,
                "static const float {up}_{name}_OFFSET[{n}] = {{{}}};",
                list(&sc.offset, "f")
            );
            let _ = writeln!(
                s,
                "static const float {up}_{name}_GAIN[{n}] = {{{}}};",
                list(&sc.gain, "f")
            );
            let _ = writeln!(
                s,
                "static const float {up}_{name}_TARGET_MIN = {}f;",
                lit(sc.target_min)
            );
        }
        for (k, l) in f.layers.iter().enumerate() {
            let rows: Vec<String> = l
                .weights
                .chunks(l.inputs)
                .map(|r| format!("{{{}}}", list(r, "f")))
                .collect();
            let _ = writeln!(
                s,
                "static const float {up}_W{}[{}][{}] = {{{}}};",
                k + 1,
                l.outputs,
                l.inputs,
                rows.join(", ")
            );
            let _ = writeln!(
                s,
                "static const float {up}_B{}[{}] = {{{}}};",
                k + 1,
                l.outputs,
                list(&l.bias, "f")
            );
        }
        let _ = writeln!(
            s,
            "\nstatic inline void {low}_predict(const float *in, float *out) {{"
        );
        let _ = writeln!(s, "    float a0[{up}_INPUTS];");
        let _ = writeln!(
            s,
            "    for (int j = 0; j < {up}_INPUTS; ++j) a0[j] = (in[j] - {up}_IN_OFFSET[j]) * {up}_IN_GAIN[j] + {up}_IN_TARGET_MIN;"
        );
        for (k, l) in f.layers.iter().enumerate() {
            let n = k + 1;
            let act = match l.activation {
                Activation::Purelin => "z",
                Activation::Tansig => "tanhf(z)",
                Activation::Logsig => "1.0f / (1.0f + expf(-z))",
                Activation::Relu => "(z > 0.0f ? z : 0.0f)",
            };
            let _ = writeln!(s, "    float a{n}[{}];", l.outputs);
            let _ = writeln!(
                s,
                "    for (int j = 0; j < {}; ++j) {{ float z = {up}_B{n}[j]; for (int i = 0; i < {}; ++i) z += {up}_W{n}[j][i] * a{k}[i]; a{n}[j] = {act}; }}",
                l.outputs, l.inputs
            );
        }
        let _ = writeln!(
            s,
            "    for (int j = 0; j < {up}_OUTPUTS; ++j) out[j] = (a{}[j] - {up}_OUT_TARGET_MIN) / {up}_OUT_GAIN[j] + {up}_OUT_OFFSET[j];",
            f.layers.len()
        );
        let _ = writeln!(s, "}}\n\n#endif");
        Ok(s)
    }

    fn size_string(&self) -> String {
        let mut sizes = vec![self.inputs()];
        sizes.extend(self.net().layers().iter().map(|l| l.outputs()));
        sizes
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join("-")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Dataset;

    fn model() -> (Dataset, Regressor) {
        let rows: Vec<[f64; 4]> = (0..10)
            .map(|k| [k as f64 * 10.0, 5.0, (k as f64).sin() * 30.0, k as f64])
            .collect();
        let d = Dataset::from_rows(2, 2, &rows).unwrap();
        let m = Regressor::fitnet(&d, 5, 1).unwrap();
        (d, m)
    }

    #[test]
    fn values_beyond_f32_are_refused_not_written_as_inf() {
        // Before, a weight of 1e300 narrowed to inf and `inf` went into
        // the generated C.
        let (_, mut m) = model();
        let mut p = m.net().parameters();
        p[0] = 1e300;
        m.net_mut().set_parameters(&p).unwrap();
        assert!(matches!(
            m.to_f32(),
            Err(Error::NonFinite {
                what: "layer weights",
                ..
            })
        ));
        assert!(m.to_c_header("arm").is_err());
        assert!(m.to_rust_module().is_err());
    }

    #[test]
    fn f32_copy_tracks_f64_predictions() {
        let (d, m) = model();
        let f = m.to_f32().unwrap();
        for i in 0..d.len() {
            let x = d.input(i);
            let want = m.predict(x).unwrap();
            let got = f.predict(&[x[0] as f32, x[1] as f32]).unwrap();
            for (a, b) in want.iter().zip(&got) {
                // f32 rounding of weights and scalers: a few 1e-7 relative to the span.
                assert!(
                    (a - f64::from(*b)).abs() < 1e-4 * (1.0 + a.abs()),
                    "{a} vs {b}"
                );
            }
        }
        assert!(f.predict(&[1.0]).is_err());
        assert!(f.predict(&[f32::NAN, 0.0]).is_err());
    }

    #[test]
    fn generated_sources_hold_every_weight() {
        let (_, m) = model();
        let rust = m.to_rust_module().unwrap();
        let c = m.to_c_header("thumb").unwrap();
        for l in m.to_f32().unwrap().layers {
            for w in l.weights.iter().chain(&l.bias) {
                assert!(rust.contains(&lit(*w)), "{w} missing");
                assert!(c.contains(&format!("{}f", lit(*w))));
            }
        }
        assert!(rust.contains("pub const W1: [[f32; 2]; 5]"));
        assert!(c.contains("static inline void thumb_predict("));
        assert!(m.to_c_header("2bad").is_err());
        assert!(m.to_c_header("with space").is_err());
    }
}
