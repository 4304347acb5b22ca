//! A grasp prediction of the InMoov knowledge base (Appendix C of
//! the InMoov thesis, index first) driven through the glove
//! mapping's servo outputs (thumb first): every finger's servo receives
//! that finger's angle, whatever order each side lists its fingers in.

#![allow(clippy::unwrap_used)]

use phalanx::glove::Fault;
use phalanx::prelude::*;
use proptest::prelude::*;

#[test]
fn each_finger_servo_gets_its_own_predicted_angle() {
    let kb = presets::inmoov::knowledge_base();
    let knn = KnnGrasp::new(&kb, 1).unwrap();
    let hand = presets::inmoov::mapping();
    // The apple record of Appendix C: 109, 140, 91, 0, 43 (index .. thumb).
    let apple = kb.records().iter().find(|r| r.label == "G-apple").unwrap();
    let prediction = knn.predict(&apple.object).unwrap();
    assert_eq!(prediction.angles, apple.pattern);

    let mut commands = [Command::default(); 5];
    let report = hand
        .command_fingers(&prediction.angles, &mut commands)
        .unwrap();
    assert_eq!(report.faults, 0);
    let expected = [
        (Finger::Thumb, "thumb servo", 43.0),
        (Finger::Index, "index servo", 109.0),
        (Finger::Middle, "middle servo", 140.0),
        (Finger::Ring, "ring servo", 91.0),
        (Finger::Little, "little servo", 0.0),
    ];
    let pwm = phalanx::glove::presets::inmoov::servo_pwm();
    for (finger, name, angle) in expected {
        let k = hand.finger_output(finger).unwrap();
        assert_eq!(hand.outputs()[k].name(), name);
        assert_eq!(commands[k].deg(), Deg(angle), "{name}");
        assert_eq!(
            commands[k].pulse_us,
            Some(1000.0 * pwm.pulse_ms(Deg(angle))),
            "{name}"
        );
    }
    // The glove's frame order is thumb first, the appendix's index first:
    // the output that moves the thumb is the first, and it got 43°, not 109°.
    assert_eq!(hand.finger_output(Finger::Thumb), Some(0));
    assert_eq!(commands[0].deg(), Deg(43.0));
}

#[test]
fn targets_past_the_limits_are_clamped_and_nan_is_safe() {
    let hand = presets::inmoov::mapping();
    let limits = presets::inmoov::servo_limits();
    let mut targets = Hand::splat(Deg(170.0));
    targets.ring = Deg(f64::NAN);
    let mut commands = [Command::default(); 5];
    let report = hand.command_fingers(&targets, &mut commands).unwrap();
    assert_eq!(report.faults, 1);
    for (finger, l) in limits.iter() {
        let c = commands[hand.finger_output(finger).unwrap()];
        if finger == Finger::Ring {
            assert_eq!((c.deg(), c.fault), (Deg(0.0), Some(Fault::NonFinite)));
        } else {
            assert_eq!(c.deg(), Deg(170f64.min(l.electrical().1.0)), "{finger}");
        }
    }
    // Radians reach a degree servo converted, not read as degrees.
    let quarter = Hand::splat(Rad(std::f64::consts::FRAC_PI_4));
    hand.command_fingers(&quarter, &mut commands).unwrap();
    for c in &commands {
        assert!((c.deg().0 - 45.0).abs() < 1e-12);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]
    #[test]
    fn finger_targets_stay_inside_the_servo_limits(
        values in proptest::array::uniform5(proptest::num::f64::ANY)
    ) {
        let hand = presets::inmoov::mapping();
        let limits = presets::inmoov::servo_limits();
        let targets = Hand::from_order(Order::ThumbToLittle, values).map(Deg);
        let mut commands = [Command::default(); 5];
        hand.command_fingers(&targets, &mut commands).unwrap();
        for (finger, l) in limits.iter() {
            let c = commands[hand.finger_output(finger).unwrap()];
            prop_assert!(l.contains(c.deg()), "{finger}: {:?}", c.deg());
            let p = c.pulse_us.unwrap();
            prop_assert!((500.0..=2000.0).contains(&p));
        }
    }
}
