//! Fuzzes the quantized-model view: any bytes either fail validation with a typed error or
//! give a model whose every actor runs a forward pass without panicking.
//!
//! Run with `cargo fuzz run blob_view` (nightly); CI builds it on stable.
#![no_main]

use libfuzzer_sys::fuzz_target;
use onboard::blob::{QModel, QTrace};

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = QModel::new(data) {
        let d = m.header().dims();
        let obs = [0.5f32; onboard::MAX_OBS];
        let mut t = QTrace::default();
        let mut out = [0.0f32; onboard::MAX_OUT];
        for a in 0..usize::from(m.header().n_actors) {
            m.actor(a).forward_traced(&obs[..d.obs()], &mut t, &mut out);
        }
    }
});
