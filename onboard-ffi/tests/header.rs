//! The checked-in C header is the one cbindgen generates from the code: a changed signature,
//! struct or constant fails here until the header is regenerated (`UPDATE_HEADER=1 cargo test
//! -p onboard-ffi --test header`) and committed.

use std::path::Path;

#[test]
fn the_header_matches_the_code() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen reads the crate")
        .write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let path = dir.join("include/onboard.h");
    if std::env::var_os("UPDATE_HEADER").is_some_and(|v| !v.is_empty()) {
        std::fs::write(&path, &generated).unwrap();
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == generated,
        "include/onboard.h differs from the code: regenerate it with UPDATE_HEADER=1 cargo test -p onboard-ffi --test header"
    );
}
