//! [`Bag`]: every readable message of a ROS 2 MCAP (ours, rosbag2's, rosbags', mcap-ros2's),
//! in log-time order, with its topic's schema. A file cut short (a recorder killed, a copy
//! interrupted) yields what precedes the damage and says where it stopped.

use std::path::{Path, PathBuf};

use super::{BagError, s_from_ns};

/// MCAP's magic: `\x89MCAP0\r\n`.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// One topic of a bag.
#[derive(Clone, Debug, PartialEq)]
pub struct Topic {
    /// ROS name, e.g. `/lander/velocity`.
    pub name: String,
    /// Schema name, e.g. `geometry_msgs/msg/TwistStamped` (empty if none).
    pub ty: String,
    /// Schema encoding (`ros2msg` in a ROS 2 bag).
    pub schema_encoding: String,
    /// Schema text.
    pub schema_text: String,
    /// Message encoding (`cdr` in a ROS 2 bag).
    pub message_encoding: String,
    /// Channel metadata (`offered_qos_profiles`, `topic_type_hash`, ...).
    pub metadata: std::collections::BTreeMap<String, String>,
    /// Messages read.
    pub count: usize,
}

/// One message.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    /// Index into [`Bag::topics`].
    pub topic: usize,
    /// When it was logged, ns since the epoch.
    pub log_time_ns: u64,
    /// When it was published, ns since the epoch.
    pub publish_time_ns: u64,
    /// The payload.
    pub data: Vec<u8>,
}

/// A bag read into memory.
#[derive(Clone, Debug)]
pub struct Bag {
    /// The MCAP file read.
    pub path: PathBuf,
    /// Header profile (`ros2` for ROS 2 bags).
    pub profile: String,
    /// `ROS_DISTRO` of the `rosbag2` metadata record, if any.
    pub ros_distro: Option<String>,
    /// Topics, in order of first appearance.
    pub topics: Vec<Topic>,
    /// Messages, by log time (stable).
    pub messages: Vec<Message>,
    /// Where and why reading stopped early, if it did.
    pub damage: Option<String>,
}

impl Bag {
    /// Reads `path`: an `.mcap` file, or a rosbag2 bag directory holding one.
    pub fn open(path: &Path) -> Result<Bag, BagError> {
        let file = mcap_file(path)?;
        let p = file.display().to_string();
        let buf = std::fs::read(&file).map_err(|source| BagError::Io {
            path: p.clone(),
            source,
        })?;
        if buf.len() < MAGIC.len() || &buf[..MAGIC.len()] != MAGIC {
            let head: String = buf
                .iter()
                .take(8)
                .map(|b| format!("{b:02x}"))
                .collect::<Vec<_>>()
                .join(" ");
            return Err(BagError::NotMcap {
                path: p,
                why: if buf.is_empty() {
                    "the file is empty".into()
                } else {
                    format!("it starts with {head}, not the MCAP magic 89 4d 43 41 50 30 0d 0a")
                },
            });
        }
        let (profile, ros_distro) = header_and_distro(&buf);
        let mut topics: Vec<Topic> = Vec::new();
        let mut by_channel: std::collections::HashMap<(String, u16), usize> = Default::default();
        let mut messages = Vec::new();
        let mut damage = None;
        let stream = mcap::MessageStream::new(&buf).map_err(|source| BagError::Mcap {
            path: p.clone(),
            source,
        })?;
        for m in stream {
            let m = match m {
                Ok(m) => m,
                Err(e) => {
                    let last = messages
                        .iter()
                        .map(|m: &Message| m.log_time_ns)
                        .max()
                        .map_or("none".to_string(), |t| {
                            format!("log time {:.3} s", s_from_ns(t))
                        });
                    let why = match e {
                        mcap::McapError::UnexpectedEof => {
                            "the file ends inside a record (truncated, or its writer was killed before closing it)".to_string()
                        }
                        e => format!("the file is cut off or damaged here ({e})"),
                    };
                    damage = Some(format!(
                        "reading stopped after {} messages (last {last}): {why}",
                        messages.len()
                    ));
                    break;
                }
            };
            let key = (m.channel.topic.clone(), m.channel.id);
            let topic = match by_channel.get(&key) {
                Some(&i) => i,
                None => {
                    let s = m.channel.schema.as_ref();
                    let t = Topic {
                        name: m.channel.topic.clone(),
                        ty: s.map(|s| s.name.clone()).unwrap_or_default(),
                        schema_encoding: s.map(|s| s.encoding.clone()).unwrap_or_default(),
                        schema_text: s
                            .map(|s| String::from_utf8_lossy(&s.data).into_owned())
                            .unwrap_or_default(),
                        message_encoding: m.channel.message_encoding.clone(),
                        metadata: m.channel.metadata.clone(),
                        count: 0,
                    };
                    // Two channels of one topic (several publishers) share a Topic if alike.
                    let i = topics
                        .iter()
                        .position(|x| {
                            x.name == t.name && x.ty == t.ty && x.schema_text == t.schema_text
                        })
                        .unwrap_or_else(|| {
                            topics.push(t);
                            topics.len() - 1
                        });
                    by_channel.insert(key, i);
                    i
                }
            };
            topics[topic].count += 1;
            messages.push(Message {
                topic,
                log_time_ns: m.log_time,
                publish_time_ns: m.publish_time,
                data: m.data.into_owned(),
            });
        }
        messages.sort_by_key(|m| m.log_time_ns);
        Ok(Bag {
            path: file,
            profile,
            ros_distro,
            topics,
            messages,
            damage,
        })
    }

    /// The topic named `name`.
    pub fn topic(&self, name: &str) -> Option<(usize, &Topic)> {
        self.topics.iter().enumerate().find(|(_, t)| t.name == name)
    }

    /// The payloads of `topic`, in log-time order (none if the bag has no such topic).
    pub fn payloads(&self, topic: &str) -> Vec<&[u8]> {
        let Some((i, _)) = self.topic(topic) else {
            return Vec::new();
        };
        self.messages
            .iter()
            .filter(|m| m.topic == i)
            .map(|m| m.data.as_slice())
            .collect()
    }

    /// The topics in words, for messages: `/a (pkg/msg/T, 12 messages), ...`.
    pub fn topics_listed(&self) -> String {
        if self.topics.is_empty() {
            return "no topics with messages".into();
        }
        self.topics
            .iter()
            .map(|t| format!("{} ({}, {} messages)", t.name, t.ty, t.count))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The `.mcap` inside a bag directory, or `path` itself.
fn mcap_file(path: &Path) -> Result<PathBuf, BagError> {
    if !path.is_dir() {
        return Ok(path.to_path_buf());
    }
    let io = |source| BagError::Io {
        path: path.display().to_string(),
        source,
    };
    let mut found: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    found.sort();
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => Err(BagError::NotMcap {
            path: path.display().to_string(),
            why: "a directory with no .mcap file in it".into(),
        }),
        n => Err(BagError::Other(format!(
            "{}: a bag directory with {n} .mcap files (split bags): give one file",
            path.display()
        ))),
    }
}

/// The header's profile and the `rosbag2` metadata record's `ROS_DISTRO`, from the top-level
/// records (chunks are not opened). Damage is left to the message stream to report.
fn header_and_distro(buf: &[u8]) -> (String, Option<String>) {
    let mut profile = String::new();
    let mut distro = None;
    let Ok(reader) = mcap::read::LinearReader::new(buf) else {
        return (profile, distro);
    };
    for r in reader {
        match r {
            Ok(mcap::records::Record::Header(h)) => profile = h.profile,
            Ok(mcap::records::Record::Metadata(m)) if m.name == "rosbag2" => {
                if let Some(d) = m.metadata.get("ROS_DISTRO") {
                    distro = Some(d.clone());
                }
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    (profile, distro)
}
