//! Plain little-endian CDR (XCDR1, what ROS 2 puts on the wire and in bags), written into a
//! reused buffer and read back from a slice.
//!
//! Rules (OMG CDR as used by ROS 2): a 4-byte encapsulation header `00 01 00 00`; every
//! primitive aligned to its own size (8 for `f64`), counted from the byte after the header;
//! `bool`/`u8` take 1 byte; a string is a `u32` length including the NUL, the bytes, the NUL;
//! an unbounded sequence is a `u32` count then the elements; a fixed array `T[N]` is the elements
//! only; nested structs are inlined. No trailing padding is added.
//!
//! The writer never allocates once its buffer has grown to the largest message it has written
//! (it only `clear`s and pushes).

use crate::error::{CdrError, CdrErrorKind};

/// Little-endian CDR encapsulation header (`CDR_LE`, options 0).
pub const ENCAPSULATION_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Nanoseconds per second.
const NS_PER_S: u64 = 1_000_000_000;

/// Splits epoch nanoseconds into a ROS 2 `builtin_interfaces/Time` (`int32 sec`, `uint32
/// nanosec`). Saturates at `i32::MAX` seconds (year 2038), as the message type cannot say more.
pub fn split_stamp(stamp_ns: u64) -> (i32, u32) {
    let sec = stamp_ns / NS_PER_S;
    // The remainder is below 1e9 and so fits u32.
    let nanosec = (stamp_ns % NS_PER_S) as u32;
    match i32::try_from(sec) {
        Ok(sec) => (sec, nanosec),
        Err(_) => (i32::MAX, nanosec),
    }
}

/// Joins a `builtin_interfaces/Time` back into epoch nanoseconds; negative seconds give 0.
pub fn join_stamp(sec: i32, nanosec: u32) -> u64 {
    u64::try_from(sec).unwrap_or(0) * NS_PER_S + u64::from(nanosec)
}

/// Appends CDR to a caller-owned buffer; `new` clears it and writes the encapsulation header.
#[derive(Debug)]
pub struct CdrWriter<'a> {
    buf: &'a mut Vec<u8>,
}

impl<'a> CdrWriter<'a> {
    /// Starts a message in `buf` (cleared first, capacity kept).
    pub fn new(buf: &'a mut Vec<u8>) -> Self {
        buf.clear();
        buf.extend_from_slice(&ENCAPSULATION_LE);
        Self { buf }
    }

    /// Bytes written so far, header included.
    pub fn len(&self) -> usize {
        self.buf.len()
    }

    /// True when nothing but the header was written.
    pub fn is_empty(&self) -> bool {
        self.buf.len() == ENCAPSULATION_LE.len()
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - ENCAPSULATION_LE.len();
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// `uint8` / `byte` / `char`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    /// `bool` (one byte, 0 or 1).
    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    /// `uint16`.
    pub fn u16(&mut self, v: u16) {
        self.align(2);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `uint64`.
    pub fn u64(&mut self, v: u64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `float32`.
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `string`: length with the NUL, bytes, NUL. Longer than `u32::MAX` cannot occur for
    /// the texts we log (config files, frame names); it is cut rather than mis-encoded.
    pub fn string(&mut self, s: &str) {
        let bytes = s.as_bytes();
        let len = bytes.len().min(u32::MAX as usize - 1);
        self.u32(len as u32 + 1);
        self.buf.extend_from_slice(&bytes[..len]);
        self.buf.push(0);
    }

    /// Count prefix of an unbounded sequence.
    pub fn sequence_len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    /// `builtin_interfaces/Time` from epoch nanoseconds.
    pub fn stamp(&mut self, stamp_ns: u64) {
        let (sec, nanosec) = split_stamp(stamp_ns);
        self.i32(sec);
        self.u32(nanosec);
    }

    /// `std_msgs/Header`.
    pub fn header(&mut self, stamp_ns: u64, frame_id: &str) {
        self.stamp(stamp_ns);
        self.string(frame_id);
    }

    /// `float64[]`: count, then the values.
    pub fn f64_sequence(&mut self, values: &[f64]) {
        self.sequence_len(values.len());
        for &v in values {
            self.f64(v);
        }
    }

    /// `string[]`: count, then the strings.
    pub fn string_sequence(&mut self, values: &[&str]) {
        self.sequence_len(values.len());
        for v in values {
            self.string(v);
        }
    }
}

/// Reads CDR from a slice, checking the header; every error names the message and field.
#[derive(Debug)]
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
    message: &'static str,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header (little-endian CDR only, which is all we write).
    pub fn new(bytes: &'a [u8], message: &'static str) -> Result<Self, CdrError> {
        match bytes {
            [0x00, 0x01, _, _, rest @ ..] => Ok(Self {
                data: rest,
                pos: 0,
                message,
            }),
            _ => Err(CdrError {
                message,
                field: "encapsulation",
                kind: CdrErrorKind::BadEncapsulation,
            }),
        }
    }

    fn error(&self, field: &'static str, kind: CdrErrorKind) -> CdrError {
        CdrError {
            message: self.message,
            field,
            kind,
        }
    }

    /// Bytes left after the current position.
    pub fn remaining(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    /// Fails unless every byte was consumed (a schema mismatch shows up here).
    pub fn finish(&self) -> Result<(), CdrError> {
        if self.remaining() == 0 {
            Ok(())
        } else {
            Err(self.error("<end>", CdrErrorKind::TrailingBytes))
        }
    }

    fn take<const N: usize>(
        &mut self,
        align: usize,
        field: &'static str,
    ) -> Result<[u8; N], CdrError> {
        let start = self.pos.div_ceil(align) * align;
        let end = start + N;
        let bytes = self
            .data
            .get(start..end)
            .ok_or_else(|| self.error(field, CdrErrorKind::Truncated))?;
        self.pos = end;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        Ok(out)
    }

    /// `uint8`.
    pub fn u8(&mut self, field: &'static str) -> Result<u8, CdrError> {
        Ok(self.take::<1>(1, field)?[0])
    }

    /// `bool`; anything but 0 or 1 is an error.
    pub fn bool(&mut self, field: &'static str) -> Result<bool, CdrError> {
        match self.u8(field)? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(self.error(field, CdrErrorKind::BadValue)),
        }
    }

    /// `uint16`.
    pub fn u16(&mut self, field: &'static str) -> Result<u16, CdrError> {
        self.take(2, field).map(u16::from_le_bytes)
    }

    /// `int32`.
    pub fn i32(&mut self, field: &'static str) -> Result<i32, CdrError> {
        self.take(4, field).map(i32::from_le_bytes)
    }

    /// `uint32`.
    pub fn u32(&mut self, field: &'static str) -> Result<u32, CdrError> {
        self.take(4, field).map(u32::from_le_bytes)
    }

    /// `uint64`.
    pub fn u64(&mut self, field: &'static str) -> Result<u64, CdrError> {
        self.take(8, field).map(u64::from_le_bytes)
    }

    /// `float32`.
    pub fn f32(&mut self, field: &'static str) -> Result<f32, CdrError> {
        self.take(4, field).map(f32::from_le_bytes)
    }

    /// `float64`.
    pub fn f64(&mut self, field: &'static str) -> Result<f64, CdrError> {
        self.take(8, field).map(f64::from_le_bytes)
    }

    /// `string`, which must be UTF-8 and NUL-terminated.
    pub fn string(&mut self, field: &'static str) -> Result<&'a str, CdrError> {
        let len = self.u32(field)? as usize;
        if len == 0 {
            return Err(self.error(field, CdrErrorKind::BadString));
        }
        let end = self
            .pos
            .checked_add(len)
            .filter(|&end| end <= self.data.len())
            .ok_or_else(|| self.error(field, CdrErrorKind::Truncated))?;
        let bytes = &self.data[self.pos..end];
        self.pos = end;
        match bytes.split_last() {
            Some((0, text)) => {
                core::str::from_utf8(text).map_err(|_| self.error(field, CdrErrorKind::BadString))
            }
            _ => Err(self.error(field, CdrErrorKind::BadString)),
        }
    }

    /// Count of an unbounded sequence, checked against the bytes left (each element takes at
    /// least `min_element_bytes`), so a corrupt count cannot make the caller allocate wildly.
    pub fn sequence_len(
        &mut self,
        field: &'static str,
        min_element_bytes: usize,
    ) -> Result<usize, CdrError> {
        let n = self.u32(field)? as usize;
        if n.saturating_mul(min_element_bytes.max(1)) > self.remaining() {
            return Err(self.error(field, CdrErrorKind::BadLength));
        }
        Ok(n)
    }

    /// `builtin_interfaces/Time` as epoch nanoseconds.
    pub fn stamp(&mut self, field: &'static str) -> Result<u64, CdrError> {
        let sec = self.i32(field)?;
        let nanosec = self.u32(field)?;
        if nanosec >= 1_000_000_000 {
            return Err(self.error(field, CdrErrorKind::BadValue));
        }
        Ok(join_stamp(sec, nanosec))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_after_the_header() {
        let mut buf = Vec::new();
        let mut w = CdrWriter::new(&mut buf);
        w.u8(7);
        w.f64(1.0);
        w.u16(3);
        w.u32(9);
        assert_eq!(
            buf,
            [
                0, 1, 0, 0, // header
                7, 0, 0, 0, 0, 0, 0, 0, // u8 then 7 bytes of padding
                0, 0, 0, 0, 0, 0, 0xf0, 0x3f, // 1.0
                3, 0, 0, 0, // u16 then 2 bytes of padding
                9, 0, 0, 0,
            ]
        );
        let mut r = CdrReader::new(&buf, "test").unwrap();
        assert_eq!(r.u8("a").unwrap(), 7);
        assert_eq!(r.f64("b").unwrap(), 1.0);
        assert_eq!(r.u16("c").unwrap(), 3);
        assert_eq!(r.u32("d").unwrap(), 9);
        r.finish().unwrap();
        assert_eq!(r.u32("e").unwrap_err().kind, CdrErrorKind::Truncated);
    }

    #[test]
    fn strings_round_trip_and_reject_missing_nul() {
        let mut buf = Vec::new();
        let mut w = CdrWriter::new(&mut buf);
        w.string("ab");
        let mut r = CdrReader::new(&buf, "test").unwrap();
        assert_eq!(r.string("s").unwrap(), "ab");
        let bad = [0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b'];
        let mut r = CdrReader::new(&bad, "test").unwrap();
        assert_eq!(r.string("s").unwrap_err().kind, CdrErrorKind::BadString);
    }

    #[test]
    fn corrupt_sequence_length_is_refused() {
        let bytes = [0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f];
        let mut r = CdrReader::new(&bytes, "test").unwrap();
        let err = r.sequence_len("values", 8).unwrap_err();
        assert_eq!((err.field, err.kind), ("values", CdrErrorKind::BadLength));
    }

    #[test]
    fn stamps_split_and_join() {
        let ns = 1_700_000_000_123_456_789;
        let (s, n) = split_stamp(ns);
        assert_eq!((s, n), (1_700_000_000, 123_456_789));
        assert_eq!(join_stamp(s, n), ns);
        assert_eq!(split_stamp(u64::MAX).0, i32::MAX);
    }

    #[test]
    fn big_endian_or_garbage_header_is_refused() {
        assert!(CdrReader::new(&[0, 0, 0, 0], "m").is_err());
        assert!(CdrReader::new(&[0, 1], "m").is_err());
    }
}
