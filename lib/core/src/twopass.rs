//! An input read twice in bounded memory: pass 1 streams the records (a tool keeps only
//! numbers, on disk), pass 2 reads the same records again to write them out with what
//! pass 1 found (vicon-align, dynamos-segment). A regular file is simply opened again;
//! anything else (standard input, a pipe) is copied record by record to a temporary file
//! during pass 1 ([`crate::temp::TempFile`], removed when dropped). Pass 2 checks that it
//! reads what pass 1 read: a mismatch is [`changed`], never a silent misalignment.

use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::lines::Lines;
use crate::stream::Record;
use crate::temp::TempFile;

/// Where pass 2 reads the records again.
enum Source {
    File(PathBuf),
    Copy(TempFile),
}

impl Source {
    /// The file of pass 2 and its name in messages (`input`, the name of pass 1's input, for
    /// a file read again; the copy's own path otherwise).
    fn file(&self, input: &str) -> (&Path, String) {
        match self {
            Source::File(p) => (p.as_path(), input.to_owned()),
            Source::Copy(f) => (f.path(), f.path().display().to_string()),
        }
    }
}

/// Bytes buffered before a write to the copy.
const CHUNK: usize = 1 << 16;

/// Pass 1: every record given to [`FirstPass::keep`], in order.
pub struct FirstPass {
    source: Source,
    copy: Option<BufWriter<File>>,
    buf: Vec<u8>,
    count_bytes: bool,
    text_bytes: u64,
}

impl FirstPass {
    /// Pass 1 of an input whose path is `reread` when it can be opened again
    /// ([`crate::cli::rereadable`]), else copied to a temporary file named after `prefix`.
    pub fn new(reread: Option<&Path>, prefix: &str) -> Result<FirstPass> {
        let (source, copy) = match reread {
            Some(p) => (Source::File(p.to_owned()), None),
            None => {
                let (f, w) = TempFile::create(prefix)?;
                (Source::Copy(f), Some(w))
            }
        };
        Ok(FirstPass { source, copy, buf: Vec::with_capacity(2 * CHUNK), count_bytes: false, text_bytes: 0 })
    }

    /// Also count the bytes of record text ([`SecondPass::text_bytes`]), for a check of the
    /// whole input at the end of pass 2 (costs a write of each record when not copying).
    pub fn counting_bytes(mut self) -> Self {
        self.count_bytes = true;
        self
    }

    /// Keep `rec` for pass 2: its text to the copy, when there is one.
    pub fn keep(&mut self, rec: &Record) -> Result<()> {
        match &mut self.copy {
            Some(w) => {
                let start = self.buf.len();
                rec.write_to(&mut self.buf);
                self.text_bytes += (self.buf.len() - start - 1) as u64;
                if self.buf.len() >= CHUNK {
                    let io = |e: std::io::Error| Error::io(copy_name(&self.source), &e);
                    w.write_all(&self.buf).map_err(io)?;
                    self.buf.clear();
                }
            }
            None if self.count_bytes => {
                rec.write_to(&mut self.buf);
                self.text_bytes += (self.buf.len() - 1) as u64;
                self.buf.clear();
            }
            None => {}
        }
        Ok(())
    }

    /// The end of pass 1: the copy written out.
    pub fn finish(self) -> Result<SecondPass> {
        let FirstPass { source, copy, buf, text_bytes, .. } = self;
        if let Some(mut w) = copy {
            let io = |e: std::io::Error| Error::io(copy_name(&source), &e);
            w.write_all(&buf).map_err(io)?;
            w.flush().map_err(io)?;
        }
        Ok(SecondPass { source, text_bytes })
    }
}

fn copy_name(s: &Source) -> String {
    s.file("").1
}

/// Pass 2: the records of pass 1 again.
pub struct SecondPass {
    source: Source,
    text_bytes: u64,
}

impl SecondPass {
    /// The lines of the records, trimmed ([`Lines`]); `input` is the name of pass 1's input.
    pub fn lines(&self, input: &str) -> Result<Lines<BufReader<File>>> {
        let (path, name) = self.source.file(input);
        let f = File::open(path).map_err(|e| Error::io(name.clone(), &e))?;
        Ok(Lines::new(BufReader::with_capacity(1 << 16, f), name))
    }

    /// Bytes of record text kept in pass 1 (trimmed lines, without newlines), when counted
    /// ([`FirstPass::counting_bytes`]; 0 otherwise, unless copying).
    pub fn text_bytes(&self) -> u64 {
        self.text_bytes
    }
}

/// The error of a pass 2 that does not read what pass 1 read.
pub fn changed(input: &str) -> Error {
    Error::data_in(input.to_owned(), "the input changed while it was being read")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_copy_gives_the_records_again_with_their_bytes() {
        let mut keep = FirstPass::new(None, "imutraj-twopass-test").unwrap().counting_bytes();
        let lines = [r#"{"t":0,"a":[1,2,3]}"#, r#"{"t":0.5,"b":null}"#];
        for l in lines {
            keep.keep(&Record::parse(l.to_owned()).unwrap()).unwrap();
        }
        let again = keep.finish().unwrap();
        assert_eq!(again.text_bytes(), lines.iter().map(|l| l.len() as u64).sum::<u64>());
        let mut src = again.lines("<stdin>").unwrap();
        for l in lines {
            assert_eq!(src.next_line().unwrap(), Some(l.as_bytes()));
        }
        assert_eq!(src.next_line().unwrap(), None);
        assert!(changed("x").to_string().contains("the input changed"));
    }
}
