//! End-to-end message authentication: who may get a command applied to a robot, or a state of
//! it answered, when anyone can reach the bus (PROTOCOL.md, "Authentication").
//!
//! A router's access control decides who may publish, but only where every message passes a
//! router: peers that connect to each other directly bypass it (zenoh #2137), and a stolen login
//! of one robot's plant could publish another robot's states. So the plant and the controller
//! check the sender themselves. Every robot has a secret [`AuthKey`] (32 random bytes, a file
//! outside the repository that only its plant and its controllers hold); every message they
//! publish carries, as its zenoh **attachment**, the tag
//!
//! ```text
//! key_of(expr) = BLAKE2b-256(key = key,          data = "slidewire-auth-v1" 0x00 <key expression>)
//! tag          = BLAKE2b-256(key = key_of(expr), data = <payload>)
//! ```
//!
//! (keyed BLAKE2b with a 32-byte digest, RFC 7693, is a MAC by design: no HMAC construction
//! around it)
//!
//! over the exact payload bytes with a key of its own for every key expression it is published
//! on (so a tag of one robot or direction, a state's say, never verifies on another key; the
//! per-expression key is derived once, so a state costs one BLAKE2b block), and a receiver that holds
//! the key refuses every message whose tag is missing or wrong (`unauthenticated`) before it
//! decodes it. The payload is unchanged: a receiver without the key (a dashboard) reads the
//! messages as before. Replays are no way in: every message names its run (a fresh random id
//! at each plant start) and its sample `k`, and the plant and the controller refuse another
//! run's messages and old samples already.
//!
//! A MAC is symmetric: whoever can verify a robot's messages can also make them. The key is
//! therefore the robot's own (its plant and its controllers hold it, nobody else), and one
//! robot's key says nothing about another's.
//!
//! This module is pure (no I/O but [`AuthKey::load`] and [`AuthKey::save`]); the agents hold a
//! [`Sealer`] per key expression and call [`Sealer::tag`] when they publish and
//! [`Sealer::check`] when they receive ([`AuthKey::tag`] and [`AuthKey::verify`] do the same for
//! any key expression, deriving its key each time).

use std::path::Path;

use crate::MessageKind;
use blake2::digest::consts::U32;
use blake2::digest::core_api::{Buffer, UpdateCore as _, VariableOutputCore as _};
use blake2::digest::{CtOutput, Mac};
use blake2::{Blake2bMac, Blake2bVarCore};

/// Keyed BLAKE2b with 32-byte output.
type Mac256 = Blake2bMac<U32>;

/// Length of a tag (a BLAKE2b-256), bytes.
pub const TAG_LEN: usize = 32;
/// Length of a key, bytes.
pub const KEY_LEN: usize = 32;
/// The domain separator that starts every key derivation (the scheme's version is in it).
pub const DOMAIN: &[u8] = b"slidewire-auth-v1";

/// A robot's secret authentication key. Its `Debug` does not print it.
#[derive(Clone, PartialEq, Eq)]
pub struct AuthKey([u8; KEY_LEN]);

impl std::fmt::Debug for AuthKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("AuthKey(<secret>)")
    }
}

/// Why a message failed authentication.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AuthError {
    /// No attachment: the sender holds no key (or strips it).
    #[error("no authentication tag: the sender holds no key of this robot")]
    Missing,
    /// An attachment that is not a tag of this length.
    #[error("an authentication tag of {0} bytes (a tag has {TAG_LEN})")]
    BadLength(usize),
    /// A tag of the right length that does not match: another key, another key expression or
    /// altered bytes.
    #[error("wrong authentication tag: the sender holds another key, or the message was altered")]
    Mismatch,
}

/// Why a received message was refused before it was decoded ([`Sealer::check`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Unread {
    /// Longer than any message of its kind: refused unread, as decoding would refuse it
    /// ([`DecodeError::TooLong`](crate::DecodeError::TooLong)).
    #[error(transparent)]
    TooLong(crate::DecodeError),
    /// Not authenticated by the robot's key.
    #[error(transparent)]
    Unauthenticated(AuthError),
}

/// A key file could not be read, written or parsed.
#[derive(Debug, thiserror::Error)]
pub enum AuthKeyError {
    /// The file could not be read or written.
    #[error("authentication key {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// Group or others may read (or write) it.
    #[error(
        "authentication key {path} is readable by others (mode {mode:03o}): it is the robot's secret; run `chmod 600 {path}`"
    )]
    Exposed {
        /// The file.
        path: String,
        /// Its permission bits.
        mode: u32,
    },
    /// Not a key file.
    #[error(
        "authentication key {path}: {reason}. A key file holds 64 hexadecimal digits (32 bytes) on one line, optionally after `#` comment lines; `slidewire secure init` writes them"
    )]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The operating system's random source failed.
    #[error("cannot draw a random key: {0}")]
    Random(String),
}

impl AuthKey {
    /// A key from its 32 bytes.
    pub const fn from_bytes(bytes: [u8; KEY_LEN]) -> Self {
        Self(bytes)
    }

    /// A fresh key from the operating system's random source.
    pub fn generate() -> Result<Self, AuthKeyError> {
        let mut bytes = [0u8; KEY_LEN];
        getrandom::fill(&mut bytes).map_err(|e| AuthKeyError::Random(e.to_string()))?;
        Ok(Self(bytes))
    }

    /// Parses a key file's text: `#` comment lines and blank lines, then one line of 64
    /// hexadecimal digits. `path` names the file in errors.
    pub fn parse(text: &str, path: &str) -> Result<Self, AuthKeyError> {
        let format = |reason: String| AuthKeyError::Format { path: path.to_owned(), reason };
        let mut lines =
            text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#'));
        let line = lines.next().ok_or_else(|| format("no key in it".into()))?;
        if lines.next().is_some() {
            return Err(format("more than one key line".into()));
        }
        if line.len() != 2 * KEY_LEN || !line.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(format(format!(
                "the key line has {} characters, not 64 hexadecimal digits",
                line.chars().count()
            )));
        }
        let mut bytes = [0u8; KEY_LEN];
        for (i, byte) in bytes.iter_mut().enumerate() {
            let pair = &line[2 * i..2 * i + 2];
            *byte = u8::from_str_radix(pair, 16).map_err(|e| format(e.to_string()))?;
        }
        Ok(Self(bytes))
    }

    /// Reads a key file, refusing one that group or others may access (on Unix).
    pub fn load(path: &Path) -> Result<Self, AuthKeyError> {
        let name = path.display().to_string();
        let io = |source| AuthKeyError::Io { path: name.clone(), source };
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            let mode = std::fs::metadata(path).map_err(io)?.permissions().mode() & 0o777;
            if mode & 0o077 != 0 {
                return Err(AuthKeyError::Exposed { path: name, mode });
            }
        }
        let text = std::fs::read_to_string(path).map_err(io)?;
        Self::parse(&text, &name)
    }

    /// Writes the key to a new file (mode 0600 on Unix; an existing file is an error, never
    /// overwritten), with `comment` as a `#` line above it.
    pub fn save(&self, path: &Path, comment: &str) -> Result<(), AuthKeyError> {
        use std::io::Write as _;
        let io = |source| AuthKeyError::Io { path: path.display().to_string(), source };
        let mut options = std::fs::OpenOptions::new();
        options.write(true).create_new(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt as _;
            options.mode(0o600);
        }
        let mut file = options.open(path).map_err(io)?;
        let comment: String = comment.chars().filter(|c| *c != '\n' && *c != '\r').collect();
        writeln!(file, "# {comment}\n{}", self.hex()).map_err(io)?;
        file.sync_all().map_err(io)
    }

    /// The key's 32 bytes, for an implementation of the tag of its own (the Python controller
    /// agent's `hashlib.blake2b`). It is the robot's secret: never log or send it.
    pub const fn bytes(&self) -> &[u8; KEY_LEN] {
        &self.0
    }

    fn hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The key of the messages on `key_expr`.
    fn derived(&self, key_expr: &str) -> [u8; KEY_LEN] {
        let mut derive = mac_with(&self.0);
        derive.update(DOMAIN);
        derive.update(&[0]);
        derive.update(key_expr.as_bytes());
        derive.finalize().into_bytes().into()
    }

    /// The keyed MAC of the messages on `key_expr` (before any payload).
    fn keyed(&self, key_expr: &str) -> Mac256 {
        mac_with(&self.derived(key_expr))
    }

    /// The tag of `payload` published on `key_expr` (the attachment to send with it). A
    /// [`Sealer`] does the same for one key expression at a quarter of the cost (the key derived
    /// and its key block compressed once).
    pub fn tag(&self, key_expr: &str, payload: &[u8]) -> [u8; TAG_LEN] {
        finish(self.keyed(key_expr), payload).into_bytes().into()
    }

    /// Checks the attachment `tag` of `payload` received on `key_expr` (in constant time).
    pub fn verify(
        &self,
        key_expr: &str,
        payload: &[u8],
        tag: Option<&[u8]>,
    ) -> Result<(), AuthError> {
        compare(tag, || finish(self.keyed(key_expr), payload))
    }
}

/// BLAKE2b-256 keyed with `key` (32 bytes: BLAKE2b takes keys of up to 64, so this cannot fail).
fn mac_with(key: &[u8; KEY_LEN]) -> Mac256 {
    <Mac256 as Mac>::new_from_slice(key)
        .unwrap_or_else(|_| unreachable!("BLAKE2b accepts 32-byte keys"))
}

/// `mac`'s MAC of `payload`: the plain way, the key block hashed with the payload.
fn finish(mut mac: Mac256, payload: &[u8]) -> CtOutput<Mac256> {
    mac.update(payload);
    mac.finalize()
}

/// Checks `tag` (an attachment) against `mac` (the MAC of the received payload, computed only
/// for a tag of the right length), in constant time.
fn compare(tag: Option<&[u8]>, mac: impl FnOnce() -> CtOutput<Mac256>) -> Result<(), AuthError> {
    let tag = tag.ok_or(AuthError::Missing)?;
    let tag: [u8; TAG_LEN] = tag.try_into().map_err(|_| AuthError::BadLength(tag.len()))?;
    if mac() == CtOutput::new(tag.into()) { Ok(()) } else { Err(AuthError::Mismatch) }
}

/// The key of one key expression: what a publisher tags with and a receiver checks against.
///
/// The derived key is computed once, and so is the compression of its key block: keyed BLAKE2b
/// hashes the zero-padded key as a first 128-byte block (RFC 7693 §3.3), which is the same for
/// every message on the key expression. [`Blake2bMac`] keeps that block buffered until the first
/// byte of a payload arrives (it would be the last block of an empty message), so each tag cost
/// two compressions; a `Sealer` keeps the state after it, and a message of up to 128 bytes (a
/// state or a command of a robot id up to about 35 bytes) costs one. The tags are the same bytes ([`AuthKey::tag`] computes them
/// the plain way; the tests compare both at every length across three blocks).
#[derive(Clone)]
pub struct Sealer {
    /// The MAC's state after the key block, for a non-empty payload.
    after_key: Blake2bVarCore,
    /// The MAC before the key block: for an empty payload, whose last block the key block is.
    keyed: Mac256,
    key_expr: String,
}

impl std::fmt::Debug for Sealer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sealer").field("key_expr", &self.key_expr).finish_non_exhaustive()
    }
}

impl Sealer {
    /// Tags and checks messages on `key_expr` with `key`.
    pub fn new(key: AuthKey, key_expr: impl Into<String>) -> Self {
        let key_expr = key_expr.into();
        let derived = key.derived(&key_expr);
        let mut after_key = Blake2bVarCore::new_with_params(&[], &[], KEY_LEN, TAG_LEN);
        let mut key_block = blake2::digest::core_api::Block::<Blake2bVarCore>::default();
        key_block[..KEY_LEN].copy_from_slice(&derived);
        after_key.update_blocks(&[key_block]);
        Self { after_key, keyed: mac_with(&derived), key_expr }
    }

    /// The MAC of `payload` (the one [`finish`] computes for the same key and bytes).
    fn mac(&self, payload: &[u8]) -> CtOutput<Mac256> {
        if payload.is_empty() {
            return finish(self.keyed.clone(), payload);
        }
        let mut core = self.after_key.clone();
        let mut buffer = Buffer::<Blake2bVarCore>::default();
        buffer.digest_blocks(payload, |blocks| core.update_blocks(blocks));
        let mut full = Default::default();
        core.finalize_variable_core(&mut buffer, &mut full);
        // BLAKE2b's output of TAG_LEN bytes is the first TAG_LEN of the state (RFC 7693 §3.3).
        let mut out = blake2::digest::Output::<Mac256>::default();
        out.copy_from_slice(&full[..TAG_LEN]);
        CtOutput::new(out)
    }

    /// The key expression.
    pub fn key_expr(&self) -> &str {
        &self.key_expr
    }

    /// The tag of `payload` on this key expression.
    pub fn tag(&self, payload: &[u8]) -> [u8; TAG_LEN] {
        self.mac(payload).into_bytes().into()
    }

    /// Checks `payload` received on this key expression with attachment `tag` (in constant
    /// time).
    pub fn verify(&self, payload: &[u8], tag: Option<&[u8]>) -> Result<(), AuthError> {
        compare(tag, || self.mac(payload))
    }

    /// What every receiver does first with a message of `kind`: refuses one longer than any
    /// of its kind unread (nothing is hashed for it), then checks its tag (PROTOCOL.md,
    /// "Authentication": after the length check, before decoding).
    pub fn check(
        &self,
        kind: MessageKind,
        payload: &[u8],
        tag: Option<&[u8]>,
    ) -> Result<(), Unread> {
        let max = kind.max_len();
        if payload.len() > max {
            return Err(Unread::TooLong(crate::DecodeError::TooLong {
                kind,
                len: payload.len(),
                max,
            }));
        }
        self.verify(payload, tag).map_err(Unread::Unauthenticated)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn unhex(text: &str) -> Vec<u8> {
        (0..text.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&text[i..i + 2], 16).unwrap())
            .collect()
    }

    #[test]
    fn the_mac_is_keyed_blake2b_of_the_documented_input() {
        // RFC 7693 appendix A: BLAKE2b-512 of "abc", through the same crate the tags use.
        use blake2::Digest as _;
        assert_eq!(
            blake2::Blake2b512::digest(b"abc").to_vec(),
            unhex(concat!(
                "ba80a53f981c4d0d6a2797b69f12f6e94c212f14685ac4b74b12bb6fdbffa2d1",
                "7d87c5392aab792dc252d5de4533cc9518d38aa8dbf1925ab92386edd4009923"
            ))
        );
        // The tag is keyed BLAKE2b of the payload under keyed BLAKE2b of DOMAIN 0 key_expr.
        let key = AuthKey::from_bytes([7; KEY_LEN]);
        let mut derive = <Mac256 as Mac>::new_from_slice(&[7; KEY_LEN]).unwrap();
        derive.update(b"slidewire-auth-v1\0slidewire/arm1/cmd");
        let derived = derive.finalize().into_bytes();
        let mut mac = <Mac256 as Mac>::new_from_slice(&derived).unwrap();
        mac.update(b"payload");
        let expected: [u8; TAG_LEN] = mac.finalize().into_bytes().into();
        assert_eq!(key.tag("slidewire/arm1/cmd", b"payload"), expected);
        let sealer = Sealer::new(key, "slidewire/arm1/cmd");
        assert_eq!(sealer.tag(b"payload"), expected);
        assert_eq!(sealer.verify(b"payload", Some(&expected)), Ok(()));
        assert_eq!(sealer.verify(b"payloaD", Some(&expected)), Err(AuthError::Mismatch));
    }

    #[test]
    fn a_sealer_tags_as_the_plain_mac_at_every_length_across_three_blocks() {
        // The sealer starts after the compressed key block; the plain MAC buffers the key block.
        // They must agree on every payload: empty (the key block is the last), shorter than a
        // block, exactly one (127, 128, 129: BLAKE2b's lazy last block), two and three blocks.
        let key = AuthKey::from_bytes(core::array::from_fn(|i| (i * 37 + 5) as u8));
        let expr = "slidewire/arm1/state";
        let sealer = Sealer::new(key.clone(), expr);
        let payload: Vec<u8> = (0..=400u32).map(|i| (i * 131 % 251) as u8).collect();
        for len in 0..=payload.len() {
            let bytes = &payload[..len];
            let tag = key.tag(expr, bytes);
            assert_eq!(sealer.tag(bytes), tag, "length {len}");
            assert_eq!(sealer.verify(bytes, Some(&tag)), Ok(()), "length {len}");
            assert_eq!(key.verify(expr, bytes, Some(&sealer.tag(bytes))), Ok(()), "length {len}");
            let mut flipped = tag;
            flipped[len % TAG_LEN] ^= 0x80;
            assert_eq!(sealer.verify(bytes, Some(&flipped)), Err(AuthError::Mismatch));
        }
        assert_eq!(sealer.verify(b"abc", None), Err(AuthError::Missing));
        assert_eq!(sealer.verify(b"abc", Some(&[0; 33])), Err(AuthError::BadLength(33)));
    }

    #[test]
    fn a_tag_verifies_only_with_its_key_its_key_expression_and_its_bytes() {
        let key = AuthKey::from_bytes([1; KEY_LEN]);
        let other = AuthKey::from_bytes([2; KEY_LEN]);
        let tag = key.tag("slidewire/arm1/state", b"abc");
        assert_eq!(key.verify("slidewire/arm1/state", b"abc", Some(&tag)), Ok(()));
        assert_eq!(
            other.verify("slidewire/arm1/state", b"abc", Some(&tag)),
            Err(AuthError::Mismatch)
        );
        assert_eq!(
            key.verify("slidewire/arm2/state", b"abc", Some(&tag)),
            Err(AuthError::Mismatch)
        );
        assert_eq!(key.verify("slidewire/arm1/cmd", b"abc", Some(&tag)), Err(AuthError::Mismatch));
        assert_eq!(
            key.verify("slidewire/arm1/state", b"abd", Some(&tag)),
            Err(AuthError::Mismatch)
        );
        assert_eq!(key.verify("slidewire/arm1/state", b"abc", None), Err(AuthError::Missing));
        assert_eq!(
            key.verify("slidewire/arm1/state", b"abc", Some(&tag[..31])),
            Err(AuthError::BadLength(31))
        );
        let mut flipped = tag;
        flipped[31] ^= 1;
        assert_eq!(
            key.verify("slidewire/arm1/state", b"abc", Some(&flipped)),
            Err(AuthError::Mismatch)
        );
        // The key expression and the payload are never confused.
        assert_ne!(key.tag("a/b", b"c"), key.tag("a/", b"bc"));
    }

    #[test]
    fn key_files_parse_strictly_and_say_what_is_wrong() {
        let hex = "00112233445566778899aabbccddeeff00112233445566778899AABBCCDDEEFF";
        let key = AuthKey::parse(&format!("# arm1\n\n  {hex}  \n"), "k").unwrap();
        assert_eq!(key.hex(), hex.to_lowercase());
        for (text, says) in [
            ("", "no key"),
            ("# only a comment\n", "no key"),
            ("abcd\n", "64 hexadecimal"),
            (&format!("{hex}\n{hex}\n"), "more than one"),
            (&format!("{}zz\n", &hex[..62]), "64 hexadecimal"),
        ] {
            let err = AuthKey::parse(text, "k").unwrap_err().to_string();
            assert!(err.contains(says), "{text:?}: {err}");
        }
        assert_eq!(format!("{key:?}"), "AuthKey(<secret>)");
    }

    #[test]
    fn a_saved_key_loads_back_and_an_exposed_one_is_refused() {
        let dir = std::env::temp_dir().join(format!("slidewire-auth-{}", crate::fresh_id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("arm1.key");
        let key = AuthKey::generate().unwrap();
        assert_ne!(key, AuthKey::generate().unwrap());
        key.save(&path, "robot arm1").unwrap();
        assert_eq!(AuthKey::load(&path).unwrap(), key);
        // Never overwritten.
        assert!(matches!(key.save(&path, "again"), Err(AuthKeyError::Io { .. })));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
            let err = AuthKey::load(&path).unwrap_err();
            assert!(matches!(err, AuthKeyError::Exposed { mode: 0o640, .. }), "{err}");
            assert!(err.to_string().contains("chmod 600"), "{err}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
