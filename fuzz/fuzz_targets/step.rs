//! Replay steps with arbitrary observations on arbitrary small models.
#![no_main]
libfuzzer_sys::fuzz_target!(|input: btr_fuzz::StepInput| btr_fuzz::step(&input));
