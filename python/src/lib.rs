//! The native module `rotorvib._rotorvib` of the Python package `rotorvib`.
//!
//! A thin layer over the library crates: numpy arrays in and out, every library error as a
//! Python exception of `rotorvib.errors` carrying its place, long computations with the GIL
//! released and Ctrl-C turned into `KeyboardInterrupt` after the result writer's clean-up. The
//! numbers are the library's: the frequency response is `rotorvib-ss`'s prepared kernel, a run
//! is `rotorvib-assembly`'s, the folder is written by `rotorvib-results`, as by the binary.
//! The Python package (`rotorvib/__init__.py`) adds the pandas tables, the python-control
//! bridge and the Dask scale-out of studies.
#![deny(missing_docs)]

mod bundle;
mod convert;
mod devices;
mod errors;
mod scenario;
mod statespace;
mod study;

use pyo3::prelude::*;

/// The version of the rotorvib crates this module was built from.
const VERSION: &str = env!("CARGO_PKG_VERSION");

/// What must agree between a Dask client and its workers for their numbers to be the same:
/// the package version and the crate versions it was built from.
fn build_id() -> String {
    format!(
        "rotorvib {VERSION} ({} {})",
        std::env::consts::ARCH,
        std::env::consts::OS
    )
}

/// The SIMD instruction sets faer can dispatch to on this CPU (its kernels are picked at run
/// time: workers with different sets may differ in the last bits).
fn simd_level() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        let mut v = Vec::new();
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            v.push("avx2+fma");
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            v.push("avx512f");
        }
        if v.is_empty() {
            return "x86_64 baseline".into();
        }
        v.join(",")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH.to_string()
    }
}

#[pymodule]
fn _rotorvib(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", VERSION)?;
    m.add("BUILD_ID", build_id())?;
    m.add("SIMD", simd_level())?;
    m.add_class::<statespace::PyStateSpace>()?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<devices::PyDevice>()?;
    m.add_class::<devices::PyPerformanceIndex>()?;
    m.add_function(wrap_pyfunction!(scenario::load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::check, m)?)?;
    m.add_function(wrap_pyfunction!(study::run_local, m)?)?;
    m.add_function(wrap_pyfunction!(study::run_with_rows, m)?)?;
    m.add_class::<study::PyStudyPlan>()?;
    m.add_class::<study::PyCancelFlag>()?;
    m.add_function(wrap_pyfunction!(devices::presets, m)?)?;
    m.add_function(wrap_pyfunction!(bundle::scenario_bundle, m)?)?;
    Ok(())
}
