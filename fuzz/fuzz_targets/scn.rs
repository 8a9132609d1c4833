//! The `.scn` parser on arbitrary text: Ok or an error, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let mut scene = snell::scene::Scene::default();
        let _ = snell::scene::scn::parse(text, std::path::Path::new("/nonexistent/fuzz.scn"), &mut scene);
    }
});
