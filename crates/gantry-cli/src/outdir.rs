//! An output folder that appears complete or not at all.
//!
//! Files are written into a temporary sibling folder (`.NAME.partial-PID`); [`StagedDir::commit`]
//! moves it into place with a rename, replacing an existing folder of the same name. Dropping a
//! [`StagedDir`] without committing removes the temporary folder.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// A temporary output folder that becomes `final_dir` on [`StagedDir::commit`].
#[derive(Debug)]
pub struct StagedDir {
    staging: PathBuf,
    final_dir: PathBuf,
    committed: bool,
}

impl StagedDir {
    /// Creates the temporary sibling of `final_dir` (and `final_dir`'s parent, if missing).
    pub fn create(final_dir: &Path) -> Result<Self> {
        let name = final_dir
            .file_name()
            .with_context(|| format!("output folder {} has no name", final_dir.display()))?
            .to_string_lossy()
            .into_owned();
        let parent = match final_dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if final_dir.exists() && !final_dir.is_dir() {
            bail!(
                "output path {} exists and is not a folder",
                final_dir.display()
            );
        }
        fs::create_dir_all(&parent)
            .with_context(|| format!("cannot create folder {}", parent.display()))?;
        let staging = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if staging.exists() {
            fs::remove_dir_all(&staging)
                .with_context(|| format!("cannot clear {}", staging.display()))?;
        }
        fs::create_dir(&staging)
            .with_context(|| format!("cannot create folder {}", staging.display()))?;
        Ok(Self {
            staging,
            final_dir: final_dir.to_path_buf(),
            committed: false,
        })
    }

    /// The folder to write into now.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The folder the outputs will have once committed.
    pub fn final_path(&self) -> &Path {
        &self.final_dir
    }

    /// Writes `contents` to `rel` inside the staging folder, creating sub-folders.
    pub fn write(&self, rel: impl AsRef<Path>, contents: impl AsRef<[u8]>) -> Result<PathBuf> {
        let p = self.staging.join(rel.as_ref());
        if let Some(dir) = p.parent() {
            fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        }
        fs::write(&p, contents).with_context(|| format!("cannot write {}", p.display()))?;
        Ok(p)
    }

    /// Moves the staging folder to its final name, replacing a previous output folder.
    pub fn commit(mut self) -> Result<PathBuf> {
        if self.final_dir.exists() {
            let old = self.staging.with_file_name(format!(
                ".{}.old-{}",
                self.final_dir
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                std::process::id()
            ));
            fs::rename(&self.final_dir, &old).with_context(|| {
                format!("cannot move the old {} aside", self.final_dir.display())
            })?;
            fs::rename(&self.staging, &self.final_dir)
                .with_context(|| format!("cannot rename {} into place", self.staging.display()))?;
            fs::remove_dir_all(&old)
                .with_context(|| format!("cannot remove the old outputs {}", old.display()))?;
        } else {
            fs::rename(&self.staging, &self.final_dir)
                .with_context(|| format!("cannot rename {} into place", self.staging.display()))?;
        }
        self.committed = true;
        Ok(self.final_dir.clone())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.staging);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commit_replaces_and_drop_cleans_up() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("nested/out");
        let s = StagedDir::create(&out).unwrap();
        s.write("a/b.txt", "1").unwrap();
        assert!(!out.exists());
        s.commit().unwrap();
        assert_eq!(fs::read_to_string(out.join("a/b.txt")).unwrap(), "1");

        let s = StagedDir::create(&out).unwrap();
        s.write("c.txt", "2").unwrap();
        s.commit().unwrap();
        assert!(!out.join("a/b.txt").exists());
        assert!(out.join("c.txt").exists());

        let s = StagedDir::create(&out).unwrap();
        let staging = s.path().to_path_buf();
        s.write("d.txt", "3").unwrap();
        drop(s);
        assert!(!staging.exists());
        assert!(!out.join("d.txt").exists());
        let leftovers: Vec<_> = fs::read_dir(out.parent().unwrap()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "only the committed folder remains");
    }
}
