//! JSON output: [`to_json`], the layout of the `leverarm` command line's JSON
//! ([`crate::json_format`], the command line's own source file): pretty, arrays of numbers on
//! one line, shortest round-trip numbers.

use crate::error::PaperError;

/// [`crate::json_format::pretty`] with its error as a [`PaperError::Compute`].
///
/// # Errors
/// [`PaperError::Compute`] if `value` cannot be serialised.
pub fn to_json<T: serde::Serialize + ?Sized>(value: &T) -> Result<String, PaperError> {
    crate::json_format::pretty(value).map_err(PaperError::Compute)
}
