//! Every sensing and glove type that loads from JSON: loaded, then asked
//! to compute on arbitrary numbers. Results are finite or errors; glove
//! commands stay inside their limits.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_fuzz::{assert_finite, case, load, number, numbers};
use phalanx_glove::{ArcsinBend, Command, HandMapping, LinearBend, ServoPwm, TendonFinger};
use phalanx_math::{Deg, Persist};
use phalanx_sensors::{
    Adc, ChannelCalibration, ChannelReading, FaultDetector, FaultSettings, FsrCalibration,
    GloveCalibration, GloveProcessor, LowPass, OneEuro, RateDivider, VoltageDivider,
};

fuzz_target!(|data: &[u8]| {
    let Some((kind, doc, xs)) = case(data) else {
        return;
    };
    let x = |i| number(&xs, i);
    match kind % 13 {
        0 => {
            if let Ok(c) = GloveCalibration::from_reader(doc) {
                let n = c.channels().len();
                if let Ok(mut p) = GloveProcessor::new(c, None, FaultSettings::default()) {
                    let mut out = vec![ChannelReading::default(); n];
                    p.process(&numbers(&xs, n), &mut out).unwrap();
                    assert_finite("bend", out.iter().map(|r| r.bend));
                }
            }
        }
        1 => {
            if let Some(mut f) = load::<LowPass>(doc) {
                assert_finite("low-pass", xs.iter().filter_map(|&v| f.update(v)));
            }
        }
        2 => {
            if let Some(mut f) = load::<OneEuro>(doc) {
                assert_finite("one euro", xs.iter().filter_map(|&v| f.update(v)));
            }
        }
        3 => {
            if let Some(mut d) = load::<RateDivider>(doc) {
                for _ in 0..1000 {
                    d.tick();
                }
            }
        }
        4 => {
            if let Some(d) = load::<VoltageDivider>(doc) {
                assert_finite(
                    "divider",
                    [d.volts(x(0)), d.sensor_ohms(x(1))].into_iter().flatten(),
                );
            }
        }
        5 => {
            if let Some(a) = load::<Adc>(doc) {
                let _ = a.counts(x(0));
                assert_finite("adc", a.volts(x(1).abs() as u32).ok());
            }
        }
        6 => {
            if let Some(f) = load::<FsrCalibration>(doc) {
                assert_finite("fsr", f.force(x(0)).ok().map(|r| r.newtons));
                assert_finite("fsr counts", f.counts_for_force(x(1)).ok());
            }
        }
        7 => {
            if let Some(s) = load::<FaultSettings>(doc) {
                if let Ok(mut d) = FaultDetector::new(s) {
                    for &v in &xs {
                        d.check(v, None);
                    }
                }
            }
        }
        8 => {
            if let Ok(mut m) = HandMapping::from_reader(doc) {
                let mut commands = vec![Command::default(); m.outputs().len()];
                let width = m.calibration().map_or(4, |c| c.channels().len());
                if m.apply(&numbers(&xs, width), &mut commands).is_ok() {
                    for (o, c) in m.outputs().iter().zip(&commands) {
                        let (lo, hi) = o.limits().electrical();
                        let v = c.value_in(o.unit());
                        assert!(v.is_finite() && lo <= v && v <= hi, "{}: {v}", o.name());
                    }
                }
            }
        }
        9 => {
            if let Some(p) = load::<ServoPwm>(doc) {
                let (lo, hi) = p.pulse_range_ms();
                let pulse = p.pulse_ms(Deg(x(0)));
                assert!(lo <= pulse && pulse <= hi, "{pulse}");
            }
        }
        10 => {
            if let Some(b) = load::<LinearBend>(doc) {
                assert_finite("linear bend", b.angle_deg(x(0)).ok());
            }
            if let Some(b) = load::<ArcsinBend>(doc) {
                assert_finite("arcsin bend", b.bend(x(0)).ok());
            }
        }
        11 => {
            if let Some(t) = load::<TendonFinger>(doc) {
                assert_finite("tendon", t.joints_deg(x(0)).ok().into_iter().flatten());
                assert_finite("tendon inverse", t.servo_deg_for(0, x(1)).ok());
            }
        }
        _ => {
            if let Some(c) = load::<ChannelCalibration>(doc) {
                assert_finite("normalised", c.normalise(x(0)).ok().map(|n| n.value));
            }
        }
    }
});
