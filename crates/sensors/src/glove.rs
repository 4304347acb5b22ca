//! Multi-channel gloves: a layout of named channels, a calibration session
//! that records one recording and is frozen by `confirm`, and a processor
//! that filters, normalises and health-checks a frame at a time.

use crate::calibration::{ChannelCalibration, Direction, Normalised, RangeStatus};
use crate::error::{Error, Result};
use crate::fault::{FaultDetector, FaultSettings, Health};
use crate::filter::LowPass;
use phalanx_math::check;

/// How one channel is read and normalised; loaded through the checks of
/// [`ChannelSpec::new`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "SpecData", into = "SpecData"))]
pub struct ChannelSpec {
    name: String,
    full_scale: f64,
    direction: Direction,
    min_range: f64,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    ChannelSpec as SpecData {
        name: String,
        full_scale: f64,
        direction: Direction,
        min_range: f64,
    }
    load(d) => Self::new(d.name, d.full_scale, d.direction, d.min_range);
    save;
}

impl ChannelSpec {
    /// A channel spec.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `full_scale` and `min_range` are
    /// positive and finite.
    pub fn new(
        name: impl Into<String>,
        full_scale: f64,
        direction: Direction,
        min_range: f64,
    ) -> Result<Self> {
        Ok(Self {
            name: name.into(),
            full_scale: check::positive("full_scale", full_scale)?,
            direction,
            min_range: check::positive("min_range", min_range)?,
        })
    }

    /// A spec from the presets' constants, which the preset tests check.
    pub(crate) fn preset(
        name: &str,
        full_scale: f64,
        direction: Direction,
        min_range: f64,
    ) -> Self {
        Self {
            name: name.to_string(),
            full_scale,
            direction,
            min_range,
        }
    }

    /// Channel name, used in errors and reports.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The `Max` of Eq. (1) of the TELESAR V paper: the bend reported
    /// at full flexion.
    pub fn full_scale(&self) -> f64 {
        self.full_scale
    }

    /// Which way the raw value moves with flexion.
    pub fn direction(&self) -> Direction {
        self.direction
    }

    /// Smallest recorded range (raw units) that counts as the sensor having
    /// moved during calibration.
    pub fn min_range(&self) -> f64 {
        self.min_range
    }
}

/// The channels of a glove, in frame order (each spec checked when built
/// or loaded).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GloveLayout {
    channels: Vec<ChannelSpec>,
}

impl GloveLayout {
    /// A layout of these channels, in frame order.
    pub fn new(channels: Vec<ChannelSpec>) -> Self {
        Self { channels }
    }

    /// One spec per channel, in frame order.
    pub fn channels(&self) -> &[ChannelSpec] {
        &self.channels
    }

    /// Number of channels.
    pub fn len(&self) -> usize {
        self.channels.len()
    }

    /// True when the layout has no channels.
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }

    /// Starts recording a calibration for this glove.
    pub fn start_calibration(&self) -> CalibrationSession {
        CalibrationSession {
            layout: self.clone(),
            min: vec![f64::INFINITY; self.len()],
            max: vec![f64::NEG_INFINITY; self.len()],
            frames: 0,
        }
    }
}

/// A calibration being recorded: the user moves every finger through its
/// range, the session tracks each channel's min and max, and `confirm`
/// freezes them (section 2.1 of the TELESAR V paper).
///
/// ```
/// use phalanx_sensors::presets;
/// let layout = presets::extra_fingers::glove();
/// let mut session = layout.start_calibration();
/// session.record(&[700.0, 650.0, 690.0])?; // flat
/// session.record(&[560.0, 540.0, 560.0])?; // fist
/// let calibration = session.confirm()?;
/// assert_eq!(calibration.channels()[0].raw_range(), (560.0, 700.0));
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationSession {
    layout: GloveLayout,
    min: Vec<f64>,
    max: Vec<f64>,
    frames: usize,
}

impl CalibrationSession {
    /// Records one frame.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for a frame of the wrong length, and
    /// [`Error::NonFinite`] naming the channel for a NaN or infinite value;
    /// such a frame is not recorded.
    pub fn record(&mut self, frame: &[f64]) -> Result<()> {
        check::same_len("channels", self.layout.len(), frame.len())?;
        check::all_finite("calibration frame", frame)?;
        for ((lo, hi), &v) in self.min.iter_mut().zip(&mut self.max).zip(frame) {
            *lo = lo.min(v);
            *hi = hi.max(v);
        }
        self.frames += 1;
        Ok(())
    }

    /// Frames recorded so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Freezes the recorded ranges into a calibration.
    ///
    /// # Errors
    ///
    /// [`Error::NoSamples`] before any frame, and [`Error::NeverMoved`]
    /// naming the first channel whose range is below its `min_range`.
    pub fn confirm(self) -> Result<GloveCalibration> {
        if self.frames == 0 {
            return Err(Error::NoSamples);
        }
        let channels = self
            .layout
            .channels
            .iter()
            .zip(self.min.iter().zip(&self.max))
            .map(|(spec, (&lo, &hi))| {
                // `min_range` is positive and finite (checked by the spec);
                // an overflowing span is refused by the calibration below.
                if hi - lo < spec.min_range {
                    return Err(Error::NeverMoved {
                        channel: spec.name.clone(),
                        range: hi - lo,
                        threshold: spec.min_range,
                    });
                }
                ChannelCalibration::new(spec.name.clone(), lo, hi, spec.full_scale, spec.direction)
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(GloveCalibration {
            layout: self.layout,
            channels,
        })
    }
}

/// The frozen calibration of a whole glove; saved and loaded through
/// [`phalanx_math::Persist`] as versioned JSON, checked on load as
/// [`GloveCalibration::from_channels`] checks.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "CalibrationData"))]
pub struct GloveCalibration {
    layout: GloveLayout,
    channels: Vec<ChannelCalibration>,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    GloveCalibration as CalibrationData {
        layout: GloveLayout,
        channels: Vec<ChannelCalibration>,
    }
    load(d) => Self::from_channels(d.layout, d.channels);
}

#[cfg(feature = "serde")]
impl phalanx_math::JsonFormat for GloveCalibration {
    const FORMAT: &'static str = "phalanx-sensors/GloveCalibration";
    const VERSION: u32 = 1;
}

impl GloveCalibration {
    /// A calibration from known per-channel calibrations, for example the
    /// tabulated bounds of a paper.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] unless there is one calibration per channel,
    /// [`Error::LayoutMismatch`] unless each has the name, full scale and
    /// direction of its channel spec.
    pub fn from_channels(layout: GloveLayout, channels: Vec<ChannelCalibration>) -> Result<Self> {
        check::same_len("channels", layout.len(), channels.len())?;
        if let Some(spec) = layout.channels.iter().zip(&channels).find_map(|(spec, c)| {
            let same = spec.name == c.channel()
                && spec.full_scale == c.full_scale()
                && spec.direction == c.direction();
            (!same).then_some(spec)
        }) {
            return Err(Error::LayoutMismatch {
                channel: spec.name.clone(),
            });
        }
        Ok(Self { layout, channels })
    }

    /// The glove layout.
    pub fn layout(&self) -> &GloveLayout {
        &self.layout
    }

    /// Per-channel calibrations, in frame order.
    pub fn channels(&self) -> &[ChannelCalibration] {
        &self.channels
    }

    /// A new session to recalibrate the same glove.
    pub fn recalibrate(&self) -> CalibrationSession {
        self.layout.start_calibration()
    }
}

/// What the processor reports for one channel of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChannelReading {
    /// Normalised bend in `[0, full_scale]`. For a NaN or infinite input,
    /// or an uncalibrated channel, the last valid bend (0 before the first),
    /// with the fault set in `health`.
    pub bend: f64,
    /// Where the filtered raw value lay relative to the calibrated range.
    pub range: RangeStatus,
    /// Fault flags of this sample.
    pub health: Health,
}

/// Filter, normalise and health-check whole frames, allocation-free.
///
/// ```
/// use phalanx_sensors::{presets, ChannelReading, FaultSettings, GloveProcessor};
/// let calibration = presets::inmoov::actual_calibration();
/// let mut glove = GloveProcessor::new(calibration, None, FaultSettings::default())?;
/// let mut out = [ChannelReading::default(); 5];
/// glove.process(&[0.503, 0.651, 0.617, 0.634, f64::NAN], &mut out)?;
/// assert!((out[0].bend - 0.5).abs() < 1e-9);   // thumb half bent
/// assert!(out[4].health.non_finite);            // pinky signal lost
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct GloveProcessor {
    calibration: GloveCalibration,
    filters: Option<Vec<LowPass>>,
    detectors: Vec<FaultDetector>,
    last: Vec<f64>,
}

impl GloveProcessor {
    /// A processor for a calibrated glove; `low_pass` is an optional
    /// filter `(cutoff_hz, sample_hz)` applied to every raw channel before
    /// normalising.
    ///
    /// # Errors
    ///
    /// Invalid filter or fault settings.
    pub fn new(
        calibration: GloveCalibration,
        low_pass: Option<(f64, f64)>,
        faults: FaultSettings,
    ) -> Result<Self> {
        let n = calibration.channels.len();
        let filters = match low_pass {
            Some((cutoff, rate)) => Some(vec![LowPass::new(cutoff, rate)?; n]),
            None => None,
        };
        Ok(Self {
            detectors: vec![FaultDetector::new(faults)?; n],
            filters,
            last: vec![0.0; n],
            calibration,
        })
    }

    /// The calibration in use.
    pub fn calibration(&self) -> &GloveCalibration {
        &self.calibration
    }

    /// Replaces the calibration (after a recalibration), keeping filters.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if the new calibration has another number of
    /// channels.
    pub fn set_calibration(&mut self, calibration: GloveCalibration) -> Result<()> {
        check::same_len("channels", self.last.len(), calibration.channels.len())?;
        self.calibration = calibration;
        Ok(())
    }

    /// Processes one frame of raw readings into `out`.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if `raw` or `out` does not have one entry per
    /// channel. Bad values never fail the frame: they are reported per
    /// channel in [`ChannelReading::health`].
    pub fn process(&mut self, raw: &[f64], out: &mut [ChannelReading]) -> Result<()> {
        self.process_with(None, raw, out)
    }

    /// Processes one frame taken at `time_s` seconds (any origin, rising),
    /// as a serial stream delivers them with jitter: the filters use the
    /// time since the last frame ([`LowPass::update_at`]) and the stuck
    /// check counts seconds ([`FaultDetector::check_at`]).
    ///
    /// # Errors
    ///
    /// As [`GloveProcessor::process`].
    pub fn process_at(
        &mut self,
        time_s: f64,
        raw: &[f64],
        out: &mut [ChannelReading],
    ) -> Result<()> {
        self.process_with(Some(time_s), raw, out)
    }

    fn process_with(
        &mut self,
        time_s: Option<f64>,
        raw: &[f64],
        out: &mut [ChannelReading],
    ) -> Result<()> {
        let n = self.last.len();
        for len in [raw.len(), out.len()] {
            check::same_len("channels", n, len)?;
        }
        for i in 0..n {
            let calibration = &self.calibration.channels[i];
            let (mut health, filtered) = match time_s {
                Some(t) => (
                    self.detectors[i].check_at(t, raw[i], Some(calibration)),
                    self.filters
                        .as_mut()
                        .and_then(|f| f[i].update_at(t, raw[i])),
                ),
                None => (
                    self.detectors[i].check(raw[i], Some(calibration)),
                    self.filters.as_mut().and_then(|f| f[i].update(raw[i])),
                ),
            };
            let x = filtered.unwrap_or(raw[i]);
            let reading = match calibration.normalise(x) {
                Ok(Normalised { value, range }) => {
                    self.last[i] = value;
                    ChannelReading {
                        bend: value,
                        range,
                        health,
                    }
                }
                Err(_) => {
                    // Non-finite (before the filter has seen a good sample),
                    // or refused by an `Error` range policy.
                    health.non_finite |= !x.is_finite();
                    health.out_of_range |= x.is_finite();
                    ChannelReading {
                        bend: self.last[i],
                        range: calibration.range_status(x),
                        health,
                    }
                }
            };
            out[i] = reading;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn session_errors() {
        let layout = presets::extra_fingers::glove();
        assert!(matches!(
            layout.start_calibration().confirm(),
            Err(Error::NoSamples)
        ));
        let mut s = layout.start_calibration();
        assert!(matches!(
            s.record(&[1.0, 2.0]),
            Err(Error::LengthMismatch {
                expected: 3,
                got: 2,
                ..
            })
        ));
        assert!(matches!(
            s.record(&[1.0, f64::NAN, 2.0]),
            Err(Error::NonFinite { index: 1, .. })
        ));
        s.record(&[700.0, 650.0, 690.0]).unwrap();
        s.record(&[560.0, 648.0, 560.0]).unwrap();
        assert!(matches!(
            s.confirm(),
            Err(Error::NeverMoved { ref channel, .. }) if channel == "x2 index"
        ));
    }

    #[test]
    fn recalibration_replaces_ranges() {
        let layout = presets::extra_fingers::glove();
        let mut s = layout.start_calibration();
        s.record(&[700.0, 650.0, 690.0]).unwrap();
        s.record(&[560.0, 540.0, 560.0]).unwrap();
        let first = s.confirm().unwrap();
        let mut again = first.recalibrate();
        again.record(&[720.0, 660.0, 700.0]).unwrap();
        again.record(&[580.0, 550.0, 570.0]).unwrap();
        let second = again.confirm().unwrap();
        assert_eq!(second.channels()[0].raw_range(), (580.0, 720.0));
        let mut p = GloveProcessor::new(first, None, FaultSettings::default()).unwrap();
        p.set_calibration(second).unwrap();
        let mut out = [ChannelReading::default(); 3];
        p.process(&[720.0, 660.0, 700.0], &mut out).unwrap();
        assert!(out.iter().all(|r| r.bend == 0.0 && r.health.is_ok()));
    }

    #[test]
    fn timed_frames_filter_by_their_times() {
        let new = || {
            let faults = FaultSettings {
                stuck_seconds: 1.0,
                ..FaultSettings::default()
            };
            GloveProcessor::new(
                presets::inmoov::actual_calibration(),
                Some((5.0, 50.0)),
                faults,
            )
            .unwrap()
        };
        let (mut timed, mut counted) = (new(), new());
        let (mut a, mut b) = (
            [ChannelReading::default(); 5],
            [ChannelReading::default(); 5],
        );
        let open = [0.651, 0.402, 0.388, 0.397, 0.440];
        let bent = [0.503, 0.536, 0.467, 0.482, 0.402];
        // On a regular 50 Hz clock the timed path gives the counted one.
        for k in 0..5 {
            let frame = if k == 0 { open } else { bent };
            timed
                .process_at(f64::from(k) * 0.02, &frame, &mut a)
                .unwrap();
            counted.process(&frame, &mut b).unwrap();
            for (x, y) in a.iter().zip(&b) {
                assert_relative_eq!(x.bend, y.bend, epsilon = 1e-9);
            }
        }
        // A frame two seconds late reaches the bent reading, and the
        // unchanged channels are stuck by time, not by frame count.
        timed.process_at(2.08, &bent, &mut a).unwrap();
        assert_relative_eq!(a[1].bend, 0.5, epsilon = 1e-6);
        assert!(a.iter().all(|r| r.health.stuck));
        assert!(b.iter().all(|r| !r.health.stuck));
    }

    #[test]
    fn nan_holds_last_bend() {
        let mut p = GloveProcessor::new(
            presets::inmoov::actual_calibration(),
            Some((5.0, 50.0)),
            FaultSettings::default(),
        )
        .unwrap();
        let mut out = [ChannelReading::default(); 5];
        p.process(&[0.503, 0.536, 0.467, 0.482, 0.402], &mut out)
            .unwrap();
        let before = out[1].bend;
        assert_relative_eq!(before, 0.5, epsilon = 1e-9);
        p.process(&[0.503, f64::NAN, 0.467, 0.482, 0.402], &mut out)
            .unwrap();
        assert!(out[1].health.non_finite);
        assert_eq!(out[1].bend, before);
    }

    #[cfg(feature = "serde")]
    #[test]
    fn json_round_trip_is_exact_and_versioned() {
        use phalanx_math::{Error as FileError, JsonFormat, Persist};
        let c = presets::inmoov::calibrated_calibration();
        let json = c.to_json().unwrap();
        assert_eq!(GloveCalibration::from_json(&json).unwrap(), c);
        let future = json.replace("\"format_version\": 1", "\"format_version\": 2");
        assert!(matches!(
            GloveCalibration::from_json(&future),
            Err(FileError::FormatVersion { found: 2, .. })
        ));
        let broken = json.replacen("0.62", "0.1", 1); // thumb flat below its bent bound
        assert!(matches!(
            GloveCalibration::from_json(&broken),
            Err(FileError::Parse(ref m)) if m.contains("degenerate")
        ));
        // Through a file, bit for bit.
        let path = std::env::temp_dir().join(format!("phalanx-cal-{}.json", std::process::id()));
        c.save(&path).unwrap();
        assert_eq!(GloveCalibration::load(&path).unwrap(), c);
        std::fs::remove_file(&path).unwrap();
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]
        #[test]
        fn bend_in_range_and_nan_never_silent(
            frame in proptest::collection::vec(
                prop_oneof![
                    -10.0..10.0f64,
                    Just(f64::NAN),
                    Just(f64::INFINITY),
                    Just(f64::NEG_INFINITY),
                    proptest::num::f64::ANY,
                ],
                5,
            ),
        ) {
            let mut p = GloveProcessor::new(presets::inmoov::calibrated_calibration(), None, FaultSettings::default()).unwrap();
            let mut out = [ChannelReading::default(); 5];
            p.process(&frame, &mut out).unwrap();
            for ((r, x), c) in out.iter().zip(&frame).zip(p.calibration().channels()) {
                prop_assert!(r.bend.is_finite());
                prop_assert!((0.0..=c.full_scale()).contains(&r.bend));
                prop_assert_eq!(r.health.non_finite, !x.is_finite());
            }
        }

        #[cfg(feature = "serde")]
        #[test]
        fn save_load_is_exact(lo in -5.0..5.0f64, span in 1e-3..5.0f64, full in 1e-3..200.0f64) {
            let layout = GloveLayout { channels: vec![ChannelSpec::new("c", full, Direction::Rising, 1e-4).unwrap()] };
            let c = GloveCalibration::from_channels(
                layout,
                vec![ChannelCalibration::new("c", lo, lo + span, full, Direction::Rising).unwrap()],
            ).unwrap();
            use phalanx_math::JsonFormat;
            prop_assert_eq!(GloveCalibration::from_json(&c.to_json().unwrap()).unwrap(), c);
        }
    }
}
