//! The HIL serial protocol (`onboard::hil`): frames round-trip, a view at the runtime's
//! capacities fits one frame, and no damaged frame is ever read as a message.

use onboard::hil::{decode, encode, FrameError, Reply, Request, MAX_FRAME, PROTOCOL_VERSION};
use onboard::view::{GtStatus, Neighbor};
use onboard::{Decision, LocalView, Params, MAX_GT, MAX_UAV};

fn full_view() -> LocalView {
    let mut v = LocalView::new(3, 123.5, -7.25, 1.5e5);
    for i in 0..MAX_UAV - 1 {
        let n = Neighbor {
            id: i as u8,
            x: 1e3 * i as f32,
            y: f32::MAX,
            age_slots: u16::MAX,
        };
        v.neighbors.push(n).unwrap();
    }
    for k in 0..MAX_GT {
        let g = GtStatus {
            x: k as f32,
            y: -(k as f32),
            aoi_lp_s: 1e9,
            aoi_sp_s: f32::NAN,
            q_lp: u16::MAX,
            q_sp: 1,
        };
        v.gts.push(g).unwrap();
    }
    v
}

fn frame_of<T: serde::Serialize>(msg: &T) -> Vec<u8> {
    let (mut scratch, mut out) = ([0u8; MAX_FRAME], [0u8; MAX_FRAME]);
    let n = encode(msg, &mut scratch, &mut out).unwrap();
    out[..n].to_vec()
}

#[test]
fn requests_and_replies_round_trip_and_a_full_view_fits() {
    let hello = Request::Hello {
        version: PROTOCOL_VERSION,
        params: Params::paper(),
    };
    let f = frame_of(&hello);
    assert_eq!(*f.last().unwrap(), 0, "delimited");
    assert_eq!(
        f.iter().filter(|&&b| b == 0).count(),
        1,
        "0x00 only as the delimiter"
    );
    let mut body = f[..f.len() - 1].to_vec();
    assert_eq!(decode::<Request>(&mut body).unwrap(), hello);
    let decide = Request::Decide {
        slot: 999,
        view: full_view(),
    };
    let f = frame_of(&decide);
    assert!(f.len() <= MAX_FRAME, "{} bytes", f.len());
    let mut body = f[..f.len() - 1].to_vec();
    match decode::<Request>(&mut body).unwrap() {
        // NaN is not equal to itself: compare the bits through the debug form.
        Request::Decide { slot, view } => {
            assert_eq!(slot, 999);
            assert_eq!(format!("{view:?}"), format!("{:?}", full_view()));
        }
        other => panic!("{other:?}"),
    }
    let reply = Reply::Decision {
        slot: 7,
        uav: 1,
        decision: Decision {
            gt: 20,
            mv: 8,
            interval: 3,
        },
        cycles: Some(1_234_567),
    };
    let f = frame_of(&reply);
    let mut body = f[..f.len() - 1].to_vec();
    assert_eq!(decode::<Reply>(&mut body).unwrap(), reply);
    // The boot announcement: variant 3 of the reply, the version as a postcard varint (4).
    let ready = Reply::Ready {
        version: PROTOCOL_VERSION,
    };
    let f = frame_of(&ready);
    let mut body = f[..f.len() - 1].to_vec();
    assert_eq!(decode::<Reply>(&mut body).unwrap(), ready);
    let mut buf = [0u8; 8];
    assert_eq!(
        postcard::to_slice(&ready, &mut buf).unwrap(),
        &[3, 4],
        "the bytes scripts/hil-check.sh expects"
    );
}

#[test]
fn no_damaged_frame_reads_as_a_message() {
    let f = frame_of(&Request::Decide {
        slot: 5,
        view: full_view(),
    });
    let body = &f[..f.len() - 1];
    // Every single-bit flip of every byte, and every truncation: an error, never a message.
    for i in 0..body.len() {
        for bit in 0..8 {
            let mut b = body.to_vec();
            b[i] ^= 1 << bit;
            assert!(decode::<Request>(&mut b).is_err(), "byte {i} bit {bit}");
        }
    }
    for n in 0..body.len() {
        let mut b = body[..n].to_vec();
        assert!(decode::<Request>(&mut b).is_err(), "{n} bytes");
    }
    // Too long, and a valid frame of the other message type.
    let mut long = vec![1u8; MAX_FRAME + 1];
    assert_eq!(decode::<Request>(&mut long), Err(FrameError::TooLong));
    let r = frame_of(&Reply::Hello {
        version: 1,
        model_crc: 0xdead_beef,
        n_uav: 2,
        n_gt: 20,
        n_int: 8,
        hidden: 128,
        obs_layout: 1,
        net_kind: 0,
    });
    let mut b = r[..r.len() - 1].to_vec();
    assert!(decode::<Request>(&mut b).is_err());
    // An output buffer too small is an error, not a panic.
    let (mut scratch, mut out) = ([0u8; MAX_FRAME], [0u8; 16]);
    assert_eq!(
        encode(
            &Request::Decide {
                slot: 1,
                view: full_view()
            },
            &mut scratch,
            &mut out
        ),
        Err(FrameError::TooLong)
    );
}

#[test]
fn cobs_matches_the_cobs_crate_byte_for_byte() {
    use onboard::hil::{cobs_decode_in_place, cobs_encode};
    let mut state = 0x1234_5678u32;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state
    };
    for case in 0..3000 {
        let len = (next() % 700) as usize;
        // Zero-heavy, zero-free and mixed payloads; runs around 254 bytes included.
        let src: Vec<u8> = (0..len)
            .map(|_| match case % 3 {
                0 => (next() % 4) as u8,
                1 => 1 + (next() % 255) as u8,
                _ => next() as u8,
            })
            .collect();
        let mut ours = vec![0u8; len + len / 254 + 2];
        let n = cobs_encode(&src, &mut ours).unwrap();
        let theirs = cobs::encode_vec(&src);
        assert_eq!(&ours[..n], &theirs[..], "case {case}");
        let mut back = ours[..n].to_vec();
        let m = cobs_decode_in_place(&mut back).unwrap();
        assert_eq!(&back[..m], &src[..], "case {case}");
        // Too small an output: None, not a panic.
        if n > 0 {
            assert_eq!(cobs_encode(&src, &mut ours[..n - 1]), None);
        }
    }
    // Not COBS: a zero inside, a run past the end.
    assert_eq!(cobs_decode_in_place(&mut [3, 1, 0, 2]), None);
    assert_eq!(cobs_decode_in_place(&mut [5, 1, 2]), None);
}

#[test]
fn the_model_crc_tells_two_blobs_apart() {
    use onboard::hil::model_crc;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
    let a = std::fs::read(format!("{dir}/paper-k20-a1000/ma-head-net/policy.q8")).unwrap();
    let b = std::fs::read(format!("{dir}/paper-k40-a1000/ma-head-net/policy.q8")).unwrap();
    // The CRC over a whole blob is the residue constant, the same for both: useless as an id.
    assert_eq!(onboard::blob::crc32(&a), onboard::blob::crc32(&b));
    assert_ne!(model_crc(&a), model_crc(&b));
    // It is the blob's own CRC field.
    assert_eq!(model_crc(&a).to_le_bytes(), a[a.len() - 4..]);
}
