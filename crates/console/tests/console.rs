//! The console's promises: commands inside the limits whatever the page
//! sends, no jump on a hand-over, an emergency stop that holds, strict
//! messages, the calibration flow of the TELESAR V paper and profiles that round-trip.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use approx::assert_relative_eq;
use phalanx_console::calibration::{PoseRecorder, RangeRecorder, apply_ranges, ok_sign_fit};
use phalanx_console::{
    Console, Error, GloveLink, Hello, MAX_MESSAGE_BYTES, Mode, ProfileStore, Request, Settings,
    Snapshot, Step,
};
use phalanx_glove::{ArcsinBend, BendModel, Command, OutputSource, presets};
use phalanx_grasp::{GraspPredictor, KnnGrasp};
use phalanx_io::wire::Delimited;
use phalanx_io::{GloveFormat, LivePipeline};
use proptest::prelude::*;

const INMOOV: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];

fn inmoov() -> Console {
    let format = GloveFormat::delimited(Delimited::COMMA, &INMOOV).unwrap();
    let pipeline = LivePipeline::new(format, presets::inmoov::mapping()).unwrap();
    Console::new(pipeline, Vec::new(), Settings::default())
        .unwrap()
        .with_knowledge_base(phalanx_grasp::presets::inmoov::knowledge_base())
        .unwrap()
}

fn telesar_channels() -> Vec<String> {
    (1..=14).map(|k| format!("s{k}")).collect()
}

fn telesar(ok_angles: Vec<(usize, f64)>) -> Console {
    let names = telesar_channels();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let format = GloveFormat::delimited(Delimited::COMMA, &names).unwrap();
    let pipeline = LivePipeline::new(format, presets::telesar::mapping()).unwrap();
    Console::new(pipeline, ok_angles, Settings::default()).unwrap()
}

fn send(console: &mut Console, text: &str) -> Result<(), Error> {
    console.handle(&Request::parse(text)?).map(|_| ())
}

fn values(console: &Console) -> Vec<f64> {
    let outputs = console.pipeline().mapping().outputs();
    console
        .commands()
        .iter()
        .zip(outputs)
        .map(|(c, o)| c.value_in(o.unit()))
        .collect()
}

/// No output moved from `before` by more than `share` of its range.
fn assert_within_share(console: &Console, before: &[f64], share: f64) {
    let outputs = console.pipeline().mapping().outputs();
    for ((a, b), o) in before.iter().zip(values(console)).zip(outputs) {
        let (lo, hi) = o.limits().electrical();
        assert!(
            (a - b).abs() <= (hi - lo) * share + 1e-9,
            "{}: {a} → {b}",
            o.name()
        );
    }
}

/// Every command inside its output's electrical limits, pulses inside the
/// servo's.
fn inside_limits(console: &Console) -> Result<(), String> {
    let mapping = console.pipeline().mapping();
    for (c, o) in console.commands().iter().zip(mapping.outputs()) {
        let (lo, hi) = o.limits().electrical();
        let v = c.value_in(o.unit());
        if !(lo..=hi).contains(&v) {
            return Err(format!("{}: {v} outside [{lo}, {hi}]", o.name()));
        }
    }
    for (p, (lo, hi)) in console
        .pulses_us()
        .iter()
        .zip(console.pipeline().pulse_limits_us())
    {
        // Whole µs limits are rounded from the exact ones.
        if !(f64::from(*lo) - 0.5..=f64::from(*hi) + 0.5).contains(p) {
            return Err(format!("pulse {p} outside [{lo}, {hi}]"));
        }
    }
    Ok(())
}

#[test]
fn before_any_frame_the_hand_is_at_its_safe_values() {
    let console = inmoov();
    let mapping = console.pipeline().mapping();
    for (c, o) in console.commands().iter().zip(mapping.outputs()) {
        assert_eq!(c.value_in(o.unit()), o.safe(), "{}", o.name());
        assert!(c.pulse_us.is_some());
    }
    assert_eq!(console.glove(), GloveLink::Waiting);
    assert!(console.pulses_us().iter().all(|p| p.is_finite()));
}

#[test]
fn a_mode_switch_hands_over_at_the_configured_rate() {
    let mut c = inmoov();
    // The glove closes the hand (bent readings of Table 3.3).
    let fist = [0.36, 0.44, 0.30, 0.40, 0.30];
    c.glove_frame(&fist).unwrap();
    for _ in 0..200 {
        c.tick(0.01);
    }
    let closed = values(&c);
    send(&mut c, r#"{"type":"mode","mode":"manual"}"#).unwrap();
    // Manual starts where the hand is: nothing moves.
    c.tick(0.01);
    assert_eq!(values(&c), closed);
    // A slider to the open end: the thumb moves at span · dt / 1 s.
    let thumb = 0;
    let (lo, hi) = c.pipeline().mapping().outputs()[thumb]
        .limits()
        .electrical();
    send(
        &mut c,
        &format!(r#"{{"type":"manual","output":0,"value":{lo}}}"#),
    )
    .unwrap();
    let mut last = values(&c)[thumb];
    let mut steps = 0usize;
    while c.handing_over() && steps < 1000 {
        c.tick(0.02);
        let v = values(&c)[thumb];
        assert!(
            (last - v).abs() <= (hi - lo) * 0.02 + 1e-9,
            "jump {last} → {v}"
        );
        last = v;
        steps += 1;
    }
    assert_eq!(values(&c)[thumb], lo);
    // The blend takes the hand-over's second: 50 ticks of 20 ms.
    assert!(steps.abs_diff(50) <= 1, "{steps} ticks");
    // Back to the glove: again no jump, then the glove's commands exactly.
    send(&mut c, r#"{"type":"mode","mode":"glove"}"#).unwrap();
    for _ in 0..100 {
        let before = values(&c);
        c.tick(0.02);
        assert_within_share(&c, &before, 0.02);
    }
    assert!(!c.handing_over());
    assert_eq!(c.commands(), c.pipeline().commands());
}

#[test]
fn sliders_stop_at_the_limits_and_refuse_beyond() {
    let mut c = inmoov();
    let outputs = c.pipeline().mapping().outputs().to_vec();
    // Outside manual mode, sliders are refused.
    assert!(send(&mut c, r#"{"type":"manual","output":1,"value":10}"#).is_err());
    send(&mut c, r#"{"type":"mode","mode":"manual"}"#).unwrap();
    let (_, hi) = outputs[1].limits().electrical();
    send(
        &mut c,
        &format!(r#"{{"type":"manual","output":1,"value":{hi}}}"#),
    )
    .unwrap();
    for _ in 0..200 {
        c.tick(0.02);
    }
    assert_eq!(values(&c)[1], hi);
    let before = c.commands().to_vec();
    for text in [
        format!(r#"{{"type":"manual","output":1,"value":{}}}"#, hi + 0.001),
        r#"{"type":"manual","output":1,"value":1e308}"#.to_string(),
        r#"{"type":"manual","output":1,"value":-1e308}"#.to_string(),
        r#"{"type":"manual","output":99,"value":1}"#.to_string(),
        r#"{"type":"manual","output":-1,"value":1}"#.to_string(),
        r#"{"type":"manual","output":1,"value":"NaN"}"#.to_string(),
        r#"{"type":"manual","output":1,"value":null}"#.to_string(),
    ] {
        let e = send(&mut c, &text).unwrap_err();
        assert!(!e.to_string().is_empty());
        c.tick(0.02);
        assert_eq!(c.commands(), &before[..], "{text} moved the hand");
    }
    let e = send(
        &mut c,
        &format!(r#"{{"type":"manual","output":1,"value":{}}}"#, hi + 1.0),
    )
    .unwrap_err();
    assert!(e.to_string().contains(outputs[1].name()), "{e}");
}

#[test]
fn the_emergency_stop_holds_and_refuses_everything_but_its_release() {
    let mut c = inmoov();
    c.glove_frame(&[0.5; 5]).unwrap();
    c.tick(0.02);
    send(&mut c, r#"{"type":"estop","engaged":true}"#).unwrap();
    let held = c.commands().to_vec();
    for frame in [[0.36, 0.44, 0.30, 0.40, 0.30], [0.62; 5], [f64::NAN; 5]] {
        c.glove_frame(&frame).unwrap();
        c.tick(0.05);
        assert_eq!(c.commands(), &held[..]);
    }
    for text in [
        r#"{"type":"mode","mode":"manual"}"#,
        r#"{"type":"object","label":"Ball"}"#,
        r#"{"type":"calibrate","action":"start"}"#,
    ] {
        assert!(
            send(&mut c, text).is_err(),
            "{text} accepted under the stop"
        );
    }
    assert_eq!(c.commands(), &held[..]);
    // Released: the glove's commands are blended in over the hand-over time.
    send(&mut c, r#"{"type":"estop","engaged":false}"#).unwrap();
    assert!(c.handing_over());
    let mut before = values(&c);
    for _ in 0..100 {
        c.tick(0.02);
        assert_within_share(&c, &before, 0.02);
        before = values(&c);
    }
    assert_eq!(c.commands(), c.pipeline().commands());
}

#[test]
fn the_network_mode_grasps_the_knowledge_bases_pattern() {
    let mut c = inmoov();
    assert!(send(&mut c, r#"{"type":"mode","mode":"network"}"#).is_err());
    assert!(send(&mut c, r#"{"type":"object","label":"no such thing"}"#).is_err());
    let kb = phalanx_grasp::presets::inmoov::knowledge_base();
    let record = &kb.records()[0];
    let label = record.label.clone();
    send(&mut c, &format!(r#"{{"type":"object","label":{label:?}}}"#)).unwrap();
    send(&mut c, r#"{"type":"mode","mode":"network"}"#).unwrap();
    for _ in 0..200 {
        c.tick(0.02);
    }
    let predicted = KnnGrasp::new(&kb, 3)
        .unwrap()
        .predict(&record.object)
        .unwrap();
    let mapping = presets::inmoov::mapping();
    let mut expected = vec![Command::default(); 5];
    mapping
        .command_fingers(&predicted.angles, &mut expected)
        .unwrap();
    assert_eq!(c.commands(), &expected[..]);
    assert_eq!(c.object(), Some(label.as_str()));
}

#[test]
fn messages_are_read_strictly() {
    for bad in [
        "",
        "{}",
        "[1,2]",
        r#"{"type":"fly"}"#,
        r#"{"type":"mode","mode":"manual","extra":1}"#,
        r#"{"type":"mode","mode":"auto"}"#,
        r#"{"type":"manual","output":1}"#,
        r#"{"type":"manual","output":1.5,"value":1}"#,
        r#"{"type":"estop","engaged":"yes"}"#,
        r#"{"type":"save","name":"../etc/passwd"}"#,
        r#"{"type":"save","name":""}"#,
        r#"{"type":"load","name":"a b"}"#,
        r#"{"type":"calibrate","action":"explode"}"#,
    ] {
        assert!(Request::parse(bad).is_err(), "{bad:?} was read");
    }
    let long = format!(r#"{{"type":"save","name":"{}"}}"#, "a".repeat(65));
    assert!(Request::parse(&long).is_err());
    let huge = format!(
        r#"{{"type":"estop","engaged":true,"pad":"{}"}}"#,
        "x".repeat(MAX_MESSAGE_BYTES)
    );
    assert!(matches!(Request::parse(&huge), Err(Error::TooLarge { .. })));
    assert_eq!(
        Request::parse(r#"{"type":"estop","engaged":true}"#).unwrap(),
        Request::Estop { engaged: true }
    );
}

#[test]
fn the_telesar_flow_records_ranges_and_fits_the_ok_sign() {
    // J7 (the index middle joint) with an OK-sign angle of 65°.
    let mapping = presets::telesar::mapping();
    let j7 = mapping
        .outputs()
        .iter()
        .position(|o| o.name() == "J7")
        .unwrap();
    let OutputSource::Channel { channel, .. } = mapping.outputs()[j7].source() else {
        panic!("J7 reads a channel");
    };
    let channel = *channel;
    let mut c = telesar(vec![(j7, 65.0)]);
    // Stop before start is refused; cancel always works.
    assert!(send(&mut c, r#"{"type":"calibrate","action":"stop"}"#).is_err());
    send(&mut c, r#"{"type":"calibrate","action":"start"}"#).unwrap();
    assert_eq!(c.calibration().step(), Step::Ranges);
    // Channel k sweeps [1.0 + k/100, 2.2 + k/100] V, with a NaN now and then.
    for t in 0..300 {
        let s = (f64::from(t) * 0.1).sin() * 0.5 + 0.5;
        let mut frame: Vec<f64> = (0..14).map(|k| 1.0 + k as f64 / 100.0 + 1.2 * s).collect();
        if t % 7 == 0 {
            frame[3] = f64::NAN;
        }
        c.glove_frame(&frame).unwrap();
    }
    send(&mut c, r#"{"type":"calibrate","action":"stop"}"#).unwrap();
    let view = c.calibration().view();
    assert_eq!(view.step, Step::Review);
    assert_eq!(view.ranges.len(), 14);
    for (k, r) in view.ranges.iter().enumerate() {
        assert_relative_eq!(r.min, 1.0 + k as f64 / 100.0, epsilon = 1e-3);
        assert_relative_eq!(r.max, 2.2 + k as f64 / 100.0, epsilon = 1e-3);
    }
    send(&mut c, r#"{"type":"calibrate","action":"confirm"}"#).unwrap();
    assert_eq!(c.calibration().step(), Step::OpenPose);
    let pose = |c: &mut Console, n: f64| {
        for _ in 0..20 {
            let frame: Vec<f64> = (0..14).map(|k| 1.0 + k as f64 / 100.0 + 1.2 * n).collect();
            c.glove_frame(&frame).unwrap();
        }
    };
    pose(&mut c, 0.1);
    send(&mut c, r#"{"type":"calibrate","action":"stop"}"#).unwrap();
    pose(&mut c, 0.6);
    send(&mut c, r#"{"type":"calibrate","action":"stop"}"#).unwrap();
    // Done and applied: the panel says so (it once went back to idle at
    // once, and "calibrated" was never shown), and the console's mapping
    // carries the new ranges and the fit through (0.1, 0°) and (0.6, 65°).
    let view = c.calibration().view();
    assert_eq!(view.step, Step::Done);
    assert!(view.prompt.starts_with("calibrated"), "{}", view.prompt);
    assert_eq!(view.ranges.len(), 14);
    assert_eq!(view.fits.len(), 1);
    let mut snapshot = Snapshot::default();
    snapshot.update(&c);
    assert_eq!(snapshot.calibration.map(|v| v.step), Some(Step::Done));
    // Start again from there.
    send(&mut c, r#"{"type":"calibrate","action":"start"}"#).unwrap();
    assert_eq!(c.calibration().step(), Step::Ranges);
    send(&mut c, r#"{"type":"calibrate","action":"cancel"}"#).unwrap();
    let mapping = c.pipeline().mapping();
    let cal = mapping.calibration().unwrap();
    assert_relative_eq!(
        cal.channels()[channel].raw_range().0,
        1.0 + channel as f64 / 100.0,
        epsilon = 1e-3
    );
    let OutputSource::Channel {
        model: BendModel::Arcsin(fit),
        ..
    } = mapping.outputs()[j7].source()
    else {
        panic!("J7 keeps its arcsin model");
    };
    let n = |x: f64| {
        cal.channels()[channel]
            .normalise(1.0 + channel as f64 / 100.0 + 1.2 * x)
            .unwrap()
            .value
    };
    let expected = ArcsinBend::fit(&[(n(0.1), 0.0), (n(0.6), 65f64.to_radians())]).unwrap();
    assert_relative_eq!(fit.a(), expected.a(), epsilon = 1e-9);
    assert_relative_eq!(fit.b(), expected.b(), epsilon = 1e-9);
}

#[test]
fn a_channel_that_never_moved_is_refused_and_the_mapping_kept() {
    let mut c = inmoov();
    let before = c.pipeline().mapping().clone();
    send(&mut c, r#"{"type":"calibrate","action":"start"}"#).unwrap();
    for _ in 0..50 {
        c.glove_frame(&[0.5, 0.4, 0.4, 0.45, 0.4]).unwrap();
    }
    let e = send(&mut c, r#"{"type":"calibrate","action":"stop"}"#).unwrap_err();
    assert!(e.to_string().contains("thumb"), "{e}");
    assert_eq!(c.calibration().step(), Step::Idle);
    assert_eq!(c.pipeline().mapping(), &before);
}

#[test]
fn inmoov_ranges_become_the_linear_bounds_and_redo_starts_over() {
    let mut mapping = presets::inmoov::mapping();
    let mut r = RangeRecorder::new(5);
    r.record(&[0.60, 0.61, 0.57, 0.60, 0.50]);
    r.record(&[0.35, 0.45, 0.31, 0.41, 0.29]);
    r.record(&[f64::INFINITY, f64::NAN, 0.4, 0.4, 0.4]);
    let names: Vec<String> = INMOOV.iter().map(|s| s.to_string()).collect();
    let ranges = apply_ranges(&mut mapping, &r, &names).unwrap();
    assert_eq!(ranges[0].min, 0.35);
    assert_eq!(ranges[0].max, 0.60);
    let OutputSource::Channel {
        model: BendModel::Linear(l),
        ..
    } = mapping.outputs()[0].source()
    else {
        panic!("linear");
    };
    // Flat readings are the high ones on this glove (Table 3.3).
    assert_eq!(l.bounds(), (0.60, 0.35));
    // The fit needs a calibration, which the InMoov mapping has none of.
    let (open, ok) = (PoseRecorder::new(5), PoseRecorder::new(5));
    assert!(ok_sign_fit(&mut mapping, &[(0, 30.0)], &open, &ok).is_err());

    let mut c = inmoov();
    send(&mut c, r#"{"type":"calibrate","action":"start"}"#).unwrap();
    c.glove_frame(&[0.60, 0.61, 0.57, 0.60, 0.50]).unwrap();
    c.glove_frame(&[0.35, 0.45, 0.31, 0.41, 0.29]).unwrap();
    send(&mut c, r#"{"type":"calibrate","action":"stop"}"#).unwrap();
    send(&mut c, r#"{"type":"calibrate","action":"redo"}"#).unwrap();
    assert_eq!(c.calibration().step(), Step::Ranges);
    assert!(c.calibration().view().ranges.is_empty());
    send(&mut c, r#"{"type":"calibrate","action":"cancel"}"#).unwrap();
    assert_eq!(c.calibration().step(), Step::Idle);
}

#[test]
fn profiles_round_trip_and_foreign_ones_are_refused() {
    let folder = std::env::temp_dir().join(format!("phalanx-console-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&folder);
    let store = ProfileStore::open(&folder).unwrap();
    let mut c = inmoov().with_store(store.clone());
    send(&mut c, r#"{"type":"calibrate","action":"start"}"#).unwrap();
    c.glove_frame(&[0.60, 0.61, 0.57, 0.60, 0.50]).unwrap();
    c.glove_frame(&[0.35, 0.45, 0.31, 0.41, 0.29]).unwrap();
    send(&mut c, r#"{"type":"calibrate","action":"stop"}"#).unwrap();
    send(&mut c, r#"{"type":"calibrate","action":"confirm"}"#).unwrap();
    let calibrated = c.pipeline().mapping().clone();
    assert_ne!(calibrated, presets::inmoov::mapping());
    let save = Request::parse(r#"{"type":"save","name":"my-hand_1"}"#).unwrap();
    let reply = serde_json::to_value(c.handle(&save).unwrap()).unwrap();
    assert_eq!(store.list(), vec!["my-hand_1".to_string()]);
    // The page learns the file's name, not the server's folder.
    assert_eq!(reply["file"], "my-hand_1.json");
    assert!(
        !reply.to_string().contains(folder.to_str().unwrap()),
        "{reply}"
    );
    let mut fresh = inmoov().with_store(store.clone());
    send(&mut fresh, r#"{"type":"load","name":"my-hand_1"}"#).unwrap();
    assert_eq!(fresh.pipeline().mapping(), &calibrated);
    // A TELESAR mapping in the folder is not this hand's.
    use phalanx_math::Persist;
    presets::telesar::mapping()
        .save(store.path("other").unwrap())
        .unwrap();
    assert!(send(&mut fresh, r#"{"type":"load","name":"other"}"#).is_err());
    let e = send(&mut fresh, r#"{"type":"load","name":"missing"}"#).unwrap_err();
    assert_eq!(e.to_string(), "no profile \"missing\"");
    std::fs::write(store.path("broken").unwrap(), "{").unwrap();
    let e = send(&mut fresh, r#"{"type":"load","name":"broken"}"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("profile \"broken\" is not a hand mapping"),
        "{e}"
    );
    assert!(!e.contains(folder.to_str().unwrap()), "{e}");
    assert_eq!(fresh.pipeline().mapping(), &calibrated);
    let _ = std::fs::remove_dir_all(&folder);
}

#[test]
fn views_serialise_with_nulls_for_missing_numbers() {
    let c = telesar(Vec::new());
    let hello = serde_json::to_value(Hello::new(&c, "TELESAR")).unwrap();
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["channels"].as_array().unwrap().len(), 14);
    let mut s = Snapshot::default();
    s.update(&c);
    s.derive();
    let v = serde_json::to_value(&s).unwrap();
    assert_eq!(v["type"], "frame");
    // No frame yet: raw readings are NaN, sent as null.
    assert!(v["raw"][0].is_null());
    assert_eq!(v["glove"], "waiting");
    assert_eq!(v["skeleton"].as_array().unwrap().len(), 20);
    assert_eq!(v["glove_faults"][0], "non_finite");
}

#[test]
fn the_skeleton_closes_with_the_fingers() {
    let mut c = inmoov();
    let mut s = Snapshot::default();
    c.glove_frame(&[0.62, 0.62, 0.58, 0.62, 0.52]).unwrap();
    for _ in 0..100 {
        c.tick(0.02);
    }
    s.update(&c);
    s.derive();
    let open = s.skeleton.clone();
    c.glove_frame(&[0.36, 0.44, 0.30, 0.40, 0.30]).unwrap();
    for _ in 0..100 {
        c.tick(0.02);
    }
    s.update(&c);
    s.derive();
    // Each fingertip (every fourth point) moves towards the palm (+z).
    for f in 0..5 {
        let tip = 4 * f + 3;
        assert!(
            s.skeleton[tip][2] > open[tip][2] + 0.01,
            "finger {f}: {:?} vs {:?}",
            s.skeleton[tip],
            open[tip]
        );
    }
}

/// A request of any kind, with values from ordinary to hostile.
fn request() -> impl Strategy<Value = String> {
    let value = prop_oneof![-400.0f64..400.0, Just(1e308), Just(-1e308), Just(0.0),];
    prop_oneof![
        prop_oneof![Just("manual"), Just("glove"), Just("network")]
            .prop_map(|m| format!(r#"{{"type":"mode","mode":"{m}"}}"#)),
        (0usize..7, value)
            .prop_map(|(k, v)| format!(r#"{{"type":"manual","output":{k},"value":{v:e}}}"#)),
        any::<bool>().prop_map(|e| format!(r#"{{"type":"estop","engaged":{e}}}"#)),
        (0usize..3).prop_map(|k| format!(
            r#"{{"type":"object","label":{:?}}}"#,
            ["Ball", "Bottle", "x"][k]
        )),
        prop_oneof![
            Just("start"),
            Just("stop"),
            Just("confirm"),
            Just("redo"),
            Just("cancel"),
            Just("skip_ok_sign")
        ]
        .prop_map(|a| format!(r#"{{"type":"calibrate","action":"{a}"}}"#)),
        ".{0,40}",
    ]
}

fn reading() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => 0.2f64..0.7,
        1 => proptest::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => Just(1e308),
    ]
}

#[derive(Debug, Clone)]
enum Event {
    Request(String),
    Frame(Vec<f64>),
    Tick(f64),
    Lost,
}

fn step() -> impl Strategy<Value = Event> {
    prop_oneof![
        request().prop_map(Event::Request),
        proptest::collection::vec(reading(), 5).prop_map(Event::Frame),
        prop_oneof![0.0f64..0.2, Just(f64::NAN), Just(f64::INFINITY), Just(-1.0)]
            .prop_map(Event::Tick),
        Just(Event::Lost),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Whatever the page and the glove send, commands stay inside their
    /// limits, and between ticks an output moves by its hand-over step at
    /// most — unless the console is in glove mode and not handing over,
    /// where the glove mapping commands directly.
    #[test]
    fn no_sequence_of_requests_leaves_the_limits_or_jumps(steps in proptest::collection::vec(step(), 1..60)) {
        let mut c = inmoov();
        let spans: Vec<f64> = c.pipeline().mapping().outputs().iter().map(|o| {
            let (lo, hi) = o.limits().electrical();
            hi - lo
        }).collect();
        // Whether the glove moved its targets since the last tick: its own
        // motion is not the hand-over's.
        let mut glove_moved = false;
        for s in steps {
            match s {
                Event::Request(text) => { let _ = send(&mut c, &text); }
                Event::Frame(f) => {
                    c.glove_frame(&f).unwrap();
                    glove_moved |= c.mode() == Mode::Glove;
                }
                Event::Lost => c.glove_lost(),
                Event::Tick(dt) => {
                    let before = values(&c);
                    let guarded = !glove_moved && (c.handing_over() || c.mode() != Mode::Glove || c.estop());
                    glove_moved = false;
                    c.tick(dt);
                    let max_dt = if dt > 0.0 { dt.min(0.1) } else { 0.0 };
                    if guarded {
                        for ((a, b), span) in before.iter().zip(values(&c)).zip(&spans) {
                            prop_assert!((a - b).abs() <= span * max_dt + 1e-9, "{a} → {b} in {dt} s");
                        }
                    }
                }
            }
            prop_assert!(inside_limits(&c).is_ok(), "{:?}", inside_limits(&c));
        }
    }
}

#[test]
fn hostile_settings_are_refused() {
    let format = GloveFormat::delimited(Delimited::COMMA, &INMOOV).unwrap();
    let pipeline = LivePipeline::new(format, presets::inmoov::mapping()).unwrap();
    for handover_s in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e308] {
        let settings = Settings {
            handover_s,
            ..Settings::default()
        };
        assert!(
            Console::new(pipeline.clone(), Vec::new(), settings).is_err(),
            "{handover_s}"
        );
    }
    let settings = Settings {
        neighbours: 0,
        ..Settings::default()
    };
    assert!(Console::new(pipeline.clone(), Vec::new(), settings).is_err());
    let settings = Settings {
        neighbours: 1000,
        ..Settings::default()
    };
    assert!(Console::new(pipeline, Vec::new(), settings).is_err());
}

#[test]
fn the_console_reports_what_it_holds() {
    let folder = std::env::temp_dir().join(format!("phalanx-console-acc-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&folder);
    let store = ProfileStore::open(&folder).unwrap();
    let mut c = inmoov().with_store(store);
    assert!(c.store().is_some());
    assert_eq!(
        c.objects().len(),
        phalanx_grasp::presets::inmoov::knowledge_base()
            .records()
            .len()
    );
    assert!(c.objects().contains(&"C1-M"), "{:?}", c.objects());
    assert_eq!((c.frames(), c.glove()), (0, GloveLink::Waiting));
    let frame = [0.49, 0.53, 0.44, 0.51, f64::NAN];
    c.glove_frame(&frame).unwrap();
    c.glove_frame(&frame).unwrap();
    assert_eq!((c.frames(), c.glove()), (2, GloveLink::Streaming));
    assert_eq!(c.raw()[..4], frame[..4]);
    // The little finger's NaN: a fault of the glove mapping, held from
    // nothing (no good frame before).
    assert_eq!(c.glove_report().faults, 1);
    c.glove_lost();
    assert_eq!(c.glove(), GloveLink::Disconnected);
    // In glove mode the pulses are the glove mapping's: 500 + 1500·θ/180 µs.
    assert!((c.pulses_us()[0] - (500.0 + 1500.0 * 45.0 / 180.0)).abs() < 1e-9);
    // Manual mode's own commands have their pulses too.
    send(&mut c, r#"{"type":"mode","mode":"manual"}"#).unwrap();
    send(&mut c, r#"{"type":"manual","output":0,"value":90.0}"#).unwrap();
    for _ in 0..100 {
        c.tick(0.02);
    }
    assert!(
        (c.pulses_us()[0] - 1250.0).abs() < 1e-9,
        "{:?}",
        c.pulses_us()
    );
    // An object chosen outside network mode hands nothing over.
    assert!(!c.handing_over());
    send(&mut c, r#"{"type":"object","label":"C1-M"}"#).unwrap();
    assert!(!c.handing_over());
    // Releasing a stop that is not engaged hands nothing over either.
    send(&mut c, r#"{"type":"estop","engaged":false}"#).unwrap();
    assert!(!c.handing_over() && !c.estop());
    send(&mut c, r#"{"type":"estop","engaged":true}"#).unwrap();
    assert!(c.estop());
    send(&mut c, r#"{"type":"estop","engaged":false}"#).unwrap();
    assert!(c.handing_over() && !c.estop());
    // A new mapping is a new generation.
    let before = c.generation();
    send(&mut c, r#"{"type":"save","name":"acc"}"#).unwrap();
    send(&mut c, r#"{"type":"load","name":"acc"}"#).unwrap();
    assert_eq!(c.generation(), before + 1);
    send(&mut c, r#"{"type":"load","name":"acc"}"#).unwrap();
    assert_eq!(c.generation(), before + 2);
    let _ = std::fs::remove_dir_all(&folder);
}

#[test]
fn a_profile_must_drive_the_same_outputs_in_every_way() {
    use phalanx_glove::{HandMapping, OutputSpec};
    use phalanx_math::Persist;
    let folder = std::env::temp_dir().join(format!("phalanx-console-same-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&folder);
    let store = ProfileStore::open(&folder).unwrap();
    let mut c = inmoov().with_store(store.clone());
    let base = presets::inmoov::mapping();
    let changed = |f: &dyn Fn(usize, &OutputSpec) -> OutputSpec| {
        let outputs = base
            .outputs()
            .iter()
            .enumerate()
            .map(|(k, o)| f(k, o))
            .collect();
        HandMapping::new(None, None, outputs).unwrap()
    };
    use phalanx_math::{Deg, Limits};
    let limits = Limits::same(Deg(0.0), Deg(45.0)).unwrap();
    // The InMoov outputs' limits are in degrees.
    let own = |o: &OutputSpec| {
        let ((ml, mu), (el, eu)) = (o.limits().mechanical(), o.limits().electrical());
        Limits::new((Deg(ml), Deg(mu)), (Deg(el), Deg(eu))).unwrap()
    };
    let variants = [
        // Another name for the thumb servo.
        changed(&|k, o| {
            let name = if k == 0 {
                "other".to_string()
            } else {
                o.name().to_string()
            };
            OutputSpec::new(name, o.source().clone(), own(o), Deg(0.0))
                .unwrap()
                .with_servo(*o.servo().unwrap())
        }),
        // Other limits.
        changed(&|_, o| {
            OutputSpec::new(o.name(), o.source().clone(), limits, Deg(0.0))
                .unwrap()
                .with_servo(*o.servo().unwrap())
        }),
        // No servos.
        changed(&|_, o| OutputSpec::new(o.name(), o.source().clone(), own(o), Deg(0.0)).unwrap()),
    ];
    for (k, v) in variants.iter().enumerate() {
        let name = format!("v{k}");
        v.save(store.path(&name).unwrap()).unwrap();
        let e = send(&mut c, &format!(r#"{{"type":"load","name":"{name}"}}"#)).unwrap_err();
        assert!(e.to_string().contains("other outputs"), "{k}: {e}");
    }
    let _ = std::fs::remove_dir_all(&folder);
}

#[test]
fn a_hand_over_takes_its_configured_time() {
    // Half a second (the other tests use the default second, where a
    // rate of dt / 1 and dt · 1 cannot be told apart).
    let format = GloveFormat::delimited(Delimited::COMMA, &INMOOV).unwrap();
    let pipeline = LivePipeline::new(format, presets::inmoov::mapping()).unwrap();
    let settings = Settings {
        handover_s: 0.5,
        ..Settings::default()
    };
    let mut c = Console::new(pipeline, Vec::new(), settings).unwrap();
    send(&mut c, r#"{"type":"mode","mode":"manual"}"#).unwrap();
    send(&mut c, r#"{"type":"manual","output":0,"value":90.0}"#).unwrap();
    c.tick(0.1);
    assert!((values(&c)[0] - 18.0).abs() < 1e-9, "{:?}", values(&c));
    for _ in 0..3 {
        c.tick(0.1);
    }
    assert!(c.handing_over());
    c.tick(0.1);
    assert!((values(&c)[0] - 90.0).abs() < 1e-9);
    c.tick(0.1);
    assert!(!c.handing_over());
}

#[test]
fn the_flow_counts_and_shows_what_it_records() {
    let mut r = RangeRecorder::new(2);
    assert_eq!(r.frames(), 0);
    r.record(&[0.1, 0.2]);
    r.record(&[0.3, f64::NAN]);
    r.record(&[0.2, 0.25]);
    assert_eq!(r.frames(), 3);
    assert_eq!(r.range(0), Some((0.1, 0.3)));
    assert_eq!(PoseRecorder::new(2).mean(0), None);
    // Live ranges while recording them.
    let mut c = telesar(vec![(6, 65.0)]);
    send(&mut c, r#"{"type":"calibrate","action":"start"}"#).unwrap();
    c.glove_frame(&[1.2; 14]).unwrap();
    c.glove_frame(&[2.2; 14]).unwrap();
    let view = c.calibration().view();
    assert_eq!(
        (view.step, view.frames, view.ranges.len()),
        (Step::Ranges, 2, 14)
    );
    assert_eq!((view.ranges[0].min, view.ranges[0].max), (1.2, 2.2));
    send(&mut c, r#"{"type":"calibrate","action":"stop"}"#).unwrap();
    send(&mut c, r#"{"type":"calibrate","action":"confirm"}"#).unwrap();
    // Each pose counts its own frames.
    for _ in 0..7 {
        c.glove_frame(&[1.3; 14]).unwrap();
    }
    assert_eq!(c.calibration().view().frames, 7);
    send(&mut c, r#"{"type":"calibrate","action":"stop"}"#).unwrap();
    assert_eq!(c.calibration().view().frames, 0);
    // A hand without a calibration to fit ends at the confirm, OK-sign
    // angles or not.
    let names: Vec<String> = INMOOV.iter().map(|s| s.to_string()).collect();
    let mut flow = phalanx_console::CalibrationFlow::new(names, vec![(0, 30.0)]);
    let mapping = presets::inmoov::mapping();
    flow.act(phalanx_console::Action::Start, &mapping).unwrap();
    flow.record(&[0.60, 0.61, 0.57, 0.60, 0.50]);
    flow.record(&[0.35, 0.45, 0.31, 0.41, 0.29]);
    flow.act(phalanx_console::Action::Stop, &mapping).unwrap();
    flow.act(phalanx_console::Action::Confirm, &mapping)
        .unwrap();
    assert_eq!(flow.step(), Step::Done);
}

#[test]
fn ranges_of_a_rising_glove_keep_their_order_and_a_small_sweep_is_refused() {
    let names: Vec<String> = INMOOV.iter().map(|s| s.to_string()).collect();
    // The LucidGloves set-up: flat 0, bent 4095, rising.
    let mut lucid = presets::inmoov::mapping();
    for k in 0..5 {
        if let Some(BendModel::Linear(l)) = lucid.model_mut(k) {
            l.set_bounds(0.0, 4095.0).unwrap();
        }
    }
    let mut r = RangeRecorder::new(5);
    r.record(&[100.0; 5]);
    r.record(&[3900.0; 5]);
    apply_ranges(&mut lucid, &r, &names).unwrap();
    let OutputSource::Channel {
        model: BendModel::Linear(l),
        ..
    } = lucid.outputs()[0].source()
    else {
        panic!("linear");
    };
    assert_eq!(l.bounds(), (100.0, 3900.0));
    // The InMoov thumb spans 0.26 V (Table 3.3): a sweep of 6 % of it is
    // taken, one of 4 % is not.
    for (moved, taken) in [(0.06, true), (0.04, false)] {
        let mut m = presets::inmoov::mapping();
        let mut r = RangeRecorder::new(5);
        r.record(&[0.50, 0.4, 0.3, 0.4, 0.3]);
        r.record(&[0.50 + moved * 0.26, 0.6, 0.55, 0.6, 0.5]);
        assert_eq!(apply_ranges(&mut m, &r, &names).is_ok(), taken, "{moved}");
    }
}
