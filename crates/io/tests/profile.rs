//! Hand profiles: the built-in set-ups load, and hostile profiles are
//! refused with the setting at fault, never a panic or a setting no
//! hardware uses.

#![allow(clippy::unwrap_used)]

use phalanx_glove::{BendModel, OutputSource};
use phalanx_io::profile::{BUILT_IN, Encoding, GloveSection};
use phalanx_io::{Error, Profile};
use proptest::prelude::*;
use std::path::Path;

fn parse(text: &str) -> Result<Profile, Error> {
    Profile::parse(text, false, Path::new("."))
}

#[test]
fn every_built_in_profile_loads_its_glove_and_hand() {
    for (name, _) in BUILT_IN {
        let p = Profile::load(name).unwrap();
        let format = p.glove.format().unwrap();
        assert!(!format.channels().is_empty(), "{name}");
        if name == "extra-fingers" {
            let e = p.mapping(None).unwrap_err();
            assert!(e.to_string().contains("hand.regressor"), "{e}");
        } else {
            let m = p.mapping(None).unwrap();
            assert!(!m.outputs().is_empty(), "{name}");
        }
    }
}

#[test]
fn wrong_format_version_and_keys_are_refused() {
    let good = BUILT_IN[0].1;
    let e = parse(&good.replace("format_version = 1", "format_version = 2")).unwrap_err();
    assert!(
        matches!(&e, Error::Setting { key, reason } if key == "format_version" && reason.contains("2 is not read")),
        "{e}"
    );
    // The key of earlier profiles still reads, for one release; both at
    // once are refused.
    let old = good.replace("format_version = 1", "version = 1");
    assert_eq!(parse(&old).unwrap().name, parse(good).unwrap().name);
    assert!(parse(&old.replace("version = 1", "version = 2")).is_err());
    assert!(parse(&good.replace("format_version = 1", "format_version = 1\nversion = 1")).is_err());
    let e = parse(&good.replace("format = \"phalanx-profile\"", "format = \"other\"")).unwrap_err();
    assert!(e.to_string().contains("phalanx-profile"), "{e}");
    let e = parse(&format!("{good}\nbogus = 1\n")).unwrap_err();
    assert!(matches!(&e, Error::Parse(m) if m.contains("bogus")), "{e}");
    for (from, to, key) in [
        (
            "reset_wait_ms = 2000\n\n[hand]",
            "reset_wait_ms = 99999999\n\n[hand]",
            "glove.reset_wait_ms",
        ),
        (
            "ack_timeout_ms = 100",
            "ack_timeout_ms = 0",
            "bridge.ack_timeout_ms",
        ),
        ("baud = 115200\n# An", "baud = 0\n# An", "glove.baud"),
        (
            "baud = 115200\n# An",
            "baud = 4294967295\n# An",
            "glove.baud",
        ),
        (
            "baud = 115200\n# An",
            "baud = 115200\nmax_line = 18446744073709551615\n# An",
            "glove.max_line",
        ),
    ] {
        assert!(good.contains(from), "{from}");
        let e = parse(&good.replacen(from, to, 1)).unwrap_err();
        assert!(
            matches!(&e, Error::Setting { key: k, .. } if k == key),
            "{key}: {e}"
        );
    }
}

#[test]
fn a_missing_file_says_so_once_and_names_the_built_in_profiles() {
    let e = Profile::load("no-such-profile.toml").unwrap_err();
    let text = e.to_string();
    assert!(text.starts_with("profile no-such-profile.toml: "), "{text}");
    assert!(text.contains("inmoov, telesar"), "{text}");
    assert_eq!(text.matches("No such file").count(), 1, "{text}");
    assert!(std::error::Error::source(&e).is_none());
}

#[test]
fn linear_bounds_replace_the_preset_ones() {
    let p = Profile::load("lucidgloves").unwrap();
    let m = p.mapping(None).unwrap();
    match &m.outputs()[1].source() {
        OutputSource::Channel {
            model: BendModel::Linear(l),
            ..
        } => assert_eq!(l.bounds(), (0.0, 4095.0)),
        other => panic!("{other:?}"),
    }
    // Bounds whose span overflows are refused with the output named.
    let text = BUILT_IN[3].1;
    let from = "\"index servo\" = [0, 4095]";
    assert!(text.contains(from));
    let hostile = text.replace(from, "\"index servo\" = [-1e308, 1e308]");
    let e = parse(&hostile).unwrap().mapping(None).unwrap_err();
    assert!(
        e.to_string().contains("hand.linear_bounds.\"index servo\""),
        "{e}"
    );
}

#[test]
fn a_glove_without_a_profile_is_checked_as_one() {
    let channels = vec!["a".to_string(), "b".to_string()];
    assert!(GloveSection::new(Encoding::Delimited, channels.clone(), None, None, 115_200).is_ok());
    for bad in [
        GloveSection::new(Encoding::Delimited, channels.clone(), None, None, 0),
        GloveSection::new(
            Encoding::Delimited,
            channels.clone(),
            None,
            Some("ab".into()),
            9600,
        ),
        GloveSection::new(Encoding::Opengloves, vec!["thumb".into()], None, None, 9600),
        GloveSection::new(Encoding::Delimited, Vec::new(), None, None, 9600),
    ] {
        assert!(bad.is_err());
    }
    assert_eq!("csv".parse::<Encoding>().unwrap(), Encoding::Delimited);
    assert!("ascii".parse::<Encoding>().is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// A built-in profile with one number replaced by anything: it loads
    /// with every serial setting inside what hardware uses, or it is
    /// refused; it never panics.
    #[test]
    fn hostile_numbers_load_checked_or_are_refused(
        which in 0usize..4,
        key in prop::sample::select(vec!["baud", "max_line", "reset_wait_ms", "ack_timeout_ms", "analog_max", "offset_deg"]),
        value in prop_oneof![
            any::<i64>().prop_map(|v| v.to_string()),
            any::<u64>().prop_map(|v| v.to_string()),
            phalanx_testkit::hostile_f64().prop_map(|v| format!("{v:?}")),
            Just("\"text\"".to_string()),
        ],
    ) {
        let text = BUILT_IN[which].1;
        let needle = format!("\n{key} = ");
        let hostile = match text.find(&needle) {
            Some(at) => {
                let start = at + needle.len();
                let end = text[start..].find('\n').map_or(text.len(), |e| start + e);
                format!("{}{}{}", &text[..start], value, &text[end..])
            }
            None => format!("{text}\n"),
        };
        if let Ok(p) = parse(&hostile) {
            let glove = p.glove.serial("/dev/null", None);
            prop_assert!(glove.check().is_ok());
            prop_assert!((1..=4_000_000).contains(&p.bridge.baud));
            prop_assert!((1..=10_000).contains(&p.bridge.ack_timeout_ms));
            prop_assert!(p.bridge.reset_wait_ms <= 60_000);
            let _ = p.mapping(None);
        }
    }
}

#[test]
fn a_profile_names_its_retarget_config_relative_to_its_folder() {
    let good = BUILT_IN[0].1;
    assert!(parse(good).unwrap().retarget_paths().is_none());
    let text =
        format!("{good}\n[retarget]\nconfig = \"configs/allegro.yml\"\nurdf_dir = \"hands\"\n");
    let p = Profile::parse(&text, false, Path::new("/site/gloves")).unwrap();
    let (config, urdf_dir) = p.retarget_paths().unwrap();
    assert_eq!(config, Path::new("/site/gloves/configs/allegro.yml"));
    assert_eq!(urdf_dir, Path::new("/site/gloves/hands"));
    let absolute = text.replace("\"hands\"", "\"/opt/hands\"");
    let p = Profile::parse(&absolute, false, Path::new("/site/gloves")).unwrap();
    assert_eq!(p.retarget_paths().unwrap().1, Path::new("/opt/hands"));
    let e = parse(&text.replace("urdf_dir", "urdf_folder")).unwrap_err();
    assert!(e.to_string().contains("urdf_folder"), "{e}");
}

#[test]
fn a_profiles_joint_servos_are_checked_when_it_is_read() {
    let good = BUILT_IN[0].1;
    let with = |servo: &str| {
        format!(
            "{good}\n[retarget]\nconfig = \"a.yml\"\nurdf_dir = \"hands\"\n\n\
             [[retarget.servos]]\njoint = \"joint_1.0\"\n{servo}\n"
        )
    };
    let p = parse(&with("joint_range = [0.0, 1.6]\npulse_us = [1000, 2000]")).unwrap();
    let servos = &p.retarget.unwrap().servos;
    assert_eq!(servos.len(), 1);
    assert_eq!(servos[0].joint_range, [0.0, 1.6]);
    assert_eq!(servos[0].pulse_us, [1000, 2000]);
    for (servo, names) in [
        (
            "joint_range = [1.0, 1.0]\npulse_us = [1000, 2000]",
            "joint_range",
        ),
        (
            "joint_range = [0.0, 1.0]\npulse_us = [1500, 1500]",
            "pulse_us",
        ),
        (
            "joint_range = [0.0, 1.0]\npulse_us = [1000, 2000]\nsafe_us = 900",
            "safe_us",
        ),
        (
            "joint_range = [0.0, 1.0]\npulse_us = [1000, 70000]",
            "70000",
        ),
        ("joint_range = [0.0, 1.0]\npulses = [1000, 2000]", "pulses"),
    ] {
        let e = parse(&with(servo)).unwrap_err().to_string();
        assert!(e.contains(names), "{servo}: {e}");
    }
}
