//! Numbers in messages.

/// A number for a message, in shortest round-trip form: `1e-300`, not 300 digits;
/// whole numbers without ".0".
///
/// ```
/// assert_eq!(btr::format::shown(1e-300), "1e-300");
/// assert_eq!(btr::format::shown(0.25), "0.25");
/// assert_eq!(btr::format::shown(3.0), "3");
/// ```
pub fn shown(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e16 {
        format!("{x}")
    } else {
        format!("{x:?}")
    }
}
