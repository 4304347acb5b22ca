//! A simulated glove: every channel of a profile's glove sweeping between
//! the readings its mapping expects, so that a session, a console or a
//! hand can be tried without hardware.

use crate::{Error, Event, Frame, GloveFormat, GloveSource, Profile, Result, Stats};
use phalanx_glove::{BendModel, HandMapping, OutputSource};
use phalanx_math::check;
use std::f64::consts::TAU;
use std::time::{Duration, Instant};

/// Most frames per second a simulated glove plays.
pub const MAX_RATE: f64 = 10_000.0;

/// Shortest and longest open-close cycle, seconds: a shorter one aliases
/// at any glove rate, and the phase of a longer one barely moves.
pub const PERIOD_RANGE: (f64, f64) = (1e-3, 1e6);

/// A glove whose every channel sweeps between its flat and bent readings
/// in an open-close cycle, each channel 1/20 of a cycle after the one
/// before.
///
/// ```
/// use phalanx_io::{Profile, sim::SimulatedGlove};
/// let profile = Profile::load("inmoov")?;
/// let glove = SimulatedGlove::new(&profile, Some(&profile.mapping(None)?), 2.0)?;
/// let (mut volts, mut line) = ([0.0; 5], [0u8; 128]);
/// let n = glove.line_at(0.5, &mut volts, &mut line)?;
/// assert_eq!(std::str::from_utf8(&line[..n])?.split(',').count(), 5);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct SimulatedGlove {
    format: GloveFormat,
    /// Flat and bent reading per channel.
    ranges: Vec<(f64, f64)>,
    period_s: f64,
}

impl SimulatedGlove {
    /// The glove of `profile`, with readings spanning what `mapping`
    /// expects: its calibration's ranges, its linear models' bounds, or
    /// else `0..analog_max` of the profile's glove (`0..1` without one).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a period outside [`PERIOD_RANGE`]
    /// (NaN included); the profile's glove-format errors.
    pub fn new(profile: &Profile, mapping: Option<&HandMapping>, period_s: f64) -> Result<Self> {
        check::in_range(
            "period_s",
            period_s,
            PERIOD_RANGE,
            "seconds of one open-close cycle, 1e-3 to 1e6",
        )?;
        let format = profile.glove.format()?;
        let n = format.channels().len();
        let full = f64::from(profile.glove.analog_max.unwrap_or(1));
        let mut ranges = vec![(0.0, full); n];
        if let Some(m) = mapping {
            if let Some(c) = m.calibration().filter(|c| c.channels().len() == n) {
                for (r, ch) in ranges.iter_mut().zip(c.channels()) {
                    *r = ch.raw_range();
                }
            }
            for o in m.outputs() {
                if let OutputSource::Channel {
                    channel,
                    model: BendModel::Linear(l),
                } = o.source()
                    && let Some(r) = ranges.get_mut(*channel)
                {
                    *r = l.bounds();
                }
            }
        }
        Ok(Self {
            format,
            ranges,
            period_s,
        })
    }

    /// The readings at `t` seconds into `out` (one per channel; extra
    /// entries are left alone). A `t` that is not finite reads as 0.
    pub fn values_at(&self, t: f64, out: &mut [f64]) {
        let t = if t.is_finite() { t } else { 0.0 };
        for (k, (v, &(flat, bent))) in out.iter_mut().zip(&self.ranges).enumerate() {
            let phase = TAU * (t / self.period_s - k as f64 / 20.0);
            let s = 0.5 - 0.5 * phase.cos();
            *v = flat + (bent - flat) * s;
        }
    }

    /// The line at `t` seconds into `out`, its length returned; `values`
    /// (one per channel) holds the readings it encodes.
    ///
    /// # Errors
    ///
    /// [`Error::Wire`] for `values` of another length than the channels,
    /// or a line longer than `out`.
    pub fn line_at(&self, t: f64, values: &mut [f64], out: &mut [u8]) -> Result<usize> {
        self.values_at(t, values);
        Ok(self.format.encode(values, out)?)
    }

    /// The glove format.
    pub fn format(&self) -> &GloveFormat {
        &self.format
    }
}

/// `rate` if it is a glove's frames per second: in (0, [`MAX_RATE`]].
///
/// # Errors
///
/// [`Error::InvalidParameter`] naming `rate` otherwise (NaN included).
pub fn check_rate(rate: f64) -> Result<f64> {
    if rate > 0.0 && rate <= MAX_RATE {
        Ok(rate)
    } else {
        Err(Error::InvalidParameter {
            name: "rate",
            value: rate,
            reason: "frames per second in (0, 10000]",
        })
    }
}

/// A [`SimulatedGlove`] as a [`GloveSource`] in the process, at a rate of
/// the wall clock; frame `i` is the glove at `i / rate` seconds.
#[derive(Debug)]
pub struct SimulatedSource {
    glove: SimulatedGlove,
    rate: f64,
    started: Instant,
    stats: Stats,
}

impl SimulatedSource {
    /// `glove` at `rate` frames per second, from now.
    ///
    /// # Errors
    ///
    /// [`check_rate`]'s.
    pub fn new(glove: SimulatedGlove, rate: f64) -> Result<Self> {
        Ok(Self {
            glove,
            rate: check_rate(rate)?,
            started: Instant::now(),
            stats: Stats::default(),
        })
    }
}

impl GloveSource for SimulatedSource {
    fn channels(&self) -> &[String] {
        self.glove.format().channels()
    }

    /// The next frame when it is due; `Idle` after 5 ms of waiting for it.
    fn next_event(&mut self, frame: &mut Frame) -> Result<Event> {
        let t = self.stats.frames as f64 / self.rate;
        let due = self.started + Duration::from_secs_f64(t);
        let now = Instant::now();
        if due > now {
            std::thread::sleep((due - now).min(Duration::from_millis(5)));
            if due > Instant::now() {
                return Ok(Event::Idle);
            }
        }
        frame
            .values
            .resize(self.glove.format().channels().len(), 0.0);
        self.glove.values_at(t, &mut frame.values);
        frame.time = Duration::from_secs_f64(t);
        self.stats.frames += 1;
        Ok(Event::Frame)
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_simulated_inmoov_glove_sweeps_table_3_3_bounds() {
        let p = Profile::load("inmoov").unwrap();
        let m = p.mapping(None).unwrap();
        let g = SimulatedGlove::new(&p, Some(&m), 2.0).unwrap();
        let mut v = [0.0; 5];
        let mut line = [0u8; 256];
        // At t = 0 the thumb is flat; half a period later it is bent: the
        // calibrated 0.620 V and 0.360 V of Table 3.3 of the InMoov thesis.
        let n = g.line_at(0.0, &mut v, &mut line).unwrap();
        let text = std::str::from_utf8(&line[..n]).unwrap();
        assert_eq!(text.split(',').count(), 5, "{text}");
        let mut back = [0.0; 5];
        g.format().decode(&line[..n], &mut back).unwrap();
        assert_eq!(back, v);
        assert!((v[0] - 0.620).abs() < 1e-12, "{v:?}");
        g.values_at(1.0, &mut v);
        assert!((v[0] - 0.360).abs() < 1e-12, "{v:?}");
        // A time that is not finite reads as 0.
        g.values_at(f64::NAN, &mut v);
        assert!((v[0] - 0.620).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn the_simulated_lucidglove_stays_inside_its_analog_range() {
        let p = Profile::load("lucidgloves").unwrap();
        let m = p.mapping(None).unwrap();
        let g = SimulatedGlove::new(&p, Some(&m), 2.0).unwrap();
        let mut v = [0.0; 5];
        let mut line = [0u8; 256];
        let mut top: f64 = 0.0;
        for k in 0..200 {
            let n = g.line_at(f64::from(k) * 0.013, &mut v, &mut line).unwrap();
            assert!(line[..n].starts_with(b"A"));
            assert!(v.iter().all(|&x| (0.0..=4095.0).contains(&x)));
            top = top.max(v[0]);
        }
        assert!(top > 4000.0, "{top}");
        for bad in [0.0, 1e-4, 2e6, f64::NAN, f64::INFINITY, -1.0] {
            assert!(matches!(
                SimulatedGlove::new(&p, None, bad),
                Err(Error::InvalidParameter {
                    name: "period_s",
                    ..
                })
            ));
        }
    }

    #[test]
    fn rates_outside_what_a_glove_sends_are_refused() {
        for bad in [0.0, -5.0, f64::NAN, 1e9, f64::INFINITY] {
            assert!(matches!(
                check_rate(bad),
                Err(Error::InvalidParameter { name: "rate", .. })
            ));
        }
        assert_eq!(check_rate(MAX_RATE).unwrap(), MAX_RATE);
    }

    #[test]
    fn the_source_plays_frames_at_its_rate() {
        let p = Profile::load("inmoov").unwrap();
        let g = SimulatedGlove::new(&p, Some(&p.mapping(None).unwrap()), 2.0).unwrap();
        let mut source = SimulatedSource::new(g, 1000.0).unwrap();
        assert_eq!(source.channels().len(), 5);
        let mut frame = Frame::default();
        let mut times = Vec::new();
        for _ in 0..10_000 {
            if source.next_event(&mut frame).unwrap() == Event::Frame {
                times.push(frame.time);
                if times.len() == 3 {
                    break;
                }
            }
        }
        assert_eq!(times, [0, 1, 2].map(Duration::from_millis).to_vec());
        assert_eq!(source.stats().frames, 3);
        assert!((frame.values[0] - 0.620).abs() < 1e-3, "{:?}", frame.values);
    }
}
