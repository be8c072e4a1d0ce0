//! The prediction atlas: DEM predictions run ahead of time over a grid of touchdowns, several
//! realizations (bed seeds) per node, answered in microseconds by multilinear interpolation
//! with an uncertainty measured from the DEM.
//!
//! | module | what |
//! |---|---|
//! | [`grid`] | multilinear interpolation, leave-one-out errors |
//! | [`layout`] | a prediction's JSON as one vector of numbers, and back |
//! | [`file`] | the file: header (JSON), body (postcard), CRC-32 |
//! | [`landing`] | the landing's axes, grid file, runner and queries |
//! | [`validate`] | leave-one-out against the nodes' own realizations |
//!
//! An answer is, for every value, the interpolated mean of the realizations, their
//! interpolated standard deviation (the **spread**: how much one landing on an unknown bed
//! differs from the mean), and the **interpolation error** from leave-one-out
//! ([`grid`]'s module docs); the reported standard deviation is the two in quadrature.

pub mod file;
pub mod grid;
pub mod landing;
pub mod layout;
pub mod validate;

use std::path::Path;

use serde_json::{Map, Value};

pub use file::{Body, Header};
pub use grid::{Cell, OutOfRange};
pub use layout::Layout;

use crate::study::{CaseResult, Plan};

/// What can go wrong with an atlas.
#[derive(Debug, thiserror::Error)]
pub enum AtlasError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Not a whole atlas of this format.
    #[error("{path}: {why}")]
    Damaged {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// The atlas was built from another configuration than the one it is used with.
    #[error(
        "the atlas was built from configuration {atlas} ({atlas_what}), not from {given} ({given_what}): rebuild it or use the configuration it names"
    )]
    OtherConfiguration {
        /// The atlas's configuration hash.
        atlas: String,
        /// What that configuration is.
        atlas_what: String,
        /// The hash of the configuration given.
        given: String,
        /// Where that configuration came from.
        given_what: String,
    },
    /// The query lies outside the grid.
    #[error(transparent)]
    OutOfRange(#[from] OutOfRange),
    /// The atlas has an axis the query did not give.
    #[error("the atlas has a {axis} axis: the query must give it")]
    AxisNotGiven {
        /// The axis.
        axis: String,
    },
    /// The cases cannot make an atlas.
    #[error("{0}")]
    Build(String),
}

/// An atlas in memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Atlas {
    /// What it is.
    pub header: Header,
    /// Its numbers.
    pub body: Body,
}

/// An interpolated answer: every value of the layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Answer {
    /// The cell of the query.
    pub cell: Cell,
    /// Interpolated mean of each value.
    pub mean: Vec<f64>,
    /// Interpolated realization spread (standard deviation) of each value.
    pub spread: Vec<f64>,
    /// Interpolation error of each value (0 at a node; NaN where unmeasured).
    pub interpolation_error: Vec<f64>,
    /// String leaves of the nearest node.
    pub strings: Vec<String>,
}

impl Answer {
    /// Standard deviation of value `i`: spread and interpolation error in quadrature (the
    /// spread alone where the interpolation error is unmeasured).
    pub fn stddev(&self, i: usize) -> f64 {
        let e = self.interpolation_error[i];
        if e.is_nan() {
            self.spread[i]
        } else {
            self.spread[i].hypot(e)
        }
    }
}

impl Atlas {
    /// Builds an atlas from a plan and its cases (in plan order): per node, the mean and the
    /// sample standard deviation over its realizations of every value, then the per-axis
    /// leave-one-out errors of the means.
    pub fn build(
        plan: &Plan,
        cases: &[CaseResult],
        layout: Layout,
        tolerance: Vec<f64>,
    ) -> Result<Self, AtlasError> {
        if cases.len() != plan.cases.len() {
            return Err(AtlasError::Build(format!(
                "{} case results for {} cases",
                cases.len(),
                plan.cases.len()
            )));
        }
        let nodes = plan.node_count();
        let len = layout.len();
        let mut vectors: Vec<Vec<Vec<f64>>> = vec![Vec::new(); nodes];
        let mut strings: Vec<Vec<Vec<String>>> = vec![Vec::new(); nodes];
        for (c, r) in plan.cases.iter().zip(cases) {
            vectors[c.node].push(layout.flatten(&r.output));
            strings[c.node].push(
                layout
                    .strings
                    .iter()
                    .map(|k| {
                        layout::get(&r.output, k)
                            .and_then(Value::as_str)
                            .unwrap_or("")
                            .to_string()
                    })
                    .collect(),
            );
        }
        let mut body = Body {
            realizations: Vec::with_capacity(nodes),
            mean: Vec::with_capacity(nodes),
            spread: Vec::with_capacity(nodes),
            interpolation_error: Vec::new(),
            strings: Vec::with_capacity(nodes),
        };
        for (vs, ss) in vectors.iter().zip(&strings) {
            let n = vs.len();
            if n == 0 {
                return Err(AtlasError::Build("a grid node has no realization".into()));
            }
            let mean: Vec<f64> = (0..len)
                .map(|j| vs.iter().map(|v| v[j]).sum::<f64>() / n as f64)
                .collect();
            let spread: Vec<f64> = (0..len)
                .map(|j| {
                    if n < 2 {
                        0.0
                    } else {
                        let ss: f64 = vs.iter().map(|v| (v[j] - mean[j]).powi(2)).sum();
                        (ss / (n - 1) as f64).sqrt()
                    }
                })
                .collect();
            body.realizations.push(n as u32);
            body.mean.push(mean);
            body.spread.push(spread);
            body.strings.push(
                (0..layout.strings.len())
                    .map(|k| most_common(ss.iter().map(|s| s[k].as_str())))
                    .collect(),
            );
        }
        body.interpolation_error = grid::interpolation_error(&plan.axes, &|n| &body.mean[n], len);
        let template = cases.first().map_or(Value::Null, |r| skeleton(&r.output));
        Ok(Atlas {
            header: Header {
                kind: plan.kind.clone(),
                program_version: plan.program_version.clone(),
                config_hash: plan.config_hash.clone(),
                config: plan.config.clone(),
                axes: plan.axes.clone(),
                tolerance,
                realizations: plan.realizations.clone(),
                metadata: plan.metadata.clone(),
                layout,
                template,
            },
            body,
        })
    }

    /// The file's bytes (the same for the same plan and cases, wherever they ran).
    pub fn to_bytes(&self) -> Vec<u8> {
        file::to_bytes(&self.header, &self.body)
    }

    /// Writes the atlas atomically.
    pub fn save(&self, path: &Path) -> Result<(), AtlasError> {
        crate::fsutil::write_atomic(path, &self.to_bytes()).map_err(|source| AtlasError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads an atlas, refusing a damaged, truncated or inconsistent file.
    pub fn load(path: &Path) -> Result<Self, AtlasError> {
        let bytes = std::fs::read(path).map_err(|source| AtlasError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Reads an atlas from its bytes (`origin` names it in errors).
    pub fn from_bytes(bytes: &[u8], origin: &Path) -> Result<Self, AtlasError> {
        let (header, body) = file::from_bytes(bytes, origin)?;
        let a = Atlas { header, body };
        a.check().map_err(|why| AtlasError::Damaged {
            path: origin.display().to_string(),
            why,
        })?;
        Ok(a)
    }

    /// The sizes agree: nodes, values, axes, strings.
    fn check(&self) -> Result<(), String> {
        let h = &self.header;
        for a in &h.axes {
            a.validate().map_err(|e| e.to_string())?;
        }
        let nodes = grid::node_count(&h.axes);
        let len = h.layout.len();
        let b = &self.body;
        let ok = b.realizations.len() == nodes
            && b.mean.len() == nodes
            && b.spread.len() == nodes
            && b.strings.len() == nodes
            && b.mean.iter().chain(&b.spread).all(|v| v.len() == len)
            && b.strings.iter().all(|s| s.len() == h.layout.strings.len())
            && b.interpolation_error.len() == h.axes.len()
            && b.interpolation_error.iter().all(|v| v.len() == len)
            && h.tolerance.len() == h.axes.len();
        if ok {
            Ok(())
        } else {
            Err(format!(
                "inconsistent: {} axes, {nodes} nodes of {len} values expected",
                h.axes.len()
            ))
        }
    }

    /// Index of a scalar in the layout.
    pub fn scalar_index(&self, key: &str) -> Option<usize> {
        self.header.layout.scalars.iter().position(|k| k == key)
    }

    /// Interpolates every value at `point` (one value per axis).
    pub fn answer(&self, point: &[f64]) -> Result<Answer, AtlasError> {
        let h = &self.header;
        let cell = grid::locate(&h.axes, point, &h.tolerance)?;
        let mut mean = Vec::new();
        let mut spread = Vec::new();
        let mut err = Vec::new();
        grid::interpolate(&cell, &|n| &self.body.mean[n], &mut mean);
        grid::interpolate(&cell, &|n| &self.body.spread[n], &mut spread);
        grid::error_at(&cell, &self.body.interpolation_error, &mut err);
        let strings = self.body.strings[cell.nearest()].clone();
        Ok(Answer {
            cell,
            mean,
            spread,
            interpolation_error: err,
            strings,
        })
    }

    /// The answer in the shape of a prediction's JSON: every key of the template with its
    /// interpolated mean (integer counts as the mean, a real number), and beside every scalar
    /// and series `K` a `K_stddev`; each histogram carries `count_stddev`. Two objects list
    /// the parts of each scalar's standard deviation: `spread` and `interpolation_error`.
    pub fn answer_json(&self, a: &Answer) -> Value {
        let l = &self.header.layout;
        let mut out = Map::new();
        let scalar = |i: usize| number(a.mean[i]);
        fill(&self.header.template, "", &mut out, &|key| {
            if let Some(i) = l.scalars.iter().position(|k| k == key) {
                Leaf::Scalar(scalar(i), number(a.stddev(i)))
            } else if let Some(i) = l.strings.iter().position(|k| k == key) {
                Leaf::Text(a.strings[i].clone())
            } else {
                Leaf::Keep
            }
        });
        let times = l.times();
        out.insert(l.time_key.clone(), Value::from(times));
        for (s, key) in l.series.iter().enumerate() {
            let at = l.series_start(s);
            let range = at..at + l.time_samples;
            out.insert(key.clone(), numbers(&a.mean[range.clone()]));
            out.insert(
                format!("{key}_stddev"),
                numbers(&range.map(|j| a.stddev(j)).collect::<Vec<_>>()),
            );
        }
        let hists: Vec<Value> = (0..l.histogram_count())
            .map(|h| {
                let at = l.histogram_start(h);
                let counts = at + 1..at + 1 + l.bands;
                serde_json::json!({
                    "time_s": number(a.mean[at]),
                    "band_m": l.band_m,
                    "band_bottom_m": (0..l.bands).map(|b| b as f64 * l.band_m).collect::<Vec<_>>(),
                    "count": numbers(&a.mean[counts.clone()]),
                    "count_stddev": numbers(&counts.map(|j| a.stddev(j)).collect::<Vec<_>>()),
                })
            })
            .collect();
        out.insert(l.histogram_key.clone(), Value::Array(hists));
        let parts = |f: &dyn Fn(usize) -> f64| -> Value {
            Value::Object(
                l.scalars
                    .iter()
                    .enumerate()
                    .map(|(i, k)| (k.clone(), number(f(i))))
                    .collect(),
            )
        };
        out.insert("spread".into(), parts(&|i| a.spread[i]));
        out.insert(
            "interpolation_error".into(),
            parts(&|i| a.interpolation_error[i]),
        );
        out.insert("source".into(), Value::from("atlas"));
        Value::Object(out)
    }
}

/// A number, or `null` if it is not finite.
fn number(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

fn numbers(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| number(x)).collect())
}

/// The most common of `values` (the first of equals).
fn most_common<'a>(values: impl Iterator<Item = &'a str>) -> String {
    let values: Vec<&str> = values.collect();
    let mut best = ("", 0);
    for v in &values {
        let n = values.iter().filter(|w| *w == v).count();
        if n > best.1 {
            best = (v, n);
        }
    }
    best.0.to_string()
}

/// The key structure of an output: objects kept, leaves zeroed, arrays emptied.
fn skeleton(v: &Value) -> Value {
    match v {
        Value::Object(m) => {
            Value::Object(m.iter().map(|(k, v)| (k.clone(), skeleton(v))).collect())
        }
        Value::Array(_) => Value::Array(Vec::new()),
        Value::Number(_) => Value::from(0),
        Value::String(_) => Value::from(""),
        other => other.clone(),
    }
}

enum Leaf {
    Scalar(Value, Value),
    Text(String),
    Keep,
}

/// Copies `template`'s objects into `out`, asking `leaf` what each leaf becomes; a scalar `K`
/// gets a sibling `K_stddev`. Arrays are left for the caller.
fn fill(template: &Value, prefix: &str, out: &mut Map<String, Value>, leaf: &dyn Fn(&str) -> Leaf) {
    let Some(m) = template.as_object() else {
        return;
    };
    for (k, v) in m {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Object(_) => {
                let mut inner = Map::new();
                fill(v, &key, &mut inner, leaf);
                out.insert(k.clone(), Value::Object(inner));
            }
            Value::Array(_) => {}
            _ => match leaf(&key) {
                Leaf::Scalar(mean, sd) => {
                    out.insert(k.clone(), mean);
                    out.insert(format!("{k}_stddev"), sd);
                }
                Leaf::Text(s) => {
                    out.insert(k.clone(), Value::from(s));
                }
                Leaf::Keep => {
                    out.insert(k.clone(), v.clone());
                }
            },
        }
    }
}
