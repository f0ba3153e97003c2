//! The NPY format (NumPy's `.npy`) of the maps: little-endian float64 in C
//! order. [`header`] and [`Writer`] write version 1.0 and hash every byte
//! (SHA-256, recorded in the side file); [`parse_header`] and [`parse`] read
//! any bytes into a checked header or an [`NpyError`]: checked arithmetic,
//! no panics, and nothing allocated from a header's claims (its length and
//! shape are checked against the file's size first).

use crate::error::UsageError;
use sha2::{Digest, Sha256};
use std::io::{self, Write};

/// The first six bytes of every NPY file.
pub const MAGIC: &[u8; 6] = b"\x93NUMPY";

/// The longest header dict the reader takes, bytes (version 1.0 allows
/// 65,535; the maps' headers are under 128).
pub const MAX_HEADER_LEN: usize = 1 << 16;

/// Bytes to read from the start of a file for [`parse_header`]: the magic,
/// the version, the longest length field and the longest header.
pub const PREFIX_LEN: usize = 12 + MAX_HEADER_LEN;

/// What is wrong with an NPY file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NpyError {
    /// The file does not start with `\x93NUMPY`.
    #[error("not an NPY file (it does not start with \\x93NUMPY)")]
    NotNpy,
    /// A version other than 1.0, 2.0 or 3.0.
    #[error("NPY version {0}.{1}: expected 1.0, 2.0 or 3.0")]
    Version(u8, u8),
    /// The file ends before the header does.
    #[error(
        "the file ends inside the NPY header (the file has {have} bytes, the header needs {need})"
    )]
    ShortHeader {
        /// The file's size, bytes.
        have: u64,
        /// The header's end by its length field, bytes.
        need: u64,
    },
    /// A header length of zero.
    #[error("the NPY header length is 0 (no header dict)")]
    EmptyHeader,
    /// A header length above [`MAX_HEADER_LEN`].
    #[error("the NPY header length is {0} bytes: more than the {MAX_HEADER_LEN} this reads")]
    HeaderTooLong(u64),
    /// The header is not the dict NumPy writes.
    #[error("bad NPY header: {0}")]
    BadHeader(String),
    /// Another dtype than little-endian float64.
    #[error("dtype '{0}': expected '<f8' (little-endian float64)")]
    Dtype(String),
    /// Fortran (column-major) order.
    #[error("fortran_order is True: expected C order (False)")]
    FortranOrder,
    /// The shape's byte count does not fit 64 bits.
    #[error("shape {0}: its byte count (8 per value) overflows 64 bits")]
    Overflow(String),
    /// Fewer data bytes than the shape takes.
    #[error("truncated: shape {shape} takes {want} bytes of data, the file has {have}")]
    Truncated {
        /// The header's shape, as NumPy prints it.
        shape: String,
        /// Bytes the shape takes.
        want: u64,
        /// Bytes after the header.
        have: u64,
    },
    /// More data bytes than the shape takes.
    #[error("{extra} bytes of trailing data after the {want} bytes that shape {shape} takes")]
    Trailing {
        /// The header's shape, as NumPy prints it.
        shape: String,
        /// Bytes the shape takes.
        want: u64,
        /// Bytes beyond them.
        extra: u64,
    },
}

/// A checked NPY header: float64, C order, and a file of exactly the size
/// the shape takes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// The dimensions.
    pub shape: Vec<usize>,
    /// Bytes before the data: magic, version, length field and header.
    pub data_offset: usize,
    /// Bytes of data: 8 per value.
    pub data_len: u64,
}

/// `shape` as NumPy prints it: `(8, 16)`, `(5,)`, `()`.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [d] => format!("({d},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Bytes of float64 data of `shape`, or `None` when that overflows 64 bits.
pub fn data_len(shape: &[usize]) -> Option<u64> {
    shape
        .iter()
        .try_fold(8u64, |acc, &d| acc.checked_mul(u64::try_from(d).ok()?))
}

/// The NPY (version 1.0) header for little-endian float64 of `shape`,
/// padded to a multiple of 64 bytes.
///
/// # Errors
/// [`NpyError::Overflow`] when the shape's byte count overflows,
/// [`NpyError::HeaderTooLong`] when the header does not fit version 1.0.
pub fn header(shape: &[usize]) -> Result<Vec<u8>, NpyError> {
    if data_len(shape).is_none() {
        return Err(NpyError::Overflow(shape_text(shape)));
    }
    let mut dict = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': {}, }}",
        shape_text(shape)
    );
    // Magic (6) + version (2) + length (2) + dict + '\n', padded to 64 bytes.
    let total = (10 + dict.len() + 1).div_ceil(64) * 64;
    let len =
        u16::try_from(total - 10).map_err(|_| NpyError::HeaderTooLong((total - 10) as u64))?;
    while 10 + dict.len() + 1 < total {
        dict.push(' ');
    }
    dict.push('\n');
    let mut h = MAGIC.to_vec();
    h.extend_from_slice(&[1, 0]);
    h.extend_from_slice(&len.to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    Ok(h)
}

/// Parse the header of an NPY file of `file_len` bytes from `head`, its
/// first bytes (at least the header's; [`PREFIX_LEN`] bytes, or the whole
/// file when shorter, always suffice). The header must describe
/// little-endian float64 in C order, and the file must hold exactly the
/// bytes its shape takes.
///
/// # Errors
/// An [`NpyError`] saying what is wrong.
pub fn parse_header(head: &[u8], file_len: u64) -> Result<Header, NpyError> {
    let have = file_len.min(head.len() as u64);
    let short = |need: u64| NpyError::ShortHeader {
        have: file_len,
        need,
    };
    let magic_len = MAGIC.len().min(head.len());
    if head[..magic_len] != MAGIC[..magic_len] {
        return Err(NpyError::NotNpy);
    }
    let (Some(&major), Some(&minor)) = (head.get(6), head.get(7)) else {
        return Err(short(10));
    };
    let (len, offset) = match (major, minor) {
        (1, 0) => match head.get(8..10) {
            Some(b) => (u64::from(u16::from_le_bytes([b[0], b[1]])), 10u64),
            None => return Err(short(10)),
        },
        (2 | 3, 0) => match head.get(8..12) {
            Some(b) => (u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])), 12),
            None => return Err(short(12)),
        },
        _ => return Err(NpyError::Version(major, minor)),
    };
    if offset > have {
        return Err(short(offset));
    }
    if len == 0 {
        return Err(NpyError::EmptyHeader);
    }
    if len > MAX_HEADER_LEN as u64 {
        return Err(NpyError::HeaderTooLong(len));
    }
    // Both at most PREFIX_LEN: no overflow, and they fit usize.
    let need = offset + len;
    if need > have {
        return Err(short(need));
    }
    let (offset, need) = (offset as usize, need as usize);
    let dict = head.get(offset..need).ok_or_else(|| short(need as u64))?;
    let (shape, descr, fortran) = parse_dict(dict)?;
    if descr != "<f8" {
        return Err(NpyError::Dtype(descr));
    }
    if fortran {
        return Err(NpyError::FortranOrder);
    }
    let text = shape_text(&shape);
    let want = data_len(&shape).ok_or_else(|| NpyError::Overflow(text.clone()))?;
    // need <= file_len was checked above.
    let data = file_len - need as u64;
    if data < want {
        return Err(NpyError::Truncated {
            shape: text,
            want,
            have: data,
        });
    }
    if data > want {
        return Err(NpyError::Trailing {
            shape: text,
            want,
            extra: data - want,
        });
    }
    Ok(Header {
        shape,
        data_offset: need,
        data_len: want,
    })
}

/// Parse a whole NPY file: its header and its data.
///
/// # Errors
/// As [`parse_header`].
pub fn parse(bytes: &[u8]) -> Result<(Header, &[u8]), NpyError> {
    let h = parse_header(bytes, bytes.len() as u64)?;
    let data = bytes.get(h.data_offset..).unwrap_or_default();
    Ok((h, data))
}

/// The float64 values of the data of an NPY file (little-endian).
pub fn values(data: &[u8]) -> Vec<f64> {
    data.chunks_exact(8)
        .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
        .collect()
}

/// A cursor over a header dict's bytes.
struct Cursor<'a> {
    s: &'a [u8],
    i: usize,
}

impl Cursor<'_> {
    fn bad<T>(&self, what: &str) -> Result<T, NpyError> {
        Err(NpyError::BadHeader(format!("{what} at byte {}", self.i)))
    }
    fn skip_ws(&mut self) {
        while matches!(self.s.get(self.i), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }
    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }
    fn eat(&mut self, c: u8) -> bool {
        self.skip_ws();
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }
    fn expect(&mut self, c: u8) -> Result<(), NpyError> {
        if self.eat(c) {
            Ok(())
        } else {
            self.bad(&format!("expected '{}'", c as char))
        }
    }
    /// A Python string literal in single or double quotes, without escapes.
    fn string(&mut self) -> Result<String, NpyError> {
        self.skip_ws();
        let Some(q @ (b'\'' | b'"')) = self.peek() else {
            return self.bad("expected a quoted string");
        };
        let start = self.i + 1;
        let Some(len) = self
            .s
            .get(start..)
            .and_then(|r| r.iter().position(|&c| c == q))
        else {
            return self.bad("unterminated string");
        };
        let text = &self.s[start..start + len];
        if text
            .iter()
            .any(|&c| c == b'\\' || !(0x20..0x7f).contains(&c))
        {
            return self.bad("a string with escapes or non-ASCII characters");
        }
        self.i = start + len + 1;
        Ok(text.iter().map(|&c| c as char).collect())
    }
    fn word(&mut self, w: &str) -> bool {
        self.skip_ws();
        let end = self.i + w.len();
        if self.s.get(self.i..end) == Some(w.as_bytes()) {
            self.i = end;
            true
        } else {
            false
        }
    }
    fn boolean(&mut self) -> Result<bool, NpyError> {
        if self.word("True") {
            Ok(true)
        } else if self.word("False") {
            Ok(false)
        } else {
            self.bad("expected True or False")
        }
    }
    /// A non-negative integer that fits usize.
    fn int(&mut self) -> Result<usize, NpyError> {
        self.skip_ws();
        let start = self.i;
        let mut v: usize = 0;
        while let Some(c @ b'0'..=b'9') = self.peek() {
            v = match v
                .checked_mul(10)
                .and_then(|v| v.checked_add(usize::from(c - b'0')))
            {
                Some(v) => v,
                None => return self.bad("a dimension too large for this machine"),
            };
            self.i += 1;
        }
        if self.i == start {
            return self.bad("expected a non-negative integer");
        }
        Ok(v)
    }
    /// A Python tuple of integers: `()`, `(5,)`, `(5, 6)`, `(5, 6,)`.
    fn shape(&mut self) -> Result<Vec<usize>, NpyError> {
        self.expect(b'(')?;
        let mut dims = Vec::new();
        loop {
            if self.eat(b')') {
                break;
            }
            dims.push(self.int()?);
            if self.eat(b',') {
                continue;
            }
            if dims.len() == 1 {
                // `(5)` is an integer in Python, not a tuple.
                return self.bad("expected ',' after the only dimension");
            }
            self.expect(b')')?;
            break;
        }
        Ok(dims)
    }
}

/// The shape, descr and fortran_order of a header dict
/// `{'descr': ..., 'fortran_order': ..., 'shape': (...), }` (any order,
/// each key once), followed by spaces and a newline only.
fn parse_dict(dict: &[u8]) -> Result<(Vec<usize>, String, bool), NpyError> {
    let mut c = Cursor { s: dict, i: 0 };
    let (mut shape, mut descr, mut fortran) = (None, None, None);
    c.expect(b'{')?;
    loop {
        if c.eat(b'}') {
            break;
        }
        let key = c.string()?;
        c.expect(b':')?;
        let twice = || Err(NpyError::BadHeader(format!("key '{key}' twice")));
        match key.as_str() {
            "descr" => {
                if descr.is_some() {
                    return twice();
                }
                c.skip_ws();
                if !matches!(c.peek(), Some(b'\'' | b'"')) {
                    return Err(NpyError::Dtype(
                        "a structured dtype (not a string)".to_string(),
                    ));
                }
                descr = Some(c.string()?);
            }
            "fortran_order" => {
                if fortran.is_some() {
                    return twice();
                }
                fortran = Some(c.boolean()?);
            }
            "shape" => {
                if shape.is_some() {
                    return twice();
                }
                shape = Some(c.shape()?);
            }
            _ => {
                return Err(NpyError::BadHeader(format!(
                    "unknown key '{key}' (expected descr, fortran_order, shape)"
                )))
            }
        }
        if c.eat(b',') {
            continue;
        }
        c.expect(b'}')?;
        break;
    }
    c.skip_ws();
    if c.i != dict.len() {
        return c.bad("more after the header dict");
    }
    match (shape, descr, fortran) {
        (Some(s), Some(d), Some(f)) => Ok((s, d, f)),
        (None, ..) => Err(NpyError::BadHeader("no 'shape'".into())),
        (_, None, _) => Err(NpyError::BadHeader("no 'descr'".into())),
        _ => Err(NpyError::BadHeader("no 'fortran_order'".into())),
    }
}

/// Check that `path`, the value of `--flag`, names an NPY file (`.npy`, any
/// case): a map is written as NPY whatever the name says, so another
/// extension is refused rather than written with the wrong contents.
///
/// # Errors
/// A [`UsageError`] naming the flag and the allowed extension.
pub fn check_file_name(flag: &str, path: &std::path::Path) -> Result<(), UsageError> {
    let npy = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"));
    if npy {
        Ok(())
    } else {
        Err(UsageError(format!(
            "`{flag}` = {}: a map is written as NPY (with FILE.json beside it): the name must end in .npy",
            path.display()
        )))
    }
}

/// Lower-case hex of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Writes one NPY file of float64: the header on creation, then the data
/// through [`Write`]; [`Writer::finish`] checks that the data has the
/// shape's size and returns the SHA-256 of the whole file.
pub struct Writer<W: Write> {
    out: W,
    hash: Sha256,
    want: u64,
    written: u64,
}

impl<W: Write> Writer<W> {
    /// Write the header of `shape` to `out`.
    ///
    /// # Errors
    /// As [`header`], or an I/O error.
    pub fn new(mut out: W, shape: &[usize]) -> anyhow::Result<Self> {
        let h = header(shape)?;
        out.write_all(&h)?;
        let mut hash = Sha256::new();
        hash.update(&h);
        Ok(Writer {
            out,
            hash,
            want: data_len(shape).unwrap_or(u64::MAX),
            written: 0,
        })
    }

    /// Flush, check the byte count, and return the SHA-256 of the file
    /// (lower-case hex).
    ///
    /// # Errors
    /// An I/O error, or a data size other than the shape's.
    pub fn finish(mut self) -> anyhow::Result<String> {
        self.out.flush()?;
        if self.written != self.want {
            anyhow::bail!(
                "internal error: {} bytes of NPY data written, the shape takes {}",
                self.written,
                self.want
            );
        }
        Ok(hex(&self.hash.finalize()))
    }
}

impl<W: Write> Write for Writer<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.out.write(buf)?;
        self.hash.update(&buf[..n]);
        self.written += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    /// A valid NPY file of `shape` with the values 0, 1, 2, …
    fn file(shape: &[usize]) -> Vec<u8> {
        let mut b = header(shape).unwrap();
        let n = data_len(shape).unwrap() / 8;
        for i in 0..n {
            b.extend_from_slice(&(i as f64).to_le_bytes());
        }
        b
    }

    /// A file with the header dict `dict` (version 1.0, unpadded) and `data`.
    fn with_dict(dict: &str, data: usize) -> Vec<u8> {
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&[1, 0]);
        b.extend_from_slice(&(dict.len() as u16).to_le_bytes());
        b.extend_from_slice(dict.as_bytes());
        b.resize(b.len() + data, 0);
        b
    }

    #[test]
    fn round_trip_and_numpy_layout() {
        for shape in [
            vec![3, 4],
            vec![2, 3, 4],
            vec![5, 6, 30, 2],
            vec![7],
            vec![],
        ] {
            let b = file(&shape);
            let (h, data) = parse(&b).unwrap();
            assert_eq!(h.shape, shape);
            assert_eq!(h.data_offset % 64, 0, "{shape:?}");
            assert_eq!(h.data_len as usize, data.len());
            let v = values(data);
            assert!(v.iter().enumerate().all(|(i, &x)| x == i as f64));
        }
        // NumPy's layout: the dict, spaces, a newline, 64-byte aligned.
        let h = header(&[2, 3]).unwrap();
        let dict = b"{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }";
        assert_eq!(h.len(), 128);
        assert_eq!(&h[..10], b"\x93NUMPY\x01\x00\x76\x00");
        assert_eq!(&h[10..10 + dict.len()], dict);
        assert!(h[10 + dict.len()..127].iter().all(|&c| c == b' '));
        assert_eq!(h[127], b'\n');
    }

    #[test]
    fn numpy_spellings_are_read() {
        // Other key order, double quotes, no trailing comma, 1-d and 0-d.
        let b = with_dict(
            "{\"shape\": (2,3), \"fortran_order\": False, \"descr\": \"<f8\"}\n",
            48,
        );
        assert_eq!(parse(&b).unwrap().0.shape, vec![2, 3]);
        let b = with_dict("{'descr':'<f8','fortran_order':False,'shape':(4,)}", 32);
        assert_eq!(parse(&b).unwrap().0.shape, vec![4]);
        let b = with_dict("{'descr':'<f8','fortran_order':False,'shape':()}", 8);
        assert_eq!(parse(&b).unwrap().0.shape, Vec::<usize>::new());
        // Version 2.0: a four-byte length.
        let dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (1,), }\n";
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&[2, 0]);
        b.extend_from_slice(&(dict.len() as u32).to_le_bytes());
        b.extend_from_slice(dict.as_bytes());
        b.extend_from_slice(&1.5f64.to_le_bytes());
        let (h, data) = parse(&b).unwrap();
        assert_eq!((h.shape, values(data)), (vec![1], vec![1.5]));
    }

    #[test]
    fn each_defect_is_its_error() {
        let good = file(&[2, 3]);
        let mut zero = good.clone();
        zero[8..10].copy_from_slice(&[0, 0]);
        assert_eq!(parse(&zero).unwrap_err(), NpyError::EmptyHeader);
        let mut i4 = good.clone();
        let at = good.windows(3).position(|w| w == b"<f8").unwrap();
        i4[at..at + 3].copy_from_slice(b"<i4");
        assert_eq!(parse(&i4).unwrap_err(), NpyError::Dtype("<i4".into()));
        let mut trailing = good.clone();
        trailing.extend_from_slice(&[0; 8]);
        assert!(matches!(
            parse(&trailing).unwrap_err(),
            NpyError::Trailing {
                extra: 8,
                want: 48,
                ..
            }
        ));
        assert!(matches!(
            parse(&good[..good.len() - 1]).unwrap_err(),
            NpyError::Truncated {
                want: 48,
                have: 47,
                ..
            }
        ));
        // 8 × 2^61 values of 8 bytes: 2^67 bytes, which wraps to 0 in u64.
        let wrap = with_dict(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (8, 2305843009213693952), }",
            0,
        );
        assert_eq!(
            parse(&wrap).unwrap_err(),
            NpyError::Overflow("(8, 2305843009213693952)".into())
        );
        let big = with_dict(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999999999999,), }",
            0,
        );
        assert!(matches!(parse(&big).unwrap_err(), NpyError::BadHeader(_)));
        let fortran = with_dict(
            "{'descr': '<f8', 'fortran_order': True, 'shape': (1,), }",
            8,
        );
        assert_eq!(parse(&fortran).unwrap_err(), NpyError::FortranOrder);
        let mut long = good.clone();
        long[8..10].copy_from_slice(&u16::MAX.to_le_bytes());
        assert!(matches!(
            parse(&long).unwrap_err(),
            NpyError::ShortHeader { need: 65545, .. }
        ));
        let mut v9 = good.clone();
        v9[6] = 9;
        assert_eq!(parse(&v9).unwrap_err(), NpyError::Version(9, 0));
        assert_eq!(parse(b"PK\x03\x04").unwrap_err(), NpyError::NotNpy);
        assert!(matches!(
            parse(b"\x93NUM").unwrap_err(),
            NpyError::ShortHeader { .. }
        ));
        for bad in [
            "{'descr': '<f8', 'fortran_order': False, 'shape': (5), }",
            "{'descr': '<f8', 'fortran_order': False}",
            "{'descr': '<f8', 'descr': '<f8', 'fortran_order': False, 'shape': (1,)}",
            "{'descr': '<f8', 'fortran_order': False, 'shape': (1,), 'x': 1}",
            "{'descr': '<f8', 'fortran_order': False, 'shape': (1,)} junk",
            "{'descr': '<f8', 'fortran_order': False, 'shape': (-1,)}",
        ] {
            assert!(
                matches!(
                    parse(&with_dict(bad, 8)).unwrap_err(),
                    NpyError::BadHeader(_)
                ),
                "{bad}"
            );
        }
        // More dimensions than a version 1.0 header holds: refused, not truncated.
        assert!(matches!(
            header(&[1; 30_000]).unwrap_err(),
            NpyError::HeaderTooLong(_)
        ));
    }

    #[test]
    fn writer_hashes_the_whole_file() {
        let mut buf = Vec::new();
        let mut w = Writer::new(&mut buf, &[2, 2]).unwrap();
        for v in [1.0f64, 2.0, 3.0, 4.0] {
            w.write_all(&v.to_le_bytes()).unwrap();
        }
        let digest = w.finish().unwrap();
        assert_eq!(digest, hex(&Sha256::digest(&buf)));
        assert_eq!(values(parse(&buf).unwrap().1), vec![1.0, 2.0, 3.0, 4.0]);
        let mut short = Vec::new();
        let w = Writer::new(&mut short, &[2, 2]).unwrap();
        assert!(w.finish().is_err());
    }

    /// A change to a valid file.
    #[derive(Debug, Clone)]
    enum Mutation {
        Flip(usize, u8),
        Truncate(usize),
        Append(Vec<u8>),
        HeaderLen(u16),
        Version(u8, u8),
    }

    fn mutation() -> impl Strategy<Value = Mutation> {
        prop_oneof![
            (any::<usize>(), 1u8..=255).prop_map(|(i, x)| Mutation::Flip(i, x)),
            any::<usize>().prop_map(Mutation::Truncate),
            proptest::collection::vec(any::<u8>(), 1..70).prop_map(Mutation::Append),
            any::<u16>().prop_map(Mutation::HeaderLen),
            (any::<u8>(), any::<u8>()).prop_map(|(a, b)| Mutation::Version(a, b)),
        ]
    }

    fn apply(b: &mut Vec<u8>, m: &Mutation) {
        match m {
            Mutation::Flip(i, x) => {
                let n = b.len();
                b[i % n] ^= x;
            }
            Mutation::Truncate(n) => b.truncate(n % b.len()),
            Mutation::Append(more) => b.extend_from_slice(more),
            Mutation::HeaderLen(len) => b[8..10].copy_from_slice(&len.to_le_bytes()),
            Mutation::Version(a, c) => {
                b[6] = *a;
                b[7] = *c;
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// Mutated files: no panic; an error, or a header whose shape and
        /// data size agree with the bytes.
        #[test]
        fn mutated_files_parse_or_fail_cleanly(
            shape in proptest::collection::vec(0usize..6, 0..5),
            muts in proptest::collection::vec(mutation(), 1..4),
        ) {
            let mut b = file(&shape);
            for m in &muts {
                if b.len() < 10 { break; }
                apply(&mut b, m);
            }
            if let Ok((h, data)) = parse(&b) {
                prop_assert_eq!(Some(h.data_len), data_len(&h.shape));
                prop_assert_eq!(data.len() as u64, h.data_len);
                prop_assert_eq!(h.data_offset + data.len(), b.len());
                // The same answer from a prefix, as the merge reads it.
                let head = &b[..b.len().min(PREFIX_LEN)];
                prop_assert_eq!(parse_header(head, b.len() as u64), Ok(h));
            }
        }

        /// Any bytes at all: no panic.
        #[test]
        fn arbitrary_bytes_do_not_panic(b in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = parse(&b);
            let mut m = MAGIC.to_vec();
            m.extend_from_slice(&b);
            let _ = parse(&m);
        }
    }
}
