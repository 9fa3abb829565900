//! `streak submit slurm`: a shot as a Slurm job array.
//!
//! One array task per (frame, tile), its task id selecting both; with tiles, one merge
//! job per frame that depends `afterok` on that frame's tasks. The scripts run the
//! `streak` binary that submitted them (or `--streak-bin`), by absolute path, in the
//! submitting directory, on absolute scene and output paths. Every file streak writes
//! goes through a temporary name renamed into place, so a killed task never leaves a
//! truncated EXR, and `--resume` can trust an output that exists.

use crate::render::{self, RenderArgs};
use clap::{Args, Subcommand};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Debug, Subcommand)]
pub enum Scheduler {
    /// Submit to Slurm with sbatch: a job array of (frame, tile) tasks and a merge job
    /// per frame.
    Slurm(Box<SlurmArgs>),
}

#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// Cut each frame into N tiles (bands of bucket rows), rendered by N tasks and
    /// merged by a job that waits for them.
    #[arg(long, default_value_t = 1)]
    tiles: u32,
    /// Slurm partition (sbatch --partition).
    #[arg(long)]
    partition: Option<String>,
    /// Time limit of each task (sbatch --time), e.g. 30:00 or 1-00:00:00.
    #[arg(long, value_name = "LIMIT")]
    time: Option<String>,
    /// CPUs per task (sbatch --cpus-per-task); streak uses the CPUs it is given.
    #[arg(long)]
    cpus_per_task: Option<u32>,
    /// Job name (default: streak-SCENE).
    #[arg(long)]
    job_name: Option<String>,
    /// The streak binary as the cluster's nodes see it (default: this one).
    #[arg(long, value_name = "PATH")]
    streak_bin: Option<PathBuf>,
    /// Directory of the tasks' logs (default: streak-logs in the submitting directory).
    #[arg(long)]
    log_dir: Option<PathBuf>,
    /// Print the scripts and the sbatch commands instead of submitting.
    #[arg(long)]
    dry_run: bool,
    /// Wait until every job is done; fail, naming the failed tasks, if any failed.
    #[arg(long)]
    wait: bool,
    /// With --wait: seconds between polls of squeue.
    #[arg(long, default_value_t = 5.0)]
    poll: f64,
    /// Skip frames whose output already exists complete.
    #[arg(long)]
    resume: bool,
    #[command(flatten)]
    render: RenderArgs,
}

pub fn run(scheduler: &Scheduler) -> Result<(), String> {
    match scheduler {
        Scheduler::Slurm(args) => slurm(args),
    }
}

/// One task of the array.
#[derive(Debug, Clone, PartialEq)]
struct Task {
    frame: i64,
    /// `(I, N)`, from 1; `None` without tiles.
    tile: Option<(u32, u32)>,
    output: PathBuf,
}

/// What gets submitted: the array script, its tasks, and per frame a merge script
/// with the tasks it waits for.
#[derive(Debug)]
struct Plan {
    array: String,
    tasks: Vec<Task>,
    merges: Vec<(i64, String, std::ops::Range<usize>)>,
    skipped: Vec<i64>,
    /// The frames submitted, each with its whole-frame output.
    outputs: Vec<(i64, PathBuf)>,
    log_dir: PathBuf,
    /// Directories the outputs go to.
    dirs: std::collections::BTreeSet<PathBuf>,
}

fn slurm(args: &SlurmArgs) -> Result<(), String> {
    let cwd = std::env::current_dir().map_err(|e| format!("cannot read the current directory: {e}"))?;
    let streak = match &args.streak_bin {
        Some(path) => absolute(&cwd, path),
        None => std::env::current_exe().map_err(|e| format!("cannot find the streak binary: {e}"))?,
    };
    let plan = plan(args, &cwd, &streak)?;
    if plan.tasks.is_empty() {
        eprintln!("nothing to submit: every frame's output exists (--resume)");
        return Ok(());
    }
    if !plan.skipped.is_empty() {
        eprintln!("--resume: skipping {} complete frames: {}", plan.skipped.len(), list(&plan.skipped));
    }
    if args.dry_run {
        print!("{}", dry_run(&plan));
        return Ok(());
    }
    std::fs::create_dir_all(&plan.log_dir).map_err(|e| format!("{}: {e}", plan.log_dir.display()))?;
    // The tasks write into these; create them once here rather than race in each task.
    for dir in &plan.dirs {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("{}: cannot create the output directory: {e}", dir.display()))?;
    }
    let array = sbatch(&[], &plan.array)?;
    let mut merges = Vec::new();
    for (frame, script, tasks) in &plan.merges {
        let after: Vec<String> = tasks.clone().map(|t| format!("{array}_{t}")).collect();
        let dependency = format!("--dependency=afterok:{}", after.join(":"));
        merges.push((*frame, sbatch(&[&dependency, "--kill-on-invalid-dep=yes"], script)?));
    }
    println!("{array}");
    for (_, id) in &merges {
        println!("{id}");
    }
    eprintln!(
        "submitted job array {array}: {} tasks ({} frames{}); logs in {}",
        plan.tasks.len(),
        plan.tasks.len() / args.tiles as usize,
        if args.tiles > 1 {
            format!(" x {} tiles, merge jobs {}", args.tiles, list(&merges.iter().map(|m| &m.1).collect::<Vec<_>>()))
        } else {
            String::new()
        },
        plan.log_dir.display()
    );
    if args.wait {
        wait(args, &plan, &array, &merges)?;
    }
    Ok(())
}

fn list<T: std::fmt::Display>(items: &[T]) -> String {
    items.iter().map(ToString::to_string).collect::<Vec<_>>().join(" ")
}

fn absolute(cwd: &Path, path: &Path) -> PathBuf {
    if path.is_absolute() { path.to_path_buf() } else { cwd.join(path) }
}

fn plan(args: &SlurmArgs, cwd: &Path, streak: &Path) -> Result<Plan, String> {
    let r = &args.render;
    let Some(range) = r.frames else {
        return Err("submit slurm needs --frames A-B[xSTEP]".into());
    };
    if r.tile.is_some() {
        return Err("submit slurm cuts frames itself: use --tiles N, not --tile".into());
    }
    if args.tiles == 0 {
        return Err("--tiles must be at least 1".into());
    }
    if !(args.poll.is_finite() && args.poll > 0.0) {
        return Err(format!("--poll {} must be a positive number of seconds", args.poll));
    }
    let frames = range.frames();
    for (flag, path) in [("-o", Some(&r.output)), ("--png", r.png.as_ref()), ("--stats", r.stats.as_ref())] {
        if let Some(path) = path
            && frames.len() > 1
            && !render::has_frame_pattern(path)
        {
            return Err(format!("{flag} {}: a shot needs a frame pattern in the name (#### or %04d)", path.display()));
        }
    }
    if let Some(scene) = &r.scene {
        // Fail here, not in a hundred tasks.
        std::fs::metadata(scene).map_err(|e| format!("{}: {e}", scene.display()))?;
    }
    if args.tiles > 1 {
        // The tile count must fit the frame: check it with the frame's resolution.
        let scene =
            render::Source::open(r.scene.as_deref())?.load(Some(frames[0] as f64), r.camera.as_deref(), r.dicing())?;
        let [_, height] = r.res.or(scene.resolution).unwrap_or([640, 480]);
        let rows = height.div_ceil(r.bucket.max(1));
        if args.tiles > rows {
            return Err(format!(
                "--tiles {}: a frame {height} pixels high has {rows} bucket rows, so at most {rows} tiles",
                args.tiles
            ));
        }
    }
    let output = absolute(cwd, &r.output);
    let png = r.png.as_ref().map(|p| absolute(cwd, p));
    let stats = r.stats.as_ref().map(|p| absolute(cwd, p));
    let log_dir = absolute(cwd, args.log_dir.as_deref().unwrap_or(Path::new("streak-logs")));
    let stem = r
        .scene
        .as_ref()
        .and_then(|s| s.file_stem())
        .map_or_else(|| "builtin".to_owned(), |s| s.to_string_lossy().into_owned());
    let name = args.job_name.clone().unwrap_or_else(|| format!("streak-{stem}"));

    let mut skipped = Vec::new();
    let mut todo = Vec::new();
    for &frame in &frames {
        if args.resume && complete(&render::frame_path(&output, frame)) {
            skipped.push(frame);
        } else {
            todo.push(frame);
        }
    }
    let n = args.tiles;
    let tile_path = |frame: i64, i: u32| tile_name(&render::frame_path(&output, frame), i, n);
    let mut tasks = Vec::new();
    for &frame in &todo {
        for i in 1..=n {
            let out = if n > 1 { tile_path(frame, i) } else { render::frame_path(&output, frame) };
            tasks.push(Task { frame, tile: (n > 1).then_some((i, n)), output: out });
        }
    }

    // The options every task passes on, identical for all of them.
    let passed_by_task = ["", "-o", "--png", "--stats", "--frames", "--frame", "--tile", "--quiet"];
    let common: Vec<String> = r
        .to_args()
        .into_iter()
        .filter(|(flag, _)| !passed_by_task.contains(flag))
        .flat_map(|(flag, value)| std::iter::once(flag.to_owned()).chain(value))
        .collect();
    let scene = r.scene.as_ref().map(|s| absolute(cwd, s));
    let header = |job: &str, array: Option<usize>| {
        let mut h = String::from("#!/bin/bash\n");
        let mut line = |s: String| {
            h.push_str("#SBATCH ");
            h.push_str(&s);
            h.push('\n');
        };
        line(format!("--job-name={}", quote(job)));
        line(format!("--chdir={}", quote_path(cwd)));
        match array {
            Some(count) => {
                line(format!("--array=0-{}", count - 1));
                line(format!("--output={}", quote_path(&log_dir.join(format!("{job}-%A_%a.out")))));
            }
            None => line(format!("--output={}", quote_path(&log_dir.join(format!("{job}-%j.out"))))),
        }
        if let Some(p) = &args.partition {
            line(format!("--partition={}", quote(p)));
        }
        if let Some(t) = &args.time {
            line(format!("--time={}", quote(t)));
        }
        if let Some(c) = args.cpus_per_task {
            line(format!("--cpus-per-task={c}"));
        }
        h.push_str("set -euo pipefail\n");
        h
    };

    let mut array = header(&name, Some(tasks.len()));
    let _ = writeln!(array, "# Task k renders frame FRAMES[k / TILES], tile k % TILES + 1.");
    let _ = writeln!(array, "FRAMES=({})", list(&todo));
    let _ = writeln!(array, "TILES={n}");
    let _ = writeln!(array, "frame=${{FRAMES[$((SLURM_ARRAY_TASK_ID / TILES))]}}");
    let _ = writeln!(array, "tile=$((SLURM_ARRAY_TASK_ID % TILES + 1))");
    let mut command = vec![quote_path(streak), "render".to_owned()];
    command.extend(scene.iter().map(|s| quote_path(s)));
    command.push("--frame \"$frame\"".to_owned());
    if n > 1 {
        command.push("--tile \"$tile/$TILES\"".to_owned());
        let pattern = tile_name(&output, 0, n);
        let pattern = pattern.to_string_lossy().replace(".tile0of", ".tile${tile}of");
        command.push(format!("-o {}", quote_with_tile(&pattern)));
        if let Some(s) = &stats {
            let s = tile_name(s, 0, n).to_string_lossy().replace(".tile0of", ".tile${tile}of");
            command.push(format!("--stats {}", quote_with_tile(&s)));
        }
    } else {
        // streak puts the frame into its own #### pattern.
        command.push(format!("-o {}", quote_path(&output)));
        if let Some(p) = &png {
            command.push(format!("--png {}", quote_path(p)));
        }
        if let Some(s) = &stats {
            command.push(format!("--stats {}", quote_path(s)));
        }
    }
    command.push("--quiet".to_owned());
    command.extend(common.iter().map(|a| quote(a)));
    let _ = writeln!(array, "exec {}", command.join(" "));

    let mut merges = Vec::new();
    if n > 1 {
        for (k, &frame) in todo.iter().enumerate() {
            let mut m = header(&format!("{name}-merge-{frame}"), None);
            let tiles: Vec<String> = (1..=n).map(|i| quote_path(&tile_path(frame, i))).collect();
            let mut line = format!(
                "{} merge {} -o {}",
                quote_path(streak),
                tiles.join(" "),
                quote_path(&render::frame_path(&output, frame))
            );
            if let Some(p) = &png {
                let _ = write!(line, " --png {}", quote_path(&render::frame_path(p, frame)));
            }
            let _ = writeln!(m, "{line}");
            let _ = writeln!(m, "rm -f {}", tiles.join(" "));
            let first = k * n as usize;
            merges.push((frame, m, first..first + n as usize));
        }
    }
    let mut dirs = std::collections::BTreeSet::new();
    for &frame in &todo {
        for path in [Some(&output), png.as_ref(), stats.as_ref()].into_iter().flatten() {
            if let Some(parent) = render::frame_path(path, frame).parent() {
                dirs.insert(parent.to_path_buf());
            }
        }
    }
    let outputs = todo.iter().map(|&frame| (frame, render::frame_path(&output, frame))).collect();
    Ok(Plan { array, tasks, merges, skipped, outputs, log_dir, dirs })
}

/// `out.0001.exr` -> `out.0001.tile2of4.exr`: where tile `i` of `n` of a frame goes.
fn tile_name(path: &Path, i: u32, n: u32) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let (stem, ext) = match name.rsplit_once('.') {
        Some((stem, ext)) => (stem.to_owned(), format!(".{ext}")),
        None => (name.clone(), String::new()),
    };
    path.with_file_name(format!("{stem}.tile{i}of{n}{ext}"))
}

/// Whether `path` is a finished whole-frame EXR from streak. Files are renamed into
/// place only when complete, so a readable header with the whole image as its data
/// window means the frame is done.
fn complete(path: &Path) -> bool {
    let Ok(meta) = exr::meta::MetaData::read_from_file(path, false) else { return false };
    meta.headers.len() == 1 && {
        let h = &meta.headers[0];
        h.own_attributes.layer_position == h.shared_attributes.display_window.position
            && h.layer_size == h.shared_attributes.display_window.size
    }
}

/// `s` as one bash word.
fn quote(s: &str) -> String {
    if !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_./=:,+@%".contains(&b)) {
        s.to_owned()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn quote_path(p: &Path) -> String {
    quote(&p.to_string_lossy())
}

/// A bash word of `s` in which `${tile}` stays a variable reference.
fn quote_with_tile(s: &str) -> String {
    s.split("${tile}").map(quote).collect::<Vec<_>>().join("\"${tile}\"")
}

fn dry_run(plan: &Plan) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# sbatch --parsable <<'EOF'   (job array: {} tasks)", plan.tasks.len());
    out.push_str(&plan.array);
    let _ = writeln!(out, "# EOF");
    for (frame, script, tasks) in &plan.merges {
        let after: Vec<String> = tasks.clone().map(|t| format!("ARRAY_{t}")).collect();
        let _ = writeln!(
            out,
            "\n# sbatch --parsable --dependency=afterok:{} --kill-on-invalid-dep=yes <<'EOF'   (merge of frame {frame}; ARRAY: the array's job id)",
            after.join(":")
        );
        out.push_str(script);
        let _ = writeln!(out, "# EOF");
    }
    out
}

/// Submits `script` on sbatch's standard input; the job id.
fn sbatch(options: &[&str], script: &str) -> Result<String, String> {
    use std::io::Write as _;
    let mut child = Command::new("sbatch")
        .arg("--parsable")
        .args(options)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run sbatch ({e}): is Slurm's client installed? --dry-run prints the scripts"))?;
    if let Some(mut stdin) = child.stdin.take() {
        stdin.write_all(script.as_bytes()).map_err(|e| format!("sbatch: {e}"))?;
    }
    let out = child.wait_with_output().map_err(|e| format!("sbatch: {e}"))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Err(format!("sbatch failed: {}", String::from_utf8_lossy(&out.stderr).trim().replace('\n', "; ")));
    }
    // --parsable prints "jobid" or "jobid;cluster".
    let id = stdout.trim().split(';').next().unwrap_or_default().to_owned();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!("sbatch printed '{}', not a job id", stdout.trim()));
    }
    Ok(id)
}

fn run_tool(program: &str, args: &[&str]) -> Result<String, String> {
    let out = Command::new(program).args(args).output().map_err(|e| format!("cannot run {program}: {e}"))?;
    if !out.status.success() {
        return Err(format!("{program} {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Polls squeue until none of the jobs is queued or running, then asks scontrol how
/// each task ended, and checks that every frame's output exists.
fn wait(args: &SlurmArgs, plan: &Plan, array: &str, merges: &[(i64, String)]) -> Result<(), String> {
    let mut ids: Vec<&str> = vec![array];
    ids.extend(merges.iter().map(|(_, id)| id.as_str()));
    let start = Instant::now();
    loop {
        // All active jobs; ours are those whose id (before an array's `_`) is one of ids.
        let queue = run_tool("squeue", &["-h", "-o", "%i %T"])?;
        let active = queue.lines().filter(|l| {
            let id = l.split_whitespace().next().unwrap_or_default();
            ids.contains(&id.split('_').next().unwrap_or_default())
        });
        if active.count() == 0 {
            break;
        }
        std::thread::sleep(Duration::from_secs_f64(args.poll));
    }
    let mut failed = Vec::new();
    let states = job_states(array)?;
    for (k, task) in plan.tasks.iter().enumerate() {
        let what = match task.tile {
            Some((i, n)) => format!("frame {} tile {i}/{n}", task.frame),
            None => format!("frame {}", task.frame),
        };
        match states.get(&Some(k)) {
            Some((state, _)) if state == "COMPLETED" => {}
            Some((state, exit)) => failed.push(format!("{what} (job {array}_{k}): {state}, exit code {exit}")),
            None if task.tile.is_none() && !complete(&task.output) => {
                failed.push(format!("{what} (job {array}_{k}): no state from scontrol and no output"));
            }
            None => {}
        }
    }
    for (frame, id) in merges {
        let states = job_states(id)?;
        match states.get(&None) {
            Some((state, _)) if state == "COMPLETED" => {}
            Some((state, exit)) => failed.push(format!("frame {frame} merge (job {id}): {state}, exit code {exit}")),
            None => {}
        }
    }
    for (frame, path) in &plan.outputs {
        if !complete(path) && !failed.iter().any(|f| f.starts_with(&format!("frame {frame} "))) {
            failed.push(format!("frame {frame}: {} is missing", path.display()));
        }
    }
    if !failed.is_empty() {
        return Err(format!(
            "{} of the shot's jobs failed (logs in {}): {}",
            failed.len(),
            plan.log_dir.display(),
            failed.join("; ")
        ));
    }
    eprintln!("all {} tasks done in {:.1}s", plan.tasks.len() + merges.len(), start.elapsed().as_secs_f64());
    Ok(())
}

/// Per array task (`Some(task id)`) or for a plain job (`None`): JobState and ExitCode,
/// from `scontrol show job ID` (which keeps finished jobs for MinJobAge, 300 s by
/// default; sacct would need slurmdbd).
fn job_states(id: &str) -> Result<std::collections::HashMap<Option<usize>, (String, String)>, String> {
    let text = run_tool("scontrol", &["show", "job", id])?;
    Ok(parse_scontrol(&text))
}

fn parse_scontrol(text: &str) -> std::collections::HashMap<Option<usize>, (String, String)> {
    let mut states = std::collections::HashMap::new();
    for record in text.split("\n\n") {
        let field = |key: &str| {
            record
                .split_whitespace()
                .find_map(|kv| kv.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
                .map(str::to_owned)
        };
        let Some(state) = field("JobState") else { continue };
        let task = field("ArrayTaskId").and_then(|t| t.parse().ok());
        states.insert(task, (state, field("ExitCode").unwrap_or_default()));
    }
    states
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting_keeps_words_whole() {
        assert_eq!(quote("plain/path.exr"), "plain/path.exr");
        assert_eq!(quote("with space"), "'with space'");
        assert_eq!(quote("it's"), r"'it'\''s'");
        assert_eq!(quote(""), "''");
        assert_eq!(quote_with_tile("/a b/f.####.tile${tile}of2.exr"), "'/a b/f.####.tile'\"${tile}\"of2.exr");
    }

    #[test]
    fn tile_names_keep_the_extension() {
        assert_eq!(tile_name(Path::new("/o/f.0003.exr"), 2, 4), PathBuf::from("/o/f.0003.tile2of4.exr"));
        assert_eq!(tile_name(Path::new("f"), 1, 2), PathBuf::from("f.tile1of2"));
    }

    #[test]
    fn scontrol_records_give_each_tasks_state() {
        let text = "JobId=13 ArrayJobId=12 ArrayTaskId=1 JobName=x\n   JobState=FAILED Reason=NonZeroExitCode Dependency=(null)\n   ExitCode=1:0\n\n\
                    JobId=12 ArrayJobId=12 ArrayTaskId=0 JobName=x\n   JobState=COMPLETED Reason=None\n   ExitCode=0:0\n\n";
        let s = parse_scontrol(text);
        assert_eq!(s.get(&Some(1)), Some(&("FAILED".to_owned(), "1:0".to_owned())));
        assert_eq!(s.get(&Some(0)), Some(&("COMPLETED".to_owned(), "0:0".to_owned())));
        let plain = parse_scontrol(
            "JobId=20 JobName=m\n   JobState=CANCELLED Reason=DependencyNeverSatisfied\n   ExitCode=0:0\n",
        );
        assert_eq!(plain.get(&None).map(|s| s.0.as_str()), Some("CANCELLED"));
    }
}
