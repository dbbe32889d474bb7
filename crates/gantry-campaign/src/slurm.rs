//! Slurm job scripts for a campaign: a job array running one shard per task, the merge as a
//! job that depends on the array (`sbatch --dependency=afterok:$JOBID`), and a submit script.

use std::path::Path;

use crate::{write_atomic, CampaignError};

/// First line of every file `--emit-slurm` writes after the shebang; only such files are
/// replaced.
pub const MARKER: &str = "# written by `gantry sweep --emit-slurm`";

/// What the job scripts need.
#[derive(Clone, Debug)]
pub struct SlurmPlan {
    /// Job name prefix.
    pub name: String,
    /// Absolute path of the `gantry` binary.
    pub gantry: String,
    /// Absolute path of the sweep file.
    pub sweep: String,
    /// Absolute path of the shared results folder.
    pub out: String,
    /// Array size = number of shards.
    pub array: usize,
    /// CPUs per task (worker threads per shard).
    pub cpus: usize,
    /// Runs in the whole sweep.
    pub total_runs: usize,
    /// Longest wall time of one pilot run, s.
    pub pilot_run_s: f64,
}

/// Quotes `s` for bash.
pub fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

impl SlurmPlan {
    /// The time limit per array task, s: twice the pilot's estimate for the largest shard
    /// (`ceil(runs / cpus)` rounds of the slowest pilot run) plus two minutes of start-up,
    /// rounded up to whole minutes.
    pub fn time_limit_s(&self) -> u64 {
        let per_shard = self.total_runs.div_ceil(self.array.max(1));
        let rounds = per_shard.div_ceil(self.cpus.max(1)) as f64;
        let est = 2.0 * rounds * self.pilot_run_s.max(0.0) + 120.0;
        let minutes = (est / 60.0).ceil().clamp(1.0, 1e7) as u64;
        minutes * 60
    }

    /// `HH:MM:SS` (hours may exceed 24, as Slurm accepts).
    pub fn time_limit(&self) -> String {
        let s = self.time_limit_s();
        format!("{:02}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
    }

    /// The files to write, `(name, text)`: `sweep.sbatch`, `merge.sbatch`, `submit-slurm.sh`.
    pub fn files(&self) -> Vec<(&'static str, String)> {
        let q = sh_quote;
        let logs = format!("{}/logs", self.out);
        let array = format!(
            "#!/bin/bash\n{MARKER}\n\
             # One shard of the campaign per array task: task I of N runs the runs with\n\
             # index % N == I and writes shard-IIII-of-NNNN.csv atomically into the results folder.\n\
             # Time limit from a pilot run: slowest run {:.3} s, {} runs in {} shards, {} CPUs each.\n\
             #SBATCH --job-name={}\n#SBATCH --array=0-{}\n#SBATCH --cpus-per-task={}\n\
             #SBATCH --time={}\n#SBATCH --output={}/shard-%a.out\n\
             set -euo pipefail\n\
             exec {} sweep {} --shard slurm --out {} --quiet\n",
            self.pilot_run_s,
            self.total_runs,
            self.array,
            self.cpus,
            self.name,
            self.array - 1,
            self.cpus,
            self.time_limit(),
            logs,
            q(&self.gantry),
            q(&self.sweep),
            q(&self.out),
        );
        let merge = format!(
            "#!/bin/bash\n{MARKER}\n\
             # Runs after every array task succeeded (afterok): checks the set of shards and\n\
             # writes results.csv, byte-identical to an unsharded run.\n\
             #SBATCH --job-name={}-merge\n#SBATCH --cpus-per-task=1\n#SBATCH --time=00:10:00\n\
             #SBATCH --output={}/merge.out\n\
             set -euo pipefail\n\
             exec {} merge {} --out {}\n",
            self.name,
            logs,
            q(&self.gantry),
            q(&self.out),
            q(&format!("{}/results.csv", self.out)),
        );
        let submit = format!(
            "#!/bin/bash\n{MARKER}\n\
             # Submits the array, then the merge depending on it. Arguments are passed to the\n\
             # merge's sbatch (e.g. --wait to block until the table is written).\n\
             set -euo pipefail\n\
             cd \"$(dirname \"$0\")\"\n\
             mkdir -p {}\n\
             JOBID=$(sbatch --parsable sweep.sbatch)\n\
             JOBID=${{JOBID%%;*}}\n\
             echo \"array job $JOBID: {} shards\"\n\
             sbatch --parsable --dependency=afterok:$JOBID \"$@\" merge.sbatch\n",
            q(&logs),
            self.array,
        );
        vec![
            ("sweep.sbatch", array),
            ("merge.sbatch", merge),
            ("submit-slurm.sh", submit),
        ]
    }

    /// Refuses when a file to be written exists and was not written by `--emit-slurm`.
    pub fn check(&self, dir: &Path) -> Result<(), CampaignError> {
        if dir.exists() && !dir.is_dir() {
            return Err(CampaignError::BadOption(format!(
                "--out {}: exists and is not a folder",
                dir.display()
            )));
        }
        for (name, _) in self.files() {
            let p = dir.join(name);
            if p.exists() && !std::fs::read_to_string(&p).is_ok_and(|t| t.contains(MARKER)) {
                return Err(CampaignError::BadOption(format!(
                    "{} exists and was not written by gantry; move it away or choose another --out",
                    p.display()
                )));
            }
        }
        Ok(())
    }

    /// Writes the scripts (and the `logs/` folder) into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), CampaignError> {
        self.check(dir)?;
        let out = |e: std::io::Error, p: &Path| {
            CampaignError::Output(format!("cannot write {}: {e}", p.display()))
        };
        std::fs::create_dir_all(dir.join("logs")).map_err(|e| out(e, dir))?;
        for (name, text) in self.files() {
            let p = dir.join(name);
            write_atomic(&p, text.as_bytes()).map_err(|e| out(e, &p))?;
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limit_scales_with_runs_per_cpu() {
        let mut p = SlurmPlan {
            name: "t".into(),
            gantry: "/bin/gantry".into(),
            sweep: "/s/it's.toml".into(),
            out: "/o".into(),
            array: 10,
            cpus: 4,
            total_runs: 1000,
            pilot_run_s: 0.6,
        };
        // 100 runs per shard, 25 rounds × 0.6 s × 2 + 120 s = 150 s → 3 min.
        assert_eq!(p.time_limit(), "00:03:00");
        p.pilot_run_s = 60.0;
        // 25 × 60 × 2 + 120 = 3120 s → 52 min.
        assert_eq!(p.time_limit(), "00:52:00");
        let files = p.files();
        assert!(files[0].1.contains("#SBATCH --array=0-9\n"));
        assert!(files[0].1.contains("#SBATCH --cpus-per-task=4\n"));
        assert!(files[0].1.contains("'/s/it'\\''s.toml' --shard slurm"));
        assert!(files[2].1.contains("--dependency=afterok:$JOBID"));
    }
}
