//! The blob view rejects every corruption with a typed error and never panics (SPEC §5, §8).

use cross_crate_tests::{model, scenario, XorShift};
use onboard::blob::{BlobError, Method, QModel};

#[test]
fn corrupt_blobs_are_typed_errors() {
    let s = scenario("paper-k20-a1000", &["K=6"]);
    let (_, _, blob) = model(&s, Method::MaHeadNet, 16, true, 9);
    assert!(QModel::new(&blob).is_ok());
    // Every truncation.
    for n in 0..blob.len() {
        assert!(QModel::new(&blob[..n]).is_err(), "truncated to {n}");
    }
    // Trailing bytes: the CRC is read from the end, so they break it.
    let mut long = blob.clone();
    long.push(0);
    assert_eq!(QModel::new(&long).unwrap_err(), BlobError::BadCrc);
    // Magic, version.
    let mut b = blob.clone();
    b[0] ^= 1;
    assert_eq!(QModel::new(&b).unwrap_err(), BlobError::BadMagic);
    let mut b = blob.clone();
    b[4] = 9;
    assert_eq!(
        QModel::new(&b).unwrap_err(),
        BlobError::UnsupportedVersion(9)
    );
    // Every single-byte change of the prefix, header and payload length (all 255 other
    // values at every offset) is refused: the CRC covers them (5 of 300 header mutations
    // were accepted by format version 1).
    let header_end = 8 + usize::from(u16::from_le_bytes([blob[6], blob[7]])) + 4;
    for i in 0..header_end {
        for v in 0..=255u8 {
            if v == blob[i] {
                continue;
            }
            let mut b = blob.clone();
            b[i] = v;
            assert!(QModel::new(&b).is_err(), "byte {i} = {v:#04x} accepted");
        }
    }
    // Sampled bit flips of the payload and of the CRC itself.
    let mut rng = XorShift(77);
    for _ in 0..2000 {
        let mut b = blob.clone();
        let i = header_end + (rng.next_u64() as usize) % (blob.len() - header_end);
        b[i] ^= 1 << (rng.next_u64() % 8);
        assert_eq!(QModel::new(&b).unwrap_err(), BlobError::BadCrc, "byte {i}");
    }
    // A version-1 blob (CRC over the payload only, before it) is refused with a re-export
    // message.
    let payload = &blob[header_end..blob.len() - 4];
    let mut v1 = blob[..header_end].to_vec();
    v1[4..6].copy_from_slice(&1u16.to_le_bytes());
    v1.extend(onboard::blob::crc32(payload).to_le_bytes());
    v1.extend(payload);
    let e = QModel::new(&v1).unwrap_err();
    assert_eq!(e, BlobError::UnsupportedVersion(1));
    assert!(e.to_string().contains("re-export"), "{e}");
    // An observation layout this runtime does not read (the header's first byte, with the
    // CRC made right) is refused, naming the layouts it reads.
    assert_eq!(blob[8], 1, "layout 1 is the header's first (varint) byte");
    let mut b = blob.clone();
    b[8] = 4;
    let body = b.len() - 4;
    let crc = onboard::blob::crc32(&b[..body]).to_le_bytes();
    b[body..].copy_from_slice(&crc);
    let e = QModel::new(&b).unwrap_err();
    assert_eq!(e, BlobError::ObsLayoutMismatch(4));
    assert!(e.to_string().contains("layouts 1, 2 and 3"), "{e}");
    // Random garbage.
    for n in [0usize, 3, 8, 16, 64, 1000] {
        let g: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
        assert!(QModel::new(&g).is_err());
    }
}

/// Every layer row's sums must fit i32 for any int16 input: a bias at the headroom
/// i32::MAX − 32768 Σ|w| is accepted, one more is refused; and a format-2 blob (int8
/// activations) is refused with a re-export message.
#[test]
fn accumulator_bound_and_format_2() {
    let s = scenario("paper-k20-a1000", &["K=6"]);
    let (_, _, blob) = model(&s, Method::MaHeadNet, 16, true, 9);
    let q = QModel::new(&blob).unwrap();
    let d = q.header().dims();
    let layout = onboard::blob::ActorLayout::new(&d).unwrap();
    let payload = 8 + usize::from(u16::from_le_bytes([blob[6], blob[7]])) + 4;
    let with_crc = |mut b: Vec<u8>| {
        let body = b.len() - 4;
        let crc = onboard::blob::crc32(&b[..body]).to_le_bytes();
        b[body..].copy_from_slice(&crc);
        b
    };
    // Row r of W1 (D columns) with b1[r], and row r of W3 (H columns) with b3[r].
    for (w, b_at, cols, row) in [
        (layout.w1, layout.b1, d.obs(), 3),
        (layout.w3, layout.b3, d.hidden, 5),
    ] {
        let at = payload + w + row * cols;
        let l1: i64 = blob[at..at + cols]
            .iter()
            .map(|&v| i64::from((v as i8).unsigned_abs()))
            .sum();
        let room = i64::from(i32::MAX) - 32768 * l1;
        assert!(room > 0);
        for (bias, ok) in [
            (room, true),
            (-room, true),
            (room + 1, false),
            (-room - 1, false),
        ] {
            let mut b = blob.clone();
            let at = payload + b_at + 4 * row;
            b[at..at + 4].copy_from_slice(&(bias as i32).to_le_bytes());
            let r = QModel::new(with_crc(b)).map(|_| ());
            match ok {
                true => assert_eq!(r, Ok(()), "bias {bias} refused"),
                false => assert_eq!(r, Err(BlobError::BadQuantParams), "bias {bias}"),
            }
        }
    }
    let mut v2 = blob.clone();
    v2[4..6].copy_from_slice(&2u16.to_le_bytes());
    let e = QModel::new(&with_crc(v2)).unwrap_err();
    assert_eq!(e, BlobError::UnsupportedVersion(2));
    assert!(e.to_string().contains("re-export"), "{e}");
}
