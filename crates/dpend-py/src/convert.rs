//! NumPy in and out: states as float64 arrays of shape (4,) or (4, n),
//! series as 1-D arrays, each built with one copy from the Rust vectors.

use crate::error::value_error;
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// `obj` as a float64 NumPy array (`numpy.asarray(obj, dtype=float64)`:
/// lists, tuples and integer arrays are converted, float64 arrays are not copied).
pub fn as_array<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        return Ok(a.clone());
    }
    if obj.is_instance_of::<pyo3::types::PyString>() || obj.is_none() {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "`{name}` must be an array of numbers, not {}",
            obj.get_type().name()?
        )));
    }
    if let Ok(kind) = obj.getattr("dtype").and_then(|d| d.getattr("kind")) {
        if kind.extract::<String>().is_ok_and(|k| k == "c") {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "`{name}` must be real numbers, not complex"
            )));
        }
    }
    let np = py.import("numpy")?;
    let f64t = np.getattr("float64")?;
    let kw = pyo3::types::PyDict::new(py);
    kw.set_item("dtype", f64t)?;
    let a = np
        .getattr("asarray")?
        .call((obj,), Some(&kw))
        .map_err(|e| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "`{name}` must be an array of numbers: {e}"
            ))
        })?;
    Ok(a.cast_into::<PyArrayDyn<f64>>()?)
}

/// A number that must be finite.
pub fn finite(name: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(value_error(format!(
            "invalid `{name}` = {}: must be a finite number",
            dpend::ode::Num(v)
        )))
    }
}

/// A number that must be finite and > 0 (a time, a step, a spacing).
pub fn positive(name: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(value_error(format!(
            "invalid `{name}` = {}: must be finite and > 0",
            dpend::ode::Num(v)
        )))
    }
}

/// One state of four components.
pub fn state4(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    what: &str,
) -> PyResult<[f64; 4]> {
    let a = as_array(py, obj, name)?;
    let ro = a.readonly();
    let v = ro.as_array();
    if v.ndim() != 1 || v.len() != 4 {
        return Err(value_error(format!(
            "`{name}` must have shape (4,): {what}; got shape {:?}",
            v.shape()
        )));
    }
    Ok([v[0], v[1], v[2], v[3]])
}

/// States of shape (4,) or (4, n): the states and whether one was given.
pub fn states(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<(Vec<[f64; 4]>, bool)> {
    let a = as_array(py, obj, name)?;
    let ro = a.readonly();
    let v = ro.as_array();
    match v.ndim() {
        1 if v.len() == 4 => Ok((vec![[v[0], v[1], v[2], v[3]]], true)),
        2 if v.shape()[0] == 4 => {
            let n = v.shape()[1];
            Ok(((0..n)
                .map(|k| [v[[0, k]], v[[1, k]], v[[2, k]], v[[3, k]]])
                .collect(), false))
        }
        _ => Err(value_error(format!(
            "`{name}` must have shape (4,) or (4, n) (θ1, θ2 and the velocities or momenta by rows); got shape {:?}",
            a.shape()
        ))),
    }
}

/// A 1-D float64 array of times or values.
pub fn vector(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let a = as_array(py, obj, name)?;
    let ro = a.readonly();
    let v = ro.as_array();
    if v.ndim() != 1 {
        return Err(value_error(format!(
            "`{name}` must be one-dimensional; got shape {:?}",
            v.shape()
        )));
    }
    Ok(v.iter().copied().collect())
}

/// Rows of `K` values as a (K, n) array (one copy, transposing).
pub fn columns<'py, const K: usize>(
    py: Python<'py>,
    rows: &[[f64; K]],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = rows.len();
    let mut flat = vec![0.0; K * n];
    for (j, r) in rows.iter().enumerate() {
        for i in 0..K {
            flat[i * n + j] = r[i];
        }
    }
    PyArray1::from_vec(py, flat).reshape([K, n])
}

/// `rows` as (K, n), or the single row as (K,) when `single`.
pub fn columns_or_one<'py, const K: usize>(
    py: Python<'py>,
    rows: &[[f64; K]],
    single: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if single {
        Ok(PyArray1::from_slice(py, &rows[0]).into_any())
    } else {
        Ok(columns(py, rows)?.into_any())
    }
}

/// Values, as a float (when `single`) or a 1-D array.
pub fn scalar_or_vec<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    single: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if single {
        Ok(pyo3::types::PyFloat::new(py, v[0]).into_any())
    } else {
        Ok(PyArray1::from_vec(py, v).into_any())
    }
}

/// A count given as a Python int (taken as i128 so that a negative or huge
/// value gets a message naming it, not an OverflowError): `min..=u64::MAX`.
pub fn count(name: &str, v: i128, min: u64) -> PyResult<u64> {
    match u64::try_from(v) {
        Ok(n) if n >= min => Ok(n),
        _ => Err(value_error(format!(
            "invalid `{name}` = {v}: must be an integer in {min}..={}",
            u64::MAX
        ))),
    }
}
