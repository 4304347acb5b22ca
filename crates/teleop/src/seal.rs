//! Attachments bound to the shared secret. rmw_zenoh's attachment (a
//! sequence number, a send time and a publisher id) is written by the
//! publisher and taken on trust; with a secret, phalanx appends a seal to
//! it: the user of the secret file's first line and an HMAC-SHA256 over
//! the key expression, the attachment, that user and the payload, keyed
//! by a hash of the user's password. A receiver with the same dictionary takes only
//! samples whose seal checks under the named user's password, and takes
//! the sender to be that user's publisher: a holder of another line of
//! the file cannot speak under this user's id.
//!
//! rmw_zenoh reads the attachment's first 33 bytes and ignores what
//! follows, so ROS 2 subscribers still read sealed samples.
//!
//! Wire form after the 33 bytes: version (1), the user's length in one
//! byte, the user, and the 32-byte tag.

use crate::keys::Attachment;
use hmac::{Hmac, Mac};
use sha2::{Digest, Sha256};
use std::sync::Arc;

type HmacSha256 = Hmac<Sha256>;

/// Bytes of a seal's tag.
pub const TAG_LEN: usize = 32;

/// The longest user name, bytes.
pub const MAX_USER_LEN: usize = 64;

/// The longest attachment any sender writes, sealed or not, bytes.
pub const MAX_ATTACHMENT_LEN: usize = Attachment::LEN + 2 + MAX_USER_LEN + TAG_LEN;

/// The seal's format version.
const VERSION: u8 = 1;

/// A user's key is the SHA-256 of this and the password: a key for this
/// one use, apart from Zenoh's own challenge-response with the password.
const KEY_LABEL: &[u8] = b"phalanx-teleop seal v1";

/// The lines of a shared-secret file (Zenoh's user/password dictionary):
/// every non-empty line `user:password`, each side trimmed and not empty,
/// a user at most [`MAX_USER_LEN`] bytes without control characters,
/// no user twice. The reason names the line, never its content.
///
/// # Errors
///
/// The reason a line is refused, or that there is none.
pub fn dictionary(text: &str) -> Result<Vec<(&str, &str)>, String> {
    let mut lines = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let n = n + 1;
        let Some((user, password)) = line.split_once(':') else {
            return Err(format!("line {n} is not user:password"));
        };
        let (user, password) = (user.trim(), password.trim());
        if user.is_empty() || password.is_empty() {
            return Err(format!("line {n}: user:password, neither side empty"));
        }
        if user.len() > MAX_USER_LEN || user.chars().any(char::is_control) {
            return Err(format!(
                "line {n}: a user is at most {MAX_USER_LEN} bytes, without control characters"
            ));
        }
        if lines.iter().any(|&(u, _)| u == user) {
            return Err(format!("line {n} repeats user {user:?}"));
        }
        lines.push((user, password));
    }
    if lines.is_empty() {
        return Err("no user:password line".into());
    }
    Ok(lines)
}

/// Why a sample's attachment was not taken under a seal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// No seal (a plain rmw_zenoh attachment, or another version).
    Unsealed,
    /// Not an attachment at all: cut short, or lengths that disagree.
    Malformed,
    /// A user the dictionary does not have.
    UnknownUser,
    /// The tag does not check: written without the user's password, or
    /// over another key, attachment or payload.
    BadTag,
}

/// An attachment whose seal checked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sealed {
    /// The attachment as written.
    pub attachment: Attachment,
    /// The user whose password sealed it.
    pub user: Arc<str>,
    /// The sender's id bound to that user: the same publisher id under
    /// another user is another sender.
    pub sender: [u8; 16],
}

/// The keys of a shared-secret file: the first line's seals what this
/// side sends, every line's checks what it receives.
#[derive(Clone)]
pub struct Seal {
    /// Users and their keys, the file's first line first.
    users: Vec<(Arc<str>, [u8; 32])>,
}

impl core::fmt::Debug for Seal {
    /// The users only: keys never leave this type.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let users: Vec<&str> = self.users.iter().map(|(u, _)| &**u).collect();
        f.debug_struct("Seal").field("users", &users).finish()
    }
}

/// HMAC-SHA256 under a 32-byte key (zero-padded to the block, as HMAC
/// pads any short key).
fn mac(key: &[u8; 32]) -> HmacSha256 {
    let mut block = [0; 64];
    block[..32].copy_from_slice(key);
    <HmacSha256 as Mac>::new(&block.into())
}

/// The tag's input after the key: the key expression (with its length, so
/// that no two inputs run together), the attachment and seal header, the
/// payload.
fn tagged(mut m: HmacSha256, key_expr: &str, head: &[u8], payload: &[u8]) -> HmacSha256 {
    m.update(&(key_expr.len() as u64).to_le_bytes());
    m.update(key_expr.as_bytes());
    m.update(head);
    m.update(payload);
    m
}

/// The sender id of publisher `gid` under `user`.
fn bound_sender(user: &str, gid: &[u8; 16]) -> [u8; 16] {
    let mut h = Sha256::new();
    h.update(b"phalanx-teleop sender");
    h.update([user.len() as u8]);
    h.update(user.as_bytes());
    h.update(gid);
    let mut id = [0; 16];
    id.copy_from_slice(&h.finalize()[..16]);
    id
}

impl Seal {
    /// The keys of a dictionary's text (see [`dictionary`]).
    ///
    /// # Errors
    ///
    /// As [`dictionary`].
    pub fn new(text: &str) -> Result<Self, String> {
        let users = dictionary(text)?
            .into_iter()
            .map(|(user, password)| {
                let key = Sha256::new()
                    .chain_update(KEY_LABEL)
                    .chain_update(password.as_bytes())
                    .finalize();
                (Arc::from(user), key.into())
            })
            .collect();
        Ok(Self { users })
    }

    /// The user whose line seals what this side sends.
    pub fn user(&self) -> &str {
        &self.users[0].0
    }

    /// `attachment` with its seal over `key_expr` and `payload`.
    pub fn seal(&self, key_expr: &str, attachment: &Attachment, payload: &[u8]) -> Vec<u8> {
        let (user, key) = &self.users[0];
        let mut out = Vec::with_capacity(Attachment::LEN + 2 + user.len() + TAG_LEN);
        out.extend_from_slice(&attachment.to_bytes());
        // At most MAX_USER_LEN, checked by `dictionary`.
        out.extend_from_slice(&[VERSION, user.len() as u8]);
        out.extend_from_slice(user.as_bytes());
        let tag = tagged(mac(key), key_expr, &out, payload).finalize();
        out.extend_from_slice(&tag.into_bytes());
        out
    }

    /// The attachment of a sample on `key_expr` with `payload`, if its
    /// seal checks under one of the dictionary's users (in constant time).
    ///
    /// # Errors
    ///
    /// Why it does not.
    pub fn open(&self, key_expr: &str, bytes: &[u8], payload: &[u8]) -> Result<Sealed, Refused> {
        let head_len = Attachment::LEN + 2;
        if bytes.len() < head_len {
            return Err(if bytes.len() == Attachment::LEN {
                Refused::Unsealed
            } else {
                Refused::Malformed
            });
        }
        let attachment =
            Attachment::from_bytes(&bytes[..Attachment::LEN]).map_err(|_| Refused::Malformed)?;
        let (version, user_len) = (bytes[Attachment::LEN], usize::from(bytes[head_len - 1]));
        if version != VERSION {
            return Err(Refused::Unsealed);
        }
        if bytes.len() != head_len + user_len + TAG_LEN {
            return Err(Refused::Malformed);
        }
        let (head, tag) = bytes.split_at(head_len + user_len);
        let user = core::str::from_utf8(&head[head_len..]).map_err(|_| Refused::UnknownUser)?;
        let (user, key) = self
            .users
            .iter()
            .find(|(u, _)| &**u == user)
            .ok_or(Refused::UnknownUser)?;
        tagged(mac(key), key_expr, head, payload)
            .verify_slice(tag)
            .map_err(|_| Refused::BadTag)?;
        Ok(Sealed {
            sender: bound_sender(user, &attachment.gid),
            attachment,
            user: user.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEY: &str = "0/phalanx/joint_targets/sensor_msgs::msg::dds_::JointState_/RIHS01_x";

    fn attachment(sequence: i64) -> Attachment {
        Attachment {
            sequence,
            source_time_ns: 1_700_000_000_000_000_000,
            gid: [9; 16],
        }
    }

    #[test]
    fn dictionaries_are_read_line_by_line_and_refused_by_line_number() {
        assert_eq!(
            dictionary("\n  operator : pw one \nmonitor:two\n").unwrap(),
            [("operator", "pw one"), ("monitor", "two")]
        );
        for (text, reason) in [
            ("", "no user:password line"),
            ("operator:a\nnocolon\n", "line 2 is not user:password"),
            ("operator:  \n", "line 1: user:password, neither side empty"),
            ("a:1\na:2\n", "line 2 repeats user \"a\""),
        ] {
            assert_eq!(dictionary(text).unwrap_err(), reason, "{text:?}");
        }
        let long = format!("{}:pw", "u".repeat(MAX_USER_LEN + 1));
        assert!(dictionary(&long).unwrap_err().contains("at most 64 bytes"));
        assert!(dictionary("op\u{7}:pw").is_err());
        // The password never appears in a reason.
        assert!(
            !dictionary("a:secret-pw\na:secret-pw")
                .unwrap_err()
                .contains("secret")
        );
    }

    #[test]
    fn a_seal_opens_under_its_users_password_only() {
        let operator = Seal::new("operator:correct horse\nmonitor:staple\n").unwrap();
        let robot = Seal::new("monitor:staple\noperator:correct horse\n").unwrap();
        assert_eq!(operator.user(), "operator");
        let payload = b"\x00\x01\x00\x00positions";
        let sealed = operator.seal(KEY, &attachment(7), payload);
        assert_eq!(sealed.len(), 33 + 2 + 8 + 32);
        // rmw_zenoh reads the first 33 bytes as the plain attachment.
        assert_eq!(
            Attachment::from_bytes(&sealed[..33]).unwrap(),
            attachment(7)
        );
        let opened = robot.open(KEY, &sealed, payload).unwrap();
        assert_eq!(opened.attachment, attachment(7));
        assert_eq!(&*opened.user, "operator");
        assert_eq!(opened.sender, bound_sender("operator", &[9; 16]));
        assert_ne!(opened.sender, [9; 16]);

        // Another password for the same user, another payload, key,
        // sequence or user: refused.
        let impostor = Seal::new("operator:guess\n").unwrap();
        let forged = impostor.seal(KEY, &attachment(7), payload);
        assert_eq!(robot.open(KEY, &forged, payload), Err(Refused::BadTag));
        assert_eq!(robot.open(KEY, &sealed, b"other"), Err(Refused::BadTag));
        assert_eq!(
            robot.open("0/phalanx/joint_states", &sealed, payload),
            Err(Refused::BadTag)
        );
        let mut bumped = sealed.clone();
        bumped[..8].copy_from_slice(&i64::MAX.to_le_bytes());
        assert_eq!(robot.open(KEY, &bumped, payload), Err(Refused::BadTag));
        let stranger = Seal::new("stranger:x\n").unwrap();
        let unknown = stranger.seal(KEY, &attachment(7), payload);
        assert_eq!(
            robot.open(KEY, &unknown, payload),
            Err(Refused::UnknownUser)
        );
        // Renamed in place to another user of the file: that user's key
        // does not check the tag.
        let twins = Seal::new("operator:correct horse\noperatos:other\n").unwrap();
        let mut renamed = sealed.clone();
        renamed[35..43].copy_from_slice(b"operatos");
        assert_eq!(twins.open(KEY, &renamed, payload), Err(Refused::BadTag));
        assert!(twins.open(KEY, &sealed, payload).is_ok());
    }

    #[test]
    fn the_longest_user_makes_the_longest_attachment() {
        assert_eq!(MAX_ATTACHMENT_LEN, 33 + 2 + 64 + 32);
        let user = "u".repeat(MAX_USER_LEN);
        let seal = Seal::new(&format!("{user}:pw")).unwrap();
        let sealed = seal.seal(KEY, &attachment(3), b"p");
        assert_eq!(sealed.len(), 131);
        assert_eq!(&*seal.open(KEY, &sealed, b"p").unwrap().user, user);
    }

    #[test]
    fn the_same_publisher_id_under_another_user_is_another_sender() {
        let both = Seal::new("operator:a\nmonitor:b\n").unwrap();
        let monitor = Seal::new("monitor:b\n").unwrap();
        let payload = b"p";
        let from_operator = both.open(KEY, &both.seal(KEY, &attachment(1), payload), payload);
        let from_monitor = both.open(KEY, &monitor.seal(KEY, &attachment(1), payload), payload);
        let (a, b) = (from_operator.unwrap(), from_monitor.unwrap());
        assert_eq!(a.attachment.gid, b.attachment.gid);
        assert_ne!(a.sender, b.sender);
        assert_eq!(&*b.user, "monitor");
    }

    #[test]
    fn plain_short_and_inconsistent_attachments_are_refused() {
        let seal = Seal::new("operator:a\n").unwrap();
        let plain = attachment(1).to_bytes();
        assert_eq!(seal.open(KEY, &plain, b""), Err(Refused::Unsealed));
        assert_eq!(seal.open(KEY, &plain[..20], b""), Err(Refused::Malformed));
        let sealed = seal.seal(KEY, &attachment(1), b"");
        let mut other_version = sealed.clone();
        other_version[33] = 2;
        assert_eq!(seal.open(KEY, &other_version, b""), Err(Refused::Unsealed));
        assert_eq!(
            seal.open(KEY, &sealed[..sealed.len() - 1], b""),
            Err(Refused::Malformed)
        );
        let mut long_user = sealed.clone();
        long_user[34] = 200;
        assert_eq!(seal.open(KEY, &long_user, b""), Err(Refused::Malformed));
        let mut bad_gid_len = sealed.clone();
        bad_gid_len[16] = 15;
        assert_eq!(seal.open(KEY, &bad_gid_len, b""), Err(Refused::Malformed));
        assert!(sealed.len() <= MAX_ATTACHMENT_LEN);
        // A header with no user or tag: another version is unsealed.
        let mut header = plain.to_vec();
        header.extend_from_slice(&[2, 0]);
        assert_eq!(seal.open(KEY, &header, b""), Err(Refused::Unsealed));
        header[33] = 1;
        assert_eq!(seal.open(KEY, &header, b""), Err(Refused::Malformed));
        // Debug shows the users, never a password or key.
        let shown = format!("{:?}", Seal::new("operator:hunter2\n").unwrap());
        assert_eq!(shown, "Seal { users: [\"operator\"] }");
    }
}
