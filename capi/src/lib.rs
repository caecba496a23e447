//! The C interface of btr (SPEC §11), built as `libbtr.so` / `libbtr.a`
//! (`scripts/install.sh`) with the header `include/btr.h` generated from `capi/src/ffi/`.
//! The Rust items are the same functions, for Rust tests and fuzz targets that drive
//! the library the way a C program does.

mod ffi;

pub use ffi::*;
