//! Bounded reading of the canonical files: no record may make a reader hold more than a fixed
//! amount, whatever the file holds (a 2 GB line of a sparse file, a JSON document of
//! gigabytes). The caps are far above anything a recording writes (docs/reliability.md).

use crate::error::{Error, Location, Problem, Result};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

/// The longest line a CSV reader accepts, bytes: a sensors.csv row is under 200.
pub const MAX_LINE: usize = 1 << 20;
/// The largest JSON file read whole (session.json, directions.json), bytes.
pub const MAX_JSON: u64 = 64 << 20;
/// The largest relabel or `--assign` file read, bytes (a million relabel rows fit).
pub const MAX_TABLE: u64 = 256 << 20;

/// A reader that fails, instead of buffering on, once a line runs past `cap` bytes.
pub struct LineCap<R> {
    inner: R,
    run: usize,
    cap: usize,
}

impl<R: Read> Read for LineCap<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let got = &buf[..n];
        self.run = match got.iter().rposition(|&b| b == b'\n') {
            Some(i) => n - i - 1,
            None => self.run + n,
        };
        if self.run > self.cap {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "a line longer than {} bytes (the most a line may hold)",
                    self.cap
                ),
            ));
        }
        Ok(n)
    }
}

/// Opens a CSV file for a reader, with the line cap [`MAX_LINE`].
pub fn open_csv(path: &Path) -> Result<LineCap<BufReader<File>>> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    Ok(LineCap {
        inner: BufReader::with_capacity(1 << 16, file),
        run: 0,
        cap: MAX_LINE,
    })
}

/// Reads a whole text file of at most `max` bytes; a larger one is refused before reading.
pub fn read_text(path: &Path, max: u64) -> Result<String> {
    let len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    if len > max {
        return Err(Error::input(
            Location::file(path),
            Problem::value(
                "its size",
                format!("{len} bytes"),
                format!("at most {max} bytes"),
            ),
            "check that this is the right file",
        ));
    }
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_past_the_cap_fails_the_read() {
        let mut ok = LineCap {
            inner: &b"ab\ncd\nef"[..],
            run: 0,
            cap: 3,
        };
        let mut s = String::new();
        ok.read_to_string(&mut s).unwrap();
        assert_eq!(s, "ab\ncd\nef");
        let long = [b'x'; 10];
        let mut r = LineCap {
            inner: &long[..],
            run: 0,
            cap: 3,
        };
        let e = r.read_to_end(&mut Vec::new()).unwrap_err();
        assert!(e.to_string().contains("longer than 3 bytes"), "{e}");
    }
}
