//! The one error type of `phalanx-teleop`.

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-teleop`.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
        /// A message that does not decode: cut short, a length past its end,
        /// text that is not UTF-8.
        #[error("{what}: malformed at byte {at}: {reason}")]
        Malformed {
            /// The message type.
            what: &'static str,
            /// Offset of the problem in the message, bytes.
            at: usize,
            /// What was wrong.
            reason: &'static str,
        },

        /// A name that a ROS 2 topic, node or key expression cannot hold.
        #[error("{what} {name:?} is not allowed: {reason}")]
        BadName {
            /// What the name is for.
            what: &'static str,
            /// The name given.
            name: String,
            /// Why it is refused.
            reason: &'static str,
        },

        /// The network engine refused or failed an operation.
        #[error("link: {what} failed: {reason}")]
        Link {
            /// The operation.
            what: &'static str,
            /// Zenoh's message.
            reason: String,
        },

        /// A shared-secret file that cannot be used: missing, open to other
        /// users, or without a `user:password` line. The secret itself is
        /// never part of the message.
        #[error("secret file {path}: {reason}")]
        Secret {
            /// The file's path.
            path: String,
            /// What is wrong with it.
            reason: String,
        },

        /// A TLS certificate or key file that cannot be used: missing, a
        /// private key open to other users, or endpoints that disagree
        /// with the files given.
        #[error("TLS file {path}: {reason}")]
        Tls {
            /// The file's path.
            path: String,
            /// What is wrong with it.
            reason: String,
        },
    }
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = core::result::Result<T, E>;
