//! The fairly tuned gains `gantry paper` reads: `scenarios/tuned/<bench>/<law>.toml`, each a
//! complete scenario on S1 written by `gantry tune`. Only its `[controller]` section is used:
//! the paper's table keeps the paper's bench and references, so the laws differ only in gains.

use std::path::{Path, PathBuf};

use crate::bench::Bench;
use crate::diag::Diagnostic;
use crate::scenario::{self, Overrides};

/// The six laws of the paper's experiment, as written in `controller.kind`, in table order.
/// LQG is not from the paper (labelled so wherever it appears).
pub const LAWS: [&str; 6] = ["pd", "ccc", "master_slave", "rscr", "arscr", "lqg"];

/// First-line marker of a placeholder file (not yet written by `gantry tune`).
pub const PROVISIONAL_MARKER: &str = "# PROVISIONAL";

/// The tuned-gains folder relative to the repository (and to the current folder).
pub const TUNED_DIR: &str = "scenarios/tuned";

/// One law's tuned controller.
#[derive(Clone, Debug)]
pub struct Tuned {
    /// The law (`controller.kind`).
    pub law: &'static str,
    /// The file as shown in messages.
    pub file: String,
    /// Its `[controller]` table, validated as part of the whole file.
    pub controller: toml::Table,
    /// The file carries the [`PROVISIONAL_MARKER`] on its first line.
    pub provisional: bool,
}

/// The default folder of tuned gains: `scenarios/tuned` in the current folder when it exists,
/// else the repository's (the folder this binary was built from).
pub fn default_dir() -> PathBuf {
    let local = Path::new(TUNED_DIR);
    if local.is_dir() {
        local.to_path_buf()
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(TUNED_DIR)
    }
}

fn help(bench: Bench, law: &str) -> String {
    format!(
        "run `gantry tune --bench {b}` to write {TUNED_DIR}/{b}/{law}.toml, or point --tuned at \
         a folder holding <bench>/<law>.toml",
        b = bench.label()
    )
}

/// Loads and validates `dir/<bench>/<law>.toml`. A missing, unreadable or invalid file, or one
/// whose `controller.kind` is not `law`, is a located error (exit code 2) that suggests
/// `gantry tune`.
pub fn load(dir: &Path, bench: Bench, law: &'static str) -> Result<Tuned, Box<Diagnostic>> {
    let path = dir.join(bench.label()).join(format!("{law}.toml"));
    let file = path.display().to_string();
    let with_help = |mut d: Diagnostic| {
        let tune = help(bench, law);
        d.help = Some(match d.help.take() {
            Some(h) => format!("{h}; {tune}"),
            None => tune,
        });
        Box::new(d)
    };
    let src = std::fs::read(&path)
        .map_err(|e| e.to_string())
        .and_then(|b| String::from_utf8(b).map_err(|e| e.to_string()))
        .map_err(|e| {
            with_help(Diagnostic::file_level(
                &file,
                format!(
                    "cannot read the tuned gains of {law} on the {} bench: {e}",
                    bench.label()
                ),
            ))
        })?;
    let base = path.parent().unwrap_or(Path::new("."));
    let sc = scenario::load_str(&file, law, &src, base, Overrides::default())
        .map_err(|d| with_help(*d))?;
    let doc: toml::Table = toml::from_str(&src)
        .map_err(|e| with_help(Diagnostic::file_level(&file, format!("invalid TOML: {e}"))))?;
    let controller = match doc.get("controller") {
        Some(toml::Value::Table(t)) => t.clone(),
        _ => {
            return Err(with_help(Diagnostic::file_level(
                &file,
                "no [controller] section: a tuned file holds the tuned gains there",
            )))
        }
    };
    let kind = controller
        .get("kind")
        .and_then(|v| v.as_str())
        .unwrap_or("");
    if kind != law {
        let span = crate::locate::locate(&src, "controller.kind").map(|l| l.span);
        return Err(with_help(Diagnostic {
            file: file.clone(),
            span,
            field: Some("controller.kind".into()),
            message: format!(
                "controller.kind = \"{kind}\" ({}): this file holds the tuned gains of {law}",
                sc.controller.kind().label()
            ),
            help: None,
            source: src.clone(),
        }));
    }
    let provisional = src
        .lines()
        .next()
        .is_some_and(|l| l.trim_start().starts_with(PROVISIONAL_MARKER));
    Ok(Tuned {
        law,
        file,
        controller,
        provisional,
    })
}

/// Loads the six laws' tuned files for `bench`, stopping at the first bad one.
pub fn load_all(dir: &Path, bench: Bench) -> Result<Vec<Tuned>, Box<Diagnostic>> {
    LAWS.iter().map(|law| load(dir, bench, law)).collect()
}

/// The warning printed for placeholder files, `None` when every file is real.
pub fn provisional_warning(tuned: &[Tuned]) -> Option<String> {
    let p: Vec<&Tuned> = tuned.iter().filter(|t| t.provisional).collect();
    let first = p.first()?;
    let dir = Path::new(&first.file)
        .parent()
        .map_or(String::new(), |d| d.display().to_string());
    let laws: Vec<&str> = p.iter().map(|t| t.law).collect();
    Some(format!(
        "PROVISIONAL tuned gains: {} of {} files in {dir}/ are placeholders, not tuned (run \
         `gantry tune`): {}.toml",
        p.len(),
        tuned.len(),
        laws.join(".toml, ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir_with(law: &str, text: &str) -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(d.path().join("realistic")).unwrap();
        std::fs::write(d.path().join(format!("realistic/{law}.toml")), text).unwrap();
        d
    }

    const GOOD: &str = "duration_s = 1\n[reference]\nkind = \"s1\"\n[controller]\nkind = \"pd\"\n\
                        [controller.pd]\nkp_n_per_m = [7.0e5, 6.0e5]\n";

    #[test]
    fn tuned_file_missing_is_located_and_suggests_tune() {
        let d = tempfile::tempdir().unwrap();
        let e = load(d.path(), Bench::Realistic, "pd").unwrap_err();
        assert!(e.file.ends_with("realistic/pd.toml"), "{}", e.file);
        assert!(e.message.contains("cannot read"), "{}", e.message);
        assert!(e.help.as_deref().unwrap().contains("gantry tune"), "{e:?}");
    }

    #[test]
    fn tuned_file_invalid_names_file_and_field() {
        let d = dir_with("pd", &GOOD.replace("7.0e5", "-7.0e5"));
        let e = load(d.path(), Bench::Realistic, "pd").unwrap_err();
        assert!(e.file.ends_with("pd.toml"));
        assert!(
            e.message.contains("-700000") || e.message.contains("-7"),
            "{e:?}"
        );
        assert!(e.span.is_some(), "located: {e:?}");
        assert!(e.help.as_deref().unwrap().contains("gantry tune"), "{e:?}");
        // The right file of another law.
        let d = dir_with("ccc", GOOD);
        let e = load(d.path(), Bench::Realistic, "ccc").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("controller.kind"), "{e:?}");
        assert!(e.line_col().is_some());
    }

    #[test]
    fn tuned_file_provisional_is_flagged_and_gains_read() {
        let d = dir_with("pd", GOOD);
        let t = load(d.path(), Bench::Realistic, "pd").unwrap();
        assert!(!t.provisional);
        assert!(provisional_warning(std::slice::from_ref(&t)).is_none());
        let kp = t.controller["pd"]["kp_n_per_m"][0].as_float();
        assert_eq!(kp, Some(7.0e5));
        let d = dir_with("pd", &format!("{PROVISIONAL_MARKER}: placeholder\n{GOOD}"));
        let t = load(d.path(), Bench::Realistic, "pd").unwrap();
        assert!(t.provisional);
        let w = provisional_warning(&[t]).unwrap();
        assert!(
            w.contains("PROVISIONAL") && w.contains("pd.toml") && w.contains("realistic/"),
            "{w}"
        );
    }

    #[test]
    fn repository_tuned_files_load() {
        for bench in [Bench::Realistic, Bench::Ideal] {
            let all = load_all(&default_dir(), bench).unwrap();
            assert_eq!(all.len(), LAWS.len());
        }
    }
}
