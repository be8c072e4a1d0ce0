//! ROS arguments on the command line, as rcl reads them (`--ros-args ... [--]`): the node's
//! name and namespace, topic remappings, parameter values and parameter files, so that
//! `ros2 launch` and `ros2 run` can start the node as any other.
//!
//! The forms read (ROS 2's "Passing ROS arguments to nodes via the command-line"):
//! `-r`/`--remap [node:]from:=to` (including `__node:=name` and `__ns:=/ns`),
//! `-p`/`--param [node:]name:=value` (the value read as YAML), `--params-file FILE`
//! (`node_name:` or `/**:` then `ros__parameters:`), and `--log-level LEVEL`, which is
//! accepted and handed to the logger. A rule prefixed by another node's name is ignored.
//! Several `--ros-args` sections may follow each other; `--` ends one.
//!
//! **Names** (ROS 2 design, "Topic and Service name mapping"): a name starting with `/` is
//! absolute; `~/x` is `<namespace>/<node>/x`; any other is relative to the node's namespace.
//! A remapping's `from` is expanded the same way before it is compared with a topic's
//! expanded name.

use std::path::{Path, PathBuf};

/// What the ROS arguments say.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __node:=NAME`.
    pub node_name: Option<String>,
    /// `-r __ns:=/NS`.
    pub namespace: Option<String>,
    /// `-r from:=to`, in order (the first matching rule applies, as in rcl).
    pub remaps: Vec<(String, String)>,
    /// `-p name:=value`, in order (a later one wins), the value as YAML.
    pub params: Vec<(String, serde_json::Value)>,
    /// `--params-file FILE`, in order.
    pub params_files: Vec<PathBuf>,
    /// `--log-level LEVEL`.
    pub log_level: Option<String>,
}

/// A ROS argument that cannot be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("--ros-args: {0}")]
pub struct RosArgsError(pub String);

fn bad(s: impl Into<String>) -> RosArgsError {
    RosArgsError(s.into())
}

/// Splits `[node:]name:=value`: the rule's node (if any), name and value.
fn rule(s: &str) -> Result<(Option<&str>, &str, &str), RosArgsError> {
    let (lhs, value) = s
        .split_once(":=")
        .ok_or_else(|| bad(format!("{s:?} is not NAME:=VALUE")))?;
    // A node prefix is `node:` before a name that is not itself a `~`/`/` name with a colon.
    let (node, name) = match lhs.split_once(':') {
        Some((n, rest)) if !n.is_empty() && !n.contains('/') => (Some(n), rest),
        _ => (None, lhs),
    };
    if name.is_empty() {
        return Err(bad(format!("{s:?} has an empty name")));
    }
    Ok((node, name, value))
}

impl RosArgs {
    /// Reads the ROS arguments among `args` (everything after `--ros-args` up to `--` or
    /// the end, for each `--ros-args`); other arguments are left to the caller. `node` is the
    /// node's default name, for node-prefixed rules.
    pub fn parse(args: &[String], node: &str) -> Result<Self, RosArgsError> {
        let mut out = RosArgs::default();
        let mut i = 0;
        let mut in_ros = false;
        let mine = |n: Option<&str>, current: &Option<String>| {
            n.is_none_or(|n| n == current.as_deref().unwrap_or(node))
        };
        while i < args.len() {
            let a = args[i].as_str();
            if a == "--ros-args" {
                in_ros = true;
                i += 1;
                continue;
            }
            if !in_ros {
                return Err(bad(format!(
                    "{a:?} before --ros-args: the node takes its own flags before it"
                )));
            }
            if a == "--" {
                in_ros = false;
                i += 1;
                continue;
            }
            let value = |i: usize| {
                args.get(i + 1)
                    .map(String::as_str)
                    .ok_or_else(|| bad(format!("{a} needs a value")))
            };
            match a {
                "-r" | "--remap" => {
                    let v = value(i)?;
                    let (n, from, to) = rule(v)?;
                    if mine(n, &out.node_name) {
                        match from {
                            "__node" | "__name" => out.node_name = Some(to.to_string()),
                            "__ns" => out.namespace = Some(to.to_string()),
                            _ => out.remaps.push((from.to_string(), to.to_string())),
                        }
                    }
                    i += 2;
                }
                "-p" | "--param" => {
                    let v = value(i)?;
                    let (n, name, text) = rule(v)?;
                    if mine(n, &out.node_name) {
                        let value: serde_json::Value = serde_saphyr::from_str(text)
                            .map_err(|e| bad(format!("-p {v}: the value is not YAML ({e})")))?;
                        out.params.push((name.to_string(), value));
                    }
                    i += 2;
                }
                "--params-file" => {
                    out.params_files.push(PathBuf::from(value(i)?));
                    i += 2;
                }
                "--log-level" => {
                    let level = value(i)?;
                    log_filter(level, out.node_name.as_deref().unwrap_or(node))?;
                    out.log_level = Some(level.to_string());
                    i += 2;
                }
                "-e" | "--enclave" => {
                    // Security enclaves are not supported; refuse rather than run unsecured.
                    return Err(bad(format!(
                        "{a}: security enclaves are not supported by this node"
                    )));
                }
                other => return Err(bad(format!("unknown ROS argument {other:?}"))),
            }
        }
        if let Some(ns) = &out.namespace {
            check_namespace(ns)?;
        }
        if let Some(n) = &out.node_name {
            check_base_name(n, "__node")?;
        }
        Ok(out)
    }

    /// The node's name: `__node`, else `default`.
    pub fn node_name<'a>(&'a self, default: &'a str) -> &'a str {
        self.node_name.as_deref().unwrap_or(default)
    }

    /// The node's namespace: `__ns`, else `/`.
    pub fn namespace(&self) -> &str {
        self.namespace.as_deref().unwrap_or("/")
    }

    /// The fully qualified name of topic `name` after expansion and remapping.
    pub fn resolve(&self, name: &str, node: &str) -> Result<String, RosArgsError> {
        let ns = self.namespace();
        let node = self.node_name(node);
        let expanded = expand(name, ns, node)?;
        for (from, to) in &self.remaps {
            if expand(from, ns, node)? == expanded {
                return expand(to, ns, node);
            }
        }
        Ok(expanded)
    }

    /// The parameters for node `node` from the parameter files (in order; `/**` applies to
    /// every node) and then `-p` (a later value wins): name to value.
    pub fn parameters(&self, node: &str) -> Result<Vec<(String, serde_json::Value)>, RosArgsError> {
        let node = self.node_name(node);
        let fq = format!("{}/{node}", self.namespace().trim_end_matches('/'));
        let mut out: Vec<(String, serde_json::Value)> = Vec::new();
        let mut set = |k: String, v: serde_json::Value| {
            out.retain(|(n, _)| *n != k);
            out.push((k, v));
        };
        for f in &self.params_files {
            for (k, v) in params_file(f, node, &fq)? {
                set(k, v);
            }
        }
        for (k, v) in &self.params {
            set(k.clone(), v.clone());
        }
        Ok(out)
    }
}

/// Splits a command line into its own arguments and its ROS arguments (every
/// `--ros-args ... [--]` section, markers included), as rcl does for `ros2 run` and
/// `ros2 launch`, which append `--ros-args ...` to a node's command line.
pub fn split_ros_args(argv: &[String]) -> (Vec<String>, Vec<String>) {
    let (mut own, mut ros) = (Vec::new(), Vec::new());
    let mut in_ros = false;
    for a in argv {
        if a == "--ros-args" {
            in_ros = true;
            ros.push(a.clone());
        } else if in_ros && a == "--" {
            in_ros = false;
            ros.push(a.clone());
        } else if in_ros {
            ros.push(a.clone());
        } else {
            own.push(a.clone());
        }
    }
    (own, ros)
}

/// The `tracing` filter for rcl's `--log-level`: `debug`, `info`, `warn`, `error`, `fatal`
/// (as `error`), or `NAME:=LEVEL` for this node's logger.
pub fn log_filter(level: &str, node: &str) -> Result<&'static str, RosArgsError> {
    let level = match level.split_once(":=") {
        Some((name, l)) if name == node || name == "lunar_dust" => l,
        Some(_) => return Ok("warn"),
        None => level,
    };
    match level.to_ascii_lowercase().as_str() {
        "debug" => Ok("debug"),
        "info" => Ok("info"),
        "warn" => Ok("warn"),
        "error" | "fatal" => Ok("error"),
        other => Err(bad(format!(
            "--log-level {other:?}: expected debug, info, warn, error or fatal"
        ))),
    }
}

/// Expands a name: absolute as is, `~` and `~/x` under the node, relative under the namespace.
pub fn expand(name: &str, namespace: &str, node: &str) -> Result<String, RosArgsError> {
    let ns = namespace.trim_end_matches('/');
    let full = if name.starts_with('/') {
        name.to_string()
    } else if name == "~" {
        format!("{ns}/{node}")
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else {
        format!("{ns}/{name}")
    };
    check_name(&full)?;
    Ok(full)
}

/// A fully qualified name: `/` then tokens of letters, digits and `_`, not starting with a
/// digit, separated by single `/`, no trailing `/`.
fn check_name(full: &str) -> Result<(), RosArgsError> {
    let body = full
        .strip_prefix('/')
        .ok_or_else(|| bad(format!("{full:?} is not absolute")))?;
    if body.is_empty() || body.split('/').any(|t| !token_ok(t)) {
        return Err(bad(format!(
            "{full:?} is not a valid ROS name (tokens of letters, digits and _, not starting with a digit)"
        )));
    }
    Ok(())
}

fn token_ok(t: &str) -> bool {
    !t.is_empty()
        && !t.starts_with(|c: char| c.is_ascii_digit())
        && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn check_namespace(ns: &str) -> Result<(), RosArgsError> {
    if ns == "/" {
        return Ok(());
    }
    check_name(ns).map_err(|_| {
        bad(format!(
            "__ns:={ns}: a namespace is absolute, like /lander_a"
        ))
    })
}

fn check_base_name(n: &str, what: &str) -> Result<(), RosArgsError> {
    if token_ok(n) {
        Ok(())
    } else {
        Err(bad(format!("{what}:={n}: not a valid node name")))
    }
}

/// The `ros__parameters` of `node` (or of `/**`, or of its fully qualified name `fq`) in a
/// parameter file, nested keys joined with `.` as ROS does.
fn params_file(
    path: &Path,
    node: &str,
    fq: &str,
) -> Result<Vec<(String, serde_json::Value)>, RosArgsError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad(format!("--params-file {}: {e}", path.display())))?;
    let doc: serde_json::Value = serde_saphyr::from_str(&text)
        .map_err(|e| bad(format!("--params-file {}: not YAML ({e})", path.display())))?;
    let top = doc.as_object().ok_or_else(|| {
        bad(format!(
            "--params-file {}: expected `node_name: {{ros__parameters: ...}}`",
            path.display()
        ))
    })?;
    let mut out = Vec::new();
    for (key, section) in top {
        let k = key.trim_start_matches('/');
        if !(key == "/**" || k == node || key == fq || k == fq.trim_start_matches('/')) {
            continue;
        }
        let params = section.get("ros__parameters").ok_or_else(|| {
            bad(format!(
                "--params-file {}: {key} has no ros__parameters",
                path.display()
            ))
        })?;
        flatten("", params, &mut out);
    }
    Ok(out)
}

fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, serde_json::Value)>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, v) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        other => out.push((prefix.to_string(), other.clone())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn names_namespaces_and_remaps_resolve_as_rcl_does() {
        let a = RosArgs::parse(
            &args("--ros-args -r __node:=dust_a -r __ns:=/lander_a -r /lander/velocity:=/gnc/vel -r odom:=/nav/odom -r other_node:x:=/y"),
            "lunar_dust_predictor",
        )
        .unwrap();
        assert_eq!(a.node_name("lunar_dust_predictor"), "dust_a");
        assert_eq!(a.namespace(), "/lander_a");
        let r = |n: &str| a.resolve(n, "lunar_dust_predictor").unwrap();
        assert_eq!(r("/lander/velocity"), "/gnc/vel");
        assert_eq!(r("/lander/attitude"), "/lander/attitude");
        assert_eq!(r("dust/prediction"), "/lander_a/dust/prediction");
        assert_eq!(r("~/status"), "/lander_a/dust_a/status");
        assert_eq!(r("odom"), "/nav/odom");
        assert_eq!(r("x"), "/lander_a/x", "a rule for another node is ignored");
    }

    #[test]
    fn parameters_come_from_files_then_the_command_line() {
        let dir = std::env::temp_dir().join(format!("lunar-dust-rosargs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.yaml");
        std::fs::write(
            &f,
            "/**:\n  ros__parameters:\n    max_rate_hz: 2.0\n    thresholds:\n      speed_mps: 0.2\nother:\n  ros__parameters:\n    max_rate_hz: 9.0\nlunar_dust_predictor:\n  ros__parameters:\n    use_sim_time: true\n",
        )
        .unwrap();
        let a = RosArgs::parse(
            &args(&format!("--ros-args --params-file {} -p max_rate_hz:=5.5 -p lunar_dust_predictor:touchdown_model:=free_fall", f.display())),
            "lunar_dust_predictor",
        )
        .unwrap();
        let p = a.parameters("lunar_dust_predictor").unwrap();
        let get = |k: &str| p.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
        assert_eq!(get("max_rate_hz"), Some(serde_json::json!(5.5)));
        assert_eq!(get("thresholds.speed_mps"), Some(serde_json::json!(0.2)));
        assert_eq!(get("use_sim_time"), Some(serde_json::json!(true)));
        assert_eq!(get("touchdown_model"), Some(serde_json::json!("free_fall")));
    }

    #[test]
    fn ros_sections_are_split_off_the_command_line() {
        let (own, ros) = split_ros_args(&args(
            "lunar-dust node --config c.yaml --ros-args -r __ns:=/a -- --record x --ros-args -p k:=1",
        ));
        assert_eq!(own, args("lunar-dust node --config c.yaml --record x"));
        assert_eq!(ros, args("--ros-args -r __ns:=/a -- --ros-args -p k:=1"));
        let a = RosArgs::parse(&ros, "n").unwrap();
        assert_eq!(a.namespace(), "/a");
        assert_eq!(a.params, vec![("k".to_string(), serde_json::json!(1))]);
        assert_eq!(log_filter("FATAL", "n").unwrap(), "error");
        assert_eq!(log_filter("n:=debug", "n").unwrap(), "debug");
        assert!(log_filter("loud", "n").unwrap_err().0.contains("loud"));
    }

    #[test]
    fn bad_arguments_say_what_is_wrong() {
        for (s, needle) in [
            ("--ros-args -r novalue", "NAME:=VALUE"),
            ("--ros-args -r", "needs a value"),
            ("--ros-args --frobnicate", "unknown ROS argument"),
            ("--ros-args -r __ns:=relative", "absolute"),
            ("--ros-args -r __node:=9lives", "node name"),
            ("--ros-args -p x:=[1, 2", "not YAML"),
            ("stray --ros-args", "before --ros-args"),
            (
                "--ros-args --params-file /no/such/file.yaml",
                "/no/such/file.yaml",
            ),
        ] {
            let e = RosArgs::parse(&args(s), "n")
                .and_then(|a| a.parameters("n").map(|_| a))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{s}: {e}");
        }
        let a = RosArgs::parse(&args("--ros-args -r /a:=/b/ -- --ros-args"), "n").unwrap();
        assert!(
            a.resolve("/a", "n").is_err(),
            "a trailing slash is not a name"
        );
    }
}
