//! Size bins of the soft hand (section IV-C of the soft-hand paper):
//! the object's shortest bounding-box edge picks one of five equal bins
//! between the hand's limits, and each bin a motor input tested to hold
//! objects of that size.

use crate::error::{Error, Result};

/// Power (enveloping) or pinch (fingertip) grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GraspMode {
    /// All fingers envelop the object: 25–92 mm.
    Power,
    /// Fingertips only: 15–92 mm.
    Pinch,
}

impl GraspMode {
    fn name(self) -> &'static str {
        match self {
            GraspMode::Power => "power grasp",
            GraspMode::Pinch => "pinch grasp",
        }
    }
}

/// Five equal bins over `[min_mm, max_mm]` (the last one closed), each
/// with a stored motor input.
///
/// ```
/// use phalanx_grasp::{GraspMode, SizeBins};
/// let bins = phalanx_grasp::presets::soft_hand::size_bins(GraspMode::Power, [0.6, 0.7, 0.8, 0.9, 1.0])?;
/// // The red chip of Fig. 15(c): shortest edge 75.6 mm → [65.2, 78.6) mm.
/// assert_eq!(bins.bin(75.6)?, 3);
/// assert_eq!(bins.motor_input(75.6)?, 0.9);
/// assert!(bins.bin(24.0).is_err()); // below the 25 mm power-grasp limit
/// # Ok::<(), phalanx_grasp::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SizeBins<T> {
    mode: GraspMode,
    min_mm: f64,
    max_mm: f64,
    inputs: [T; 5],
}

impl<T: Clone> SizeBins<T> {
    /// Bins over any limits.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `0 ≤ min < max`, both finite.
    pub fn new(mode: GraspMode, min_mm: f64, max_mm: f64, inputs: [T; 5]) -> Result<Self> {
        if !(min_mm.is_finite() && max_mm.is_finite() && 0.0 <= min_mm && min_mm < max_mm) {
            return Err(Error::InvalidParameter {
                name: "size limits",
                value: max_mm,
                reason: "need finite 0 <= min < max",
            });
        }
        Ok(Self {
            mode,
            min_mm,
            max_mm,
            inputs,
        })
    }

    /// Bin edges, mm: six values from the lower to the upper limit.
    pub fn edges(&self) -> [f64; 6] {
        // The span is scaled before it is added, and the span itself cannot
        // overflow: both limits are finite and non-negative.
        core::array::from_fn(|k| self.min_mm + (self.max_mm - self.min_mm) * (k as f64 / 5.0))
    }

    /// The bin (0..5) of a size: `[e_k, e_{k+1})`, the last bin closed.
    ///
    /// # Errors
    ///
    /// [`Error::SizeOutOfRange`] naming the limit crossed;
    /// [`Error::InvalidParameter`] for NaN.
    pub fn bin(&self, size_mm: f64) -> Result<usize> {
        if size_mm.is_nan() {
            return Err(Error::InvalidParameter {
                name: "size_mm",
                value: size_mm,
                reason: "must be a number",
            });
        }
        let out = |side, limit_mm| Error::SizeOutOfRange {
            size_mm,
            side,
            mode: self.mode.name(),
            limit_mm,
        };
        if size_mm < self.min_mm {
            return Err(out("below", self.min_mm));
        }
        if size_mm > self.max_mm {
            return Err(out("above", self.max_mm));
        }
        let edges = self.edges();
        Ok((1..5).filter(|&k| size_mm >= edges[k]).count())
    }

    /// The motor input stored for the bin of a size.
    ///
    /// # Errors
    ///
    /// As [`SizeBins::bin`].
    pub fn motor_input(&self, size_mm: f64) -> Result<T> {
        Ok(self.inputs[self.bin(size_mm)?].clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn edges_of_section_iv_c() {
        let power = crate::presets::soft_hand::size_bins(GraspMode::Power, [0; 5]).unwrap();
        for (e, want) in power
            .edges()
            .iter()
            .zip([25.0, 38.4, 51.8, 65.2, 78.6, 92.0])
        {
            assert_relative_eq!(*e, want, epsilon = 1e-12);
        }
        let pinch = crate::presets::soft_hand::size_bins(GraspMode::Pinch, [0; 5]).unwrap();
        for (e, want) in pinch
            .edges()
            .iter()
            .zip([15.0, 30.4, 45.8, 61.2, 76.6, 92.0])
        {
            assert_relative_eq!(*e, want, epsilon = 1e-12);
        }
    }

    #[test]
    fn half_open_bins_and_named_limits() {
        let b =
            crate::presets::soft_hand::size_bins(GraspMode::Pinch, [10, 20, 30, 40, 50]).unwrap();
        assert_eq!(b.bin(15.0).unwrap(), 0);
        assert_eq!(b.bin(30.4).unwrap(), 1);
        assert_eq!(b.bin(30.39).unwrap(), 0);
        assert_eq!(b.bin(92.0).unwrap(), 4);
        assert_eq!(b.motor_input(61.2).unwrap(), 40);
        match b.bin(92.5) {
            Err(Error::SizeOutOfRange { side, limit_mm, .. }) => {
                assert_eq!((side, limit_mm), ("above", 92.0))
            }
            other => panic!("{other:?}"),
        }
        assert!(b.bin(f64::NAN).is_err());
        assert!(SizeBins::new(GraspMode::Power, 50.0, 40.0, [0; 5]).is_err());
    }
}
