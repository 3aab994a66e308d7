//! Echoing user input in a message: bounded and on one line.
//!
//! A message quotes what it rejects (a CSV cell, a header name, an option value), but input
//! can be megabytes long or hold control characters; [`quote`] and [`list`] keep the line
//! short whatever the input.

/// The most characters of one quoted value.
pub const MAX_QUOTED_CHARS: usize = 40;
/// The most names a [`list`] shows.
pub const MAX_LISTED: usize = 8;

/// `s` for a message: at most [`MAX_QUOTED_CHARS`] characters, control characters escaped
/// (`\n`, `\u{1b}`), and `… (N bytes)` when cut.
pub fn quote(s: &str) -> String {
    let mut out = String::new();
    let mut chars = s.chars();
    for c in chars.by_ref().take(MAX_QUOTED_CHARS) {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if chars.next().is_some() {
        out.push_str(&format!("… ({} bytes)", s.len()));
    }
    out
}

/// `names` joined by `, `, each [`quote`]d, at most [`MAX_LISTED`] of them and `… and N
/// more` after.
pub fn list<S: AsRef<str>>(names: &[S]) -> String {
    let mut out: Vec<String> = names
        .iter()
        .take(MAX_LISTED)
        .map(|n| quote(n.as_ref()))
        .collect();
    if names.len() > MAX_LISTED {
        out.push(format!("… and {} more", names.len() - MAX_LISTED));
    }
    out.join(", ")
}

/// Cut a whole message to at most `max` characters (`…` at the end when cut): the last
/// guard for messages of other libraries that may quote their input.
pub fn cap(message: &str, max: usize) -> String {
    let mut chars = message.chars();
    let head: String = chars.by_ref().take(max).collect();
    if chars.next().is_some() {
        format!("{head}…")
    } else {
        head
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_are_short_and_on_one_line() {
        assert_eq!(quote("1.2.3"), "1.2.3");
        assert_eq!(quote("a\nb\u{1b}"), "a\\nb\\u{1b}");
        let q = quote(&"x".repeat(2_000_000));
        assert!(q.len() < 80 && q.ends_with("(2000000 bytes)"), "{q}");
        assert_eq!(list(&["a", "b"]), "a, b");
        let many: Vec<String> = (0..100_000).map(|i| format!("c{i}")).collect();
        let l = list(&many);
        assert!(l.len() < 100 && l.ends_with("… and 99992 more"), "{l}");
        assert_eq!(cap("abcdef", 3), "abc…");
        assert_eq!(cap("abc", 3), "abc");
    }
}
