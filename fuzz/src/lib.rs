//! aigd's coverage-guided fuzz targets (issue 17): [`targets`] holds them; each binary in
//! src/bin/ runs one under AFL++, and `seeds` makes the base directory and the seed inputs.

pub mod targets;

use std::path::PathBuf;

/// Sets target `name` up for a fuzzing process: the base directory from `AIGD_FUZZ_BASE` (made
/// by the `seeds` binary), a scratch directory of this process under `AIGD_FUZZ_SCRATCH`
/// (default: the system's temporary directory). The setup runs before AFL's fork server
/// starts, so every child process forked for a batch of cases inherits it.
pub fn harness(name: &str) -> targets::Harness {
    let base = PathBuf::from(
        std::env::var_os("AIGD_FUZZ_BASE")
            .expect("set AIGD_FUZZ_BASE to the base directory `seeds` made (just fuzz does)"),
    );
    let root = std::env::var_os("AIGD_FUZZ_SCRATCH")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    std::fs::create_dir_all(&root).expect("the scratch root");
    let scratch = tempfile::Builder::new()
        .prefix(&format!("{name}-"))
        .tempdir_in(&root)
        .expect("a scratch directory")
        .keep();
    targets::Harness::new(name, &base, &scratch)
}
