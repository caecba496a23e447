//! Gives libbtr.so its SONAME (libbtr.so.MAJOR) so C programs link against the ABI
//! version rather than a file name.
fn main() {
    let major = std::env::var("CARGO_PKG_VERSION_MAJOR").expect("set by cargo");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if os == "linux" {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libbtr.so.{major}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
