//! numpy arrays to and from faer matrices.

use crate::errors;
use faer::{Mat, c64};
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::prelude::*;

/// A real 2-D array-like (numpy array, nested lists; ints are converted) as a matrix.
///
/// Raises StateSpaceError naming `name` when it is not a 2-D array of real numbers.
pub(crate) fn mat_from_py(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Mat<f64>> {
    let arr: PyArrayLike2<'_, f64, AllowTypeChange> = obj.extract().map_err(|e| {
        errors::plain(
            "StateSpaceError",
            format!("matrix {name}: not a 2-D array of real numbers ({e})"),
        )
    })?;
    let v = arr.as_array();
    Ok(Mat::from_fn(v.nrows(), v.ncols(), |i, j| v[[i, j]]))
}

/// A real 1-D array-like as a vector; `what` names it in the error.
pub(crate) fn vec_from_py(obj: &Bound<'_, PyAny>, what: &str, class: &str) -> PyResult<Vec<f64>> {
    let arr: PyArrayLike1<'_, f64, AllowTypeChange> = obj.extract().map_err(|e| {
        errors::plain(
            class,
            format!("{what}: not a 1-D array of real numbers ({e})"),
        )
    })?;
    Ok(arr.as_array().to_vec())
}

/// A complex 1-D array-like (real values are taken as complex) as a vector.
pub(crate) fn cvec_from_py(obj: &Bound<'_, PyAny>, what: &str, class: &str) -> PyResult<Vec<c64>> {
    let arr: PyArrayLike1<'_, c64, AllowTypeChange> = obj.extract().map_err(|e| {
        errors::plain(
            class,
            format!("{what}: not a 1-D array of complex numbers ({e})"),
        )
    })?;
    Ok(arr.as_array().to_vec())
}

/// A matrix as a new numpy array.
pub(crate) fn mat_to_py<'py>(py: Python<'py>, m: &Mat<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A complex matrix as a new numpy array.
pub(crate) fn cmat_to_py<'py>(py: Python<'py>, m: &Mat<c64>) -> Bound<'py, PyArray2<c64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}
