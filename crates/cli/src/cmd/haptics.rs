//! Force feedback to an OpenGloves glove, shared by `phalanx map
//! --haptics` and `phalanx teleop operator --haptics`: each finger's
//! contact through the glove-feedback law to one force line per frame on
//! the glove's own port; and the simulated object of `--touch-at`.

use anyhow::{Result, bail};
use phalanx::control::{Contact, HapticLaw, presets::glove_feedback};
use phalanx::glove::HandMapping;
use phalanx::io::wire::alpha::{FORCE_MAX, Feedback};
use phalanx::io::{GloveSource, LivePipeline};
use phalanx::math::{Hand, Order};
use std::time::Instant;

/// The position error past a simulated object at which a finger counts
/// as fully held, degrees.
const TOUCH_FULL_DEG: f64 = 20.0;

/// Refuses a `--touch-at` angle that is not finite or beyond a turn.
pub(crate) fn check_touch(deg: f64) -> Result<()> {
    if !(deg.is_finite() && (-360.0..=360.0).contains(&deg)) {
        bail!("--touch-at {deg}: an angle within ±360°");
    }
    Ok(())
}

/// Which output bends each finger.
pub(crate) fn curl_outputs(mapping: &HandMapping) -> Hand<Option<usize>> {
    Hand::from_fn(|f| mapping.curl_output(f))
}

/// Each finger's contact with a simulated object at `touch_at` degrees,
/// given the commands (degrees per output): how far the finger's command
/// goes past it, fully held [`TOUCH_FULL_DEG`] past. Absent without an
/// object, or for a finger that no output bends.
pub(crate) fn touch_contacts(
    curl: &Hand<Option<usize>>,
    touch_at: Option<f64>,
    degrees: &[f64],
) -> Hand<Contact> {
    Hand::from_fn(|f| match (touch_at, curl[f].and_then(|k| degrees.get(k))) {
        (Some(object), Some(&deg)) => Contact::from_servo(
            deg.to_radians(),
            Some(deg.min(object).to_radians()),
            TOUCH_FULL_DEG.to_radians(),
        ),
        _ => Contact::Absent,
    })
}

/// The law, the glove's line buffer and what was sent.
pub(crate) struct Haptics {
    law: HapticLaw,
    curl: Hand<Option<usize>>,
    buf: [u8; 64],
    lines: u64,
    peak: [u16; 5],
}

impl Haptics {
    /// Force feedback for the glove of `pipeline`, the law's clock
    /// counting from `started`; refused for a glove without force lines.
    pub(crate) fn new(pipeline: &LivePipeline, started: Instant) -> Result<Self> {
        if pipeline.format().name() != "opengloves" {
            bail!(
                "--haptics sends OpenGloves alpha force lines; this glove's encoding is {}",
                pipeline.format().name()
            );
        }
        Ok(Self {
            law: glove_feedback::haptic_law(FORCE_MAX, started.elapsed().as_secs_f64())?,
            curl: curl_outputs(pipeline.mapping()),
            buf: [0; 64],
            lines: 0,
            peak: [0; 5],
        })
    }

    /// The simulated object's contacts at the commands (degrees).
    pub(crate) fn touch(&self, touch_at: Option<f64>, degrees: &[f64]) -> Hand<Contact> {
        touch_contacts(&self.curl, touch_at, degrees)
    }

    /// Advances the law to `now` (s) with `contacts` (`None`: none new)
    /// and sends the force line on the glove's port.
    pub(crate) fn send(
        &mut self,
        source: &mut dyn GloveSource,
        now: f64,
        contacts: Option<&Hand<Contact>>,
    ) -> Result<()> {
        let forces = self
            .law
            .update(now, contacts)
            .into_order(Order::ThumbToLittle);
        let n = Feedback::Force(forces).encode(&mut self.buf)?;
        source.send(&self.buf[..n])?;
        self.lines += 1;
        for (peak, force) in self.peak.iter_mut().zip(forces) {
            *peak = (*peak).max(force);
        }
        Ok(())
    }

    /// Lines sent and the largest force per finger, for a run's summary.
    pub(crate) fn summary(&self) -> serde_json::Value {
        serde_json::json!({ "lines": self.lines, "peak": self.peak })
    }
}
