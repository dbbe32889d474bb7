//! Output folders that appear complete or not at all, and that never cost a user a byte.
//!
//! Rules (issue "never lose a user's data"):
//! - gantry writes into a hidden sibling staging folder (`.NAME.partial-PID`, marked by a
//!   [`STAGING_MARKER`] file) and moves it into place with renames on [`StagedDir::commit`].
//! - Every output folder carries a manifest ([`MANIFEST`]) listing each file gantry wrote with its
//!   size. An existing folder is replaced only while it holds exactly such files (unchanged
//!   sizes) — i.e. only a previous gantry output; an empty folder is taken over. Anything else
//!   (a project folder, the scenarios' folder, an old output the user added files to, a symbolic
//!   link) is refused with exit code 2 before anything runs, naming what is there.
//! - `--force` is the explicit way out: the existing folder is not deleted but kept beside the new
//!   one as `NAME.replaced-UNIXTIME`.
//! - The default folder `out/<name>` is replaced only when it was written from the same scenario
//!   file (two scenarios that share a name do not overwrite each other's outputs).
//! - On SIGINT/SIGTERM the staging folders of this process are removed ([`install_signal_cleanup`]);
//!   leftovers of processes that no longer exist (killed with SIGKILL, power loss) are removed,
//!   or an interrupted swap is undone, by the next run that writes beside them.

use std::collections::BTreeMap;
use std::fs;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, RwLock};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use crate::diag::CliError;

/// Name of the manifest that marks a folder as a gantry output.
pub const MANIFEST: &str = ".gantry-output";
/// Name of the marker inside a staging folder (holds the writing process's id).
pub const STAGING_MARKER: &str = ".gantry-staging";
/// Longest part of the output folder's name kept in the staging folder's name, bytes (so that
/// `.NAME.partial-PID` stays within the 255-byte limit of file names).
const STAGING_NAME_BYTES: usize = 200;

/// Who writes an output folder, recorded in its manifest.
#[derive(Clone, Debug)]
pub struct Owner {
    /// The command line, for people reading the manifest.
    pub command: String,
    /// What the outputs are made from: the scenario file's canonical path, or a fixed label for
    /// built-in experiments (`gantry paper`).
    pub source: String,
}

/// How the output folder was chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OutOptions {
    /// `--force`: keep whatever the folder holds as `NAME.replaced-UNIXTIME` and write anew.
    pub force: bool,
    /// The folder is the command's default (`out/<name>`), not given by `--out`: it is then only
    /// replaced when the same source wrote it.
    pub default_location: bool,
}

#[derive(Debug, Default, Serialize, Deserialize)]
struct Manifest {
    /// Which gantry wrote the folder.
    gantry_version: String,
    /// The command line that wrote it.
    command: String,
    /// The scenario file (canonical path) or built-in experiment it was made from.
    source: String,
    /// Every file written, relative path → size in bytes.
    files: BTreeMap<String, u64>,
}

const MANIFEST_HEADER: &str =
    "# This folder was written by gantry. gantry replaces it only while it holds exactly the\n\
# files listed below (with these sizes); add a file of your own and gantry will leave it alone.\n";

/// What [`StagedDir::commit`] does with an existing folder.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Existing {
    /// Nothing there.
    None,
    /// An empty folder: removed (it holds nothing) and replaced.
    Empty,
    /// A previous gantry output: replaced.
    Ours,
    /// `--force`: moved aside to this path and kept.
    KeepAs(PathBuf),
}

/// Staging folders of this process, removed on SIGINT/SIGTERM.
static STAGING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Writers hold it shared while they create files; the signal handler takes it exclusively, so
/// that no file is created in a staging folder after it has been removed.
static WRITE_GATE: RwLock<()> = RwLock::new(());
/// Set by the signal handler: writers stop.
static ABORTING: AtomicBool = AtomicBool::new(false);

/// Installs a SIGINT/SIGTERM handler that removes this process's staging folders and exits with
/// code 130. Call once at start-up; a second call is a no-op.
pub fn install_signal_cleanup() {
    let _ = ctrlc::set_handler(|| {
        let _gate = WRITE_GATE.write();
        ABORTING.store(true, Ordering::SeqCst);
        let dirs = STAGING.lock().map(|v| v.clone()).unwrap_or_default();
        for d in dirs {
            let _ = fs::remove_dir_all(&d);
        }
        eprintln_quiet("interrupted: partial outputs removed");
        std::process::exit(130);
    });
}

fn eprintln_quiet(msg: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{msg}");
}

fn register(p: &Path) {
    if let Ok(mut v) = STAGING.lock() {
        v.push(p.to_path_buf());
    }
}

fn unregister(p: &Path) {
    if let Ok(mut v) = STAGING.lock() {
        v.retain(|q| q != p);
    }
}

fn refuse(msg: String) -> CliError {
    CliError::BadOption(msg)
}

fn unix_time_s() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// Truncates `s` to at most `n` bytes at a character boundary.
fn truncate_bytes(s: &str, n: usize) -> &str {
    if s.len() <= n {
        return s;
    }
    let mut end = n;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

/// Every file below `dir` (relative path with `/` separators → size); symbolic links and other
/// non-regular entries are returned in the second list.
fn walk(dir: &Path) -> std::io::Result<(BTreeMap<String, u64>, Vec<String>)> {
    let mut files = BTreeMap::new();
    let mut odd = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), String::new())];
    while let Some((d, rel)) = stack.pop() {
        for e in fs::read_dir(&d)? {
            let e = e?;
            let name = e.file_name().to_string_lossy().into_owned();
            let r = if rel.is_empty() {
                name
            } else {
                format!("{rel}/{name}")
            };
            let ft = e.file_type()?;
            if ft.is_dir() {
                stack.push((e.path(), r));
            } else if ft.is_file() {
                files.insert(r, e.metadata()?.len());
            } else {
                odd.push(r);
            }
        }
    }
    Ok((files, odd))
}

fn read_manifest(dir: &Path) -> Option<Manifest> {
    let text = fs::read_to_string(dir.join(MANIFEST)).ok()?;
    toml::from_str(&text).ok()
}

fn listing(items: &[String]) -> String {
    let shown: Vec<&str> = items.iter().take(5).map(String::as_str).collect();
    let more = items.len().saturating_sub(shown.len());
    if more > 0 {
        format!("{} and {more} more", shown.join(", "))
    } else {
        shown.join(", ")
    }
}

/// Decides what may happen to an existing `final_dir`, or refuses (exit code 2).
fn judge(final_dir: &Path, owner: &Owner, opt: OutOptions) -> Result<Existing, CliError> {
    let shown = final_dir.display();
    let meta = match fs::symlink_metadata(final_dir) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(Existing::None),
        Err(e) => return Err(refuse(format!("--out {shown}: cannot inspect it: {e}"))),
    };
    let keep_as = || {
        let name = final_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        final_dir.with_file_name(format!(
            "{}.replaced-{}",
            truncate_bytes(&name, STAGING_NAME_BYTES),
            unix_time_s()
        ))
    };
    if meta.file_type().is_symlink() {
        if opt.force {
            return Ok(Existing::KeepAs(keep_as()));
        }
        return Err(refuse(format!(
            "--out {shown} is a symbolic link; gantry does not replace links. Give the folder it \
             points to, or another --out (or --force to keep the link as {} and write a new \
             folder)",
            keep_as().display()
        )));
    }
    if !meta.is_dir() {
        return Err(refuse(format!(
            "--out {shown} exists and is not a folder; choose another --out"
        )));
    }
    let how = format!(
        "Choose another --out, move those files away, or pass --force to keep the folder as {} \
         and write a new one",
        keep_as().display()
    );
    let Some(man) = read_manifest(final_dir) else {
        if holds_no_file(final_dir)
            .map_err(|e| refuse(format!("--out {shown}: cannot read the folder: {e}")))?
        {
            return Ok(Existing::Empty);
        }
        if opt.force {
            return Ok(Existing::KeepAs(keep_as()));
        }
        let mut top: Vec<String> = fs::read_dir(final_dir)
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .map(|e| {
                        let n = e.file_name().to_string_lossy().into_owned();
                        if e.file_type().is_ok_and(|t| t.is_dir()) {
                            format!("{n}/")
                        } else {
                            n
                        }
                    })
                    .collect()
            })
            .unwrap_or_default();
        top.sort();
        return Err(refuse(format!(
            "--out {shown} is not a gantry output folder (it has no {MANIFEST}) and is not \
             empty: it holds {}. gantry only replaces folders it wrote. {how}",
            listing(&top)
        )));
    };
    // A gantry output is small: list it whole and compare with the manifest.
    let (files, odd) = walk(final_dir)
        .map_err(|e| refuse(format!("--out {shown}: cannot read the folder: {e}")))?;
    let mut foreign: Vec<String> = odd;
    for (rel, size) in &files {
        if rel == MANIFEST {
            continue;
        }
        match man.files.get(rel) {
            Some(s) if s == size => {}
            Some(_) => foreign.push(format!("{rel} (changed since gantry wrote it)")),
            None => foreign.push(rel.clone()),
        }
    }
    if !foreign.is_empty() {
        if opt.force {
            return Ok(Existing::KeepAs(keep_as()));
        }
        return Err(refuse(format!(
            "--out {shown} is a gantry output folder, but it also holds {} file(s) gantry did \
             not write: {}. gantry replaces a folder only while it holds nothing but its own \
             outputs. {how}",
            foreign.len(),
            listing(&foreign)
        )));
    }
    if opt.default_location && man.source != owner.source {
        if opt.force {
            return Ok(Existing::KeepAs(keep_as()));
        }
        return Err(refuse(format!(
            "{shown} holds the outputs of {} (written by `{}`), not of {}: two scenarios with \
             the same name would overwrite each other. Give --out, set a different `name` in \
             the scenario, or pass --force to keep the old folder as {}",
            man.source,
            man.command,
            owner.source,
            keep_as().display()
        )));
    }
    Ok(Existing::Ours)
}

/// Whether the tree at `p` holds no file (only empty folders); stops at the first entry that is
/// not a folder, so a huge folder costs one look.
fn holds_no_file(p: &Path) -> std::io::Result<bool> {
    for e in fs::read_dir(p)? {
        let e = e?;
        if !e.file_type()?.is_dir() || !holds_no_file(&e.path())? {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Whether process `pid` is alive (`true` when it cannot be told, so nothing is removed).
fn pid_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc = Path::new("/proc");
    if !proc.is_dir() {
        return true;
    }
    proc.join(pid.to_string()).exists()
}

/// Parses `.NAME.partial-PID` / `.NAME.old-PID` into (NAME, kind, PID).
fn parse_leftover(file_name: &str) -> Option<(&str, &str, u32)> {
    let rest = file_name.strip_prefix('.')?;
    for kind in ["partial", "old"] {
        let sep = format!(".{kind}-");
        if let Some(pos) = rest.rfind(&sep) {
            let pid: u32 = rest[pos + sep.len()..].parse().ok()?;
            return Some((&rest[..pos], kind, pid));
        }
    }
    None
}

fn dir_size(p: &Path) -> u64 {
    walk(p).map_or(0, |(f, _)| f.values().sum())
}

/// Removes leftovers of dead gantry processes in `parent` (staging folders it marked, or
/// moved-aside old outputs); an interrupted swap whose new folder never arrived is undone.
/// Returns one line describing what was done, if anything.
pub fn clean_stale(parent: &Path) -> Option<String> {
    let rd = fs::read_dir(parent).ok()?;
    let mut removed = Vec::new();
    let mut restored = Vec::new();
    let mut bytes = 0u64;
    for e in rd.filter_map(|e| e.ok()) {
        let fname = e.file_name().to_string_lossy().into_owned();
        let Some((name, kind, pid)) = parse_leftover(&fname) else {
            continue;
        };
        if pid_alive(pid) || !e.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let path = e.path();
        let ours = match kind {
            "partial" => path.join(STAGING_MARKER).is_file() || path.join(MANIFEST).is_file(),
            _ => path.join(MANIFEST).is_file(),
        };
        if !ours {
            continue;
        }
        if kind == "old" {
            let target = parent.join(name);
            if fs::symlink_metadata(&target).is_err() && fs::rename(&path, &target).is_ok() {
                restored.push(name.to_string());
                continue;
            }
        }
        let size = dir_size(&path);
        if fs::remove_dir_all(&path).is_ok() {
            bytes += size;
            removed.push(fname);
        }
    }
    if removed.is_empty() && restored.is_empty() {
        return None;
    }
    let mut parts = Vec::new();
    if !removed.is_empty() {
        parts.push(format!(
            "removed {} leftover(s) of interrupted gantry runs in {} ({:.1} MB): {}",
            removed.len(),
            parent.display(),
            bytes as f64 / 1e6,
            listing(&removed)
        ));
    }
    if !restored.is_empty() {
        parts.push(format!(
            "restored {} output folder(s) an interrupted run had moved aside: {}",
            restored.len(),
            listing(&restored)
        ));
    }
    Some(parts.join("; "))
}

/// Checks `--out` before anything runs: it must name a folder that gantry may write (exit code
/// 2 otherwise, with the reason and how to proceed).
pub fn check_out_path(out: &Path) -> Result<(), CliError> {
    let shown = out.display();
    let Some(name) = out.file_name() else {
        return Err(refuse(format!(
            "--out {shown}: must name a folder of its own (e.g. out/paper), not {shown}"
        )));
    };
    let name = name.to_string_lossy();
    if name.len() > 255 {
        return Err(refuse(format!(
            "--out: the folder name is {} bytes long; file systems allow 255",
            name.len()
        )));
    }
    Ok(())
}

/// A temporary output folder that becomes `final_dir` on [`StagedDir::commit`].
#[derive(Debug)]
pub struct StagedDir {
    staging: PathBuf,
    final_dir: PathBuf,
    owner: Owner,
    opt: OutOptions,
    committed: bool,
    notes: Vec<String>,
}

impl StagedDir {
    /// Checks `final_dir` against the rules of this module and creates the staging folder beside
    /// it (and `final_dir`'s parent, if missing). Call it before simulating: a refusal or an
    /// unwritable destination is then reported before any work (exit code 2).
    pub fn prepare(final_dir: &Path, owner: Owner, opt: OutOptions) -> Result<Self, CliError> {
        check_out_path(final_dir)?;
        let name = final_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let parent = match final_dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent).map_err(|e| {
            refuse(format!(
                "--out {}: cannot create its parent folder {}: {e}",
                final_dir.display(),
                parent.display()
            ))
        })?;
        let mut notes = Vec::new();
        if let Some(n) = clean_stale(&parent) {
            notes.push(n);
        }
        judge(final_dir, &owner, opt)?;
        let staging = parent.join(format!(
            ".{}.partial-{}",
            truncate_bytes(&name, STAGING_NAME_BYTES),
            std::process::id()
        ));
        if staging.exists() {
            fs::remove_dir_all(&staging).map_err(|e| {
                refuse(format!(
                    "cannot clear this process's old staging folder {}: {e}",
                    staging.display()
                ))
            })?;
        }
        fs::create_dir(&staging).map_err(|e| {
            refuse(format!(
                "--out {}: cannot write in {}: {e}",
                final_dir.display(),
                parent.display()
            ))
        })?;
        register(&staging);
        fs::write(
            staging.join(STAGING_MARKER),
            format!("gantry staging folder of process {}\n", std::process::id()),
        )
        .map_err(|e| {
            let _ = fs::remove_dir_all(&staging);
            unregister(&staging);
            refuse(format!(
                "--out {}: cannot write in {}: {e}",
                final_dir.display(),
                parent.display()
            ))
        })?;
        Ok(Self {
            staging,
            final_dir: final_dir.to_path_buf(),
            owner,
            opt,
            committed: false,
            notes,
        })
    }

    /// One-line notes about leftovers that were cleaned up while preparing.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// The folder to write into now.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The folder the outputs will have once committed.
    pub fn final_path(&self) -> &Path {
        &self.final_dir
    }

    /// Runs `f` with the path of `rel` inside the staging folder, its parent folders created;
    /// refused once an interrupt has begun removing the staging folder.
    pub fn with_file<T>(
        &self,
        rel: impl AsRef<Path>,
        f: impl FnOnce(&Path) -> Result<T>,
    ) -> Result<T> {
        let _gate = WRITE_GATE.read();
        if ABORTING.load(Ordering::SeqCst) {
            anyhow::bail!("interrupted");
        }
        let p = self.staging.join(rel.as_ref());
        if let Some(dir) = p.parent() {
            fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        }
        f(&p)
    }

    /// Writes `contents` to `rel` inside the staging folder, creating sub-folders.
    pub fn write(&self, rel: impl AsRef<Path>, contents: impl AsRef<[u8]>) -> Result<PathBuf> {
        self.with_file(rel, |p| {
            fs::write(p, contents).with_context(|| format!("cannot write {}", p.display()))?;
            Ok(p.to_path_buf())
        })
    }

    fn write_manifest(&self) -> Result<()> {
        let (mut files, _) = walk(&self.staging)
            .with_context(|| format!("cannot list {}", self.staging.display()))?;
        files.remove(STAGING_MARKER);
        files.remove(MANIFEST);
        let man = Manifest {
            gantry_version: env!("CARGO_PKG_VERSION").to_string(),
            command: self.owner.command.clone(),
            source: self.owner.source.clone(),
            files,
        };
        let text = toml::to_string(&man).context("cannot format the manifest")?;
        fs::write(
            self.staging.join(MANIFEST),
            format!("{MANIFEST_HEADER}{text}"),
        )
        .with_context(|| format!("cannot write {}", self.staging.join(MANIFEST).display()))?;
        fs::remove_file(self.staging.join(STAGING_MARKER))
            .with_context(|| format!("cannot finish {}", self.staging.display()))?;
        Ok(())
    }

    /// Moves the staging folder to its final name. The existing folder is judged again (the
    /// user may have added files during a long run): a previous gantry output is replaced, an
    /// empty folder taken over, with `--force` anything else is kept as `NAME.replaced-TIME`;
    /// otherwise the new outputs are kept under a visible sibling name and an error says where.
    pub fn commit(mut self) -> Result<PathBuf, CliError> {
        self.write_manifest()?;
        let _gate = WRITE_GATE
            .write()
            .map_err(|_| anyhow::anyhow!("output lock poisoned"))?;
        if ABORTING.load(Ordering::SeqCst) {
            return Err(anyhow::anyhow!("interrupted").into());
        }
        let existing = match judge(&self.final_dir, &self.owner, self.opt) {
            Ok(e) => e,
            Err(e) => {
                let keep = self.final_dir.with_file_name(format!(
                    "{}.new-{}",
                    truncate_bytes(
                        &self
                            .final_dir
                            .file_name()
                            .map(|n| n.to_string_lossy().into_owned())
                            .unwrap_or_default(),
                        STAGING_NAME_BYTES
                    ),
                    std::process::id()
                ));
                fs::rename(&self.staging, &keep).map_err(|err| {
                    anyhow::anyhow!("{e}; the new outputs could not be kept either: {err}")
                })?;
                unregister(&self.staging);
                self.committed = true;
                return Err(CliError::BadOption(format!(
                    "{e}\nThe folder changed during the run; the new outputs are in {}",
                    keep.display()
                )));
            }
        };
        let rename_in = |from: &Path| -> Result<()> {
            fs::rename(from, &self.final_dir).with_context(|| {
                format!(
                    "cannot move {} into place as {}",
                    from.display(),
                    self.final_dir.display()
                )
            })
        };
        match existing {
            Existing::None => rename_in(&self.staging)?,
            Existing::Empty => {
                // Only empty folders: remove_dir on each, never anything with a file in it.
                remove_empty_tree(&self.final_dir).with_context(|| {
                    format!("cannot take over the empty {}", self.final_dir.display())
                })?;
                rename_in(&self.staging)?;
            }
            Existing::KeepAs(keep) => {
                fs::rename(&self.final_dir, &keep).with_context(|| {
                    format!(
                        "cannot keep the old {} as {}",
                        self.final_dir.display(),
                        keep.display()
                    )
                })?;
                // Where the user's data went matters even with --quiet.
                crate::say::note(&format!(
                    "--force: the previous {} is kept as {}",
                    self.final_dir.display(),
                    keep.display()
                ));
                rename_in(&self.staging)?;
            }
            Existing::Ours => {
                let old = self.staging.with_file_name(format!(
                    ".{}.old-{}",
                    truncate_bytes(
                        &self
                            .final_dir
                            .file_name()
                            .map(|n| n.to_string_lossy().into_owned())
                            .unwrap_or_default(),
                        STAGING_NAME_BYTES
                    ),
                    std::process::id()
                ));
                fs::rename(&self.final_dir, &old).with_context(|| {
                    format!("cannot move the old {} aside", self.final_dir.display())
                })?;
                if let Err(e) = rename_in(&self.staging) {
                    let _ = fs::rename(&old, &self.final_dir);
                    return Err(e.into());
                }
                fs::remove_dir_all(&old)
                    .with_context(|| format!("cannot remove the old outputs {}", old.display()))?;
            }
        }
        unregister(&self.staging);
        self.committed = true;
        Ok(self.final_dir.clone())
    }
}

/// Removes a folder tree that holds no files (fails on the first non-empty folder).
fn remove_empty_tree(p: &Path) -> std::io::Result<()> {
    for e in fs::read_dir(p)? {
        let e = e?;
        if e.file_type()?.is_dir() {
            remove_empty_tree(&e.path())?;
        }
    }
    fs::remove_dir(p)
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.staging);
            unregister(&self.staging);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn owner(src: &str) -> Owner {
        Owner {
            command: "gantry test".into(),
            source: src.into(),
        }
    }

    fn explicit() -> OutOptions {
        OutOptions::default()
    }

    #[test]
    fn commit_replaces_own_outputs_and_drop_cleans_up() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("nested/out");
        let s = StagedDir::prepare(&out, owner("a"), explicit()).unwrap();
        s.write("a/b.txt", "1").unwrap();
        assert!(!out.exists());
        s.commit().unwrap();
        assert_eq!(fs::read_to_string(out.join("a/b.txt")).unwrap(), "1");
        assert!(out.join(MANIFEST).is_file());
        assert!(!out.join(STAGING_MARKER).exists());

        let s = StagedDir::prepare(&out, owner("a"), explicit()).unwrap();
        s.write("c.txt", "2").unwrap();
        s.commit().unwrap();
        assert!(!out.join("a/b.txt").exists());
        assert!(out.join("c.txt").exists());

        let s = StagedDir::prepare(&out, owner("a"), explicit()).unwrap();
        let staging = s.path().to_path_buf();
        s.write("d.txt", "3").unwrap();
        drop(s);
        assert!(!staging.exists());
        assert!(!out.join("d.txt").exists());
        let leftovers: Vec<_> = fs::read_dir(out.parent().unwrap()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "only the committed folder remains");
    }

    #[test]
    fn a_foreign_or_extended_folder_is_refused_and_force_keeps_it() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("proj");
        fs::create_dir_all(out.join("src")).unwrap();
        fs::write(out.join("src/main.rs"), "fn main() {}").unwrap();
        let e = StagedDir::prepare(&out, owner("a"), explicit()).unwrap_err();
        assert!(e.to_string().contains("not a gantry output"), "{e}");
        assert_eq!(e.exit_code(), crate::diag::EXIT_BAD_INPUT);
        // Nothing was created beside it.
        assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 1);

        let s = StagedDir::prepare(
            &out,
            owner("a"),
            OutOptions {
                force: true,
                ..explicit()
            },
        )
        .unwrap();
        s.write("t.txt", "x").unwrap();
        s.commit().unwrap();
        let kept: Vec<PathBuf> = fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.to_string_lossy().contains("proj.replaced-"))
            .collect();
        assert_eq!(kept.len(), 1);
        assert_eq!(
            fs::read_to_string(kept[0].join("src/main.rs")).unwrap(),
            "fn main() {}"
        );

        // A user's file added to a gantry output protects the whole folder.
        fs::write(out.join("notes.txt"), "mine").unwrap();
        let e = StagedDir::prepare(&out, owner("a"), explicit()).unwrap_err();
        assert!(e.to_string().contains("notes.txt"), "{e}");
        // So does a changed file.
        fs::remove_file(out.join("notes.txt")).unwrap();
        fs::write(out.join("t.txt"), "changed").unwrap();
        let e = StagedDir::prepare(&out, owner("a"), explicit()).unwrap_err();
        assert!(e.to_string().contains("changed since"), "{e}");
    }

    #[test]
    fn default_folder_of_another_source_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("example");
        let def = OutOptions {
            default_location: true,
            ..explicit()
        };
        let s = StagedDir::prepare(&out, owner("/a.toml"), def).unwrap();
        s.write("x", "1").unwrap();
        s.commit().unwrap();
        let e = StagedDir::prepare(&out, owner("/b.toml"), def).unwrap_err();
        assert!(e.to_string().contains("/a.toml"), "{e}");
        StagedDir::prepare(&out, owner("/a.toml"), def).unwrap();
    }

    #[test]
    fn stale_leftovers_of_dead_processes_are_removed_or_restored() {
        let tmp = tempfile::tempdir().unwrap();
        // PID 0 never names a user process: /proc/0 does not exist.
        let partial = tmp.path().join(".out.partial-0");
        fs::create_dir(&partial).unwrap();
        fs::write(partial.join(STAGING_MARKER), "x").unwrap();
        let unmarked = tmp.path().join(".mine.partial-0");
        fs::create_dir(&unmarked).unwrap();
        let old = tmp.path().join(".gone.old-0");
        fs::create_dir(&old).unwrap();
        fs::write(old.join(MANIFEST), "").unwrap();
        let line = clean_stale(tmp.path()).expect("something was cleaned");
        assert!(line.contains(".out.partial-0"), "{line}");
        assert!(!partial.exists());
        assert!(
            unmarked.exists(),
            "a folder gantry did not mark is left alone"
        );
        assert!(tmp.path().join("gone").join(MANIFEST).is_file(), "{line}");
    }

    #[test]
    fn staging_names_stay_within_255_bytes() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("é".repeat(120)); // 240 bytes
        let s = StagedDir::prepare(&out, owner("a"), explicit()).unwrap();
        assert!(s.path().file_name().unwrap().len() <= 255);
        s.commit().unwrap();
        assert!(out.is_dir());
    }
}
