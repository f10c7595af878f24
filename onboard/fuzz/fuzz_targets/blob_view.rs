//! Fuzzes the quantized-model view: any bytes either fail validation with a typed error or
//! give a model whose every actor runs a forward pass without panicking. Each input is tried
//! as it is and with a correct trailing CRC, so that the fuzzer gets past the integrity check
//! and explores the header and payload checks behind it.
//!
//! `scripts/fuzz.sh` runs it coverage-guided for 10⁶ inputs; CI builds it and runs a short
//! smoke.
#![no_main]

use libfuzzer_sys::fuzz_target;
use onboard::blob::{crc32, QModel, QTrace, CRC_LEN};

fn exercise(data: &[u8]) {
    if let Ok(m) = QModel::new(data) {
        let d = m.header().dims();
        let obs = [0.5f32; onboard::MAX_OBS];
        let mut t = QTrace::default();
        let mut out = [0.0f32; onboard::MAX_OUT];
        for a in 0..usize::from(m.header().n_actors) {
            m.actor(a).forward_traced(&obs[..d.obs()], &mut t, &mut out);
        }
    }
}

fuzz_target!(|data: &[u8]| {
    exercise(data);
    if data.len() > CRC_LEN {
        let mut fixed = data[..data.len() - CRC_LEN].to_vec();
        let crc = crc32(&fixed);
        fixed.extend(crc.to_le_bytes());
        exercise(&fixed);
    }
});
