//! The atlas file: `LDATLAS\n`, the format version (u32), the header's length (u64) and the
//! header (JSON: what the atlas is, readable with any JSON tool), the body's length (u64) and
//! the body (postcard: the numbers), then a CRC-32 of everything before it. A damaged or
//! truncated file fails the CRC or the lengths and is refused.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::AtlasError;
use super::layout::Layout;
use crate::study::Axis;

/// First bytes of an atlas file.
pub const MAGIC: &[u8; 8] = b"LDATLAS\n";

/// Version of the file layout this program reads and writes.
pub const FORMAT: u32 = 1;

/// What the atlas is: everything but the numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// What was run (`landing-atlas`).
    pub kind: String,
    /// The program version that built it.
    pub program_version: String,
    /// Hash of the configuration it was built from.
    pub config_hash: String,
    /// That configuration, as JSON.
    pub config: serde_json::Value,
    /// The grid's axes.
    pub axes: Vec<Axis>,
    /// Per axis, how far outside its range a query is still answered at the edge.
    pub tolerance: Vec<f64>,
    /// The realizations of every node (bed seeds, ...).
    pub realizations: Vec<serde_json::Value>,
    /// Notes carried from the grid file: known biases, how it was built.
    pub metadata: serde_json::Value,
    /// How each node's vector is laid out.
    pub layout: Layout,
    /// The key structure of a prediction, to answer in its shape.
    pub template: serde_json::Value,
}

/// The numbers: per node, the realizations' mean and standard deviation of every value;
/// per axis, the leave-one-out interpolation error of every value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// Realizations per node.
    pub realizations: Vec<u32>,
    /// Mean per node.
    pub mean: Vec<Vec<f64>>,
    /// Sample standard deviation (n − 1) per node; 0 with one realization.
    pub spread: Vec<Vec<f64>>,
    /// Per axis, the RMS leave-one-out residual of each value (NaN: unmeasured).
    pub interpolation_error: Vec<Vec<f64>>,
    /// Per node, the most common value of each string leaf.
    pub strings: Vec<Vec<String>>,
}

/// Serialises an atlas.
pub fn to_bytes(header: &Header, body: &Body) -> Vec<u8> {
    let h = serde_json::to_vec_pretty(header).expect("a header serialises");
    let b = postcard::to_stdvec(body).expect("a body serialises");
    let mut out = Vec::with_capacity(8 + 4 + 16 + h.len() + b.len() + 4);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT.to_le_bytes());
    out.extend_from_slice(&(h.len() as u64).to_le_bytes());
    out.extend_from_slice(&h);
    out.extend_from_slice(&(b.len() as u64).to_le_bytes());
    out.extend_from_slice(&b);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// Reads an atlas, refusing anything that is not a whole atlas of this format.
pub fn from_bytes(bytes: &[u8], origin: &Path) -> Result<(Header, Body), AtlasError> {
    let bad = |why: String| AtlasError::Damaged {
        path: origin.display().to_string(),
        why,
    };
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err(bad("not a lunar-dust atlas (no LDATLAS header)".into()));
    }
    let take = |at: usize, n: usize| -> Result<&[u8], AtlasError> {
        bytes.get(at..at + n).ok_or_else(|| {
            bad(format!(
                "truncated: {} bytes, needs more than {}",
                bytes.len(),
                at + n
            ))
        })
    };
    let format = u32::from_le_bytes(take(8, 4)?.try_into().expect("4 bytes"));
    if format != FORMAT {
        return Err(bad(format!(
            "atlas format {format}; this program reads format {FORMAT}: rebuild the atlas"
        )));
    }
    let h_len = u64::from_le_bytes(take(12, 8)?.try_into().expect("8 bytes")) as usize;
    let h = take(20, h_len)?;
    let at = 20 + h_len;
    let b_len = u64::from_le_bytes(take(at, 8)?.try_into().expect("8 bytes")) as usize;
    let b = take(at + 8, b_len)?;
    let end = at + 8 + b_len;
    let crc = u32::from_le_bytes(take(end, 4)?.try_into().expect("4 bytes"));
    if bytes.len() != end + 4 {
        return Err(bad(format!(
            "{} bytes after the checksum",
            bytes.len() - end - 4
        )));
    }
    if crc32fast::hash(&bytes[..end]) != crc {
        return Err(bad("checksum mismatch: the file is damaged".into()));
    }
    let header: Header =
        serde_json::from_slice(h).map_err(|e| bad(format!("unreadable header: {e}")))?;
    let body: Body = postcard::from_bytes(b).map_err(|e| bad(format!("unreadable body: {e}")))?;
    Ok((header, body))
}
