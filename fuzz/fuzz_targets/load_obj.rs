//! Any bytes given to the OBJ loader yield a mesh whose indices are in range, or an error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut r = std::io::Cursor::new(data);
    if let Ok(m) = turboray::scene::Mesh::parse_obj(&mut r) {
        for f in &m.faces {
            for &i in f {
                assert!((i as usize) < m.positions.len());
            }
        }
        assert!(m.positions.iter().all(|p| p.is_finite()));
    }
});
