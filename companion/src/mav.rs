//! MAVLink 2 over UDP datagrams: every datagram parsed here (so that what the decoder skips is
//! counted), every message written whole.

use mavlink::dialects::common::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{MavHeader, MavlinkReader, MavlinkVersion};

/// What arrived, and what of it was ignored.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Counters {
    /// Datagrams received.
    pub datagrams: u64,
    /// Messages decoded (of the common dialect, CRC valid).
    pub decoded: u64,
    /// Datagrams that held no valid message: garbage, another dialect's message, a CRC
    /// failure, a message cut short. Ignored.
    pub ignored: u64,
    /// Decoded messages the bridge has no use for. Ignored.
    pub unused: u64,
}

/// The messages of one datagram, in order; the counters updated.
pub fn parse(datagram: &[u8], counters: &mut Counters) -> Vec<(MavHeader, MavMessage)> {
    counters.datagrams += 1;
    let mut reader = MavlinkReader::new(datagram);
    let mut out = Vec::new();
    loop {
        match reader.read_message::<MavMessage>(MavlinkVersion::V2) {
            Ok(m) => out.push(m),
            // The end of the datagram (what was left was not a valid message).
            Err(MessageReadError::Io(_)) => break,
            // A frame that passed its CRC but does not parse (an unknown id, a bad enum).
            Err(MessageReadError::Parse(_)) => {}
        }
    }
    counters.decoded += out.len() as u64;
    if out.is_empty() {
        counters.ignored += 1;
    }
    out
}

/// One message as a MAVLink 2 frame from `header`'s system and component.
pub fn frame(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut out = Vec::new();
    // Writing into a Vec cannot fail.
    let _ = mavlink::write_v2_msg(&mut out, header, msg);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA};

    fn header(sys: u8) -> MavHeader {
        MavHeader {
            system_id: u32::from(sys),
            component_id: 1,
            sequence: 0,
        }
    }

    #[test]
    fn messages_garbage_and_strangers_are_told_apart() {
        let mut c = Counters::default();
        let pos = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 3000,
            x: 1.0,
            y: 2.0,
            ..Default::default()
        });
        let mut two = frame(header(2), &pos);
        two.extend(frame(
            header(2),
            &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        ));
        let got = parse(&two, &mut c);
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].0.system_id, 2);
        assert_eq!(got[0].1, pos);
        // Garbage, a cut frame, a flipped byte (CRC): nothing, counted.
        assert!(parse(b"\xfd\x09garbage-not-mavlink\x00\x01", &mut c).is_empty());
        assert!(parse(&two[..5], &mut c).is_empty());
        let mut bad = frame(header(2), &pos);
        bad[12] ^= 0x40;
        assert!(parse(&bad, &mut c).is_empty());
        assert!(parse(&[], &mut c).is_empty());
        assert_eq!(
            c,
            Counters {
                datagrams: 5,
                decoded: 2,
                ignored: 4,
                unused: 0
            }
        );
    }
}
