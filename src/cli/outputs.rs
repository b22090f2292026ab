//! A command's output files, checked before the command computes anything
//! and then written all or nothing (`curve`'s CSV and TOML, the files of
//! `defaults write`).
//!
//! [`Outputs::plan`] resolves each path (links followed: the file a link
//! points to is the one written, and the link stays) and refuses, naming
//! the flag: a folder; a missing or unwritable folder; two outputs that are
//! the same file (after canonicalisation, or hard links to one file). A
//! regular file, or a new one, gets a temporary file in its own folder at
//! once (so an unwritable folder is known before the work starts; the
//! temporary files are removed if anything fails). Anything else that
//! exists, a device such as /dev/null or a FIFO, is written directly, in
//! place (it cannot be renamed over); two outputs may both be the same
//! such file.
//!
//! [`Outputs::write`] writes every temporary file and syncs it, then the
//! devices and FIFOs, and only then renames the temporary files over their
//! targets: a failure before the renames (a full disk, /dev/full) leaves
//! every regular target as it was. What went to a device cannot be taken
//! back. New files get the permissions of any new file (the umask's), a
//! replaced file keeps its own.

use std::io::Write;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};

/// One output: where it goes and how it is written.
struct Output {
    /// The flag and path as given, for messages (`--toml x.toml`).
    shown: String,
    /// The canonical file written (for a new file, its folder's canonical
    /// path and its name).
    target: PathBuf,
    kind: Kind,
}

enum Kind {
    /// A regular file, or a new one: written to `tmp`, then renamed.
    Regular {
        tmp: tempfile::NamedTempFile,
        /// The permissions of the file it replaces.
        mode: Option<u32>,
        /// The device and inode of the file it replaces.
        id: Option<(u64, u64)>,
    },
    /// A device or FIFO, written in place.
    Special,
}

/// Checked output files, written by [`Outputs::write`].
pub struct Outputs {
    files: Vec<Output>,
}

impl Outputs {
    /// Check the outputs `(flag, path)` (a flag such as `Some("--out")`
    /// names the path in messages) and prepare their temporary files.
    pub fn plan(outputs: Vec<(Option<&'static str>, PathBuf)>) -> anyhow::Result<Self> {
        let mut files: Vec<Output> = Vec::with_capacity(outputs.len());
        for (flag, path) in outputs {
            let shown = match flag {
                Some(f) => format!("{f} {}", path.display()),
                None => path.display().to_string(),
            };
            let out = resolve(&shown, &path)?;
            let same = |a: &Output, b: &Output| match (&a.kind, &b.kind) {
                (Kind::Special, Kind::Special) => false,
                (Kind::Regular { id: Some(x), .. }, Kind::Regular { id: Some(y), .. }) if x == y => true,
                _ => a.target == b.target,
            };
            if let Some(other) = files.iter().find(|o| same(o, &out)) {
                bail!(
                    "{} and {} are the same file ({}); give each output its own path",
                    other.shown,
                    out.shown,
                    out.target.display()
                );
            }
            files.push(out);
        }
        Ok(Outputs { files })
    }

    /// Write `contents[i]` to output `i`, all or nothing (see the module
    /// comment).
    pub fn write(self, contents: &[&[u8]]) -> anyhow::Result<()> {
        assert_eq!(contents.len(), self.files.len(), "one content per output");
        let mut files = self.files;
        for (o, bytes) in files.iter_mut().zip(contents) {
            if let Kind::Regular { tmp, mode, .. } = &mut o.kind {
                if let Some(m) = mode {
                    tmp.as_file()
                        .set_permissions(std::fs::Permissions::from_mode(*m))
                        .with_context(|| {
                            format!("{}: cannot set the permissions of {}", o.shown, tmp.path().display())
                        })?;
                }
                tmp.write_all(bytes)
                    .and_then(|()| tmp.as_file().sync_all())
                    .with_context(|| format!("{}: cannot write {}", o.shown, tmp.path().display()))?;
            }
        }
        let mut written: Vec<&str> = Vec::new();
        for (o, bytes) in files.iter().zip(contents) {
            if let Kind::Special = o.kind {
                std::fs::OpenOptions::new()
                    .write(true)
                    .open(&o.target)
                    .and_then(|mut f| f.write_all(bytes).and_then(|()| f.flush()))
                    .with_context(|| {
                        let devices = match written.as_slice() {
                            [] => String::new(),
                            w => format!(" ({} written already)", w.join(", ")),
                        };
                        format!("{}: cannot write it; no file was replaced{devices}", o.shown)
                    })?;
                written.push(&o.shown);
            }
        }
        let mut dirs = Vec::new();
        for o in files {
            if let Kind::Regular { tmp, .. } = o.kind {
                tmp.persist(&o.target)
                    .map_err(|e| anyhow!("{}: cannot rename the new file into place: {}", o.shown, e.error))?;
                let dir = o.target.parent().unwrap_or(Path::new("/")).to_owned();
                if !dirs.contains(&dir) {
                    dirs.push(dir);
                }
            }
        }
        for d in dirs {
            std::fs::File::open(&d)
                .and_then(|f| f.sync_all())
                .with_context(|| format!("cannot sync the folder {}", d.display()))?;
        }
        Ok(())
    }
}

/// One output's target and kind, or why it cannot be written.
fn resolve(shown: &str, path: &Path) -> anyhow::Result<Output> {
    if let Ok(link) = std::fs::symlink_metadata(path) {
        let target = std::fs::canonicalize(path).map_err(|e| {
            if link.file_type().is_symlink() {
                anyhow!("{shown} is a link to nothing ({e}); remove it or choose another path")
            } else {
                anyhow!("{shown}: {e}")
            }
        })?;
        let meta = std::fs::metadata(&target).with_context(|| shown.to_string())?;
        if meta.is_dir() {
            bail!("{shown} is a folder; give a file path");
        }
        if !meta.is_file() {
            // SAFETY: access(2) reads the NUL-terminated path only.
            let writable = std::ffi::CString::new(target.as_os_str().as_encoded_bytes())
                .is_ok_and(|c| unsafe { libc::access(c.as_ptr(), libc::W_OK) } == 0);
            if !writable {
                bail!("{shown} cannot be written (no permission); choose another path");
            }
            return Ok(Output {
                shown: shown.into(),
                target,
                kind: Kind::Special,
            });
        }
        let dir = target.parent().unwrap_or(Path::new("/")).to_owned();
        let tmp = temp_in(shown, &dir)?;
        return Ok(Output {
            shown: shown.into(),
            target,
            kind: Kind::Regular {
                tmp,
                mode: Some(meta.permissions().mode()),
                id: Some((meta.dev(), meta.ino())),
            },
        });
    }
    let Some(name) = path.file_name() else {
        bail!("{shown} names no file; give a file path");
    };
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let dir = std::fs::canonicalize(parent)
        .ok()
        .filter(|d| d.is_dir())
        .ok_or_else(|| {
            anyhow!(
                "{shown}: the folder {} does not exist; create it first (mkdir -p) or choose another path",
                parent.display()
            )
        })?;
    let tmp = temp_in(shown, &dir)?;
    Ok(Output {
        shown: shown.into(),
        target: dir.join(name),
        kind: Kind::Regular {
            tmp,
            mode: None,
            id: None,
        },
    })
}

/// A temporary file in `dir` with the permissions of a new file.
fn temp_in(shown: &str, dir: &Path) -> anyhow::Result<tempfile::NamedTempFile> {
    tempfile::Builder::new()
        .prefix(".hvac-setpoint-")
        .suffix(".partial")
        .permissions(std::fs::Permissions::from_mode(0o666))
        .tempfile_in(dir)
        .with_context(|| format!("{shown}: cannot create a file in {}", dir.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(paths: &[&Path]) -> anyhow::Result<Outputs> {
        Outputs::plan(paths.iter().map(|p| (Some("--out"), p.to_path_buf())).collect())
    }

    #[test]
    fn a_failed_write_changes_no_file_and_leaves_no_temporary_file() {
        let d = tempfile::tempdir().unwrap();
        let (a, b) = (d.path().join("a"), d.path().join("b"));
        std::fs::write(&a, "old a").unwrap();
        let o = Outputs::plan(vec![(None, a.clone()), (None, b.clone()), (None, "/dev/full".into())]).unwrap();
        let err = o.write(&[b"new a", b"new b", b"x"]).unwrap_err();
        assert!(format!("{err:#}").contains("/dev/full"), "{err:#}");
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "old a");
        assert!(!b.exists());
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);

        plan(&[&a, &b]).unwrap().write(&[b"new a", b"new b"]).unwrap();
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "new a");
        assert_eq!(std::fs::read_to_string(&b).unwrap(), "new b");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 2);
    }

    #[test]
    fn the_same_file_twice_is_refused_however_it_is_named() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a");
        std::fs::create_dir(d.path().join("sub")).unwrap();
        assert!(plan(&[&a, &d.path().join("sub/../a")]).is_err());
        std::fs::write(&a, "").unwrap();
        std::fs::hard_link(&a, d.path().join("h")).unwrap();
        std::os::unix::fs::symlink(&a, d.path().join("l")).unwrap();
        for other in ["h", "l"] {
            let e = plan(&[&a, &d.path().join(other)]).err().unwrap();
            assert!(e.to_string().contains("same file"), "{other}: {e}");
        }
        // Devices may repeat: nothing is renamed over them.
        plan(&[Path::new("/dev/null"), Path::new("/dev/null")]).unwrap();
    }

    #[test]
    fn a_link_is_followed_and_kept() {
        let d = tempfile::tempdir().unwrap();
        let (real, link) = (d.path().join("real"), d.path().join("link"));
        std::fs::write(&real, "old").unwrap();
        std::os::unix::fs::symlink(&real, &link).unwrap();
        plan(&[&link]).unwrap().write(&[b"new"]).unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
    }

    #[test]
    fn folders_and_missing_folders_are_refused_before_anything_is_written() {
        let d = tempfile::tempdir().unwrap();
        let e = plan(&[d.path()]).err().unwrap();
        assert!(e.to_string().contains("is a folder"), "{e}");
        let e = plan(&[&d.path().join("no/such/file")]).err().unwrap();
        assert!(e.to_string().contains("does not exist"), "{e}");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
    }
}
