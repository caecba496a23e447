//! Gives libbtr.so its SONAME (libbtr.so.MAJOR) so C programs link against the ABI
//! version rather than a file name; passes the target and host triples on to the tests
//! (capi/tests/c_examples.rs gives them to the `cc` crate to pick the C compiler).
fn main() {
    let major = std::env::var("CARGO_PKG_VERSION_MAJOR").expect("set by cargo");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if os == "linux" {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libbtr.so.{major}");
    }
    for (name, variable) in [("BTR_TARGET", "TARGET"), ("BTR_HOST", "HOST")] {
        let triple = std::env::var(variable).expect("set by cargo");
        println!("cargo:rustc-env={name}={triple}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
