//! ROS 2 message payloads: `00 01 00 00` (CDR little endian, XCDR1) then the fields in `.msg`
//! order, aligned from after the 4-byte header (OMG CDR, as ROS 2's rmw layers write it: `docs/ros2-mcap.md#message-payloads-cdr`).

use byteorder::{BigEndian, LittleEndian};
use serde::{Serialize, de::DeserializeOwned};

/// The encapsulation header of little-endian CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0, 1, 0, 0];

/// Serializes `msg` as a ROS 2 payload.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, String> {
    let mut out = CDR_LE_HEADER.to_vec();
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, msg).map_err(|e| e.to_string())?;
    Ok(out)
}

/// Deserializes a ROS 2 payload (little- or big-endian CDR). Trailing bytes (fields a newer
/// definition appends) are allowed.
pub fn decode<T: DeserializeOwned>(data: &[u8]) -> Result<T, String> {
    if data.len() < 4 {
        return Err(format!("{} bytes: shorter than the CDR header", data.len()));
    }
    let body = &data[4..];
    let r = match (data[0], data[1]) {
        (0, 1) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0, 0) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => {
            return Err(format!(
                "encapsulation {a:02x} {b:02x} is not plain CDR (00 00 or 00 01)"
            ));
        }
    };
    r.map(|(m, _)| m).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::{Header, Time, TwistStamped};

    #[test]
    fn a_header_payload_has_the_layout_ros_2_uses() {
        let m = Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "ab".into(),
        };
        let b = encode(&m).unwrap();
        // header, sec, nanosec, string length 3 (with NUL), "ab\0".
        assert_eq!(
            b,
            [
                0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, b'a', b'b', 0
            ]
        );
        assert_eq!(decode::<Header>(&b).unwrap(), m);
    }

    #[test]
    fn short_or_foreign_payloads_are_refused() {
        assert!(
            decode::<TwistStamped>(&[0, 1])
                .unwrap_err()
                .contains("shorter")
        );
        assert!(
            decode::<TwistStamped>(&[0, 7, 0, 0, 1])
                .unwrap_err()
                .contains("encapsulation")
        );
        assert!(decode::<TwistStamped>(&[0, 1, 0, 0, 1, 2]).is_err());
    }
}
