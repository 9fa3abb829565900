//! Project chores, run as `cargo xtask ...` (an alias in `.cargo/config.toml`).
//!
//! `cargo xtask fixtures` regenerates the committed USD fixtures in `fixtures/` with
//! Pixar's usd-core, through `fixtures/generate.py`:
//!
//! - a virtual environment is made in `target/xtask-venv` (`python3 -m venv`) and
//!   usd-core ([`USD_CORE`], pinned) is pip-installed into it, only when it is not
//!   there yet;
//! - `--on-demand NAME` (repeatable) also writes `target/fixtures/NAME.usdc`, a scene
//!   too large to commit, for benchmarks, reports and by-hand renders (see [`ON_DEMAND`]):
//!   `fur_large` (200k hairs; `--large` is short for it), `fur_1m` (1M hairs) and `fur_ball_20k` (20k
//!   catmullRom hairs of 6 CVs on a ball that translates and turns 30 degrees in the
//!   shutter, two shadowing lights, 480x360: the measured kind of issue 8), and
//!   `fur_ball_lit` (the same lit as in production: soft key, fill, rect rim). `cargo xtask
//!   report` generates the ones it is asked for when they are missing;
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
//! the release `streak` binary over a fixed set of configurations and writes, into
//! `--out DIR` (default `target/report/`), `DIR/report.md`, `DIR/report.json`,
//! `DIR/images/` (previews side by side, difference images, FLIP maps, plots) and
//! `DIR/runs/` (every run's EXR and stats).
//!
//! `cargo xtask report --baseline REV` (see [`baseline`]) instead builds the `streak` of
//! git revision REV from the repository's history into `target/baseline/<rev>/` (once),
//! runs it and the working tree's binary side by side, alternating them repeat by
//! repeat, and writes `target/report/baseline.md` and `baseline.json`: render and total
//! seconds of both, speedups (baseline / current), PSNR of the current image against
//! the baseline's, counts and per-phase times, for every scene x shading mode (regular,
//! undersampled at the default level and at level 1) x shadows on/off. `--scene PATH`
//! (repeatable), `--shading`, `--level`, `--shadows`, `--render-arg` and `--current-arg`
//! choose what runs; `--quick` makes it small. For issue 8's fur:
//!
//! ```text
//! cargo xtask report --baseline a9d1ee6 --scene target/fixtures/fur_ball_20k.usdc \
//!     --res 480x360 --spp 16 --repeat 3
//! ```

mod baseline;
mod figures;
mod report;

use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

/// The usd-core release the fixtures are generated with.
const USD_CORE: &str = "usd-core==26.11";

/// Fixtures written into `target/fixtures/NAME.usdc` on demand only (too large to
/// commit), with what they are; `fixtures/generate.py` knows the same names.
pub(crate) const ON_DEMAND: [(&str, &str); 4] = [
    ("fur_large", "200k linear hairs of 5 points on a ball (1.6 M triangles), 320x240"),
    ("fur_1m", "1M linear hairs of 6 points on a ball (10 M triangles, the original's production size), 320x240"),
    (
        "fur_ball_20k",
        "20k catmullRom hairs of 6 CVs on a ball translating and turning 30 degrees in the shutter, \
         a DistantLight and a SphereLight (both shadowing), 480x360",
    ),
    (
        "fur_ball_lit",
        "fur_ball_20k lit as in production: a soft key (DistantLight 3 degrees across), a SphereLight fill \
         and a RectLight rim, all shadowing",
    ),
];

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
        /// Also write a large fur fixture (200k hairs) into target/fixtures/ (= `--on-demand fur_large`).
        #[arg(long)]
        large: bool,
        /// Also write the on-demand fixture NAME.usdc into target/fixtures/ (repeatable).
        #[arg(
            long = "on-demand",
            value_name = "NAME",
            value_parser = clap::builder::PossibleValuesParser::new(ON_DEMAND.map(|(name, _)| name))
        )]
        on_demand: Vec<String>,
        /// Regenerate into a temporary folder and fail if the committed fixtures differ.
        #[arg(long)]
        check: bool,
    },
    /// Performance report: runs the release `streak` binary, writes DIR/report.{md,json} and DIR/images/
    /// (DIR: --out, default target/report).
    Report(report::ReportArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Task::Fixtures { large, on_demand, check } => {
            let mut names = on_demand;
            if large {
                names.push("fur_large".to_owned());
            }
            names.sort();
            names.dedup();
            fixtures(&names, check)
        }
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

fn fixtures(on_demand: &[String], check: bool) -> Result<(), String> {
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
    on_demand_args(&mut cmd, &root, on_demand);
    run(&mut cmd)?;

    if !check {
        eprintln!("fixtures written to {}", committed.display());
    }
    for name in on_demand {
        eprintln!("on-demand fixture written to {}", on_demand_path(&root, name).display());
    }
    if !check {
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

/// `generate.py`'s arguments that write the on-demand fixtures `names` into target/fixtures/.
fn on_demand_args(cmd: &mut Command, root: &Path, names: &[String]) {
    if names.is_empty() {
        return;
    }
    cmd.arg("--on-demand-dir").arg(root.join("target").join("fixtures"));
    for name in names {
        cmd.arg("--on-demand").arg(name);
    }
}

/// Where the on-demand fixture `name` (one of [`ON_DEMAND`]) is written.
pub(crate) fn on_demand_path(root: &Path, name: &str) -> PathBuf {
    root.join("target").join("fixtures").join(format!("{name}.usdc"))
}

/// The on-demand fixture `name` (one of [`ON_DEMAND`]), generated when missing: what
/// `cargo xtask fixtures --on-demand NAME` writes, without touching the committed fixtures.
pub(crate) fn on_demand_fixture(root: &Path, name: &str) -> Result<PathBuf, String> {
    let path = on_demand_path(root, name);
    if path.exists() {
        return Ok(path);
    }
    if !ON_DEMAND.iter().any(|(n, _)| *n == name) {
        return Err(format!(
            "{name} is not an on-demand fixture (those are: {})",
            ON_DEMAND.map(|(n, _)| n).join(", ")
        ));
    }
    eprintln!("{} is missing: generating it (as `cargo xtask fixtures --on-demand {name}` does)", path.display());
    let generate = || {
        let python = ensure_venv(root)?;
        let mut cmd = Command::new(&python);
        cmd.arg(root.join("fixtures").join("generate.py"));
        on_demand_args(&mut cmd, root, &[name.to_owned()]);
        run(&mut cmd)
    };
    generate().map_err(|e| {
        format!(
            "{} is missing and could not be generated ({e}); run `cargo xtask fixtures --on-demand {name}`",
            path.display()
        )
    })?;
    Ok(path)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_demand_names_are_the_generators() {
        let script = std::fs::read_to_string(workspace_root().join("fixtures").join("generate.py"))
            .expect("read fixtures/generate.py");
        let table = script.split_once("ON_DEMAND = {").map(|(_, rest)| rest).expect("an ON_DEMAND table");
        let table = table.split_once('}').map_or(table, |(t, _)| t);
        let names: Vec<&str> =
            table.lines().filter_map(|l| l.trim().strip_prefix('"')?.split_once('"')).map(|(n, _)| n).collect();
        assert_eq!(names, ON_DEMAND.map(|(name, _)| name), "xtask and generate.py list different on-demand fixtures");
    }
}
