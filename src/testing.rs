//! Helpers for the project's own tests, unit and integration alike (hidden
//! from the documentation; not an interface for users).
//!
//! Tests that check how a config or a data file is refused take the
//! bundled text and change one piece of it. With `str::replace` a renamed
//! key or a reworded line makes the edit a silent no-op, and the test then
//! checks the unedited file, which passes or fails for the wrong reason.
//! [`Edit::edit`] panics instead, naming the text it did not find.

/// A writer into a shared buffer, for tests that read what a tracing
/// subscriber wrote (`with_writer(move || buf.clone())`).
#[derive(Clone, Default)]
pub struct Captured(pub std::sync::Arc<std::sync::Mutex<Vec<u8>>>);

impl Captured {
    /// What was written so far, as text.
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.0.lock().unwrap()).into_owned()
    }
}

impl std::io::Write for Captured {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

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
