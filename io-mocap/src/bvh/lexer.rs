//! Whitespace-separated tokens with line and column, accepting LF, CRLF and lone CR line ends.

use super::error::BvhError;

/// A token: its bytes and 1-based position.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Token<'a> {
    pub text: &'a [u8],
    pub line: usize,
    pub column: usize,
}

impl Token<'_> {
    /// The token as text for messages (lossy, shortened).
    pub fn display(&self) -> String {
        let s = String::from_utf8_lossy(self.text);
        let short: String = s.chars().take(40).collect();
        if short.len() < s.len() {
            format!("`{short}…`")
        } else {
            format!("`{short}`")
        }
    }

    /// Case-insensitive keyword comparison.
    pub fn is(&self, keyword: &str) -> bool {
        self.text.eq_ignore_ascii_case(keyword.as_bytes())
    }
}

pub(crate) struct Lexer<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
    line_start: usize,
}

fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\x0b' | b'\x0c')
}

fn is_break(b: u8) -> bool {
    matches!(b, b'\n' | b'\r')
}

impl<'a> Lexer<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        // A UTF-8 byte-order mark is skipped.
        let pos = if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
            3
        } else {
            0
        };
        Lexer {
            bytes,
            pos,
            line: 1,
            line_start: 0,
        }
    }

    /// Current 1-based (line, column).
    pub fn position(&self) -> (usize, usize) {
        (self.line, self.pos - self.line_start + 1)
    }

    /// Bytes not yet consumed.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// Consumes one line break (`\n`, `\r\n` or `\r`) at the current position.
    fn eat_break(&mut self) {
        if self.bytes[self.pos] == b'\r'
            && self.pos + 1 < self.bytes.len()
            && self.bytes[self.pos + 1] == b'\n'
        {
            self.pos += 1;
        }
        self.pos += 1;
        self.line += 1;
        self.line_start = self.pos;
    }

    /// Skips spaces, tabs and line breaks.
    pub fn skip_whitespace(&mut self) {
        while self.pos < self.bytes.len() {
            let b = self.bytes[self.pos];
            if is_space(b) {
                self.pos += 1;
            } else if is_break(b) {
                self.eat_break();
            } else {
                break;
            }
        }
    }

    /// Skips spaces and tabs but not line breaks.
    fn skip_spaces(&mut self) {
        while self.pos < self.bytes.len() && is_space(self.bytes[self.pos]) {
            self.pos += 1;
        }
    }

    fn take_word(&mut self) -> Token<'a> {
        let (line, column) = self.position();
        let start = self.pos;
        while self.pos < self.bytes.len() {
            let b = self.bytes[self.pos];
            if is_space(b) || is_break(b) {
                break;
            }
            self.pos += 1;
        }
        Token {
            text: &self.bytes[start..self.pos],
            line,
            column,
        }
    }

    /// The next token anywhere (across line breaks), or `None` at end of input.
    pub fn next(&mut self) -> Option<Token<'a>> {
        self.skip_whitespace();
        if self.pos >= self.bytes.len() {
            None
        } else {
            Some(self.take_word())
        }
    }

    /// The next token on the current line, or `None` at a line break or end of input.
    pub fn next_on_line(&mut self) -> Option<Token<'a>> {
        self.skip_spaces();
        if self.pos >= self.bytes.len() || is_break(self.bytes[self.pos]) {
            None
        } else {
            Some(self.take_word())
        }
    }

    /// The rest of the current line with surrounding spaces trimmed (as one token; empty text if
    /// nothing is left on the line).
    pub fn rest_of_line(&mut self) -> Token<'a> {
        self.skip_spaces();
        let (line, column) = self.position();
        let start = self.pos;
        while self.pos < self.bytes.len() && !is_break(self.bytes[self.pos]) {
            self.pos += 1;
        }
        let mut end = self.pos;
        while end > start && is_space(self.bytes[end - 1]) {
            end -= 1;
        }
        Token {
            text: &self.bytes[start..end],
            line,
            column,
        }
    }

    /// An `Unexpected` error at the current position (for end of input).
    pub fn eof_error(&self, expected: &str) -> BvhError {
        let (line, column) = self.position();
        BvhError::Unexpected {
            line,
            column,
            expected: expected.to_string(),
            found: "end of file".to_string(),
        }
    }
}

/// `Unexpected` error at a token.
pub(crate) fn unexpected(tok: &Token<'_>, expected: &str) -> BvhError {
    BvhError::Unexpected {
        line: tok.line,
        column: tok.column,
        expected: expected.to_string(),
        found: tok.display(),
    }
}

/// `Invalid` error at a token.
pub(crate) fn invalid(tok: &Token<'_>, message: String) -> BvhError {
    BvhError::Invalid {
        line: tok.line,
        column: tok.column,
        message,
    }
}

/// Parses a finite `f64` token.
pub(crate) fn parse_f64(tok: &Token<'_>, what: &str) -> Result<f64, BvhError> {
    let v = std::str::from_utf8(tok.text)
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .ok_or_else(|| unexpected(tok, &format!("a number ({what})")))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(tok, format!("{what} is not finite")))
    }
}

/// Parses a non-negative integer token.
pub(crate) fn parse_usize(tok: &Token<'_>, what: &str) -> Result<usize, BvhError> {
    std::str::from_utf8(tok.text)
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
        .ok_or_else(|| unexpected(tok, &format!("a non-negative integer ({what})")))
}
