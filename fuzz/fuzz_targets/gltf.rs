//! The glTF loading path (.glb bytes) on arbitrary files.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("snell-fuzz-gltf-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("f.glb");
    if std::fs::write(&path, data).is_ok() {
        let _ = snell::scene::Scene::load(&path);
    }
});
