//! Every controller that loads from JSON: loaded, then stepped through
//! arbitrary samples. Outputs stay finite and inside their limits.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_control::{
    FingerMotors, HandMotors, Pid, PositionHold, RateLimiter, SlipCompensator, SlipDetector,
};
use phalanx_fuzz::{case, load, number};
use phalanx_math::{Finger, Hand, Rad};

fuzz_target!(|data: &[u8]| {
    let Some((kind, doc, xs)) = case(data) else {
        return;
    };
    let x = |i| number(&xs, i);
    match kind % 5 {
        0 => {
            if let Some(mut pid) = load::<Pid>(doc) {
                let (lo, hi) = pid.gains().output;
                for k in 0..xs.len() {
                    let u = pid.update(x(k), x(k + 1), x(k + 2));
                    assert!(u.is_finite() && lo <= u && u <= hi, "{u}");
                }
            }
        }
        1 => {
            if let Some(mut r) = load::<RateLimiter>(doc) {
                for k in 0..xs.len() {
                    assert!(r.update(x(k), x(k + 1)).is_finite());
                }
            }
        }
        2 => {
            if let Some(mut h) = load::<PositionHold>(doc) {
                for k in 0..xs.len() {
                    h.update(x(k), x(k + 1), x(k + 2));
                }
            }
        }
        3 => {
            if let Some(mut d) = load::<SlipDetector>(doc) {
                for &v in &xs {
                    if let Some(dx) = d.update(v) {
                        assert!(dx.is_finite());
                    }
                }
            }
        }
        _ => {
            if let Some(mut c) = load::<SlipCompensator>(doc) {
                let mut motors: HandMotors<Rad> = Hand::from_fn(|f| FingerMotors {
                    bend: Rad(x(2 * f as usize)),
                    lateral: Rad(x(2 * f as usize + 1)),
                });
                for k in 0..xs.len() {
                    c.update(x(k), &mut motors);
                    for f in Finger::ALL {
                        let m = c.motors()[f];
                        assert!(m.bend.limits.contains(motors[f].bend));
                        assert!(m.lateral.limits.contains(motors[f].lateral));
                    }
                }
            }
        }
    }
});
