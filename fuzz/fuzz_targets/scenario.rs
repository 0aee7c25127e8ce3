//! Scenario parser and validator: `load_scenario` on arbitrary text, as the file
//! `<repository>/fuzz-scenario.toml`, so that the seeds' relative paths reach the example plant's
//! matrices (`scenarios/data/example-plant/`) and the test structures
//! (`tests/data/scenarios/structures/`): the validator then also reads Matrix Market files,
//! builds device recipes and reduces small structures. Every error must name the scenario file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

static FILE: OnceLock<PathBuf> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    let file = FILE.get_or_init(|| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join("fuzz-scenario.toml")
    });
    let Ok(text) = std::str::from_utf8(data) else {
        // The binary reads the file with `read_to_string`, which refuses non-UTF-8 text itself.
        return;
    };
    match rotorvib_assembly::load_scenario(file, text) {
        Ok(model) => {
            assert!(
                model.rotor.blades >= 2,
                "a rotor with fewer than two blades was accepted"
            );
            assert!(model.rotor.omega_rad_s.is_finite() && model.rotor.omega_rad_s > 0.0);
            assert!(
                !model.analyses.is_empty(),
                "a scenario without analyses was accepted"
            );
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("fuzz-scenario.toml"),
                "error without the file: {msg}"
            );
        }
    }
});
