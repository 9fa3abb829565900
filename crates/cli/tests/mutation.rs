//! Bad input never takes the process down: a few hundred mutated `.usdc` and `.usda`
//! layers, each read by `streak info` in its own process under a time limit. Every
//! one must load, or fail with one line naming the file: no panic, no abort (a
//! signal, as a failed allocation raises), no hang.
//!
//! The crate files are the committed text fixtures written as `.usdc` by openusd's
//! own writer (small layers, so that a mutation often lands in a structural section),
//! plus the committed `fur.usdc`; the mutations are deterministic (a hash of the case
//! number), so a failure names a case that reproduces.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::*;

/// Per case; a load of these small layers takes milliseconds.
const TIME_LIMIT: Duration = Duration::from_secs(20);
const CASES_PER_LAYER: u64 = 40;

fn mix(mut x: u64) -> u64 {
    // splitmix64's finalizer.
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Mutation `case` of a crate file: bytes flipped, a count replaced by a huge one, a
/// run of 0xff, or a cut, mostly in the structural sections near the end.
fn mutate_binary(original: &[u8], case: u64) -> Vec<u8> {
    let mut bytes = original.to_vec();
    let n = bytes.len() as u64;
    let r = |d: u64| mix(case.wrapping_mul(31).wrapping_add(d));
    // Three cases in four land in the last third (tokens, fields, specs, TOC).
    let at = if r(0) % 4 == 0 { r(1) % n } else { n - 1 - r(1) % (n / 3).max(1) } as usize;
    match r(2) % 5 {
        0 => bytes[at] ^= 1 << (r(3) % 8),
        1 => {
            let big = (r(4) | 1 << 40).to_le_bytes();
            let at = at & !7;
            for (k, b) in big.iter().enumerate() {
                if let Some(slot) = bytes.get_mut(at + k) {
                    *slot = *b;
                }
            }
        }
        2 => {
            for slot in bytes.iter_mut().skip(at).take(1 + (r(5) % 16) as usize) {
                *slot = 0xff;
            }
        }
        3 => bytes.truncate(at),
        _ => {
            // A 32-bit count made enormous.
            let at = at & !3;
            for (k, b) in (0x7fff_0000u32 | (r(6) as u32 & 0xffff)).to_le_bytes().iter().enumerate() {
                if let Some(slot) = bytes.get_mut(at + k) {
                    *slot = *b;
                }
            }
        }
    }
    bytes
}

/// Mutation `case` of a text layer: a cut, a deleted span, a number made huge or
/// negative, a duplicated line, or a stray bracket or quote.
fn mutate_text(original: &str, case: u64) -> String {
    let r = |d: u64| mix(case.wrapping_mul(17).wrapping_add(d));
    let chars: Vec<char> = original.chars().collect();
    let n = chars.len() as u64;
    let at = (r(0) % n) as usize;
    let mut out: Vec<char> = chars.clone();
    match r(1) % 6 {
        0 => out.truncate(at),
        1 => {
            let end = (at + 1 + (r(2) % 40) as usize).min(out.len());
            out.drain(at..end);
        }
        2 => {
            // The next number from `at` on becomes huge, negative or not a number.
            if let Some(start) = (at..out.len()).find(|&i| out[i].is_ascii_digit()) {
                let end = (start..out.len()).find(|&i| !out[i].is_ascii_digit()).unwrap_or(out.len());
                let replacement = ["99999999999", "-7", "1e308", "nan", "4294967296"][(r(3) % 5) as usize];
                out.splice(start..end, replacement.chars());
            }
        }
        3 => {
            let line_start = chars[..at].iter().rposition(|&c| c == '\n').map_or(0, |i| i + 1);
            let line_end = chars[at..].iter().position(|&c| c == '\n').map_or(chars.len(), |i| at + i + 1);
            let line: Vec<char> = chars[line_start..line_end].to_vec();
            out.splice(line_end..line_end, line);
        }
        4 => out.insert(at, ['{', '}', '[', ']', '(', ')', '"', '<', '@', ';'][(r(4) % 10) as usize]),
        _ => {
            // Indices past the end: a large index into any int array.
            if let Some(start) = (at..out.len()).find(|&i| out[i] == '[') {
                out.splice(start + 1..start + 1, "2147483647, ".chars());
            }
        }
    }
    out.into_iter().collect()
}

/// Runs `streak info` on `path` and checks the contract; returns whether it loaded.
fn check(dir: &Path, path: &Path, case: &str) -> bool {
    let mut child = Command::new(STREAK)
        .arg("info")
        .arg(path)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run the streak binary");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for streak") {
            break status;
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{case}: streak info hung for more than {TIME_LIMIT:?} ({})", path.display());
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let mut stderr = String::new();
    if let Some(mut pipe) = child.stderr.take() {
        use std::io::Read;
        pipe.read_to_string(&mut stderr).expect("read stderr");
    }
    let code = status.code();
    assert!(code.is_some(), "{case}: streak was killed by a signal (an abort?): {status:?}\n{stderr}");
    if code == Some(0) {
        return true;
    }
    assert_ne!(code, Some(101), "{case}: panicked\n{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{case}: stderr is not one line:\n{stderr}");
    assert!(stderr.starts_with("streak: error: ") && !stderr.contains("panicked"), "{case}: {stderr}");
    assert!(stderr.contains(&path.display().to_string()), "{case}: the error does not name the file: {stderr}");
    false
}

#[test]
fn hundreds_of_mutated_layers_load_or_fail_with_one_line() {
    let dir = TempDir::new("mutation");
    let text_layers = ["triangle.usda", "features.usda", "velocities.usda", "spin_rotate.usda", "z_up.usda"];
    // Crate versions of the text fixtures, written by openusd.
    let mut binary_layers: Vec<(String, Vec<u8>)> = Vec::new();
    for name in text_layers {
        let stage = openusd::usd::Stage::open(fixture(name).to_str().expect("UTF-8 path")).expect("fixture opens");
        let out = dir.join(&name.replace(".usda", ".usdc"));
        stage.root_layer().export(out.to_str().expect("UTF-8 path")).expect("openusd writes usdc");
        let bytes = std::fs::read(&out).expect("read back");
        assert_eq!(&bytes[..8], b"PXR-USDC");
        binary_layers.push((name.replace(".usda", ".usdc"), bytes));
    }
    binary_layers.push(("fur.usdc".into(), std::fs::read(fixture("fur.usdc")).expect("fur.usdc")));

    let start = Instant::now();
    let (mut cases, mut loaded) = (0u64, 0u64);
    for (k, (name, original)) in binary_layers.iter().enumerate() {
        // Fewer cases of the big file: each costs a full read.
        let count = if name == "fur.usdc" { CASES_PER_LAYER / 4 } else { CASES_PER_LAYER };
        for c in 0..count {
            let case = (k as u64) << 32 | c;
            let path = dir.join(&format!("m{case}.usdc"));
            std::fs::write(&path, mutate_binary(original, case)).expect("write");
            loaded += u64::from(check(&dir.0, &path, &format!("{name} case {case}")));
            cases += 1;
            std::fs::remove_file(&path).ok();
        }
    }
    for (k, name) in text_layers.iter().enumerate() {
        let original = std::fs::read_to_string(fixture(name)).expect("fixture");
        for c in 0..CASES_PER_LAYER {
            let case = (k as u64 + 100) << 32 | c;
            let path = dir.join(&format!("m{case}.usda"));
            std::fs::write(&path, mutate_text(&original, case)).expect("write");
            loaded += u64::from(check(&dir.0, &path, &format!("{name} case {case}")));
            cases += 1;
            std::fs::remove_file(&path).ok();
        }
    }
    eprintln!(
        "{cases} mutated layers in {:.1} s: {loaded} loaded, the rest failed cleanly",
        start.elapsed().as_secs_f64()
    );
    assert!(cases >= 300);
    // Both outcomes occur: the mutations are neither all harmless nor all fatal.
    assert!(loaded > 0 && loaded < cases, "{loaded} of {cases} loaded");
}
