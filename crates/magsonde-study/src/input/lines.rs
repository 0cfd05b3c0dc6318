//! The one reader of delimited text: a file read line by line from any [`Read`], each line
//! split into trimmed fields, with the line number every message needs.
//!
//! A line ends at `\n` (a `\r` before it is dropped, so CRLF files read alike). Lines that
//! are empty or start with `#` are skipped, as is a UTF-8 byte-order mark at the start of
//! the file. A field is trimmed of white space; a line with a `"` is split by the `csv`
//! crate, which reads quoted fields (a quoted field cannot span lines). Text that is not
//! UTF-8 is refused at its line and column.
//!
//! The reader holds one buffer of [`CHUNK`] bytes (more only for a longer line, up to
//! [`MAX_LINE`]), so a file of any size is read in bounded memory.

use std::io::{ErrorKind, Read};

use super::{InputError, delimiter_name};

/// Bytes read from the source at a time.
pub const CHUNK: usize = 1 << 18;

/// The longest line read (bytes): a longer one is refused, so that a file without line
/// ends is not read whole into memory.
pub const MAX_LINE: usize = 64 << 20;

/// Lines of a file, in order, with their 1-based numbers. The bytes are read into `raw`;
/// its whole lines, `raw[..text_end]`, are checked to be UTF-8 once, a piece at a time, and
/// handed out from there as they are.
pub(crate) struct Lines<'r> {
    /// The file's name in messages.
    pub(crate) file: String,
    src: &'r mut dyn Read,
    raw: Vec<u8>,
    /// Bytes of `raw` read: the checked lines, then the start of a line read ahead.
    raw_len: usize,
    /// `raw[..text_end]` is whole lines (all the rest, at the file's end), checked UTF-8.
    text_end: usize,
    /// The next line starts at `raw[pos]`.
    pos: usize,
    eof: bool,
    /// The number of the line last returned.
    line: u64,
    /// Whether any byte other than white space has been seen (an empty file is named so).
    pub(crate) any_text: bool,
    /// The text holds no `"` before this index (searched once per piece, not per line).
    quote_at: usize,
    /// The file offset of `raw[0]` (from where reading started).
    text_base: u64,
}

impl<'r> Lines<'r> {
    /// Lines of `src`, named `file` in messages.
    pub(crate) fn new(file: String, src: &'r mut dyn Read) -> Self {
        Lines {
            file,
            src,
            raw: vec![0; CHUNK],
            raw_len: 0,
            text_end: 0,
            pos: 0,
            eof: false,
            line: 0,
            any_text: false,
            quote_at: 0,
            text_base: 0,
        }
    }

    /// Lines of `src` whose first line is line `first` of the file (a part of it).
    pub(crate) fn starting_at(file: String, src: &'r mut dyn Read, first: u64) -> Self {
        let mut lines = Lines::new(file, src);
        lines.line = first - 1;
        lines
    }

    /// The number of the line last read (the one before the first, before any).
    pub(crate) fn line(&self) -> u64 {
        self.line
    }

    /// The offset, from where reading started, of the next line.
    pub(crate) fn offset(&self) -> u64 {
        self.text_base + self.pos as u64
    }

    /// Read until `raw` holds a whole line or the file ends.
    fn read_more(&mut self) -> Result<(), InputError> {
        loop {
            if self.raw_len == self.raw.len() {
                let n = self.raw.len();
                if n >= MAX_LINE {
                    return Err(InputError {
                        message: format!(
                            "{}:{}: a line longer than {} MiB; expected one row of delimited \
                             values per line",
                            self.file,
                            self.line + 1,
                            MAX_LINE >> 20
                        )
                        .into(),
                    });
                }
                self.raw.resize(2 * n, 0);
            }
            match self.src.read(&mut self.raw[self.raw_len..]) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(());
                }
                Ok(n) => {
                    let had = self.raw_len;
                    self.raw_len += n;
                    if memchr::memchr(b'\n', &self.raw[had..self.raw_len]).is_some() {
                        return Ok(());
                    }
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(InputError {
                        message: format!(
                            "{}:{}: cannot read the file: {e}",
                            self.file,
                            self.line + 1
                        )
                        .into(),
                    });
                }
            }
        }
    }

    /// Makes the next whole lines of the file (all the rest at its end) the text, checked
    /// to be UTF-8, once the text before them is used up. Returns `false` when nothing is
    /// left.
    fn refill(&mut self) -> Result<bool, InputError> {
        // The line read ahead moves to the front; the rest is read after it.
        self.raw.copy_within(self.text_end..self.raw_len, 0);
        self.raw_len -= self.text_end;
        self.text_base += self.text_end as u64;
        (self.text_end, self.pos, self.quote_at) = (0, 0, 0);
        self.read_more()?;
        let cut = if self.eof {
            self.raw_len
        } else {
            memchr::memrchr(b'\n', &self.raw[..self.raw_len]).map_or(self.raw_len, |i| i + 1)
        };
        let piece = &self.raw[..cut];
        // The `simdutf8` crate checks the piece many bytes at a time; only a piece it
        // refuses is checked again by the standard library, which says where.
        if simdutf8::basic::from_utf8(piece).is_err()
            && let Err(e) = std::str::from_utf8(piece)
        {
            let at = e.valid_up_to();
            let before = &piece[..at];
            let lines = memchr::memchr_iter(b'\n', before).count() as u64;
            let column = at - memchr::memrchr(b'\n', before).map_or(0, |i| i + 1) + 1;
            return Err(InputError {
                message: format!(
                    "{}:{}:{column}: byte 0x{:02x} is not valid UTF-8; expected a UTF-8 text file",
                    self.file,
                    self.line + lines + 1,
                    piece[at]
                )
                .into(),
            });
        }
        self.text_end = cut;
        Ok(cut > 0)
    }

    /// The byte range in `raw` of the next line that is neither empty nor a `#` comment,
    /// without its line end (and, on line 1, without a byte-order mark).
    fn next_range(&mut self) -> Result<Option<(usize, usize)>, InputError> {
        loop {
            if self.pos == self.text_end && !self.refill()? {
                return Ok(None);
            }
            let bytes = &self.raw[..self.text_end];
            let (mut from, mut to) = match memchr::memchr(b'\n', &bytes[self.pos..]) {
                Some(i) => (self.pos, self.pos + i),
                None => (self.pos, bytes.len()),
            };
            self.pos = (to + 1).min(bytes.len());
            self.line += 1;
            if self.line == 1 && bytes[from..to].starts_with("\u{feff}".as_bytes()) {
                from += 3;
            }
            if to > from && bytes[to - 1] == b'\r' {
                to -= 1;
            }
            let line = &bytes[from..to];
            if !self.any_text && line.iter().any(|b| !b.is_ascii_whitespace()) {
                self.any_text = true;
            }
            if !(line.is_empty() || line[0] == b'#') {
                return Ok(Some((from, to)));
            }
        }
    }

    /// The next line that is neither empty nor a `#` comment: its number, its text, and
    /// whether it surely has no `"`.
    ///
    /// # Errors
    /// A read error, or text that is not UTF-8.
    pub(crate) fn next_line(&mut self) -> Result<Option<(u64, &str, bool)>, InputError> {
        let Some((from, to)) = self.next_range()? else {
            return Ok(None);
        };
        if self.quote_at < to {
            self.quote_at = memchr::memchr(b'"', &self.raw[from..self.text_end])
                .map_or(self.text_end, |i| from + i);
        }
        // Checked as UTF-8 with its piece, and cut at ASCII bytes or after the mark.
        let text = std::str::from_utf8(&self.raw[from..to]).map_err(|e| InputError {
            message: format!("{}:{}: {e}", self.file, self.line).into(),
        })?;
        Ok(Some((self.line, text, self.quote_at >= to)))
    }

    /// Offers `sink` the rows from the next line on, in one pass each
    /// ([`RowSink::fast`]), until it declines one or the lines read so far are used up;
    /// the line it declines is read next by [`Lines::next_line`]. Only rows below the
    /// first line are offered (not a byte-order mark), after the first text, and never a
    /// `"`: `sink` is handed the text up to the next one.
    fn fast_lines<S: RowSink + ?Sized>(&mut self, sink: &mut S) {
        if self.line == 0 || !self.any_text {
            return;
        }
        let len = self.text_end;
        while self.pos < len {
            if self.quote_at <= self.pos {
                self.quote_at =
                    memchr::memchr(b'"', &self.raw[self.pos..len]).map_or(len, |i| self.pos + i);
            }
            // Text that ends where the checked text does ends at a line end: `refill`
            // cuts after a `\n`, or at the end of the file.
            let text = &self.raw[self.pos..self.quote_at];
            let (taken, rows) = sink.fast(self.line + 1, text, self.quote_at == len);
            self.pos += taken;
            self.line += rows;
            // Declined a row (or took none): it is read next by `next_line`.
            if rows == 0 || self.pos < self.quote_at {
                return;
            }
        }
    }
}

/// Splits `text` at the ASCII byte `delimiter` into the spans of its trimmed fields
/// ([`trim_span`]), appended to `out`. Returns `false` for a line with a `"` (its fields
/// may be quoted: [`split_quoted`] reads it); `quote_free` says the line has none.
pub(crate) fn split_spans(
    text: &str,
    delimiter: u8,
    quote_free: bool,
    out: &mut Vec<(usize, usize)>,
) -> bool {
    let bytes = text.as_bytes();
    if !quote_free && memchr::memchr(b'"', bytes).is_some() {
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

    /// The number of the line last read ([`Lines::line`]).
    pub(crate) fn line(&self) -> u64 {
        self.lines.line()
    }

    /// Calls `each` with every row's line and fields, until the file ends or `each` fails.
    ///
    /// # Errors
    /// A row with another number of fields, unreadable text, or `each`'s error.
    pub(crate) fn for_each(
        &mut self,
        each: &mut dyn FnMut(u64, &Fields<'_>) -> Result<(), InputError>,
    ) -> Result<(), InputError> {
        /// Every row read from its fields.
        struct Slow<'e>(&'e mut dyn FnMut(u64, &Fields<'_>) -> Result<(), InputError>);
        impl RowSink for Slow<'_> {
            fn fast(&mut self, _: u64, _: &[u8], _: bool) -> (usize, u64) {
                (0, 0)
            }
            fn fields(&mut self, line: u64, f: &Fields<'_>) -> Result<(), InputError> {
                (self.0)(line, f)
            }
        }
        self.read(&mut Slow(each))
    }

    /// Hands every row to `sink`: in one pass where [`RowSink::fast`] reads it, else
    /// split into its fields for [`RowSink::fields`], until the file ends or `sink` fails.
    ///
    /// # Errors
    /// A row with another number of fields, unreadable text, or `sink`'s error.
    pub(crate) fn read<S: RowSink + ?Sized>(&mut self, sink: &mut S) -> Result<(), InputError> {
        let (delimiter, width) = (self.delimiter, self.width);
        loop {
            self.lines.fast_lines(sink);
            let Some((line, text, quote_free)) = self.lines.next_line()? else {
                return Ok(());
            };
            self.spans.clear();
            let text = if split_spans(text, delimiter, quote_free, &mut self.spans) {
                text
            } else {
                let owned = split_quoted(text, delimiter).map_err(|e| InputError {
                    message: format!("{}:{line}: {e}", self.file).into(),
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
                    message: unequal(&self.file, line, self.spans.len(), width, delimiter).into(),
                });
            }
            sink.fields(
                line,
                &Fields {
                    text,
                    spans: &self.spans,
                },
            )?;
        }
    }
}

/// What reads the rows of [`Rows::read`].
pub(crate) trait RowSink {
    /// Reads the rows at the start of `text`, the first on line `line`, each in one pass
    /// (a [`FastRow`]), up to the first it does not read or the end of `text`; returns the
    /// bytes it took, line ends included, and the rows. The row it stops at is left,
    /// untouched, to [`RowSink::fields`]. `text` holds no `"`, and `ends` says whether its
    /// end is the end of a line (of the file's last).
    fn fast(&mut self, line: u64, text: &[u8], ends: bool) -> (usize, u64);

    /// Reads a row from its fields.
    ///
    /// # Errors
    /// What is wrong with the row.
    fn fields(&mut self, line: u64, f: &Fields<'_>) -> Result<(), InputError>;
}

/// The text a [`Cell::Same`] cell repeats, with its bytes as one little-endian word when
/// there are at most eight, so that [`FastRow::read`] compares a short cell at once.
#[derive(Debug, Clone, Default)]
pub(crate) struct Spelled {
    text: String,
    /// The text's bytes, the first the lowest (zero where the text is longer than eight).
    word: u64,
    /// The bytes of `word` that are the text's (zero where the text is longer than eight).
    mask: u64,
}

impl Spelled {
    /// The text.
    pub(crate) fn as_str(&self) -> &str {
        &self.text
    }

    /// Makes `text` the text.
    pub(crate) fn set(&mut self, text: &str) {
        self.text.clear();
        self.text.push_str(text);
        let b = text.as_bytes();
        (self.word, self.mask) = if b.len() <= 8 {
            let mut w = [0u8; 8];
            w[..b.len()].copy_from_slice(b);
            let mask = u64::MAX.checked_shr(8 * (8 - b.len()) as u32).unwrap_or(0);
            (u64::from_le_bytes(w), mask)
        } else {
            (0, 0)
        };
    }

    /// Whether `text` starts with the text.
    #[inline(always)]
    fn starts(&self, text: &[u8]) -> bool {
        let p = self.text.as_bytes();
        if self.mask != 0
            && let Some(w) = text.get(..8).and_then(|w| <[u8; 8]>::try_from(w).ok())
        {
            return (u64::from_le_bytes(w) ^ self.word) & self.mask == 0;
        }
        text.get(..p.len()).is_some_and(|head| head == p)
    }
}

/// What [`FastRow::read`] expects of one column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Cell {
    /// Anything: the cell is not used.
    Skip,
    /// The same text as the cell `prev[i]` the caller holds (a record's id, angle or rate).
    Same(usize),
    /// A plain decimal ([`super::decimal::plain`]), written to `out[i]`.
    Number(usize),
}

/// A row read in one pass over its bytes, for the rows that are all a logger writes: every
/// number cell a plain decimal, every repeated cell the same text as on the row before, no
/// white space around a cell, no `"`. Such a row reads as the general path reads it (split
/// at the delimiter, trimmed, parsed); any other row is left to the general path, which
/// also says what is wrong with it.
pub(crate) struct FastRow {
    cells: Vec<Cell>,
    delimiter: u8,
}

impl FastRow {
    /// A plan for rows of `width` columns split at `delimiter`: the columns given are read
    /// as their [`Cell`]s say, the others skipped.
    pub(crate) fn new(width: usize, delimiter: u8, used: &[(usize, Cell)]) -> Self {
        let mut cells = vec![Cell::Skip; width];
        for &(i, cell) in used {
            cells[i] = cell;
        }
        FastRow { cells, delimiter }
    }

    /// Reads the row at the start of `text` into `out` as the plan says, and returns the
    /// bytes it took with its line end (`\n` or `\r\n`; none where `ends` says the text
    /// ends at the file's end). `None` (with `out` in any state) when the row is not one the
    /// plan reads, or is a comment: then the caller reads it the general way.
    #[inline]
    pub(crate) fn read(
        &self,
        text: &[u8],
        ends: bool,
        prev: &[&Spelled],
        out: &mut [f64],
    ) -> Option<usize> {
        let d = self.delimiter;
        if text.first() == Some(&b'#') {
            return None;
        }
        let (last, init) = self.cells.split_last()?;
        let mut at = 0;
        // Each cell but the last ends at a delimiter, and the last at the line's end.
        for cell in init {
            at += Self::cell(*cell, text.get(at..)?, d, prev, out)?;
            if text.get(at) != Some(&d) {
                return None;
            }
            at += 1;
        }
        at += Self::cell(*last, text.get(at..)?, d, prev, out)?;
        match (text.get(at), text.get(at + 1)) {
            (Some(b'\n'), _) => Some(at + 1),
            (Some(b'\r'), Some(b'\n')) => Some(at + 2),
            (None, _) if ends => Some(at),
            _ => None,
        }
    }

    /// Reads the cell at the start of `rest` as `cell` says, and returns its length.
    #[inline(always)]
    fn cell(cell: Cell, rest: &[u8], d: u8, prev: &[&Spelled], out: &mut [f64]) -> Option<usize> {
        Some(match cell {
            // A cell that is not used ends at the delimiter or the line end.
            Cell::Skip => memchr::memchr2(d, b'\n', rest).unwrap_or(rest.len()),
            Cell::Same(i) => {
                let p = prev.get(i)?;
                if !p.starts(rest) {
                    return None;
                }
                p.text.len()
            }
            Cell::Number(i) => {
                let (v, len) = super::decimal::plain(rest)?;
                *out.get_mut(i)? = v;
                len
            }
        })
    }
}
