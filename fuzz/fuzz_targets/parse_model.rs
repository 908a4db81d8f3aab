//! Any text: the model parser accepts it or returns a located error, and a
//! model it accepts goes through assembly and eigen analysis without a panic.
//!
//! Run: `RUSTC_BOOTSTRAP=1 cargo fuzz run parse_model -- -max_total_time=300`
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static ENGINE: OnceLock<imita::Engine> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let engine = ENGINE.get_or_init(|| imita::Engine::new().expect("registry"));
    match engine.parse_model("fuzz.toml", text) {
        Ok(model) => {
            if model.n() <= 60 {
                let _ = engine.eigen(&model, &imita::EigenOptions::default());
            }
        }
        Err(e) => assert!(e.to_string().starts_with("fuzz.toml:")),
    }
});
