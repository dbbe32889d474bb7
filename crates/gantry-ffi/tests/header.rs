//! `include/gantry.h` is what cbindgen generates from the current source: this test fails when
//! the checked-in header is stale. `GANTRY_BLESS=1 cargo test -p gantry-ffi --test header`
//! rewrites it.

use std::path::Path;

#[test]
fn header_is_current() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cfg = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(cfg)
        .generate()
        .expect("cbindgen generates the header");
    let mut fresh = Vec::new();
    bindings.write(&mut fresh);
    let path = dir.join("include/gantry.h");
    if std::env::var_os("GANTRY_BLESS").is_some() {
        std::fs::write(&path, &fresh).expect("write include/gantry.h");
        return;
    }
    let checked_in = std::fs::read(&path).unwrap_or_default();
    assert!(
        checked_in == fresh,
        "crates/gantry-ffi/include/gantry.h is stale: run \
         `GANTRY_BLESS=1 cargo test -p gantry-ffi --test header` and commit it"
    );
}
