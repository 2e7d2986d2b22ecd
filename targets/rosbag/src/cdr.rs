//! CDR, the payload of a ROS 2 message in a bag: a four-byte encapsulation header (`00 01`:
//! little-endian CDR, `00 00`: big-endian, then two option bytes) and the message in
//! `cdr-encoding`'s serde encoding.

use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The encapsulation header vinepilot writes: little-endian plain CDR.
pub const HEADER_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `msg` as a ROS 2 payload (little-endian CDR).
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, String> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(msg).map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&HEADER_LE);
    out.extend_from_slice(&body);
    Ok(out)
}

/// A ROS 2 payload decoded as `T`. The error is one line: an unknown encapsulation, or where
/// the bytes stop making a `T`.
pub fn decode<T: DeserializeOwned>(payload: &[u8]) -> Result<T, String> {
    let (head, body) = payload
        .split_at_checked(4)
        .ok_or_else(|| format!("{} bytes, shorter than the CDR header", payload.len()))?;
    let r = match (head[0], head[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => {
            return Err(format!(
                "encapsulation {a:02x} {b:02x} is not plain CDR (00 00 or 00 01)"
            ));
        }
    };
    r.map(|(v, _)| v).map_err(|e| format!("not valid CDR: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Image, Odometry, Time};

    #[test]
    fn messages_survive_the_round_trip_and_the_layout_is_cdr() {
        let img = Image {
            header: Header {
                stamp: Time { sec: 3, nanosec: 7 },
                frame_id: "cam".into(),
            },
            height: 1,
            width: 2,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: 6,
            data: vec![1, 2, 3, 4, 5, 6],
        };
        let b = encode(&img).unwrap();
        // header, sec, nanosec, "cam\0" with its length, then height at offset 16.
        assert_eq!(&b[..4], &HEADER_LE);
        assert_eq!(&b[4..8], &3i32.to_le_bytes());
        assert_eq!(&b[12..16], &4u32.to_le_bytes());
        assert_eq!(&b[16..20], b"cam\0");
        assert_eq!(decode::<Image>(&b).unwrap(), img);
        let o = Odometry::default();
        assert_eq!(decode::<Odometry>(&encode(&o).unwrap()).unwrap(), o);
    }

    #[test]
    fn short_foreign_and_truncated_payloads_are_errors() {
        assert!(decode::<Time>(&[0, 1]).unwrap_err().contains("shorter"));
        assert!(
            decode::<Time>(&[0, 7, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8])
                .unwrap_err()
                .contains("encapsulation")
        );
        let b = encode(&Image::default()).unwrap();
        assert!(decode::<Image>(&b[..b.len() - 3]).is_err());
        assert!(decode::<Odometry>(&b[..9]).is_err());
    }
}
