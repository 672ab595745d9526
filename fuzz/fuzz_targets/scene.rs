//! Any bytes as a scene file: `Ok` or a one-line error; an `Ok` scene's budget and world too.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match stepwise::particles::Scene::parse(&text, "fuzz.toml") {
        Err(e) => assert!(!e.to_string().contains('\n')),
        Ok(scene) => {
            if scene.budget(scene.scene.frames.clamp(1, 3)).is_ok() {
                let _ = scene.build(None, None);
            }
        }
    }
});
