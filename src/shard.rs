//! Which sessions one of N ingest jobs takes (`aigd ingest --shard K/N`, `--shard-from-env`;
//! docs/distributed.md). Pure: the hash and the reading of a job array's environment.
//!
//! A session belongs to shard `h mod N`, where `h` is the first 8 bytes of the SHA-256 of its
//! `session_id` (UTF-8), read as a big-endian unsigned integer. That depends on the id alone:
//! not on the machine, the aigd version, the other sessions or the order of the arguments, so
//! adding sessions never moves the existing ones, and any tool can compute it:
//!
//! ```text
//! python3 -c 'import hashlib,sys; print(int.from_bytes(hashlib.sha256(sys.argv[1].encode()).digest()[:8], "big") % int(sys.argv[2]))' ID N
//! ```

use serde::Serialize;
use sha2::{Digest, Sha256};

/// Shard `index` of `count`, `index` counted from 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
    /// Where it came from.
    pub from: ShardSource,
}

/// How a shard was given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShardSource {
    /// `--shard K/N`.
    Flag,
    /// SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN of SLURM_ARRAY_TASK_COUNT.
    Slurm,
    /// JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) of `--shard-count`.
    Kubernetes,
}

/// A shard that cannot be used: the variable or flag, the value seen and what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("{what} is {seen:?}: expected {expected}")]
    Bad {
        what: String,
        seen: String,
        expected: String,
    },
    #[error("{0}")]
    Missing(String),
}

fn bad(what: &str, seen: &str, expected: &str) -> ShardError {
    ShardError::Bad {
        what: what.into(),
        seen: seen.into(),
        expected: expected.into(),
    }
}

/// The shard, 0 ≤ h mod `count` < `count`, of `session_id`.
pub fn shard_of(session_id: &str, count: u32) -> u32 {
    let d = Sha256::digest(session_id.as_bytes());
    let h = u64::from_be_bytes(d[..8].try_into().expect("32 bytes"));
    (h % u64::from(count.max(1))) as u32
}

impl Shard {
    /// Whether `session_id` is in this shard.
    pub fn takes(&self, session_id: &str) -> bool {
        shard_of(session_id, self.count) == self.index
    }

    fn new(index: u32, count: u32, from: ShardSource, what: &str) -> Result<Shard, ShardError> {
        if count == 0 {
            return Err(bad(what, "0 shards", "at least 1 shard"));
        }
        if index >= count {
            return Err(bad(
                what,
                &format!("shard {index} of {count}"),
                &format!("a shard from 0 to {} (K counts from 0)", count - 1),
            ));
        }
        Ok(Shard { index, count, from })
    }

    /// `K/N` as given to `--shard`.
    pub fn parse(s: &str) -> Result<Shard, ShardError> {
        let expected = "K/N with whole numbers 0 ≤ K < N, like 0/4";
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| bad("--shard", s, expected))?;
        let num = |v: &str| {
            v.trim()
                .parse::<u32>()
                .map_err(|_| bad("--shard", s, expected))
        };
        Shard::new(num(k)?, num(n)?, ShardSource::Flag, "--shard")
    }

    /// The shard of this task of a job array, from its environment (`var` looks a variable
    /// up): a Slurm array task (K = SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN, N =
    /// SLURM_ARRAY_TASK_COUNT, which `count` must equal when given) or a Kubernetes Indexed
    /// Job's pod (K = JOB_COMPLETION_INDEX, N = `count`, which is then required).
    pub fn from_env(
        var: impl Fn(&str) -> Option<String>,
        count: Option<u32>,
    ) -> Result<Shard, ShardError> {
        let num = |name: &str| -> Result<Option<u32>, ShardError> {
            match var(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse::<u32>()
                    .map(Some)
                    .map_err(|_| bad(name, &v, "a whole number ≥ 0")),
            }
        };
        let slurm = num("SLURM_ARRAY_TASK_ID")?;
        let k8s = num("JOB_COMPLETION_INDEX")?;
        match (slurm, k8s) {
            (Some(_), Some(_)) => Err(ShardError::Missing(
                "both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set: cannot tell which job array this is; use --shard K/N".into(),
            )),
            (Some(id), None) => {
                let need = |name: &str| {
                    num(name)?.ok_or_else(|| {
                        ShardError::Missing(format!(
                            "SLURM_ARRAY_TASK_ID is set but {name} is not: run under sbatch --array"
                        ))
                    })
                };
                let min = need("SLURM_ARRAY_TASK_MIN")?;
                let n = need("SLURM_ARRAY_TASK_COUNT")?;
                if let Some(step) = num("SLURM_ARRAY_TASK_STEP")? {
                    if step != 1 {
                        return Err(bad(
                            "SLURM_ARRAY_TASK_STEP",
                            &step.to_string(),
                            "1: an array of consecutive task ids, like --array=0-3",
                        ));
                    }
                }
                if id < min {
                    return Err(bad(
                        "SLURM_ARRAY_TASK_ID",
                        &id.to_string(),
                        &format!("at least SLURM_ARRAY_TASK_MIN = {min}"),
                    ));
                }
                if let Some(c) = count {
                    if c != n {
                        return Err(bad(
                            "--shard-count",
                            &c.to_string(),
                            &format!("SLURM_ARRAY_TASK_COUNT = {n}, or no --shard-count"),
                        ));
                    }
                }
                Shard::new(
                    id - min,
                    n,
                    ShardSource::Slurm,
                    "SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN",
                )
            }
            (None, Some(k)) => {
                let n = count.ok_or_else(|| {
                    ShardError::Missing(
                        "JOB_COMPLETION_INDEX is set but the number of shards is not: pass --shard-count N (the Job's completions)".into(),
                    )
                })?;
                Shard::new(k, n, ShardSource::Kubernetes, "JOB_COMPLETION_INDEX")
            }
            (None, None) => Err(ShardError::Missing(
                "--shard-from-env found neither SLURM_ARRAY_TASK_ID (sbatch --array) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job)".into(),
            )),
        }
    }

    /// What was resolved, for stderr.
    pub fn describe(&self) -> String {
        let from = match self.from {
            ShardSource::Flag => "--shard",
            ShardSource::Slurm => {
                "SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN of SLURM_ARRAY_TASK_COUNT"
            }
            ShardSource::Kubernetes => "JOB_COMPLETION_INDEX of --shard-count",
        };
        format!("shard {}/{} (from {from})", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    #[test]
    fn the_hash_is_the_documented_one() {
        // Golden values from the Python one-liner in the module docs.
        assert_eq!(shard_of("synth-1", 4), 3);
        assert_eq!(shard_of("synth-1", 7), 2);
        assert_eq!(shard_of("synth-2", 4), 3);
        assert_eq!(shard_of("synth-2", 7), 5);
        assert_eq!(shard_of("hallway-2024-05-01", 7), 2);
        assert_eq!(shard_of("anything", 1), 0);
    }

    #[test]
    fn every_session_is_in_exactly_one_shard_and_stays_there() {
        let ids: Vec<String> = (0..200).map(|i| format!("s{i}")).collect();
        for n in [1u32, 2, 3, 4, 16] {
            for id in &ids {
                let owners: Vec<u32> = (0..n)
                    .filter(|&k| Shard::new(k, n, ShardSource::Flag, "").unwrap().takes(id))
                    .collect();
                assert_eq!(owners, [shard_of(id, n)]);
            }
        }
        // Not all in one shard.
        let counts = (0..4).map(|k| ids.iter().filter(|id| shard_of(id, 4) == k).count());
        assert!(
            counts.clone().all(|c| c > 30),
            "{:?}",
            counts.collect::<Vec<_>>()
        );
    }

    #[test]
    fn flag_values_are_checked() {
        assert_eq!(
            Shard::parse("2/4").unwrap(),
            Shard {
                index: 2,
                count: 4,
                from: ShardSource::Flag
            }
        );
        for bad in ["4/4", "1/0", "x/4", "-1/4", "3", "1/4/5", ""] {
            let e = Shard::parse(bad).unwrap_err().to_string();
            assert!(
                e.contains("--shard") && e.contains("expected"),
                "{bad}: {e}"
            );
        }
        assert!(Shard::parse("4/4")
            .unwrap_err()
            .to_string()
            .contains("0 to 3"));
    }

    #[test]
    fn slurm_arrays_count_from_their_minimum() {
        let s = Shard::from_env(
            env(&[
                ("SLURM_ARRAY_TASK_ID", "12"),
                ("SLURM_ARRAY_TASK_MIN", "10"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_STEP", "1"),
            ]),
            None,
        )
        .unwrap();
        assert_eq!((s.index, s.count, s.from), (2, 4, ShardSource::Slurm));
        let err = |pairs: &[(&str, &str)], count| {
            Shard::from_env(env(pairs), count).unwrap_err().to_string()
        };
        let base = [
            ("SLURM_ARRAY_TASK_ID", "14"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(err(&base, None).contains("shard 4 of 4"));
        assert!(err(&base[..2], None).contains("SLURM_ARRAY_TASK_COUNT is not"));
        assert!(
            err(&[base[0], base[2], ("SLURM_ARRAY_TASK_MIN", "20")], None)
                .contains("at least SLURM_ARRAY_TASK_MIN = 20")
        );
        let with_step = [
            ("SLURM_ARRAY_TASK_ID", "12"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ];
        assert!(err(&with_step, None).contains("SLURM_ARRAY_TASK_STEP"));
        assert!(err(&[("SLURM_ARRAY_TASK_ID", "a1")], None).contains("\"a1\""));
        let ok3 = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert!(err(&ok3, Some(4)).contains("SLURM_ARRAY_TASK_COUNT = 3"));
        assert_eq!(Shard::from_env(env(&ok3), Some(3)).unwrap().index, 1);
    }

    #[test]
    fn kubernetes_indexed_jobs_need_the_count() {
        let s = Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "3")]), Some(5)).unwrap();
        assert_eq!((s.index, s.count, s.from), (3, 5, ShardSource::Kubernetes));
        let e = |pairs: &[(&str, &str)], c| Shard::from_env(env(pairs), c).unwrap_err().to_string();
        assert!(e(&[("JOB_COMPLETION_INDEX", "3")], None).contains("--shard-count"));
        assert!(e(&[("JOB_COMPLETION_INDEX", "5")], Some(5)).contains("shard 5 of 5"));
        assert!(e(&[], Some(5)).contains("neither"));
        assert!(e(
            &[("JOB_COMPLETION_INDEX", "0"), ("SLURM_ARRAY_TASK_ID", "0")],
            Some(1)
        )
        .contains("both"));
    }
}
