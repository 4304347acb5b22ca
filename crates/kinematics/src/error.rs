//! The one error type of `phalanx-kinematics`.

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-kinematics`.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
        /// A mimic joint refers to a joint that cannot be its master.
        #[error(
            "joint {joint} mimics {master}, which is not a moving, independent joint before it \
             (in a chain, the master must be on the same path)"
        )]
        InvalidMimic {
            /// The dependent joint.
            joint: String,
            /// The named master.
            master: String,
        },

        /// Two joints of a chain share a name.
        #[error("joint name {joint} is used twice")]
        DuplicateJoint {
            /// The name.
            joint: String,
        },

        /// A URDF could not be read or does not describe the requested chain.
        #[error("URDF: {0}")]
        Urdf(String),

        /// The QP solver could not be set up or failed numerically.
        #[error("QP solver failed: {0}")]
        Solver(String),
    }
    wraps {
        /// An error from phalanx-math.
        Math(phalanx_math::Error),
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;
