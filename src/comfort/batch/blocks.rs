//! The input side of the `pmv` batch tool (`mod.rs`): the byte stream cut
//! into blocks of whole lines, read straight into a fixed buffer with no
//! per-line copy, and the line that follows a block's lines when it cannot
//! be read (longer than `caps::CSV_LINE_BYTES`, or an I/O error).
//!
//! Why not `bounded_io::LineReader`: it copies every line into its own
//! buffer and was, with the copy of each line into the block, a seventh of
//! the run's time; here a block is one `read` into memory that is reused,
//! and the workers find the lines in it. The bounds are the same: a line
//! longer than the cap is never held (a block holds at most the cap of a
//! line that continues into the next block), only counted, and memory is
//! the two blocks whatever the input.

use std::io::{self, Read};

use crate::bounded_io::caps::CSV_LINE_BYTES;

/// Why a block's lines stop before the end of the input, about the line
/// right after them (the run stops there).
#[derive(Debug)]
pub(super) enum Trailer {
    /// That line is longer than the cap: `len` bytes without the newline.
    TooLong { len: u64 },
    /// Reading that line failed.
    Read(io::Error),
}

/// A buffer of whole input lines, the next block's start (a partial line)
/// after them.
pub(super) struct Block {
    buf: Vec<u8>,
    /// Bytes read into `buf`.
    filled: usize,
    /// `buf[..end]` are whole lines, each ending in `\n` except the
    /// input's last line when it has none.
    end: usize,
    /// Set when the block ends the run early; see [`Trailer`].
    pub trailer: Option<Trailer>,
    /// The input ended in this block.
    pub eof: bool,
}

impl Block {
    /// An empty block of `size` bytes; `size` must exceed twice the line
    /// cap so that a carried partial line always leaves room to read.
    pub fn new(size: usize) -> Self {
        assert!(size > 2 * CSV_LINE_BYTES, "block of {size} bytes");
        Block {
            buf: vec![0; size],
            filled: 0,
            end: 0,
            trailer: None,
            eof: false,
        }
    }

    /// The block's whole lines.
    pub fn lines(&self) -> &[u8] {
        &self.buf[..self.end]
    }

    /// True when nothing follows this block (end of input or a trailer).
    pub fn last(&self) -> bool {
        self.eof || self.trailer.is_some()
    }

    /// The partial line the next block starts with.
    pub fn carry(&self) -> &[u8] {
        if self.last() {
            &[]
        } else {
            &self.buf[self.end..self.filled]
        }
    }

    /// Fill the block: `carry` (the previous block's partial line, at most
    /// the cap), then input until the buffer is full, the input ends or a
    /// read fails. Reading until full, not line by line, is what makes a
    /// block one or a few `read` calls; a terminal reading rows by hand
    /// sees its output at the end of the input, as before (blocks of lines).
    pub fn fill<R: Read>(&mut self, carry: &[u8], input: &mut R) {
        self.buf[..carry.len()].copy_from_slice(carry);
        let mut filled = carry.len();
        self.trailer = None;
        self.eof = false;
        while filled < self.buf.len() {
            match input.read(&mut self.buf[filled..]) {
                Ok(0) => {
                    self.eof = true;
                    break;
                }
                Ok(n) => filled += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => {
                    // The partial line is lost with the error, as when a
                    // line reader fails in the middle of a line.
                    self.trailer = Some(Trailer::Read(e));
                    break;
                }
            }
        }
        self.filled = filled;
        let whole = memchr::memrchr(b'\n', &self.buf[..filled]).map_or(0, |i| i + 1);
        self.end = whole;
        let tail = filled - whole;
        if self.trailer.is_some() {
            return;
        }
        if self.eof {
            // The last line needs no newline.
            if tail <= CSV_LINE_BYTES {
                self.end = filled;
            } else {
                self.trailer = Some(Trailer::TooLong { len: tail as u64 });
            }
        } else if tail > CSV_LINE_BYTES {
            self.trailer = Some(drain_line(input, tail as u64));
        }
    }
}

/// Read to the end of an over-long line (`len` bytes so far), keeping
/// nothing, to name its length.
fn drain_line<R: Read>(input: &mut R, mut len: u64) -> Trailer {
    let mut scratch = [0u8; 8192];
    loop {
        match input.read(&mut scratch) {
            Ok(0) => return Trailer::TooLong { len },
            Ok(n) => match memchr::memchr(b'\n', &scratch[..n]) {
                Some(i) => return Trailer::TooLong { len: len + i as u64 },
                None => len += n as u64,
            },
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Trailer::Read(e),
        }
    }
}

/// Cut `body` (whole lines) into pieces of about `piece` bytes, each
/// ending at a line end, for the workers.
pub(super) fn split_pieces(body: &[u8], piece: usize) -> Vec<&[u8]> {
    let mut pieces = Vec::with_capacity(body.len() / piece + 1);
    let mut start = 0;
    while start < body.len() {
        let target = start + piece;
        let end = if target >= body.len() {
            body.len()
        } else {
            memchr::memchr(b'\n', &body[target..]).map_or(body.len(), |k| target + k + 1)
        };
        pieces.push(&body[start..end]);
        start = end;
    }
    pieces
}
