//! The shared key of a robot link: 32 random bytes in a file of its own (64 hex digits and a
//! newline, mode 0600), written by `amca keygen` and read by both sides with `--key`.

use crate::protocol::MacKey;
use std::io::{Read, Write};
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::path::Path;

/// The shared key of a link.
#[derive(Clone, PartialEq, Eq)]
pub struct Key {
    mac: MacKey,
    loopback: bool,
}

impl std::fmt::Debug for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.loopback {
            f.write_str("Key(loopback, no secret)")
        } else {
            f.write_str("Key(…)")
        }
    }
}

/// Why a key file was refused.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// It could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Group or others may read or write it.
    #[error(
        "{path}: the key file is accessible by others (mode {mode:04o}); run `chmod 600 {path}`"
    )]
    Permissions {
        /// The file.
        path: String,
        /// Its permission bits.
        mode: u32,
    },
    /// Not a regular file, or not 64 hex digits.
    #[error("{path}: {why}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
}

impl Key {
    /// No key file: the all-zero key. It authenticates nothing (anyone may compute its
    /// MACs), so a link without a key file is allowed on loopback only.
    pub const LOOPBACK: Key = Key {
        mac: MacKey::new([0; 32]),
        loopback: true,
    };

    /// A fresh random key (from the operating system's generator).
    pub fn generate() -> std::io::Result<Key> {
        let mut b = [0u8; 32];
        getrandom::fill(&mut b).map_err(std::io::Error::other)?;
        Ok(Key {
            mac: MacKey::new(b),
            loopback: false,
        })
    }

    /// Whether this is [`Key::LOOPBACK`].
    pub fn is_loopback_only(&self) -> bool {
        self.loopback
    }

    /// The MAC key of the handshake.
    pub fn mac(&self) -> &MacKey {
        &self.mac
    }

    /// Reads a key file: a regular file (not followed through a symlink), mode 0600 or
    /// stricter, holding 64 hex digits (surrounding whitespace ignored).
    pub fn load(path: &Path) -> Result<Key, KeyError> {
        let p = path.display().to_string();
        let io = |source| KeyError::Io {
            path: p.clone(),
            source,
        };
        let mut f = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(path)
            .map_err(io)?;
        let meta = f.metadata().map_err(io)?;
        if !meta.is_file() {
            return Err(KeyError::Format {
                path: p,
                why: "not a regular file".into(),
            });
        }
        let mode = meta.permissions().mode() & 0o7777;
        if mode & 0o077 != 0 {
            return Err(KeyError::Permissions { path: p, mode });
        }
        let mut text = String::new();
        Read::take(&mut f, 1024)
            .read_to_string(&mut text)
            .map_err(io)?;
        let hex = text.trim();
        let bad = || KeyError::Format {
            path: p.clone(),
            why: "expected 64 hex digits (a key written by `amca keygen`)".into(),
        };
        if hex.len() != 64 || !hex.bytes().all(|c| c.is_ascii_hexdigit()) {
            return Err(bad());
        }
        let mut b = [0u8; 32];
        for (i, chunk) in hex.as_bytes().chunks(2).enumerate() {
            let s = std::str::from_utf8(chunk).map_err(|_| bad())?;
            b[i] = u8::from_str_radix(s, 16).map_err(|_| bad())?;
        }
        if b == [0; 32] {
            return Err(KeyError::Format {
                path: p,
                why: "the all-zero key is the no-key key (anyone can compute its MACs): write a real one with `amca keygen`".into(),
            });
        }
        Ok(Key {
            mac: MacKey::new(b),
            loopback: false,
        })
    }

    /// Writes a fresh key to a new file `path`, mode 0600 (an existing file is refused,
    /// never replaced).
    pub fn write_new(path: &Path) -> Result<Key, KeyError> {
        let p = path.display().to_string();
        let io = |source| KeyError::Io {
            path: p.clone(),
            source,
        };
        let key = Key::generate().map_err(io)?;
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .custom_flags(libc::O_NOFOLLOW)
            .open(path)
            .map_err(io)?;
        // create_new with mode 0600 under any umask that keeps the owner's bits.
        f.set_permissions(std::fs::Permissions::from_mode(0o600))
            .map_err(io)?;
        let hex: String = key.mac.bytes().iter().map(|b| format!("{b:02x}")).collect();
        f.write_all(format!("{hex}\n").as_bytes()).map_err(io)?;
        f.sync_all().map_err(io)?;
        Ok(key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir() -> tempfile::TempDir {
        tempfile::tempdir().expect("temp dir")
    }

    #[test]
    fn a_written_key_reads_back_and_is_0600() {
        let d = dir();
        let path = d.path().join("link.key");
        let k = Key::write_new(&path).expect("keygen");
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(Key::load(&path).expect("load"), k);
        assert!(!k.is_loopback_only());
        // never replaced
        assert!(matches!(Key::write_new(&path), Err(KeyError::Io { .. })));
        assert_ne!(Key::generate().unwrap(), k, "two keys differ");
    }

    #[test]
    fn a_key_readable_by_others_a_symlink_or_bad_text_is_refused() {
        let d = dir();
        let path = d.path().join("link.key");
        Key::write_new(&path).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = Key::load(&path).unwrap_err();
        assert!(
            matches!(e, KeyError::Permissions { mode: 0o644, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("chmod 600"), "{e}");
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
        let link = d.path().join("via-link.key");
        std::os::unix::fs::symlink(&path, &link).unwrap();
        assert!(Key::load(&link).is_err(), "a symlink is not followed");
        let bad = d.path().join("bad.key");
        std::fs::write(&bad, "zz\n").unwrap();
        std::fs::set_permissions(&bad, std::fs::Permissions::from_mode(0o600)).unwrap();
        assert!(matches!(Key::load(&bad), Err(KeyError::Format { .. })));
        assert!(Key::load(d.path()).is_err(), "a directory is no key");
    }
}
