//! A bounds check of a crate (`.usdc`) file's table of contents, run before openusd
//! reads it.
//!
//! openusd 0.6 sizes its buffers from counts stored in the file. A corrupt count (a
//! flipped bit in a size field) can ask for terabytes, and a failed allocation aborts
//! the process: unlike a panic, `catch_unwind` cannot turn that into an error. This
//! walks the structural sections the way openusd's `CrateFile::open` does and checks
//! every count and compressed size it will allocate from against the section that
//! holds it. Then, with the structure known safe, it reads the table of fields with
//! openusd and checks the element count at every array, vector, list-op, dictionary
//! and time-samples value the fields point to (recursively through time samples),
//! which openusd reads lazily during composition. Deliberately nested dictionaries
//! (which recurse on the stack) and layers brought in by reference are not checked.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

const MAGIC: &[u8; 8] = b"PXR-USDC";

/// Most elements a compressed section can hold per byte: LZ4 expands at most ~255x
/// and integer coding needs at least 2 bits per element.
const ELEMENTS_PER_BYTE: u64 = 1024;

/// `Ok` when the file is not a crate file (another format, left to openusd) or its
/// structure is within bounds; `Err(message)` otherwise.
pub(crate) fn check(path: &Path) -> Result<(), String> {
    let mut file = File::open(path).map_err(|e| e.to_string())?;
    let len = file.metadata().map_err(|e| e.to_string())?.len();
    let mut magic = [0u8; 8];
    if len < 32 || file.read_exact(&mut magic).is_err() || &magic != MAGIC {
        return Ok(());
    }
    let mut r = Reader { file: &mut file, pos: 16, end: 32 };
    let toc = r.u64("bootstrap")?;
    if toc.checked_add(8).is_none_or(|end| end > len) {
        return Err(format!("table of contents at byte {toc} is past the end of the {len}-byte file"));
    }
    let mut r = Reader { file: &mut file, pos: toc, end: len };
    let count = r.u64("table of contents")?;
    if !(1..64).contains(&count) {
        return Err(format!("table of contents lists {count} sections"));
    }
    let mut sections = Vec::new();
    for _ in 0..count {
        let mut name = [0u8; 16];
        r.bytes(&mut name, "table of contents")?;
        let start = r.u64("table of contents")?;
        let size = r.u64("table of contents")?;
        let name = String::from_utf8_lossy(name.split(|&b| b == 0).next().unwrap_or(&[])).into_owned();
        if start.checked_add(size).is_none_or(|end| end > len) {
            return Err(format!("{name} section (bytes {start}..+{size}) is past the end of the {len}-byte file"));
        }
        sections.push((name, start, size));
    }
    for (name, start, size) in &sections {
        let (start, size) = (*start, *size);
        let mut s = Reader { file: &mut file, pos: start, end: start + size };
        let bound = size.saturating_mul(ELEMENTS_PER_BYTE).saturating_add(4096);
        let what = format!("{name} section");
        let counted = |s: &mut Reader<'_>| -> Result<u64, String> {
            let n = s.u64(&what)?;
            if n > bound { Err(format!("{what} claims {n} elements in {size} bytes")) } else { Ok(n) }
        };
        match name.as_str() {
            "TOKENS" => {
                counted(&mut s)?;
                counted(&mut s)?;
                s.block(&what)?;
            }
            "STRINGS" => {
                let n = counted(&mut s)?;
                if n.saturating_mul(4) > size.saturating_sub(8) {
                    return Err(format!("{what} claims {n} strings in {size} bytes"));
                }
            }
            "FIELDS" => {
                counted(&mut s)?;
                s.block(&what)?;
                s.block(&what)?;
            }
            "FIELDSETS" => {
                counted(&mut s)?;
                s.block(&what)?;
            }
            "PATHS" => {
                counted(&mut s)?;
                counted(&mut s)?;
                for _ in 0..3 {
                    s.block(&what)?;
                }
            }
            "SPECS" => {
                counted(&mut s)?;
                for _ in 0..3 {
                    s.block(&what)?;
                }
            }
            _ => {}
        }
    }
    check_values(path, len)
}

/// Checks every value the FIELDS table points to.
fn check_values(path: &Path, len: u64) -> Result<(), String> {
    let reader = std::io::BufReader::new(File::open(path).map_err(|e| e.to_string())?);
    let crate_file = openusd::usdc::CrateFile::open(reader).map_err(|e| format!("{e:#}"))?;
    let v = crate_file.version();
    let mut values = Values {
        file: File::open(path).map_err(|e| e.to_string())?,
        len,
        shape_prefix: v < openusd::usdc::version(0, 5, 0),
        wide_counts: v >= openusd::usdc::version(0, 7, 0),
    };
    let mut reps: Vec<u64> = crate_file.fields.iter().map(|f| f.value_rep.0).collect();
    reps.sort_unstable();
    reps.dedup();
    for rep in reps {
        values.rep(rep, 0)?;
    }
    Ok(())
}

struct Values {
    file: File,
    len: u64,
    /// Files before 0.5.0 store a 32-bit shape before each array.
    shape_prefix: bool,
    /// Files from 0.7.0 on store 64-bit array counts.
    wide_counts: bool,
}

impl Values {
    fn read<const N: usize>(&mut self, at: u64) -> Result<[u8; N], String> {
        let mut b = [0u8; N];
        if at.checked_add(N as u64).is_none_or(|e| e > self.len) {
            return Err(format!("a value at byte {at} is past the end of the {}-byte file", self.len));
        }
        self.file.seek(SeekFrom::Start(at)).map_err(|e| e.to_string())?;
        self.file.read_exact(&mut b).map_err(|e| e.to_string())?;
        Ok(b)
    }

    fn u64_at(&mut self, at: u64) -> Result<u64, String> {
        self.read::<8>(at).map(u64::from_le_bytes)
    }

    fn count_at(&mut self, at: u64, bytes_each: u64) -> Result<u64, String> {
        let n = self.u64_at(at)?;
        self.bounded(n, at, bytes_each)
    }

    /// Element counts must fit the file: stored elements take `bytes_each` bytes
    /// (0 for compressed data, allowed the generous [`ELEMENTS_PER_BYTE`]).
    fn bounded(&self, n: u64, at: u64, bytes_each: u64) -> Result<u64, String> {
        let fits = if bytes_each == 0 {
            n <= self.len.saturating_mul(ELEMENTS_PER_BYTE).saturating_add(4096)
        } else {
            n.saturating_mul(bytes_each) <= self.len
        };
        if fits { Ok(n) } else { Err(format!("a value at byte {at} claims {n} elements in a {}-byte file", self.len)) }
    }

    fn rep(&mut self, raw: u64, depth: u32) -> Result<(), String> {
        const INLINED: u64 = 1 << 62;
        const ARRAY: u64 = 1 << 63;
        let payload = raw & ((1 << 48) - 1);
        // openusd tests the array bit before the inlined one: a rep with both set is
        // read as an array at `payload`, so it must be bounded like one.
        if (raw & INLINED != 0 && raw & ARRAY == 0) || payload == 0 || depth > 16 {
            return Ok(());
        }
        if payload >= self.len {
            return Err(format!("a value points to byte {payload}, past the end of the {}-byte file", self.len));
        }
        if raw & ARRAY != 0 {
            let at = if self.shape_prefix { payload + 4 } else { payload };
            let n =
                if self.wide_counts { self.u64_at(at)? } else { u64::from(u32::from_le_bytes(self.read::<4>(at)?)) };
            self.bounded(n, at, 0)?;
            return Ok(());
        }
        match (raw >> 48) & 0xff {
            // PathVector, TokenVector, StringVector: u32 indices; DoubleVector: f64;
            // LayerOffsetVector: two f64.
            40 | 41 | 50 => {
                self.count_at(payload, 4)?;
            }
            48 => {
                self.count_at(payload, 8)?;
            }
            49 => {
                self.count_at(payload, 16)?;
            }
            // Dictionary: (string index, value) entries.
            31 => {
                self.count_at(payload, 12)?;
            }
            // List ops: a header byte, then the first list's count.
            32..=39 | 55 => {
                let [header] = self.read::<1>(payload)?;
                if header & 0b0111_1110 != 0 {
                    self.count_at(payload + 1, 4)?;
                }
            }
            // TimeSamples: a jump to the times' value rep, then a jump to the count
            // and the values' reps.
            46 => {
                let jump = i64::from_le_bytes(self.read::<8>(payload)?);
                let times_at = payload.checked_add_signed(jump).ok_or("time samples jump out of the file")?;
                let times_rep = self.u64_at(times_at)?;
                self.rep(times_rep, depth + 1)?;
                let after = times_at + 8;
                let jump = i64::from_le_bytes(self.read::<8>(after)?);
                let count_at = after.checked_add_signed(jump).ok_or("time samples jump out of the file")?;
                let n = self.count_at(count_at, 8)?;
                for k in 0..n {
                    let rep = self.u64_at(count_at + 8 + 8 * k)?;
                    self.rep(rep, depth + 1)?;
                }
            }
            _ => {}
        }
        Ok(())
    }
}

struct Reader<'a> {
    file: &'a mut File,
    pos: u64,
    end: u64,
}

impl Reader<'_> {
    fn bytes(&mut self, buf: &mut [u8], what: &str) -> Result<(), String> {
        let n = buf.len() as u64;
        if self.pos.checked_add(n).is_none_or(|e| e > self.end) {
            return Err(format!("{what} is truncated"));
        }
        self.file.seek(SeekFrom::Start(self.pos)).map_err(|e| e.to_string())?;
        self.file.read_exact(buf).map_err(|e| format!("{what}: {e}"))?;
        self.pos += n;
        Ok(())
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        let mut b = [0u8; 8];
        self.bytes(&mut b, what)?;
        Ok(u64::from_le_bytes(b))
    }

    /// A compressed block: a byte count and that many bytes, inside the section.
    fn block(&mut self, what: &str) -> Result<(), String> {
        let n = self.u64(what)?;
        match self.pos.checked_add(n) {
            Some(e) if e <= self.end => {
                self.pos = e;
                Ok(())
            }
            _ => Err(format!("{what}: a {n}-byte compressed block overruns the section")),
        }
    }
}
