//! Deterministic slices of a campaign: run `i` belongs to shard `i % count` (so every shard
//! gets a mix of the sweep's controllers and values), the same whatever machine runs it.

use crate::CampaignError;

/// Most shards a campaign may be split into.
pub const MAX_SHARDS: usize = 100_000;

/// One shard of a campaign: `index` of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 0-based shard index, < `count`.
    pub index: usize,
    /// Number of shards, ≥ 1.
    pub count: usize,
}

impl Shard {
    /// The whole campaign as one shard.
    pub const ALL: Self = Self { index: 0, count: 1 };

    /// Whether run `run` belongs to this shard.
    pub fn contains(&self, run: usize) -> bool {
        run % self.count == self.index
    }

    /// Number of the `total` runs in this shard.
    pub fn len_of(&self, total: usize) -> usize {
        if self.index >= total {
            0
        } else {
            (total - self.index).div_ceil(self.count)
        }
    }

    /// The shard's file name, e.g. `shard-0003-of-0010.csv`.
    pub fn file_name(&self) -> String {
        format!("shard-{:04}-of-{:04}.csv", self.index, self.count)
    }

    /// The same rows as Parquet, e.g. `shard-0003-of-0010.parquet`.
    pub fn parquet_name(&self) -> String {
        format!("shard-{:04}-of-{:04}.parquet", self.index, self.count)
    }

    /// Builds a shard, checking `index < count` and `1 <= count <= MAX_SHARDS`; `what` names
    /// the source of the numbers in the message.
    pub fn new(index: usize, count: usize, what: &str) -> Result<Self, CampaignError> {
        if count == 0 || count > MAX_SHARDS {
            return Err(CampaignError::BadOption(format!(
                "{what}: the shard count {count} must be between 1 and {MAX_SHARDS}"
            )));
        }
        if index >= count {
            return Err(CampaignError::BadOption(format!(
                "{what}: shard index {index} is out of range: with {count} shards the index is \
                 0 to {}",
                count - 1
            )));
        }
        Ok(Self { index, count })
    }

    /// Parses `--shard`: `I/N`, `slurm` (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`) or
    /// `k8s` (`JOB_COMPLETION_INDEX`, `GANTRY_SHARD_COUNT`), reading variables with `env`.
    pub fn parse(arg: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Self, CampaignError> {
        let num = |name: &str, v: &str, what: &str| -> Result<usize, CampaignError> {
            v.trim().parse::<usize>().map_err(|_| {
                CampaignError::BadOption(format!(
                    "{what}: {name} = \"{v}\" is not a non-negative integer"
                ))
            })
        };
        let var = |name: &str, what: &str| -> Result<String, CampaignError> {
            env(name).ok_or_else(|| {
                CampaignError::BadOption(format!(
                    "{what}: the environment variable {name} is not set"
                ))
            })
        };
        match arg {
            "slurm" => {
                let what = "--shard slurm";
                let id = num(
                    "SLURM_ARRAY_TASK_ID",
                    &var("SLURM_ARRAY_TASK_ID", what)?,
                    what,
                )?;
                let count = match env("SLURM_ARRAY_TASK_COUNT") {
                    Some(c) => num("SLURM_ARRAY_TASK_COUNT", &c, what)?,
                    // Older Slurm: an array 0..=MAX has MAX + 1 tasks.
                    None => {
                        let min = num(
                            "SLURM_ARRAY_TASK_MIN",
                            &var("SLURM_ARRAY_TASK_MIN", what)?,
                            what,
                        )?;
                        if min != 0 {
                            return Err(CampaignError::BadOption(format!(
                                "{what}: the array must start at 0 (SLURM_ARRAY_TASK_MIN = {min})"
                            )));
                        }
                        num(
                            "SLURM_ARRAY_TASK_MAX",
                            &var("SLURM_ARRAY_TASK_MAX", what)?,
                            what,
                        )? + 1
                    }
                };
                Self::new(id, count, what)
            }
            "k8s" => {
                let what = "--shard k8s";
                let id = num(
                    "JOB_COMPLETION_INDEX",
                    &var("JOB_COMPLETION_INDEX", what)?,
                    what,
                )?;
                let count = num(
                    "GANTRY_SHARD_COUNT",
                    &var("GANTRY_SHARD_COUNT", what)?,
                    what,
                )?;
                Self::new(id, count, what)
            }
            other => {
                let what = format!("--shard {other}");
                let Some((i, n)) = other.split_once('/') else {
                    return Err(CampaignError::BadOption(format!(
                        "{what}: expected I/N (e.g. 3/10), slurm or k8s"
                    )));
                };
                let i = num("I", i, &what)?;
                let n = num("N", n, &what)?;
                Self::new(i, n, &what)
            }
        }
    }
}

/// Worker threads: `--jobs` when given, else `SLURM_CPUS_PER_TASK`, else every core.
pub fn jobs_from(
    jobs: Option<usize>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<usize, CampaignError> {
    const MAX_JOBS: usize = 1024;
    let n = match jobs {
        Some(n) => n,
        None => match env("SLURM_CPUS_PER_TASK") {
            Some(v) => v.trim().parse().map_err(|_| {
                CampaignError::BadOption(format!(
                    "SLURM_CPUS_PER_TASK = \"{v}\" is not a positive integer"
                ))
            })?,
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        },
    };
    if n == 0 || n > MAX_JOBS {
        return Err(CampaignError::BadOption(format!(
            "--jobs {n}: must be between 1 and {MAX_JOBS}"
        )));
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn none(_: &str) -> Option<String> {
        None
    }

    #[test]
    fn shards_partition_the_runs() {
        let total = 23;
        let mut seen = vec![0; total];
        for i in 0..4 {
            let s = Shard::new(i, 4, "t").unwrap();
            let members: Vec<usize> = (0..total).filter(|&r| s.contains(r)).collect();
            assert_eq!(members.len(), s.len_of(total));
            for r in members {
                seen[r] += 1;
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
        assert_eq!(Shard::new(30, 40, "t").unwrap().len_of(total), 0);
    }

    #[test]
    fn shard_arguments_and_environment() {
        assert_eq!(
            Shard::parse("3/10", &none).unwrap(),
            Shard {
                index: 3,
                count: 10
            }
        );
        let e = Shard::parse("3/3", &none).unwrap_err().to_string();
        assert!(e.contains("shard index 3 is out of range"), "{e}");
        assert!(Shard::parse("x", &none).is_err());
        assert!(Shard::parse("1/0", &none).is_err());
        let env = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("2".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("5".to_string()),
            "JOB_COMPLETION_INDEX" => Some("7".to_string()),
            "GANTRY_SHARD_COUNT" => Some("7".to_string()),
            _ => None,
        };
        assert_eq!(
            Shard::parse("slurm", &env).unwrap(),
            Shard { index: 2, count: 5 }
        );
        let e = Shard::parse("k8s", &env).unwrap_err().to_string();
        assert!(e.contains("index 7 is out of range"), "{e}");
        let e = Shard::parse("slurm", &none).unwrap_err().to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_ID is not set"), "{e}");
        let old = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("1".to_string()),
            "SLURM_ARRAY_TASK_MIN" => Some("0".to_string()),
            "SLURM_ARRAY_TASK_MAX" => Some("2".to_string()),
            _ => None,
        };
        assert_eq!(
            Shard::parse("slurm", &old).unwrap(),
            Shard { index: 1, count: 3 }
        );
        let cpus = |k: &str| (k == "SLURM_CPUS_PER_TASK").then(|| "3".to_string());
        assert_eq!(jobs_from(None, &cpus).unwrap(), 3);
        assert_eq!(jobs_from(Some(2), &cpus).unwrap(), 2);
        assert!(jobs_from(Some(0), &none).is_err());
    }
}
