//! [`BagWriter`]: a ROS 2 MCAP as rosbag2's MCAP plugin writes it: header profile `ros2`, one
//! `ros2msg` schema per type (full text with its dependencies), `cdr` channels carrying
//! `offered_qos_profiles` and `topic_type_hash`, a `rosbag2` metadata record with `ROS_DISTRO`, zstd chunks, and the
//! summary and indexes on [`BagWriter::finish`].
//!
//! The file is written in place, chunk by chunk: [`BagWriter::flush`] closes the open chunk and
//! hands it to the OS, so a process killed outright leaves every flushed chunk readable (only
//! the summary is missing, which streaming readers do not need). Dropping the writer finishes
//! the file, so an error that unwinds still leaves a complete bag.
//!
//! A path ending in `.mcap` is written as that one file. Any other path is a rosbag2 bag
//! directory, as `ros2 bag record -s mcap -o DIR` writes it: `DIR/DIR_0.mcap` and, when the
//! writer finishes, `DIR/metadata.yaml` ([`BagWriter::finish`]; rosbag2's
//! `rosbag2_bagfile_information`, see `docs/ros2-mcap.md#bag-directories-and-metadatayaml`). A
//! writer killed outright leaves the directory without `metadata.yaml`: the `.mcap` in it is
//! readable as a bare file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use serde::Serialize;

use super::BagError;
use crate::ros::definitions;

/// The ROS 2 distribution whose conventions the files follow (the build's distro feature).
pub const ROS_DISTRO: &str = if cfg!(feature = "humble") {
    "humble"
} else {
    "jazzy"
};

/// Uncompressed bytes per chunk (rosbag2's MCAP default is 768 KiB; smaller chunks lose less
/// when a recorder is killed).
pub const CHUNK_SIZE_BYTES: u64 = 256 * 1024;

/// The QoS a publisher offered on a topic, as rosbag2 records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OfferedQos {
    /// Reliable (else best effort).
    pub reliable: bool,
    /// Transient local (else volatile).
    pub transient_local: bool,
    /// Keep-last depth.
    pub depth: u32,
}

impl OfferedQos {
    /// ROS's default publisher: reliable, volatile, keep last 10 (what a lander's sensors
    /// usually offer; it serves reliable and best-effort readers alike on playback).
    pub const DEFAULT: OfferedQos = OfferedQos {
        reliable: true,
        transient_local: false,
        depth: 10,
    };
    /// The node's prediction and histogram: reliable, transient local, keep last 1.
    pub const LATCHED: OfferedQos = OfferedQos {
        reliable: true,
        transient_local: true,
        depth: 1,
    };

    /// The YAML list rosbag2 writes in `offered_qos_profiles` (Jazzy: policy names; Humble:
    /// the rmw enum values). Durations are rmw's "infinite".
    pub fn yaml(&self) -> String {
        let inf = "\n    sec: 9223372036\n    nsec: 854775807";
        let (hist, rel, dur, live) = if ROS_DISTRO == "humble" {
            (
                "1".to_string(),
                if self.reliable { "1" } else { "2" }.to_string(),
                if self.transient_local { "1" } else { "2" }.to_string(),
                "1".to_string(),
            )
        } else {
            (
                "keep_last".to_string(),
                if self.reliable {
                    "reliable"
                } else {
                    "best_effort"
                }
                .to_string(),
                if self.transient_local {
                    "transient_local"
                } else {
                    "volatile"
                }
                .to_string(),
                "automatic".to_string(),
            )
        };
        format!(
            "- history: {hist}\n  depth: {}\n  reliability: {rel}\n  durability: {dur}\n  deadline:{inf}\n  lifespan:{inf}\n  liveliness: {live}\n  liveliness_lease_duration:{inf}\n  avoid_ros_namespace_conventions: false\n",
            self.depth
        )
    }
}

/// The version of rosbag2's `metadata.yaml` written: 9 as Jazzy's rosbag2 writes it (QoS
/// profiles as a YAML list, type hashes, custom data, the distribution), 5 as Humble's (QoS
/// profiles as one YAML string, none of the rest).
pub const METADATA_VERSION: u32 = if cfg!(feature = "humble") { 5 } else { 9 };

/// A topic added to a [`BagWriter`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TopicId(usize);

/// One channel: its MCAP id, the last sequence number, and what `metadata.yaml` says of it.
struct Channel {
    id: u16,
    seq: u32,
    topic: String,
    ty: String,
    qos: OfferedQos,
    type_hash: Option<String>,
    count: u64,
}

/// Writes one ROS 2 MCAP, or a rosbag2 bag directory holding one.
pub struct BagWriter {
    w: Option<mcap::Writer<BufWriter<File>>>,
    path: String,
    /// The bag directory, when the bag is one.
    dir: Option<std::path::PathBuf>,
    channels: Vec<Channel>,
    schemas: BTreeMap<String, u16>,
    /// Earliest and latest log times, ns.
    span_ns: Option<(u64, u64)>,
}

/// Where a bag at `path` goes: `(directory, .mcap file)`; no directory for a path ending in
/// `.mcap`. A bag directory must not exist yet, or be empty (rosbag2 refuses to overwrite one).
pub fn bag_layout(
    path: &Path,
) -> Result<(Option<std::path::PathBuf>, std::path::PathBuf), BagError> {
    if path.extension().is_some_and(|x| x == "mcap") {
        return Ok((None, path.to_path_buf()));
    }
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .filter(|n| !n.is_empty() && *n != "." && *n != "..")
        .ok_or_else(|| {
            BagError::Other(format!(
                "{}: a bag directory needs a name (or give a FILE.mcap)",
                path.display()
            ))
        })?;
    if path.exists() {
        let empty = path.is_dir()
            && std::fs::read_dir(path)
                .map_err(|source| BagError::Io {
                    path: path.display().to_string(),
                    source,
                })?
                .next()
                .is_none();
        if !empty {
            return Err(BagError::Other(format!(
                "{}: already exists; a bag directory is written only where none is (give a \
                 new name, or a FILE.mcap)",
                path.display()
            )));
        }
    }
    Ok((
        Some(path.to_path_buf()),
        path.join(format!("{name}_0.mcap")),
    ))
}

impl BagWriter {
    /// Creates (or truncates) `path`, a `.mcap` file; any other path is created as a rosbag2
    /// bag directory ([`bag_layout`]).
    pub fn create(path: &Path) -> Result<Self, BagError> {
        let (dir, path) = bag_layout(path)?;
        let path = path.as_path();
        let p = path.display().to_string();
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| BagError::Io {
                path: dir.display().to_string(),
                source,
            })?;
        }
        let file = File::create(path).map_err(|source| BagError::Io {
            path: p.clone(),
            source,
        })?;
        let mcap_err = |source| BagError::Mcap {
            path: p.clone(),
            source,
        };
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("lunar-dust {}", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE_BYTES))
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let mut meta = BTreeMap::new();
        meta.insert("ROS_DISTRO".to_string(), ROS_DISTRO.to_string());
        w.write_metadata(&mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: meta,
        })
        .map_err(mcap_err)?;
        Ok(BagWriter {
            w: Some(w),
            path: p,
            dir,
            channels: Vec::new(),
            schemas: BTreeMap::new(),
            span_ns: None,
        })
    }

    /// The `.mcap` file being written.
    pub fn mcap_path(&self) -> &str {
        &self.path
    }

    fn err(&self, source: mcap::McapError) -> BagError {
        BagError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>, BagError> {
        let path = self.path.clone();
        self.w
            .as_mut()
            .ok_or_else(|| BagError::Other(format!("{path}: already finished")))
    }

    /// Adds `topic` of ROS type `ty` (`pkg/msg/Name`, one of [`definitions::DEFINITIONS`]).
    pub fn add_topic(
        &mut self,
        topic: &str,
        ty: &str,
        qos: OfferedQos,
    ) -> Result<TopicId, BagError> {
        let schema = definitions::schema_text(ty)
            .ok_or_else(|| BagError::Other(format!("no definition of {ty}")))?;
        let hash = definitions::rihs01(ty);
        let topic = crate::ros::config::root_name(topic);
        self.add_topic_with_schema(&topic, ty, &schema, qos, hash.as_deref())
    }

    /// Adds the node's two lander inputs, velocity (`TwistStamped`) then attitude
    /// (`QuaternionStamped`), under their configured names, as the node offers them.
    pub fn add_input_topics(
        &mut self,
        topics: &crate::ros::config::Topics,
    ) -> Result<(TopicId, TopicId), BagError> {
        use crate::ros::definitions as defs;
        let vel = self.add_topic(&topics.velocity, defs::TWIST_STAMPED, OfferedQos::DEFAULT)?;
        let att = self.add_topic(
            &topics.attitude,
            defs::QUATERNION_STAMPED,
            OfferedQos::DEFAULT,
        )?;
        Ok((vel, att))
    }

    /// Adds `topic` with a schema text of the caller's (copying a topic from another bag) and,
    /// if known, its REP 2011 type hash (written as `topic_type_hash`, as rosbag2 does from
    /// Iron on; Humble bags have none).
    pub fn add_topic_with_schema(
        &mut self,
        topic: &str,
        ty: &str,
        schema: &str,
        qos: OfferedQos,
        type_hash: Option<&str>,
    ) -> Result<TopicId, BagError> {
        let schema_id = match self.schemas.get(ty) {
            Some(&id) => id,
            None => {
                let r = self.writer()?.add_schema(ty, "ros2msg", schema.as_bytes());
                let id = r.map_err(|e| self.err(e))?;
                self.schemas.insert(ty.to_string(), id);
                id
            }
        };
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), qos.yaml());
        let type_hash = type_hash.filter(|_| ROS_DISTRO != "humble");
        if let Some(h) = type_hash {
            meta.insert("topic_type_hash".to_string(), h.to_string());
        }
        let r = self.writer()?.add_channel(schema_id, topic, "cdr", &meta);
        let ch = r.map_err(|e| self.err(e))?;
        self.channels.push(Channel {
            id: ch,
            seq: 0,
            topic: topic.to_string(),
            ty: ty.to_string(),
            qos,
            type_hash: type_hash.map(str::to_string),
            count: 0,
        });
        Ok(TopicId(self.channels.len() - 1))
    }

    /// Writes one payload (already CDR, with its 4-byte header).
    pub fn write(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let (channel_id, seq) = {
            let c = self
                .channels
                .get_mut(topic.0)
                .ok_or_else(|| BagError::Other(format!("unknown topic id {}", topic.0)))?;
            c.seq = c.seq.wrapping_add(1);
            (c.id, c.seq)
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: seq,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let r = self.writer()?.write_to_known_channel(&header, data);
        r.map_err(|e| self.err(e))?;
        self.channels[topic.0].count += 1;
        self.span_ns = Some(match self.span_ns {
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
            None => (log_time_ns, log_time_ns),
        });
        Ok(())
    }

    /// Serializes and writes `msg`, log time = publish time = `time_ns`.
    pub fn write_msg<T: Serialize>(
        &mut self,
        topic: TopicId,
        time_ns: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        let data = super::cdr::encode(msg).map_err(|why| BagError::Encode {
            what: std::any::type_name::<T>().to_string(),
            why,
        })?;
        self.write(topic, time_ns, time_ns, &data)
    }

    /// Closes the open chunk and passes it to the OS: a kill after this loses nothing before.
    pub fn flush(&mut self) -> Result<(), BagError> {
        let r = self.writer()?.flush();
        r.map_err(|e| self.err(e))
    }

    /// Writes the summary, indexes and footer, and syncs the file; in a bag directory, then
    /// writes `metadata.yaml` beside it.
    pub fn finish(mut self) -> Result<(), BagError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<(), BagError> {
        let mut w = self
            .w
            .take()
            .ok_or_else(|| BagError::Other(format!("{}: already finished", self.path)))?;
        w.finish().map_err(|e| self.err(e))?;
        let file = w.into_inner().into_inner().map_err(|e| BagError::Io {
            path: self.path.clone(),
            source: e.into_error(),
        })?;
        file.sync_all().map_err(|source| BagError::Io {
            path: self.path.clone(),
            source,
        })?;
        let Some(dir) = &self.dir else {
            return Ok(());
        };
        // Written whole, then renamed: a metadata.yaml is never half there.
        let io = |path: &Path| {
            let path = path.display().to_string();
            move |source| BagError::Io { path, source }
        };
        let tmp = dir.join("metadata.yaml.tmp");
        let final_path = dir.join("metadata.yaml");
        std::fs::write(&tmp, self.metadata_yaml()).map_err(io(&tmp))?;
        std::fs::rename(&tmp, &final_path).map_err(io(&final_path))?;
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }

    /// The `metadata.yaml` of this bag as rosbag2 writes it for its MCAP storage (version
    /// [`METADATA_VERSION`]): one file, its topics with their message counts, offered QoS and
    /// (Jazzy) type hashes; no rosbag2 compression (MCAP compresses its chunks itself).
    pub fn metadata_yaml(&self) -> String {
        use std::fmt::Write as _;
        let q = |s: &str| serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into());
        let file_name = Path::new(&self.path)
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        let (start, end) = self.span_ns.unwrap_or((0, 0));
        let duration = end - start;
        let total: u64 = self.channels.iter().map(|c| c.count).sum();
        let jazzy = METADATA_VERSION >= 9;
        let mut y = String::new();
        let _ = writeln!(y, "rosbag2_bagfile_information:");
        let _ = writeln!(y, "  version: {METADATA_VERSION}");
        let _ = writeln!(y, "  storage_identifier: mcap");
        let _ = writeln!(y, "  duration:\n    nanoseconds: {duration}");
        let _ = writeln!(y, "  starting_time:\n    nanoseconds_since_epoch: {start}");
        let _ = writeln!(y, "  message_count: {total}");
        if self.channels.is_empty() {
            let _ = writeln!(y, "  topics_with_message_count: []");
        } else {
            let _ = writeln!(y, "  topics_with_message_count:");
        }
        for c in &self.channels {
            let _ = writeln!(y, "    - topic_metadata:");
            let _ = writeln!(y, "        name: {}", q(&c.topic));
            let _ = writeln!(y, "        type: {}", q(&c.ty));
            let _ = writeln!(y, "        serialization_format: cdr");
            if jazzy {
                let _ = writeln!(y, "        offered_qos_profiles:");
                for line in c.qos.yaml().lines() {
                    let _ = writeln!(y, "          {line}");
                }
                let hash = c.type_hash.as_deref().unwrap_or("");
                let _ = writeln!(y, "        type_description_hash: {}", q(hash));
            } else {
                let _ = writeln!(y, "        offered_qos_profiles: {}", q(&c.qos.yaml()));
            }
            let _ = writeln!(y, "      message_count: {}", c.count);
        }
        let _ = writeln!(y, "  compression_format: \"\"");
        let _ = writeln!(y, "  compression_mode: \"\"");
        let _ = writeln!(y, "  relative_file_paths:\n    - {}", q(&file_name));
        let _ = writeln!(y, "  files:");
        let _ = writeln!(y, "    - path: {}", q(&file_name));
        let _ = writeln!(
            y,
            "      starting_time:\n        nanoseconds_since_epoch: {start}"
        );
        let _ = writeln!(y, "      duration:\n        nanoseconds: {duration}");
        let _ = writeln!(y, "      message_count: {total}");
        if jazzy {
            let _ = writeln!(y, "  custom_data: ~");
            let _ = writeln!(y, "  ros_distro: {ROS_DISTRO}");
        }
        y
    }
}

impl Drop for BagWriter {
    /// An unfinished writer (an error unwound past it) finishes its bag as far as it got.
    fn drop(&mut self) {
        if self.w.is_some() {
            if let Err(e) = self.finish_inner() {
                tracing::error!("finishing {}: {e}", self.path);
            }
        }
    }
}
