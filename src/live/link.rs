//! MAVLink on the wire: one datagram in, one verdict and message out; one message in,
//! one signed or unsigned MAVLink 2 frame out; a [`Link`] frames messages over any
//! [`Transport`](super::transport::Transport).
//!
//! Framing, CRC and signing are the `mavlink` crate's. A datagram is `Malformed` when it
//! holds no CRC-valid frame of the dialect, `BadSignature` when signing is on and the
//! frame is unsigned or wrongly signed.
pub use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::{MAVLinkMessageRaw, MavHeader, MavlinkVersion, Message};

use super::transport::Transport;

/// What the link layer made of a datagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Ok,
    Malformed,
    BadSignature,
}

/// Signing state of one link (key and replay-protection timestamps).
pub struct Signing(mavlink::SigningData);

impl Signing {
    /// `sign_outgoing`: sign what we send; unsigned incoming frames are refused.
    pub fn new(key: [u8; 32], link_id: u8) -> Self {
        Signing(mavlink::SigningData::from_config(
            mavlink::SigningConfig::new(key, link_id, true, false),
        ))
    }
}

/// The first CRC-valid frame of a datagram and whether it passes signing.
pub fn check(bytes: &[u8], signing: Option<&Signing>) -> (Verdict, Option<MAVLinkMessageRaw>) {
    let mut reader = mavlink::MavlinkReader::new(bytes);
    match reader.read_any_raw_message::<MavMessage>() {
        Err(_) => (Verdict::Malformed, None),
        Ok(raw) => {
            if let Some(s) = signing {
                let ok = match &raw {
                    MAVLinkMessageRaw::V2(r) => s.0.verify_signature(r),
                    MAVLinkMessageRaw::V1(_) => false,
                };
                if !ok {
                    return (Verdict::BadSignature, Some(raw));
                }
            }
            (Verdict::Ok, Some(raw))
        }
    }
}

/// Decode a datagram the link accepted: `(system id, component id, message)`.
pub fn decode(bytes: &[u8]) -> Option<(u8, u8, MavMessage)> {
    let mut reader = mavlink::MavlinkReader::new(bytes);
    let raw = reader.read_any_raw_message::<MavMessage>().ok()?;
    let msg = MavMessage::parse(raw.version(), raw.message_id(), raw.payload()).ok()?;
    Some((raw.system_id() as u8, raw.component_id(), msg))
}

/// Encode one message as a MAVLink 2 frame, signed when `signing` is given.
pub fn encode(
    sysid: u8,
    compid: u8,
    sequence: u8,
    msg: &MavMessage,
    signing: Option<&Signing>,
) -> Vec<u8> {
    let header = MavHeader {
        system_id: sysid as u32,
        component_id: compid,
        sequence,
    };
    let mut out = Vec::with_capacity(300);
    let failed = match signing {
        Some(s) => mavlink::write_v2_msg_signed(&mut out, header, msg, Some(&s.0)).is_err(),
        None => mavlink::write_versioned_msg(&mut out, MavlinkVersion::V2, header, msg).is_err(),
    };
    if failed {
        out.clear();
    }
    out
}

/// MAVLink over one [`Transport`]: one frame per datagram, our own sequence numbers.
pub struct Link {
    transport: Box<dyn Transport>,
    seq: u8,
}

impl Link {
    pub fn new(transport: Box<dyn Transport>) -> Self {
        Self { transport, seq: 0 }
    }

    /// One datagram if one is waiting.
    pub fn recv(&mut self, buf: &mut [u8]) -> Option<usize> {
        self.transport.recv(buf)
    }

    /// Send one message; `false` when there is nobody to send to yet (udpin before the
    /// first packet) or the transport refused.
    pub fn send(
        &mut self,
        sysid: u8,
        compid: u8,
        msg: &MavMessage,
        signing: Option<&Signing>,
    ) -> bool {
        let bytes = encode(sysid, compid, self.seq, msg, signing);
        self.seq = self.seq.wrapping_add(1);
        !bytes.is_empty() && self.transport.send(&bytes)
    }
}

/// A `NAMED_VALUE_FLOAT.name` as text: up to the first NUL or all 10 bytes.
pub fn name_of(name: &[u8]) -> String {
    let end = name.iter().position(|&b| b == 0).unwrap_or(name.len());
    String::from_utf8_lossy(&name[..end]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::*;

    fn hb() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())
    }

    #[test]
    fn round_trip_and_garbage() {
        let b = encode(7, 1, 3, &hb(), None);
        assert_eq!(check(&b, None).0, Verdict::Ok);
        let (s, c, m) = decode(&b).expect("decodes");
        assert_eq!((s, c), (7, 1));
        assert!(matches!(m, MavMessage::HEARTBEAT(_)));
        let mut bad = b.clone();
        let last = bad.len() - 1;
        bad[last] ^= 0xff; // CRC broken
        assert_eq!(check(&bad, None).0, Verdict::Malformed);
        assert_eq!(check(b"hello", None).0, Verdict::Malformed);
        assert_eq!(check(&[], None).0, Verdict::Malformed);
    }

    #[test]
    fn signing_refuses_unsigned_and_wrong_keys() {
        let key = [7u8; 32];
        let tx = Signing::new(key, 0);
        let rx = Signing::new(key, 1);
        let good = encode(1, 1, 0, &hb(), Some(&tx));
        assert_eq!(check(&good, Some(&rx)).0, Verdict::Ok);
        let unsigned = encode(1, 1, 1, &hb(), None);
        assert_eq!(check(&unsigned, Some(&rx)).0, Verdict::BadSignature);
        let wrong = encode(1, 1, 2, &hb(), Some(&Signing::new([8u8; 32], 0)));
        assert_eq!(check(&wrong, Some(&rx)).0, Verdict::BadSignature);
        // A replayed frame (same timestamp) is refused too.
        assert_eq!(check(&good, Some(&rx)).0, Verdict::BadSignature);
    }

    #[test]
    fn names_without_terminator() {
        assert_eq!(name_of(b"OIL\0\0\0\0\0\0\0"), "OIL");
        assert_eq!(name_of(b"ABCDEFGHIJ"), "ABCDEFGHIJ");
    }
}
