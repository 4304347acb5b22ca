//! The one error type of `phalanx-retarget`.

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-retarget`.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
        /// A retargeting config that cannot be used: what is wrong, naming
        /// the key or value.
        #[error("retargeting config: {0}")]
        Config(String),

        /// Links a config names that the URDF does not have.
        #[error("the URDF has no link named {}", .0.join(", "))]
        MissingLinks(Vec<String>),

        /// Joints a config names that the URDF does not move.
        #[error("the URDF has no moving joint named {}", .0.join(", "))]
        MissingJoints(Vec<String>),
    }
    wraps {
        /// From phalanx-kinematics (the URDF, the tree).
        Kinematics(phalanx_kinematics::Error),
        /// From phalanx-math (the linear solve).
        Math(phalanx_math::Error),
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = core::result::Result<T, E>;
