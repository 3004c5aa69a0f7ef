//! Named weight arrays, the `weights` of a model file (DESIGN §3.4): the [`NamedArray`] type and
//! the helpers every model uses to list its tensors and find them again, with shape checks and
//! messages that say exactly which array is wrong. This module depends on no model; each model
//! writes and reads its own arrays (`crate::esn`, `crate::lstm`, `crate::snn::store`).
#![forbid(unsafe_code)]

use serde::{Deserialize, Serialize};

/// A named, row-major array of weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedArray {
    pub name: String,
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

/// A missing, misshapen or non-finite weight array.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("weights.{name}{problem}")]
pub struct ArrayError {
    pub name: String,
    /// What is wrong, as it follows the name: ` is missing`, `[3] is NaN, ...`.
    pub problem: String,
}

/// A named array holding `data` with `shape`.
pub fn array(name: &str, shape: &[usize], data: &[f32]) -> NamedArray {
    NamedArray {
        name: name.into(),
        shape: shape.to_vec(),
        data: data.to_vec(),
    }
}

/// The data of the array `name` in `arrays`, checked to have exactly `shape` (a wrong size is
/// named by axis: rows, columns, or entries beyond two dimensions) and finite values.
pub fn find<'a>(
    arrays: &'a [NamedArray],
    name: &str,
    shape: &[usize],
) -> Result<&'a [f32], ArrayError> {
    let fail = |problem: String| ArrayError {
        name: name.into(),
        problem,
    };
    let a = arrays
        .iter()
        .find(|a| a.name == name)
        .ok_or_else(|| fail(" is missing".into()))?;
    if a.shape.len() != shape.len() {
        return Err(fail(format!(
            " has shape {:?}, expected {shape:?}",
            a.shape
        )));
    }
    for (axis, (&got, &want)) in a.shape.iter().zip(shape).enumerate() {
        if got != want {
            let what = match (shape.len(), axis) {
                (2, 0) => "rows",
                (2, 1) => "columns",
                _ => "entries",
            };
            return Err(fail(format!(" has {got} {what}, expected {want}")));
        }
    }
    let n: usize = shape.iter().product();
    if a.data.len() != n {
        return Err(fail(format!(
            " holds {} values, its shape {shape:?} needs {n}",
            a.data.len()
        )));
    }
    if let Some(i) = a.data.iter().position(|v| !v.is_finite()) {
        return Err(fail(format!("[{i}] is {}, not a finite number", a.data[i])));
    }
    Ok(&a.data)
}

/// Fails on the first array whose name is not in `known`.
pub fn reject_unknown(arrays: &[NamedArray], known: &[&str]) -> Result<(), ArrayError> {
    match arrays.iter().find(|a| !known.contains(&a.name.as_str())) {
        Some(a) => Err(ArrayError {
            name: a.name.clone(),
            problem: format!(" is not a weight of this model (expected {known:?})"),
        }),
        None => Ok(()),
    }
}

/// Indices stored as f32 (exact below 2^24) back to `u32`, or a message naming the entry.
pub fn indices(name: &str, data: &[f32]) -> Result<Vec<u32>, ArrayError> {
    data.iter()
        .enumerate()
        .map(|(i, &v)| {
            if v >= 0.0 && v.fract() == 0.0 && v < 16_777_216.0 {
                Ok(v as u32)
            } else {
                Err(ArrayError {
                    name: name.into(),
                    problem: format!("[{i}] is {v}, not an index (an integer in 0..2^24)"),
                })
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lookups_name_what_is_wrong() {
        let arrays = vec![
            array("w", &[2, 2], &[1.0, 2.0, 3.0, 4.0]),
            array("bad", &[1], &[f32::NAN]),
        ];
        assert_eq!(find(&arrays, "w", &[2, 2]).unwrap(), &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(
            find(&arrays, "v", &[1]).unwrap_err().to_string(),
            "weights.v is missing"
        );
        assert_eq!(
            find(&arrays, "w", &[4]).unwrap_err().to_string(),
            "weights.w has shape [2, 2], expected [4]"
        );
        assert_eq!(
            find(&arrays, "w", &[2, 3]).unwrap_err().to_string(),
            "weights.w has 2 columns, expected 3"
        );
        assert!(
            find(&arrays, "bad", &[1])
                .unwrap_err()
                .to_string()
                .contains("[0] is NaN")
        );
        let mut short = arrays.clone();
        short[0].data.pop();
        assert!(
            find(&short, "w", &[2, 2])
                .unwrap_err()
                .to_string()
                .contains("weights.w holds 3 values")
        );
        assert!(
            reject_unknown(&arrays, &["w"])
                .unwrap_err()
                .to_string()
                .starts_with("weights.bad is not a weight")
        );
        assert_eq!(
            indices("i", &[0.0, 3.0, 16_777_215.0]).unwrap(),
            vec![0, 3, 16_777_215]
        );
        assert!(
            indices("i", &[1.5]).is_err()
                && indices("i", &[-1.0]).is_err()
                && indices("i", &[3e7]).is_err()
        );
    }
}
