//! Cutting a byte stream into lines of a bounded length.

use crate::error::Result;
use phalanx_math::check;

/// The longest line a framer accepts (64 KiB).
pub const MAX_LINE_CAP: usize = 1 << 16;

/// What a framer found.
#[derive(Debug, PartialEq, Eq)]
pub enum Framed<'a> {
    /// A whole line, without its `\n`.
    Line(&'a [u8]),
    /// A line longer than the maximum ended; its bytes were dropped.
    TooLong {
        /// How many bytes it had (saturating).
        bytes: usize,
    },
}

/// Cuts bytes into lines at `\n`, holding at most `max_line` bytes of an
/// unfinished line, so that a stream without line ends (a wrong baud rate,
/// a binary protocol) cannot grow it.
#[derive(Debug, Clone)]
pub struct LineFramer {
    buf: Vec<u8>,
    max_line: usize,
    /// Bytes of a line already known to be too long.
    overlong: Option<usize>,
    /// The last line returned, to clear before the next push.
    emitted: bool,
}

impl LineFramer {
    /// A framer for lines of at most `max_line` bytes.
    ///
    /// # Errors
    ///
    /// [`crate::Error::TooLarge`] above [`MAX_LINE_CAP`],
    /// [`crate::Error::InvalidParameter`] for 0.
    pub fn new(max_line: usize) -> Result<Self> {
        check::size("max_line", &[max_line], MAX_LINE_CAP)?;
        if max_line == 0 {
            return Err(crate::Error::InvalidParameter {
                name: "max_line",
                value: 0.0,
                reason: "must be at least 1 byte",
            });
        }
        Ok(Self {
            buf: Vec::with_capacity(max_line),
            max_line,
            overlong: None,
            emitted: false,
        })
    }

    /// The maximum line length.
    pub fn max_line(&self) -> usize {
        self.max_line
    }

    /// Forgets an unfinished line (after a reconnection, whose first bytes
    /// may be the middle of a line).
    pub fn reset(&mut self) {
        self.buf.clear();
        self.overlong = None;
        self.emitted = false;
    }

    /// Takes bytes from the front of `input` up to and including the next
    /// `\n` and returns the line it ends; `None` when `input` ran out first
    /// (its bytes are kept for the next call).
    ///
    /// ```
    /// use phalanx_io::{Framed, LineFramer};
    /// let mut f = LineFramer::new(8)?;
    /// let mut input = &b"A1B2\nA3"[..];
    /// assert_eq!(f.push(&mut input), Some(Framed::Line(b"A1B2")));
    /// assert_eq!(f.push(&mut input), None);
    /// let mut rest = &b"B4\n"[..];
    /// assert_eq!(f.push(&mut rest), Some(Framed::Line(b"A3B4")));
    /// # Ok::<(), phalanx_io::Error>(())
    /// ```
    pub fn push<'a>(&'a mut self, input: &mut &[u8]) -> Option<Framed<'a>> {
        if self.emitted {
            self.buf.clear();
            self.emitted = false;
        }
        let (chunk, ended) = match input.iter().position(|&b| b == b'\n') {
            Some(i) => (&input[..i], true),
            None => (*input, false),
        };
        *input = &input[(chunk.len() + usize::from(ended)).min(input.len())..];
        match self.overlong.as_mut() {
            Some(n) => *n = n.saturating_add(chunk.len()),
            None if self.buf.len() + chunk.len() > self.max_line => {
                self.overlong = Some(self.buf.len().saturating_add(chunk.len()));
                self.buf.clear();
            }
            None => self.buf.extend_from_slice(chunk),
        }
        if !ended {
            return None;
        }
        if let Some(bytes) = self.overlong.take() {
            return Some(Framed::TooLong { bytes });
        }
        self.emitted = true;
        Some(Framed::Line(&self.buf))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn drops_overlong_lines_and_recovers() {
        let mut f = LineFramer::new(4).unwrap();
        let mut input = &b"123456\nab\n"[..];
        assert_eq!(f.push(&mut input), Some(Framed::TooLong { bytes: 6 }));
        assert_eq!(f.push(&mut input), Some(Framed::Line(b"ab")));
        assert_eq!(f.push(&mut input), None);
        // Over-long across pushes.
        let mut a = &b"abc"[..];
        assert_eq!(f.push(&mut a), None);
        let mut b = &b"defg\nok\n"[..];
        assert_eq!(f.push(&mut b), Some(Framed::TooLong { bytes: 7 }));
        assert_eq!(f.push(&mut b), Some(Framed::Line(b"ok")));
        assert!(LineFramer::new(0).is_err());
        assert!(LineFramer::new(MAX_LINE_CAP + 1).is_err());
    }

    proptest! {
        /// However the stream is cut into reads, the lines come out the
        /// same, and none is longer than the maximum.
        #[test]
        fn lines_do_not_depend_on_read_boundaries(
            bytes in proptest::collection::vec(prop_oneof![Just(b'\n'), any::<u8>()], 0..200),
            cuts in proptest::collection::vec(0usize..200, 0..10),
            max in 1usize..20,
        ) {
            let collect = |pieces: Vec<&[u8]>| {
                let mut f = LineFramer::new(max).unwrap();
                let mut out = Vec::new();
                for mut piece in pieces {
                    while let Some(framed) = f.push(&mut piece) {
                        out.push(match framed {
                            Framed::Line(l) => Ok(l.to_vec()),
                            Framed::TooLong { bytes } => Err(bytes),
                        });
                    }
                }
                out
            };
            let mut cuts: Vec<usize> = cuts.into_iter().map(|c| c.min(bytes.len())).collect();
            cuts.sort_unstable();
            let mut pieces = Vec::new();
            let mut at = 0;
            for c in cuts {
                pieces.push(&bytes[at..c]);
                at = c;
            }
            pieces.push(&bytes[at..]);
            let whole = collect(vec![&bytes[..]]);
            prop_assert_eq!(&collect(pieces), &whole);
            let expected: Vec<_> = bytes.split(|&b| b == b'\n').collect();
            let ended = &expected[..expected.len() - 1];
            prop_assert_eq!(whole.len(), ended.len());
            for (got, want) in whole.iter().zip(ended) {
                match got {
                    Ok(l) => prop_assert!(l.as_slice() == *want && l.len() <= max),
                    Err(n) => prop_assert!(*n == want.len() && *n > max),
                }
            }
        }
    }
}
