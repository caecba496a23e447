//! The committed C header is what cbindgen makes of the Rust sources today, and its
//! version macros agree with Cargo.toml. Refresh with `scripts/gen-header.sh`.

use std::path::PathBuf;

/// The committed header: `include/btr.h` at the top of the repository.
fn header_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../include/btr.h")
}

fn generate() -> String {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(root.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_crate(&root)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut out);
    String::from_utf8(out).expect("UTF-8 header")
}

#[test]
fn committed_header_is_up_to_date() {
    let path = header_path();
    let fresh = generate();
    if std::env::var_os("BTR_UPDATE_HEADER").is_some() {
        std::fs::write(&path, &fresh).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == fresh,
        "include/btr.h is out of date with src/ffi: run scripts/gen-header.sh and commit it"
    );
}

#[test]
fn header_version_matches_cargo() {
    let header = std::fs::read_to_string(header_path()).unwrap();
    for (name, value) in [
        ("BTR_VERSION_MAJOR", env!("CARGO_PKG_VERSION_MAJOR")),
        ("BTR_VERSION_MINOR", env!("CARGO_PKG_VERSION_MINOR")),
        ("BTR_VERSION_PATCH", env!("CARGO_PKG_VERSION_PATCH")),
    ] {
        let line = format!("#define {name} {value}");
        assert!(header.contains(&line), "header lacks `{line}`");
    }
    let version = unsafe { std::ffi::CStr::from_ptr(btr_capi::btr_version()) };
    assert_eq!(version.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
}
