//! The robot hand the retargeting tests drive: the Allegro hand of the
//! kinematics test data, with dex-retargeting's vector config for it.
//! Shared by `cli`, `end_to_end`, `teleop` and `console`.

#![allow(dead_code, unreachable_pub)]

use std::path::{Path, PathBuf};

/// The workspace's `crates/` folder.
pub(crate) fn crates() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The Allegro config and the folder its `urdf_path` is read from.
pub(crate) fn allegro() -> (PathBuf, PathBuf) {
    let root = crates();
    (
        root.join("retarget/tests/data/configs/allegro_hand_right.yml"),
        root.join("kinematics/tests/data/hands"),
    )
}
