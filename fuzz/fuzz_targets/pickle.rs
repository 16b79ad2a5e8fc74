#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| pdhuman_fuzz::pickle(data));
