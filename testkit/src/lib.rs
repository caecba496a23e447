//! What the tests and the benchmarks of btr share, outside the library:
//!
//! - [`reference`](mod@reference): the straightforward transcription of SPEC §4–§7 that the tracker
//!   is compared with (tests/reference.rs, the golden test, the fuzz targets) and timed
//!   against (`btr-dev bench`). Its Python twin is `tests/spec_reference/`.
//! - [`synthetic`]: demonstration sets of any size and observations for them.
//! - [`alloc_count`]: a counting global allocator, for "a step allocates nothing".

pub mod alloc_count;
pub mod reference;
pub mod synthetic;
