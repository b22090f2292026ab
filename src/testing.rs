//! Helpers for the project's own tests, unit and integration alike (hidden
//! from the documentation; not an interface for users).
//!
//! Tests that check how a config or a data file is refused take the
//! bundled text and change one piece of it. With `str::replace` a renamed
//! key or a reworded line makes the edit a silent no-op, and the test then
//! checks the unedited file, which passes or fails for the wrong reason.
//! [`Edit::edit`] panics instead, naming the text it did not find.

/// A checked text replacement for tests.
pub trait Edit {
    /// `self` with every `from` replaced by `to`; panics if `from` does not
    /// occur (the test would otherwise test the unedited text).
    fn edit(&self, from: &str, to: &str) -> String;
}

impl Edit for str {
    #[track_caller]
    fn edit(&self, from: &str, to: &str) -> String {
        assert!(
            !from.is_empty() && self.contains(from),
            "test edit: {from:?} is not in the text (renamed or reworded?); the test would check the unedited text"
        );
        self.replace(from, to)
    }
}

#[cfg(test)]
mod tests {
    use super::Edit;

    #[test]
    fn an_edit_replaces_every_match() {
        assert_eq!("a = 1\nb = 1".edit("= 1", "= 2"), "a = 2\nb = 2");
        assert_eq!(String::from("x").edit("x", "").as_str(), "");
    }

    #[test]
    #[should_panic(expected = "\"tau_s = 60.0\" is not in the text")]
    fn an_edit_that_matches_nothing_fails_the_test() {
        let _ = "tau_s = 30.0".edit("tau_s = 60.0", "tau_s = 5.0");
    }
}
