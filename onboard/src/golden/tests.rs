//! Tests of the GLD1 codec: round trips, version 1, truncation, the digest.

extern crate std;

use super::*;
use std::vec::Vec;

/// The paper's parameters with every field the file carries moved off its default, so a
/// field the reader drops or swaps shows.
fn params() -> Params {
    let mut intervals = heapless::Vec::new();
    for l in [1u16, 2, 5, 10] {
        intervals.push(l).unwrap();
    }
    Params {
        gamma_th: 3.16,
        aoi_th_lp_s: 20.0,
        e_init_j: 1e5,
        q_max_lp: 20,
        q_max_sp: 1,
        intervals,
        gnss_sigma_m: 2.5,
        ..Params::paper()
    }
}

#[test]
fn written_files_read_back() {
    let p = params();
    let mut v = LocalView::new(1, 12.5, -3.0, 9e4);
    v.neighbors
        .push(Neighbor {
            id: 0,
            x: 7.0,
            y: 8.0,
            age_slots: 3,
        })
        .unwrap();
    for k in 0..3 {
        let g = GtStatus {
            x: k as f32,
            y: 2.0 * k as f32,
            aoi_lp_s: 4.5,
            aoi_sp_s: 0.25,
            q_lp: k,
            q_sp: 1,
        };
        v.gts.push(g).unwrap();
    }
    let d = Decision {
        gt: 2,
        mv: 5,
        interval: 3,
    };
    let mut file = Vec::new();
    let mut sink = |b: &[u8]| file.extend_from_slice(b);
    write_header(2, &mut sink);
    write_params(&p, &mut sink);
    write_vector(&v, &d, 0xDEAD_BEEF, &mut sink);
    write_vector(&v, &d, 7, &mut sink);
    let mut r = Reader::new(&file);
    assert_eq!(r.header(), Some(2));
    assert_eq!(r.params(), Some(p));
    let mut back = LocalView::new(0, 0.0, 0.0, 0.0);
    let e = r.vector(&mut back).unwrap();
    assert_eq!(back, v);
    assert_eq!(
        e,
        Expected {
            decision: d,
            digest: 0xDEAD_BEEF
        }
    );
    assert_eq!(r.vector(&mut back).unwrap().digest, 7);
    assert_eq!(r.vector(&mut back), None);
    // A truncated file or another magic reads as nothing, never a panic.
    for n in 0..file.len() {
        let mut r = Reader::new(&file[..n]);
        let ok = r.header().is_some()
            && r.params().is_some()
            && r.vector(&mut back).is_some()
            && r.vector(&mut back).is_some();
        assert!(!ok, "{n} bytes read as a whole file");
    }
    file[0] = b'X';
    assert_eq!(Reader::new(&file).header(), None);
}

#[test]
fn version_1_files_read_as_exact_positions_and_fresh_reports() {
    // A version-1 file: 17 parameters, neighbour id as u32.
    let p = Params {
        gnss_sigma_m: 0.0,
        gnss_k: 3.0,
        collision: CollisionRule::Paper,
        ..params()
    };
    let mut file = Vec::new();
    let mut sink = |b: &[u8]| file.extend_from_slice(b);
    sink(&MAGIC);
    sink(&1u16.to_le_bytes());
    sink(&1u16.to_le_bytes());
    let mut params = Vec::new();
    write_params(&p, &mut |b: &[u8]| params.extend_from_slice(b));
    // Drop the collision rule (the last u16), gnss_sigma and gnss_k, the 18th and 19th f32.
    params.truncate(params.len() - 2);
    params.drain(17 * 4..19 * 4);
    file.extend_from_slice(&params);
    let mut v = LocalView::new(1, 1.0, 2.0, 3.0);
    v.neighbors
        .push(Neighbor {
            id: 5,
            x: 7.0,
            y: 8.0,
            age_slots: 0,
        })
        .unwrap();
    file.extend_from_slice(&[1, 1]);
    file.extend_from_slice(&0u16.to_le_bytes());
    for x in [1.0f32, 2.0, 3.0] {
        file.extend_from_slice(&x.to_le_bytes());
    }
    file.extend_from_slice(&5u32.to_le_bytes());
    file.extend_from_slice(&7.0f32.to_le_bytes());
    file.extend_from_slice(&8.0f32.to_le_bytes());
    file.extend_from_slice(&[0; 8]);
    file.extend_from_slice(&9u32.to_le_bytes());
    let mut r = Reader::new(&file);
    assert_eq!(r.header(), Some(1));
    assert_eq!(r.params(), Some(p));
    let mut back = LocalView::new(0, 0.0, 0.0, 0.0);
    assert_eq!(r.vector(&mut back).unwrap().digest, 9);
    assert_eq!(back, v);
    // Unknown versions are refused.
    file[4] = VERSION as u8 + 1;
    assert_eq!(Reader::new(&file).header(), None);
}

#[test]
fn version_2_files_read_as_the_papers_mask_and_unknown_rules_are_refused() {
    // Versions 2 and 3 have no gnss_k: they read as the 3 σ margins they were made with.
    let p = Params {
        gnss_k: 3.0,
        ..params()
    };
    let mut params_v3 = Vec::new();
    write_params(&p, &mut |b: &[u8]| params_v3.extend_from_slice(b));
    params_v3.drain(18 * 4..19 * 4);
    assert_eq!(params_v3[params_v3.len() - 2..], [1, 0], "reachable = 1");
    let file_of = |version: u16, params: &[u8]| {
        let mut f = Vec::new();
        f.extend_from_slice(&MAGIC);
        f.extend_from_slice(&version.to_le_bytes());
        f.extend_from_slice(&0u16.to_le_bytes());
        f.extend_from_slice(params);
        f
    };
    let v2 = file_of(2, &params_v3[..params_v3.len() - 2]);
    let mut r = Reader::new(&v2);
    assert_eq!(r.header(), Some(0));
    let back = r.params().unwrap();
    assert_eq!(back.collision, CollisionRule::Paper);
    assert_eq!(
        Params {
            collision: CollisionRule::Reachable,
            ..back
        },
        p
    );
    let mut bad = params_v3.clone();
    let n = bad.len();
    bad[n - 2] = 7;
    let f = file_of(3, &bad);
    let mut r = Reader::new(&f);
    assert_eq!(r.header(), Some(0));
    assert_eq!(r.params(), None, "collision code 7");
    let v3 = file_of(3, &params_v3);
    let mut r = Reader::new(&v3);
    assert_eq!(r.header(), Some(0));
    assert_eq!(r.params(), Some(p), "version 3: k = 3");
}

#[test]
fn digest_is_the_crc_of_the_concatenation() {
    let (x, h1, h2, acc) = ([1i16, -2, 3], [-32768i16, 32767], [0i16], [-1i32, 65_536]);
    let mut bytes = Vec::new();
    x.iter()
        .chain(&h1)
        .chain(&h2)
        .for_each(|v| bytes.extend(v.to_le_bytes()));
    // x = (1, −2, 3) as i16 LE, as the module docs say.
    assert_eq!(bytes[..6], [1, 0, 0xFE, 0xFF, 3, 0]);
    acc.iter().for_each(|a| bytes.extend(a.to_le_bytes()));
    assert_eq!(digest(&x, &h1, &h2, &acc), crate::blob::crc32(&bytes));
    // The standard check value of CRC-32/ISO-HDLC.
    assert_eq!(crate::blob::crc32(b"123456789"), 0xCBF4_3926);
}
