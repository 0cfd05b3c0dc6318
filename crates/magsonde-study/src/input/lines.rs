//! The one reader of delimited text: a file read line by line from any [`Read`], each line
//! split into trimmed fields, with the line number every message needs.
//!
//! A line ends at `\n` (a `\r` before it is dropped, so CRLF files read alike). Lines that
//! are empty or start with `#` are skipped, as is a UTF-8 byte-order mark at the start of
//! the file. A field is trimmed of white space; a line with a `"` is split by the `csv`
//! crate, which reads quoted fields (a quoted field cannot span lines). Text that is not
//! UTF-8 is refused at its line and column.
//!
//! The reader holds one buffer of [`CHUNK`] bytes (more only for a longer line), so a file
//! of any size is read in bounded memory.

use std::io::{ErrorKind, Read};

use super::{InputError, delimiter_name};

/// Bytes read from the source at a time.
pub const CHUNK: usize = 1 << 20;

/// Lines of a file, in order, with their 1-based numbers.
pub(crate) struct Lines<'r> {
    /// The file's name in messages.
    pub(crate) file: String,
    src: &'r mut dyn Read,
    buf: Vec<u8>,
    start: usize,
    end: usize,
    eof: bool,
    /// The number of the line last returned.
    line: u64,
    /// Whether any byte other than white space has been seen (an empty file is named so).
    pub(crate) any_text: bool,
}

impl<'r> Lines<'r> {
    /// Lines of `src`, named `file` in messages.
    pub(crate) fn new(file: String, src: &'r mut dyn Read) -> Self {
        Lines {
            file,
            src,
            buf: vec![0; CHUNK],
            start: 0,
            end: 0,
            eof: false,
            line: 0,
            any_text: false,
        }
    }

    /// Fill the buffer until it holds a whole line past `start`, or the file ends.
    fn fill(&mut self) -> Result<(), InputError> {
        if self.start > 0 {
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.start = 0;
        }
        if self.end == self.buf.len() {
            let n = self.buf.len();
            self.buf.resize(2 * n, 0);
        }
        loop {
            match self.src.read(&mut self.buf[self.end..]) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(());
                }
                Ok(n) => {
                    self.end += n;
                    return Ok(());
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(InputError {
                        message: format!(
                            "{}:{}: cannot read the file: {e}",
                            self.file,
                            self.line + 1
                        ),
                    });
                }
            }
        }
    }

    /// The byte range of the next line that is neither empty nor a `#` comment, without
    /// its line end (and, on line 1, without a byte-order mark).
    fn next_range(&mut self) -> Result<Option<(usize, usize)>, InputError> {
        loop {
            let found = memchr::memchr(b'\n', &self.buf[self.start..self.end]);
            let (mut from, mut to, next) = match found {
                Some(i) => (self.start, self.start + i, self.start + i + 1),
                None if !self.eof => {
                    self.fill()?;
                    continue;
                }
                None if self.start == self.end => return Ok(None),
                None => (self.start, self.end, self.end),
            };
            self.start = next;
            self.line += 1;
            if self.line == 1 && self.buf[from..to].starts_with(b"\xef\xbb\xbf") {
                from += 3;
            }
            if to > from && self.buf[to - 1] == b'\r' {
                to -= 1;
            }
            let bytes = &self.buf[from..to];
            if !self.any_text && bytes.iter().any(|b| !b.is_ascii_whitespace()) {
                self.any_text = true;
            }
            if !(bytes.is_empty() || bytes[0] == b'#') {
                return Ok(Some((from, to)));
            }
        }
    }

    /// The next line that is neither empty nor a `#` comment: its number and its text.
    ///
    /// # Errors
    /// A read error, or text that is not UTF-8.
    pub(crate) fn next_line(&mut self) -> Result<Option<(u64, &str)>, InputError> {
        let Some((from, to)) = self.next_range()? else {
            return Ok(None);
        };
        let line = self.line;
        let bytes = &self.buf[from..to];
        let text = std::str::from_utf8(bytes).map_err(|e| {
            let at = e.valid_up_to();
            InputError {
                message: format!(
                    "{}:{line}:{}: byte 0x{:02x} is not valid UTF-8; expected a UTF-8 text file",
                    self.file,
                    at + 1,
                    bytes[at]
                ),
            }
        })?;
        Ok(Some((line, text)))
    }
}

/// Splits `text` at the ASCII byte `delimiter` into the spans of its trimmed fields
/// ([`trim_span`]), appended to `out`. Returns `false` for a line with a `"` (its fields
/// may be quoted: [`split_quoted`] reads it).
pub(crate) fn split_spans(text: &str, delimiter: u8, out: &mut Vec<(usize, usize)>) -> bool {
    let bytes = text.as_bytes();
    if memchr::memchr(b'"', bytes).is_some() {
        return false;
    }
    let mut start = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == delimiter {
            out.push(trim_span(text, start, i));
            start = i + 1;
        }
    }
    out.push(trim_span(text, start, bytes.len()));
    true
}

/// The span of `text[a..b]` trimmed as `str::trim` trims: the white space
/// `char::is_whitespace` knows in ASCII is cut byte by byte, and `str::trim` finishes only
/// where a non-ASCII character is left at an end. `a` and `b` lie on character boundaries.
fn trim_span(text: &str, mut a: usize, mut b: usize) -> (usize, usize) {
    let bytes = text.as_bytes();
    let ws = |c: u8| matches!(c, b' ' | b'\t' | b'\n' | b'\x0b' | b'\x0c' | b'\r');
    while a < b && ws(bytes[a]) {
        a += 1;
    }
    while b > a && ws(bytes[b - 1]) {
        b -= 1;
    }
    if a < b && (!bytes[a].is_ascii() || !bytes[b - 1].is_ascii()) {
        let field = &text[a..b];
        let cut = field.trim_start();
        a += field.len() - cut.len();
        b = a + cut.trim_end().len();
    }
    (a, b)
}

/// A line with quoted fields, read by the `csv` crate (trimmed fields).
///
/// # Errors
/// The `csv` crate's message.
pub(crate) fn split_quoted(line: &str, delimiter: u8) -> Result<Vec<String>, String> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .delimiter(delimiter)
        .from_reader(line.as_bytes());
    let mut rec = csv::StringRecord::new();
    match rdr.read_record(&mut rec) {
        Ok(_) => Ok(rec.iter().map(str::to_owned).collect()),
        Err(e) => Err(e.to_string()),
    }
}

/// The message of a row whose field count is not the header's.
pub(crate) fn unequal(file: &str, line: u64, len: usize, expected: usize, delimiter: u8) -> String {
    format!(
        "{file}:{line}: this row has {len} fields but the header has {expected}; expected every \
         row to have {expected} {} fields",
        delimiter_name(delimiter)
    )
}

/// One row's fields: spans of a line's text (trimmed).
pub(crate) struct Fields<'a> {
    text: &'a str,
    spans: &'a [(usize, usize)],
}

impl std::ops::Index<usize> for Fields<'_> {
    type Output = str;

    fn index(&self, i: usize) -> &str {
        let (a, b) = self.spans[i];
        &self.text[a..b]
    }
}

/// The rows of a file below its header: each row's line and fields, checked to have the
/// header's number of fields.
pub(crate) struct Rows<'r> {
    lines: Lines<'r>,
    file: String,
    delimiter: u8,
    width: usize,
    spans: Vec<(usize, usize)>,
    quoted: String,
}

impl<'r> Rows<'r> {
    /// The rows of `lines`, each with `width` fields split at `delimiter`.
    pub(crate) fn new(lines: Lines<'r>, delimiter: u8, width: usize) -> Self {
        let file = lines.file.clone();
        Rows {
            lines,
            file,
            delimiter,
            width,
            spans: Vec::with_capacity(width),
            quoted: String::new(),
        }
    }

    /// Calls `each` with every row's line and fields, until the file ends or `each` fails.
    ///
    /// # Errors
    /// A row with another number of fields, unreadable text, or `each`'s error.
    pub(crate) fn for_each(
        &mut self,
        each: &mut dyn FnMut(u64, &Fields<'_>) -> Result<(), InputError>,
    ) -> Result<(), InputError> {
        let (delimiter, width) = (self.delimiter, self.width);
        while let Some((line, text)) = self.lines.next_line()? {
            self.spans.clear();
            let text = if split_spans(text, delimiter, &mut self.spans) {
                text
            } else {
                let owned = split_quoted(text, delimiter).map_err(|e| InputError {
                    message: format!("{}:{line}: {e}", self.file),
                })?;
                self.quoted.clear();
                self.spans.clear();
                for f in owned {
                    let a = self.quoted.len();
                    self.quoted.push_str(&f);
                    self.spans.push((a, self.quoted.len()));
                }
                self.quoted.as_str()
            };
            if self.spans.len() != width {
                return Err(InputError {
                    message: unequal(&self.file, line, self.spans.len(), width, delimiter),
                });
            }
            each(
                line,
                &Fields {
                    text,
                    spans: &self.spans,
                },
            )?;
        }
        Ok(())
    }
}
