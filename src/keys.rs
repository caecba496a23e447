//! Unknown keys (SPEC §9): a key the loader does not know is refused, naming the
//! closest known key when one is close enough to be the one meant.

/// The known key closest to `key`, if it is close enough to be a typo of it.
///
/// A key equal to a known one but for letter case is the closest of all; otherwise
/// the Damerau–Levenshtein distance (case-insensitive) must be at most a third of the
/// key's length (at least 1), so `sigam` → `sigma` but `speed` → nothing.
///
/// ```
/// use btr::keys::closest;
/// let known = ["theta_tau", "theta_i", "alpha"];
/// assert_eq!(closest("theta_I", &known), Some("theta_i"));
/// assert_eq!(closest("alpah", &known), Some("alpha"));
/// assert_eq!(closest("speed", &known), None);
/// ```
pub fn closest<'a>(key: &str, known: &[&'a str]) -> Option<&'a str> {
    // The distance is at least the difference in length: a key much longer than every
    // known one is no typo of any (and is not compared, whatever its size).
    let longest = known.iter().map(|k| k.chars().count()).max().unwrap_or(0);
    let length = key.chars().take(2 * longest + 4).count();
    if length > longest + (length / 3).max(1) {
        return None;
    }
    let key = key.to_lowercase();
    let allowed = (length / 3).max(1);
    known
        .iter()
        .map(|&name| {
            (
                strsim::damerau_levenshtein(&key, &name.to_lowercase()),
                name,
            )
        })
        .filter(|&(distance, _)| distance <= allowed)
        .min_by_key(|&(distance, _)| distance)
        .map(|(_, name)| name)
}

/// `unknown {what} '{key}'`, then `; did you mean '…'?` with the closest known key, or
/// the list of known keys when none is close.
///
/// ```
/// use btr::keys::unknown;
/// let known = ["theta_tau", "theta_i"];
/// assert_eq!(
///     unknown("parameter", "theta_I", &known),
///     "unknown parameter 'theta_I'; did you mean 'theta_i'?"
/// );
/// assert_eq!(
///     unknown("key", "speed", &known),
///     "unknown key 'speed' (known: theta_tau, theta_i)"
/// );
/// ```
pub fn unknown(what: &str, key: &str, known: &[&str]) -> String {
    let shown = crate::error::excerpt(key);
    match closest(key, known) {
        Some(name) => format!("unknown {what} '{shown}'; did you mean '{name}'?"),
        None => format!("unknown {what} '{shown}' (known: {})", known.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CHANNEL: [&str; 6] = ["name", "kind", "min", "max", "sigma", "weight"];

    #[test]
    fn a_case_difference_is_closest_of_all() {
        // "MAX" is one edit from nothing else but case; "Min" beats "max" by case.
        assert_eq!(closest("Min", &CHANNEL), Some("min"));
        assert_eq!(closest("NAME", &CHANNEL), Some("name"));
    }

    #[test]
    fn transpositions_insertions_and_deletions_are_typos() {
        assert_eq!(closest("sigam", &CHANNEL), Some("sigma"));
        assert_eq!(closest("weigth", &CHANNEL), Some("weight"));
        assert_eq!(closest("kinds", &CHANNEL), Some("kind"));
        assert_eq!(closest("mx", &CHANNEL), Some("max"));
    }

    #[test]
    fn nothing_close_suggests_nothing() {
        assert_eq!(closest("noise", &CHANNEL), None);
        assert_eq!(closest("range", &CHANNEL), None);
        assert_eq!(closest("", &CHANNEL), None);
        assert_eq!(closest("x", &[]), None);
    }
}
