//! [`Error`]: why a build of specs failed, as the text a user reads.

use std::fmt;

/// Every failure of one [`Config::compile`](crate::Config::compile): spec diagnostics
/// (located, as `estc check` prints them), a stale module in check mode, an option the
/// spec does not fit, a file that could not be written.
///
/// `Debug` prints the same text as `Display`: returned from a build script's `main`, the
/// error is what cargo shows, so it reads as diagnostics, not as a struct.
pub struct Error {
    failures: Vec<String>,
}

impl Error {
    pub(crate) fn new(failures: Vec<String>) -> Self {
        Self { failures }
    }

    /// Each failure's message, in the order of the specs.
    pub fn failures(&self) -> &[String] {
        &self.failures
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, failure) in self.failures.iter().enumerate() {
            if k > 0 {
                f.write_str("\n")?;
            }
            f.write_str(failure.trim_end())?;
            f.write_str("\n")?;
        }
        Ok(())
    }
}

impl fmt::Debug for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl std::error::Error for Error {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_is_the_display_text() {
        let e = Error::new(vec!["first\n".to_owned(), "second".to_owned()]);
        assert_eq!(e.to_string(), "first\n\nsecond\n");
        assert_eq!(format!("{e:?}"), e.to_string());
        assert!(!format!("{e:?}").contains("Error {"));
    }
}
