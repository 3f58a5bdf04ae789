//! Splitting a byte stream (or text lines) into NMEA sentences, the same way
//! for both: line input is fed through the byte splitter, so the two can
//! never disagree.
//!
//! - A `$` or `!` starts a sentence (resynchronising after garbage); a `$`
//!   right after a lone `$` is part of the same start (`$$GNGGA,…`, ST
//!   Teseo receivers).
//! - CR or LF ends one; a line's non-blank bytes outside any sentence
//!   (comments, binary noise, text) count once as a garbage line.
//! - Sentences longer than [`MAX_SENTENCE_LEN`] are dropped: proprietary
//!   ones (`$P…`, vendors' status dumps) as skipped, others as too long.
//! - No allocation: one fixed line buffer.

/// Longest sentence buffered (NMEA's own limit is 82 characters; HiPAP and
/// RTK receivers exceed it a little).
pub const MAX_SENTENCE_LEN: usize = 160;

/// What the splitter found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Piece<'a> {
    /// A complete sentence (start character to the last byte before CR/LF),
    /// ASCII.
    Sentence(&'a str),
    /// A sentence longer than [`MAX_SENTENCE_LEN`]; `proprietary` when its
    /// address starts with `P`.
    TooLong {
        /// `$P…`: a vendor's sentence, skipped rather than bad.
        proprietary: bool,
    },
    /// A sentence with non-ASCII bytes.
    NotAscii,
    /// A line with bytes outside any sentence.
    Garbage,
}

/// The byte-stream splitter.
#[derive(Clone, Debug)]
pub struct LineSplitter {
    line: [u8; MAX_SENTENCE_LEN],
    len: usize,
    overflow: bool,
    noise: bool,
}

impl Default for LineSplitter {
    fn default() -> Self {
        Self::new()
    }
}

impl LineSplitter {
    /// An empty splitter.
    pub fn new() -> Self {
        LineSplitter {
            line: [0; MAX_SENTENCE_LEN],
            len: 0,
            overflow: false,
            noise: false,
        }
    }

    /// Feeds bytes in any chunking; calls `sink` for every piece found.
    pub fn push(&mut self, bytes: &[u8], sink: &mut impl FnMut(Piece<'_>)) {
        for &b in bytes {
            match b {
                b'\r' | b'\n' => {
                    self.end_sentence(sink);
                    if self.noise {
                        sink(Piece::Garbage);
                        self.noise = false;
                    }
                }
                b'$' if self.len == 1 && self.line[0] == b'$' && !self.overflow => {}
                b'$' | b'!' => {
                    self.end_sentence(sink);
                    self.put(b);
                }
                _ => {
                    if self.len > 0 || self.overflow {
                        self.put(b);
                    } else if !b.is_ascii_whitespace() {
                        self.noise = true;
                    }
                }
            }
        }
    }

    /// One text line (its end is implied).
    pub fn push_line(&mut self, line: &str, sink: &mut impl FnMut(Piece<'_>)) {
        self.push(line.as_bytes(), sink);
        self.push(b"\n", sink);
    }

    /// Ends the input: a last sentence without CR/LF is handed out.
    pub fn finish(&mut self, sink: &mut impl FnMut(Piece<'_>)) {
        self.push(b"\n", sink);
    }

    fn put(&mut self, b: u8) {
        if self.len < MAX_SENTENCE_LEN {
            self.line[self.len] = b;
            self.len += 1;
        } else {
            self.overflow = true;
        }
    }

    fn end_sentence(&mut self, sink: &mut impl FnMut(Piece<'_>)) {
        if self.overflow {
            let proprietary = self.line[0] == b'$' && self.line[1] == b'P';
            sink(Piece::TooLong { proprietary });
        } else if self.len > 0 {
            let s = &self.line[..self.len];
            match core::str::from_utf8(s) {
                Ok(s) if s.is_ascii() => sink(Piece::Sentence(s)),
                _ => sink(Piece::NotAscii),
            }
        }
        self.len = 0;
        self.overflow = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pieces(input: &[u8], chunk: usize) -> Vec<String> {
        let mut s = LineSplitter::new();
        let mut out = Vec::new();
        for c in input.chunks(chunk) {
            s.push(c, &mut |p| out.push(format!("{p:?}")));
        }
        s.finish(&mut |p| out.push(format!("{p:?}")));
        out
    }

    #[test]
    fn doubled_start_comments_long_proprietary_and_chunking() {
        let mut input = b"# a comment\r\n$$GNGGA,1*00\r\nnoise$GPHDT,1,T*00\n".to_vec();
        input.extend_from_slice(b"$PSTMVER,");
        input.extend(std::iter::repeat_n(b'x', 300));
        input.extend_from_slice(b"*00\r\n$GPGGA,");
        input.extend(std::iter::repeat_n(b'1', 300));
        input.extend_from_slice(b"\r\n$GPVTG,no end");
        let want = vec![
            "Garbage",
            "Sentence(\"$GNGGA,1*00\")",
            "Sentence(\"$GPHDT,1,T*00\")",
            "Garbage",
            "TooLong { proprietary: true }",
            "TooLong { proprietary: false }",
            "Sentence(\"$GPVTG,no end\")",
        ];
        for chunk in [1, 2, 3, 7, 64, 1000] {
            assert_eq!(pieces(&input, chunk), want, "chunk {chunk}");
        }
        // Line input agrees with the byte stream.
        let mut s = LineSplitter::new();
        let mut out = Vec::new();
        for line in String::from_utf8(input).unwrap().lines() {
            s.push_line(line, &mut |p| out.push(format!("{p:?}")));
        }
        assert_eq!(out, want);
    }
}
