//! Small file helpers shared by the readers and writers: every reader goes through
//! [`read_bytes`], which refuses what is not a regular file and bounds what it reads by the
//! file's length and [`crate::MEMORY_BUDGET`].

use std::io::Read;
use std::path::Path;

use crate::error::{IoError, Location, ParseErrorKind, Result};

/// Reads a whole file as UTF-8 text. A byte-order mark and bytes that are not UTF-8 are
/// errors naming their line and byte offset (a text format of this crate is ASCII, and a
/// replaced byte would only resurface as an unexplained bad number).
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = read_bytes(path)?;
    text_from_bytes(bytes, path)
}

/// Checks that `bytes` are UTF-8 without a byte-order mark (see [`read_text`]).
pub fn text_from_bytes(bytes: Vec<u8>, path: &Path) -> Result<String> {
    let parse = |line: usize, kind: ParseErrorKind| IoError::Parse {
        path: path.to_path_buf(),
        location: Location::Line(line),
        matrix: None,
        kind,
    };
    if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
        return Err(parse(1, ParseErrorKind::ByteOrderMark));
    }
    if bytes.starts_with(&[0xFF, 0xFE]) || bytes.starts_with(&[0xFE, 0xFF]) {
        return Err(parse(1, ParseErrorKind::Utf16));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let b = e.as_bytes();
        let line = 1 + b[..at].iter().filter(|&&c| c == b'\n').count();
        parse(
            line,
            ParseErrorKind::NotUtf8 {
                byte: at as u64,
                value: b[at],
            },
        )
    })
}

/// Reads a whole file as bytes: only a regular file (a symbolic link is followed), of at most
/// [`crate::MEMORY_BUDGET`] bytes, and no more than the length it had when opened (a device or
/// a pipe, which has no length and may never end, is refused before any byte is read).
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let fail = |source: std::io::Error| IoError::Read {
        path: path.to_path_buf(),
        source,
    };
    // Looked at before opening: opening a named pipe would wait for a writer.
    let meta = std::fs::metadata(path).map_err(fail)?;
    if !meta.is_file() {
        return Err(fail(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("it is {}, not a regular file", file_kind(&meta)),
        )));
    }
    let file = std::fs::File::open(path).map_err(fail)?;
    let meta = file.metadata().map_err(fail)?;
    if !meta.is_file() {
        return Err(fail(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("it is {}, not a regular file", file_kind(&meta)),
        )));
    }
    let len = meta.len();
    if len > crate::MEMORY_BUDGET as u64 {
        return Err(fail(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "the file holds {len} bytes, more than the {} bytes a reader may load",
                crate::MEMORY_BUDGET
            ),
        )));
    }
    let mut out = Vec::with_capacity(len as usize);
    // A file that grows while it is read (another program writing it) is read up to the
    // length it had.
    file.take(len).read_to_end(&mut out).map_err(fail)?;
    Ok(out)
}

/// What a file that is not a regular one is, for the message.
fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a named pipe (FIFO)";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "a special file"
}

/// Writes a whole file.
pub(crate) fn write_text(path: &Path, text: &str) -> Result<()> {
    write_bytes(path, text.as_bytes())
}

/// Writes a whole file.
pub(crate) fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|source| IoError::Write {
        path: path.to_path_buf(),
        source,
    })
}
