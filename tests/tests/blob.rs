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
    // Trailing bytes.
    let mut long = blob.clone();
    long.push(0);
    assert_eq!(QModel::new(&long).unwrap_err(), BlobError::BadLength);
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
    // Any flipped bit of the payload is caught by the CRC.
    let payload_start = blob.len() - QModel::new(&blob).unwrap().actor_len();
    let mut rng = XorShift(77);
    for _ in 0..500 {
        let mut b = blob.clone();
        let i = payload_start + (rng.next_u64() as usize) % (blob.len() - payload_start);
        b[i] ^= 1 << (rng.next_u64() % 8);
        assert_eq!(QModel::new(&b).unwrap_err(), BlobError::BadCrc);
    }
    // Every single-byte change of the prefix and header is rejected or, if it still parses,
    // yields a model (never a panic).
    for i in 0..payload_start {
        for v in [0u8, 1, 0x7F, 0x80, 0xFF] {
            let mut b = blob.clone();
            b[i] = v;
            let _ = QModel::new(&b);
        }
    }
    // Random garbage.
    for n in [0usize, 3, 8, 16, 64, 1000] {
        let g: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
        assert!(QModel::new(&g).is_err());
    }
}
