//! Any bytes given to the RAY parser yield a scene or an error, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = turboray::format::parse_bytes(std::path::Path::new("fuzz.ray"), data.to_vec());
});
