//! Parameters changed through the C ABI, then a replay made (the bytes decode to a
//! `btr_fuzz::ParamInput`).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| btr_fuzz::set_param_replay_bytes(data));
