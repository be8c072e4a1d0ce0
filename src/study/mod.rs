//! A study: independent cases over a grid of axes times realizations, planned once, run in
//! shards and gathered for a merge. The atlas builds on it; any grid of runs (a calibration, a
//! sweep on a cluster) can.
//!
//! - **Plan** (`DIR/plan.json`): the program version, the configuration (as JSON) and its
//!   hash, the axes, the realizations and every case with its id, in a fixed order.
//! - **Run**: a shard `K/N` takes the cases whose index is `K` modulo `N`, so shards are
//!   disjoint and together cover the plan. A case's result is written atomically to
//!   `DIR/cases/<id>.json` (a temporary file and a rename), so a killed run loses at most the
//!   cases it was running and a rerun runs only what is missing.
//! - **Gather**: every case present, from the plan's configuration and from this program's
//!   version, or an error naming the ones that are not.

mod run;

pub use run::{Runner, ShardProgress, run_shard, sweep_schedule};

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Version of the plan and case file layout.
pub const PLAN_FORMAT: u32 = 1;

/// This program's version, written into plans and cases and checked on gathering.
pub const PROGRAM_VERSION: &str = env!("CARGO_PKG_VERSION");

/// One axis of the grid: a named input (the name carries its unit) and its values, strictly
/// increasing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// Name, e.g. `speed_mps`.
    pub name: String,
    /// Values, strictly increasing and finite.
    pub values: Vec<f64>,
}

/// One case: a grid node and a realization.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// File-name-safe id, unique in the plan.
    pub id: String,
    /// Index of the grid node (axes in order, the last varying fastest).
    pub node: usize,
    /// The node's value on each axis.
    pub point: Vec<f64>,
    /// Index of the realization.
    pub realization: usize,
}

/// The plan of a study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// [`PLAN_FORMAT`].
    pub format: u32,
    /// What the study is (`landing-atlas`, ...): the runner that reads it.
    pub kind: String,
    /// The program version that wrote the plan; cases must come from the same.
    pub program_version: String,
    /// Hash of the configuration (the kind defines which parts count).
    pub config_hash: String,
    /// The configuration, as JSON.
    pub config: serde_json::Value,
    /// The axes.
    pub axes: Vec<Axis>,
    /// What each realization is (a bed seed, ...), as JSON.
    pub realizations: Vec<serde_json::Value>,
    /// Free-form metadata carried into the result (notes, known biases).
    pub metadata: serde_json::Value,
    /// Every case: nodes in grid order, realizations innermost.
    pub cases: Vec<Case>,
}

/// A finished case as written to `cases/<id>.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// The case's id.
    pub id: String,
    /// The plan's configuration hash when the case ran.
    pub config_hash: String,
    /// The program version that ran it.
    pub program_version: String,
    /// The runner's output.
    pub output: serde_json::Value,
    /// Wall time of the case, s.
    pub wall_s: f64,
}

/// What can go wrong with a study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A plan or case file is not what it should be.
    #[error("{path}: {why}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// Bad arguments (an axis, a shard).
    #[error("{0}")]
    Usage(String),
    /// Cases are missing or do not belong to the plan.
    #[error("{0}")]
    Incomplete(String),
    /// Cases of this run failed (the others were written).
    #[error("{failed} case(s) failed: {first}")]
    Failed {
        /// How many.
        failed: usize,
        /// The first failure, with its case id.
        first: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io {
        path: path.display().to_string(),
        source,
    }
}

impl Axis {
    /// Checks the values: at least one, finite, strictly increasing.
    pub fn validate(&self) -> Result<(), StudyError> {
        let bad = |why: &str| StudyError::Usage(format!("axis {}: {why}", self.name));
        if self.values.is_empty() {
            return Err(bad("needs at least one value"));
        }
        if !self.values.iter().all(|v| v.is_finite()) {
            return Err(bad("values must be finite"));
        }
        if self.values.windows(2).any(|w| w[1] <= w[0]) {
            return Err(bad("values must be strictly increasing"));
        }
        Ok(())
    }
}

impl Plan {
    /// A plan over the full grid of `axes` times `realizations` (nodes in grid order, the last
    /// axis varying fastest, realizations innermost); `label` names a case from its point and
    /// realization (made file-name safe and unique by its index).
    pub fn new(
        kind: &str,
        config_hash: String,
        config: serde_json::Value,
        axes: Vec<Axis>,
        realizations: Vec<serde_json::Value>,
        metadata: serde_json::Value,
        label: &dyn Fn(&[f64], usize) -> String,
    ) -> Result<Self, StudyError> {
        for a in &axes {
            a.validate()?;
        }
        if realizations.is_empty() {
            return Err(StudyError::Usage(
                "a study needs at least one realization".into(),
            ));
        }
        let nodes: usize = axes.iter().map(|a| a.values.len()).product();
        let mut cases = Vec::with_capacity(nodes * realizations.len());
        for node in 0..nodes {
            let point = node_point(&axes, node);
            for r in 0..realizations.len() {
                let safe: String = label(&point, r)
                    .chars()
                    .map(|c| {
                        if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                            c
                        } else {
                            '_'
                        }
                    })
                    .collect();
                cases.push(Case {
                    id: format!("{:05}-{safe}", cases.len()),
                    node,
                    point: point.clone(),
                    realization: r,
                });
            }
        }
        Ok(Plan {
            format: PLAN_FORMAT,
            kind: kind.into(),
            program_version: PROGRAM_VERSION.into(),
            config_hash,
            config,
            axes,
            realizations,
            metadata,
            cases,
        })
    }

    /// Number of grid nodes.
    pub fn node_count(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// Writes `dir/plan.json` (and creates `dir/cases/`). Refuses a directory that holds a
    /// plan of other cases, so that results of two plans never mix; a plan of the same cases
    /// (configuration, axes, realizations, program version) may change its metadata.
    pub fn write(&self, dir: &Path) -> Result<(), StudyError> {
        std::fs::create_dir_all(cases_dir(dir)).map_err(io(dir))?;
        let path = plan_path(dir);
        if path.exists() {
            let old = Plan::read(dir)?;
            let same_cases = Plan {
                metadata: self.metadata.clone(),
                ..old
            } == *self;
            if !same_cases {
                return Err(StudyError::Usage(format!(
                    "{} holds another plan: use a new directory",
                    dir.display()
                )));
            }
        }
        let text = serde_json::to_string_pretty(self).expect("a plan serialises");
        crate::fsutil::write_atomic(&path, text.as_bytes()).map_err(io(&path))
    }

    /// Reads `dir/plan.json`.
    pub fn read(dir: &Path) -> Result<Self, StudyError> {
        let path = plan_path(dir);
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let plan: Plan = serde_json::from_str(&text).map_err(|e| StudyError::Invalid {
            path: path.display().to_string(),
            why: format!("not a plan ({e})"),
        })?;
        if plan.format != PLAN_FORMAT {
            return Err(StudyError::Invalid {
                path: path.display().to_string(),
                why: format!(
                    "plan format {} (this program reads {PLAN_FORMAT})",
                    plan.format
                ),
            });
        }
        let invalid = |why: String| StudyError::Invalid {
            path: path.display().to_string(),
            why,
        };
        for a in &plan.axes {
            a.validate().map_err(|e| invalid(e.to_string()))?;
        }
        for (i, c) in plan.cases.iter().enumerate() {
            if c.node >= plan.node_count()
                || c.realization >= plan.realizations.len()
                || c.point != node_point(&plan.axes, c.node)
                || c.id.contains('/')
                || !c.id.starts_with(&format!("{i:05}-"))
            {
                return Err(invalid(format!("case {i} ({}) is inconsistent", c.id)));
            }
        }
        Ok(plan)
    }

    /// Whether case `index` belongs to `shard`.
    pub fn in_shard(index: usize, shard: Shard) -> bool {
        index % shard.count == shard.index
    }

    /// Reads every case result, checking that each belongs to this plan: same configuration
    /// hash and program version as the plan, and this program's version. The error names the
    /// missing and mismatched cases.
    pub fn gather(&self, dir: &Path) -> Result<Vec<CaseResult>, StudyError> {
        if self.program_version != PROGRAM_VERSION {
            return Err(StudyError::Incomplete(format!(
                "the plan was written by lunar-dust {}, this is {PROGRAM_VERSION}: merge with the version that ran it",
                self.program_version
            )));
        }
        let mut missing = Vec::new();
        let mut foreign = Vec::new();
        let mut out = Vec::with_capacity(self.cases.len());
        for c in &self.cases {
            let path = case_path(dir, &c.id);
            let text = match std::fs::read_to_string(&path) {
                Ok(t) => t,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    missing.push(c.id.clone());
                    continue;
                }
                Err(e) => return Err(io(&path)(e)),
            };
            let r: CaseResult = serde_json::from_str(&text).map_err(|e| StudyError::Invalid {
                path: path.display().to_string(),
                why: format!("not a case result ({e})"),
            })?;
            if r.id != c.id {
                foreign.push(format!("{} (holds case {})", c.id, r.id));
            } else if r.config_hash != self.config_hash {
                foreign.push(format!(
                    "{} (configuration {}, the plan's is {})",
                    c.id, r.config_hash, self.config_hash
                ));
            } else if r.program_version != self.program_version {
                foreign.push(format!(
                    "{} (run by lunar-dust {}, the plan's is {})",
                    c.id, r.program_version, self.program_version
                ));
            }
            out.push(r);
        }
        let list = |ids: &[String]| {
            let shown: Vec<_> = ids.iter().take(8).cloned().collect();
            let more = ids.len().saturating_sub(shown.len());
            format!(
                "{}{}",
                shown.join(", "),
                if more > 0 {
                    format!(" and {more} more")
                } else {
                    String::new()
                }
            )
        };
        if !foreign.is_empty() {
            return Err(StudyError::Incomplete(format!(
                "{} case(s) in {} do not belong to its plan: {}",
                foreign.len(),
                cases_dir(dir).display(),
                list(&foreign)
            )));
        }
        if !missing.is_empty() {
            return Err(StudyError::Incomplete(format!(
                "the plan in {} is incomplete: {} of {} cases missing ({}); run `lunar-dust atlas run {}`",
                dir.display(),
                missing.len(),
                self.cases.len(),
                list(&missing),
                dir.display()
            )));
        }
        Ok(out)
    }
}

/// The value of each axis at grid node `node` (the last axis varying fastest).
pub fn node_point(axes: &[Axis], node: usize) -> Vec<f64> {
    let mut rest = node;
    let mut point = vec![0.0; axes.len()];
    for (a, axis) in axes.iter().enumerate().rev() {
        let n = axis.values.len();
        point[a] = axis.values[rest % n];
        rest /= n;
    }
    point
}

/// A shard `K/N`: the cases whose index is `K` modulo `N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// K, from 0.
    pub index: usize,
    /// N.
    pub count: usize,
}

impl Shard {
    /// The whole plan.
    pub const ALL: Shard = Shard { index: 0, count: 1 };
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// `K/N` with `0 <= K < N` (Slurm's `--array=0-(N-1)` gives `$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT`).
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("shard {s:?}: expected K/N, e.g. 0/4"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("shard {s:?}: K is not a number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("shard {s:?}: N is not a number"))?;
        if n == 0 || k >= n {
            return Err(format!(
                "shard {s:?}: needs 0 <= K < N (with Slurm, submit --array=0-{})",
                n.max(1) - 1
            ));
        }
        Ok(Shard { index: k, count: n })
    }
}

/// `dir/plan.json`.
pub fn plan_path(dir: &Path) -> PathBuf {
    dir.join("plan.json")
}

/// `dir/cases`.
pub fn cases_dir(dir: &Path) -> PathBuf {
    dir.join("cases")
}

/// `dir/cases/<id>.json`.
pub fn case_path(dir: &Path, id: &str) -> PathBuf {
    cases_dir(dir).join(format!("{id}.json"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Plan {
        Plan::new(
            "test",
            "h".into(),
            serde_json::json!({}),
            vec![
                Axis {
                    name: "a".into(),
                    values: vec![1.0, 2.0, 3.0],
                },
                Axis {
                    name: "b".into(),
                    values: vec![10.0, 20.0],
                },
            ],
            vec![serde_json::json!(1), serde_json::json!(2)],
            serde_json::json!({}),
            &|p, r| format!("a{}_b{}_r{r}", p[0], p[1]),
        )
        .unwrap()
    }

    #[test]
    fn cases_cover_the_grid_in_order_and_shards_partition_them() {
        let p = plan();
        assert_eq!(p.cases.len(), 12);
        assert_eq!(p.cases[0].id, "00000-a1_b10_r0");
        assert_eq!(p.cases[3].point, vec![1.0, 20.0]);
        assert_eq!(p.cases[11].point, vec![3.0, 20.0]);
        let mut seen = [0; 12];
        for k in 0..5 {
            let s: Shard = format!("{k}/5").parse().unwrap();
            for (i, n) in seen.iter_mut().enumerate() {
                if Plan::in_shard(i, s) {
                    *n += 1;
                }
            }
        }
        assert!(seen.iter().all(|&n| n == 1));
    }

    #[test]
    fn bad_shards_and_axes_are_refused() {
        for s in ["3/3", "1", "a/2", "0/0", "-1/2"] {
            assert!(s.parse::<Shard>().is_err(), "{s}");
        }
        assert!(
            Axis {
                name: "x".into(),
                values: vec![1.0, 1.0]
            }
            .validate()
            .is_err()
        );
        assert!(
            Axis {
                name: "x".into(),
                values: vec![f64::NAN]
            }
            .validate()
            .is_err()
        );
    }
}
