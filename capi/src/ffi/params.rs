//! `btr_param_*`: the SPEC §8 parameters a model takes, listed from the library's one
//! table (`btr::params::PARAMETERS`), so that a program (the ROS node) can offer them
//! all without a list of its own.

use super::{arg_mut, btr_status, export, fail, BTR_OK};
use btr::error::ErrorKind;
use btr::params::{Domain, PARAMETERS};
use std::ffi::c_char;

/// What a parameter's value is, as `btr_param_kind` reports it.
pub type btr_param_type = i32;
/// A real number: set with `btr_model_set_param`, read with `btr_model_get_param`.
pub const BTR_PARAM_REAL: btr_param_type = 0;
/// A whole number: set with `btr_model_set_param` (an integral value), read with
/// `btr_model_get_param`.
pub const BTR_PARAM_INTEGER: btr_param_type = 1;
/// One of a few words: set with `btr_model_set_param_string`.
pub const BTR_PARAM_STRING: btr_param_type = 2;

/// Bytes of the longest parameter name, its NUL included.
const NAME_BYTES: usize = 32;

/// Every parameter's name, NUL-terminated, in static storage (made at compile time from
/// the table: no allocation, nothing to free).
static NAMES: [[u8; NAME_BYTES]; PARAMETERS.len()] = {
    let mut names = [[0; NAME_BYTES]; PARAMETERS.len()];
    let mut i = 0;
    while i < PARAMETERS.len() {
        let name = PARAMETERS[i].name.as_bytes();
        assert!(name.len() < NAME_BYTES, "a parameter name is too long");
        let mut k = 0;
        while k < name.len() {
            names[i][k] = name[k];
            k += 1;
        }
        i += 1;
    }
    names
};

/// Number of SPEC §8 parameters, the indices `btr_param_name` and `btr_param_kind`
/// take being 0 to this count − 1 (in SPEC §8's order).
#[export]
#[no_mangle]
pub extern "C" fn btr_param_count() -> usize {
    Some(PARAMETERS.len())
}

/// Name of parameter `index` ("theta_tau", …), the name `btr_model_set_param*` and
/// `btr_model_get_param` take. Static storage: never free it. NULL past the end.
#[export]
#[no_mangle]
pub extern "C" fn btr_param_name(index: usize) -> *const c_char {
    Some(NAMES.get(index)?.as_ptr().cast())
}

/// Writes what parameter `index`'s value is (`BTR_PARAM_REAL`, `BTR_PARAM_INTEGER` or
/// `BTR_PARAM_STRING`) into `*kind`. An index past the end is
/// `BTR_ERROR_INVALID_ARGUMENT`, and `*kind` is not written.
#[export]
#[no_mangle]
pub unsafe extern "C" fn btr_param_kind(index: usize, kind: *mut btr_param_type) -> btr_status {
    let kind = arg_mut(kind, "kind")?;
    let parameter = PARAMETERS.get(index).ok_or_else(|| {
        fail(
            ErrorKind::InvalidArgument,
            format_args!(
                "index {index} is past the end: there are {} parameters",
                PARAMETERS.len()
            ),
        )
    })?;
    *kind = match parameter.domain {
        Domain::Real { .. } => BTR_PARAM_REAL,
        Domain::Integer { .. } => BTR_PARAM_INTEGER,
        Domain::Choice { .. } => BTR_PARAM_STRING,
    };
    Ok(BTR_OK)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;

    #[test]
    fn every_row_of_the_table_is_listed_with_its_name_and_kind() {
        assert_eq!(btr_param_count(), PARAMETERS.len());
        for (i, row) in PARAMETERS.iter().enumerate() {
            let name = unsafe { CStr::from_ptr(btr_param_name(i)) };
            assert_eq!(name.to_str().unwrap(), row.name);
            let mut kind = -1;
            assert_eq!(unsafe { btr_param_kind(i, &mut kind) }, BTR_OK);
            let want = match row.domain {
                Domain::Real { .. } => BTR_PARAM_REAL,
                Domain::Integer { .. } => BTR_PARAM_INTEGER,
                Domain::Choice { .. } => BTR_PARAM_STRING,
            };
            assert_eq!(kind, want, "{}", row.name);
        }
        assert!(btr_param_name(PARAMETERS.len()).is_null());
    }
}
