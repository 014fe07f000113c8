//! User text quoted in one-line messages: a scenario line, an expression,
//! a flag's value, a line of a file, a path.

use std::borrow::Cow;

/// `s` with every control character (line breaks included) written as its
/// escape (`\r`, `\n`, `\u{1b}`), so a message quoting it stays one line.
pub fn one_line(s: &str) -> Cow<'_, str> {
    if !s.chars().any(char::is_control) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// At most the first `max` characters of [`one_line`]`(s)`, with `…` where
/// it was cut: a long quote that still reads in one line.
pub(crate) fn cut(s: &str, max: usize) -> String {
    let s = one_line(s);
    match s.char_indices().nth(max) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.into_owned(),
    }
}

/// A path for a one-line message ([`one_line`] of its display form).
pub(crate) fn path(p: &std::path::Path) -> String {
    one_line(&p.display().to_string()).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_are_escaped() {
        assert_eq!(one_line("plain µs"), "plain µs");
        assert_eq!(one_line("a\rb\nc\u{1b}"), "a\\rb\\nc\\u{1b}");
        assert!(matches!(one_line("x1 + u"), Cow::Borrowed(_)));
    }
}
