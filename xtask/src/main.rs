//! Project chores, run as `cargo xtask ...` (an alias in `.cargo/config.toml`).
//!
//! `cargo xtask fixtures` regenerates the committed USD fixtures in `fixtures/` with
//! Pixar's usd-core, through `fixtures/generate.py`:
//!
//! - a virtual environment is made in `target/xtask-venv` (`python3 -m venv`) and
//!   usd-core ([`USD_CORE`], pinned) is pip-installed into it, only when it is not
//!   there yet;
//! - `--large` also writes `target/fixtures/fur_large.usdc` (150k hairs, not
//!   committed: for benchmarks and by-hand renders);
//! - `--check` regenerates into a temporary folder and fails when any committed
//!   fixture differs, is missing, or is left over (a staleness check for CI).
//!
//! With the usd-core version pinned, usd-core writes both `.usda` and `.usdc`
//! byte-for-byte reproducibly (checked: two runs give identical files), so `--check`
//! compares bytes. Should a `.usdc` ever differ in bytes only (another usd-core
//! build), it is compared again as exported `.usda` text, and only a difference
//! there fails the check.
//!
//! `cargo xtask report` is the project's performance report (see [`report`]): it runs
//! the release `streak` binary over a fixed set of configurations and writes
//! `target/report/report.md` and `report.json`.

mod report;

use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

/// The usd-core release the fixtures are generated with.
const USD_CORE: &str = "usd-core==26.11";

#[derive(Debug, Parser)]
#[command(name = "xtask", about = "streak project chores")]
struct Cli {
    #[command(subcommand)]
    command: Task,
}

#[derive(Debug, Subcommand)]
enum Task {
    /// Regenerate the committed USD fixtures in fixtures/ (Python usd-core in a venv).
    Fixtures {
        /// Also write a large fur fixture (150k hairs) into target/fixtures/.
        #[arg(long)]
        large: bool,
        /// Regenerate into a temporary folder and fail if the committed fixtures differ.
        #[arg(long)]
        check: bool,
    },
    /// Performance report: runs the release `streak` binary, writes target/report/report.{md,json}.
    Report(report::ReportArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Task::Fixtures { large, check } => fixtures(large, check),
        Task::Report(args) => report::report(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn workspace_root() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().unwrap_or(manifest).to_path_buf()
}

fn fixtures(large: bool, check: bool) -> Result<(), String> {
    let root = workspace_root();
    let python = ensure_venv(&root)?;
    let script = root.join("fixtures").join("generate.py");
    let committed = root.join("fixtures");
    let out =
        if check { root.join("target").join(format!("xtask-check-{}", std::process::id())) } else { committed.clone() };
    if check {
        remove_dir(&out)?;
    }

    let mut cmd = Command::new(&python);
    cmd.arg(&script).arg("--out").arg(&out);
    if large {
        cmd.arg("--large").arg(root.join("target").join("fixtures"));
    }
    run(&mut cmd)?;

    if !check {
        eprintln!("fixtures written to {}", committed.display());
        if large {
            eprintln!("large fixture written to {}", root.join("target/fixtures/fur_large.usdc").display());
        }
        return Ok(());
    }
    let result = compare(&python, &committed, &out);
    remove_dir(&out)?;
    let stale = result?;
    if stale.is_empty() {
        eprintln!("fixtures are up to date");
        Ok(())
    } else {
        Err(format!("fixtures are stale (run `cargo xtask fixtures` and commit the result):\n  {}", stale.join("\n  ")))
    }
}

/// Writes only `target/fixtures/fur_large.usdc` (what `cargo xtask fixtures --large` adds):
/// the generator's other output goes to a temporary folder that is removed, so the
/// committed fixtures are not touched.
fn large_fixture(root: &Path) -> Result<PathBuf, String> {
    let python = ensure_venv(root)?;
    let tmp = root.join("target").join(format!("xtask-large-{}", std::process::id()));
    let large_dir = root.join("target").join("fixtures");
    let mut cmd = Command::new(&python);
    cmd.arg(root.join("fixtures").join("generate.py")).arg("--out").arg(&tmp).arg("--large").arg(&large_dir);
    let result = run(&mut cmd);
    remove_dir(&tmp)?;
    result?;
    Ok(large_dir.join("fur_large.usdc"))
}

/// The venv's python, with usd-core installed.
fn ensure_venv(root: &Path) -> Result<PathBuf, String> {
    let venv = root.join("target").join("xtask-venv");
    let python = venv.join("bin").join("python");
    if !python.exists() {
        eprintln!("creating {}", venv.display());
        run(Command::new("python3").arg("-m").arg("venv").arg(&venv))?;
    }
    let has_usd =
        Command::new(&python).args(["-c", "import pxr.Usd"]).output().map(|o| o.status.success()).unwrap_or(false);
    if !has_usd {
        eprintln!("installing {USD_CORE} into {}", venv.display());
        run(Command::new(&python).args(["-m", "pip", "install", "--quiet", USD_CORE]))?;
    }
    Ok(python)
}

fn run(cmd: &mut Command) -> Result<(), String> {
    let status = cmd.status().map_err(|e| format!("cannot run {cmd:?}: {e}"))?;
    if status.success() { Ok(()) } else { Err(format!("{cmd:?} failed ({status})")) }
}

fn remove_dir(dir: &Path) -> Result<(), String> {
    match std::fs::remove_dir_all(dir) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(format!("cannot remove {}: {e}", dir.display())),
    }
}

/// Files (relative paths) the generator writes, found under `dir`; hand-written files
/// that live beside them are left out.
fn generated_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|e| format!("cannot list {}: {e}", d.display()))?;
        for entry in entries {
            let entry = entry.map_err(|e| format!("cannot list {}: {e}", d.display()))?;
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if matches!(path.extension().and_then(|e| e.to_str()), Some("usda" | "usdc" | "usdz" | "usd"))
                && let Ok(rel) = path.strip_prefix(dir)
            {
                files.push(rel.to_path_buf());
            }
        }
    }
    files.sort();
    Ok(files)
}

/// Names of committed fixtures that differ from the fresh ones.
fn compare(python: &Path, committed: &Path, fresh: &Path) -> Result<Vec<String>, String> {
    let old = generated_files(committed)?;
    let new = generated_files(fresh)?;
    let mut stale = Vec::new();
    for rel in &new {
        let a = committed.join(rel);
        let b = fresh.join(rel);
        if !a.exists() {
            stale.push(format!("{} is missing", rel.display()));
            continue;
        }
        let bytes_a = std::fs::read(&a).map_err(|e| format!("cannot read {}: {e}", a.display()))?;
        let bytes_b = std::fs::read(&b).map_err(|e| format!("cannot read {}: {e}", b.display()))?;
        if bytes_a == bytes_b {
            continue;
        }
        let is_crate = rel.extension().and_then(|e| e.to_str()) == Some("usdc");
        if is_crate && same_as_text(python, &a, &b) {
            continue;
        }
        stale.push(format!("{} differs", rel.display()));
    }
    for rel in old.iter().filter(|rel| !new.contains(rel)) {
        stale.push(format!("{} is no longer generated", rel.display()));
    }
    Ok(stale)
}

/// True when both crate files open and export to the same `.usda` text.
fn same_as_text(python: &Path, a: &Path, b: &Path) -> bool {
    let export = |p: &Path| {
        Command::new(python)
            .args(["-c", "import sys\nfrom pxr import Sdf\nprint(Sdf.Layer.FindOrOpen(sys.argv[1]).ExportToString())"])
            .arg(p)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| o.stdout)
    };
    match (export(a), export(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}
