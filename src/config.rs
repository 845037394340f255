//! The one error every library setting reports when it is out of range, and
//! the checks that make it.
//!
//! Each library config (`AnalyticConfig`, `CriticConfig`, …) is also the
//! scenario section that sets it: it derives serde, and its `validate`
//! returns an [`InvalidSetting`] naming the field. The scenario loader adds
//! the `section.` prefix ([`InvalidSetting::in_section`]), so a setting is
//! defined, defaulted and checked in one place.

/// A setting outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{key}` = {value} is out of range: expected {expected}")]
#[non_exhaustive]
pub struct InvalidSetting {
    /// The setting's key: the field name, or `section.field` once a scenario
    /// has prefixed it; list items as `field[i]`.
    pub key: String,
    /// The offending value, as written.
    pub value: String,
    /// What would be accepted.
    pub expected: String,
}

impl InvalidSetting {
    /// A new error for `key`.
    pub fn new(key: impl Into<String>, value: impl ToString, expected: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// The same error with `section.` before its key.
    pub fn in_section(mut self, section: &str) -> Self {
        self.key = format!("{section}.{}", self.key);
        self
    }
}

/// `Err` unless `v` is finite and `ok(v)`.
pub fn check(
    key: &str,
    v: f64,
    ok: impl Fn(f64) -> bool,
    expected: &str,
) -> Result<(), InvalidSetting> {
    if v.is_finite() && ok(v) {
        Ok(())
    } else {
        Err(InvalidSetting::new(key, v, expected))
    }
}

/// `Err` unless `lo ≤ v ≤ hi`.
pub fn check_count(key: &str, v: usize, lo: usize, hi: usize) -> Result<(), InvalidSetting> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(InvalidSetting::new(
            key,
            v,
            format!("an integer in {lo}..={hi}"),
        ))
    }
}

/// [`check`] on every item of a list, keys `key[i]`.
pub fn check_each(
    key: &str,
    values: &[f64],
    ok: impl Fn(f64) -> bool,
    expected: &str,
) -> Result<(), InvalidSetting> {
    for (i, v) in values.iter().enumerate() {
        check(&format!("{key}[{i}]"), *v, &ok, expected)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_rejects_non_finite_and_out_of_range() {
        assert!(check("k", 1.0, |v| v > 0.0, "> 0").is_ok());
        assert!(check("k", 0.0, |v| v > 0.0, "> 0").is_err());
        assert!(check("k", f64::NAN, |_| true, "finite").is_err());
        assert!(check("k", f64::INFINITY, |_| true, "finite").is_err());
        let e = check_each("q", &[0.0, f64::NAN], |_| true, "finite").unwrap_err();
        assert_eq!(e.in_section("robot").key, "robot.q[1]");
        assert!(check_count("n", 0, 1, 3).is_err());
        assert!(check_count("n", 3, 1, 3).is_ok());
    }
}
