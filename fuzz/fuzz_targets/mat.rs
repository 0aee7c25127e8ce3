//! MATLAB Level 5 reader: `parse_mat` on arbitrary bytes, then `read_mat_matrix` of the
//! variables it found through a scratch file (`read_mat_matrix` converts only the one variable,
//! a separate code path).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

static SCRATCH: OnceLock<PathBuf> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    let file = SCRATCH.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("rotorvib-fuzz-mat-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir.join("fuzz-input.bin")
    });
    rotorvib_fuzz::check_mat(data, file);
});
