//! Shots: sequences, tiles that merge exactly, and the Slurm scripts, run without
//! Slurm (the live cluster test is `.ci/slurm-live`).

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

const SMALL: [&str; 4] = ["--res", "96x72", "--spp", "4"];

fn render(dir: &TempDir, extra: &[&str]) {
    let scene = fixture("features.usda");
    let mut args = vec!["render".to_owned(), scene.display().to_string(), "--quiet".into()];
    args.extend(SMALL.iter().map(|s| (*s).to_owned()));
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    assert_success(&streak(&dir.0, &args));
}

fn bytes(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_sequence_frame_is_the_same_file_as_the_frame_rendered_alone() {
    let dir = TempDir::new("sequence");
    render(&dir, &["--frames", "1-5x2", "-o", "seq.####.exr", "--png", "seq.%03d.png", "--stats", "seq.#.json"]);
    for frame in [1, 3, 5] {
        render(&dir, &["--frame", &frame.to_string(), "-o", "alone.exr", "--png", "alone.png"]);
        assert!(bytes(&dir.join(&format!("seq.{frame:04}.exr"))) == bytes(&dir.join("alone.exr")), "frame {frame}");
        assert!(bytes(&dir.join(&format!("seq.{frame:03}.png"))) == bytes(&dir.join("alone.png")), "frame {frame}");
        let stats = std::fs::read_to_string(dir.join(&format!("seq.{frame}.json"))).expect("stats per frame");
        assert!(stats.contains("\"resolution\""), "{stats}");
    }
    for absent in ["seq.0002.exr", "seq.0004.exr", "seq.0006.exr"] {
        assert!(!dir.join(absent).exists(), "{absent} is not in 1-5x2");
    }
    // Frames differ (the scene moves), so the files above are not trivially equal.
    assert!(bytes(&dir.join("seq.0001.exr")) != bytes(&dir.join("seq.0003.exr")));
    assert!(
        std::fs::read_dir(&dir.0).expect("dir").all(|e| !e
            .expect("entry")
            .file_name()
            .to_string_lossy()
            .contains("partial"))
    );
}

#[test]
fn a_sequence_needs_a_frame_pattern_and_a_valid_range() {
    let dir = TempDir::new("sequence-errors");
    let scene = fixture("features.usda");
    let scene = scene.to_str().expect("utf-8");
    let out = streak(&dir.0, ["render", scene, "--frames", "1-3", "-o", "plain.exr"]);
    assert_one_line_errors(&out, &["plain.exr", "frame pattern"]);
    for bad in ["3-1", "1-3x0", "a-b", "1-"] {
        let out = streak(&dir.0, ["render", scene, "--frames", bad, "-o", "f.####.exr"]);
        assert_one_line_error(&out, bad);
    }
    let out = streak(&dir.0, ["render", scene, "--frames", "1-3", "--frame", "2", "-o", "f.####.exr"]);
    assert_one_line_error(&out, "--frame");
    // One frame needs no pattern; a pattern with --frame takes the frame's number.
    render(&dir, &["--frames", "2-2", "-o", "two.exr"]);
    render(&dir, &["--frame", "2", "-o", "f.####.exr"]);
    assert!(bytes(&dir.join("two.exr")) == bytes(&dir.join("f.0002.exr")));
}

#[test]
fn tiles_merge_into_the_same_file_as_the_whole_frame() {
    let dir = TempDir::new("tiles");
    // A wide filter: its margin crosses every seam. Regular shading and undersampled.
    for shading in ["regular", "undersampled"] {
        let common =
            ["--frame", "2", "--bucket", "16", "--filter", "gaussian", "--filter-radius", "2", "--shading", shading];
        let mut whole = common.to_vec();
        whole.extend(["-o", "whole.exr", "--png", "whole.png"]);
        render(&dir, &whole);
        for n in [2, 3] {
            let mut tiles = Vec::new();
            for i in (1..=n).rev() {
                let name = format!("t{i}of{n}.exr");
                let tile = format!("{i}/{n}");
                let mut args = common.to_vec();
                args.extend(["--tile", &tile, "-o", &name]);
                render(&dir, &args);
                tiles.push(name);
            }
            let mut args = vec!["merge".to_owned()];
            args.extend(tiles.iter().cloned());
            args.extend(["-o".into(), "merged.exr".into(), "--png".into(), "merged.png".into()]);
            assert_success(&streak(&dir.0, &args));
            assert!(bytes(&dir.join("merged.exr")) == bytes(&dir.join("whole.exr")), "{shading}, {n} tiles: EXR");
            assert!(bytes(&dir.join("merged.png")) == bytes(&dir.join("whole.png")), "{shading}, {n} tiles: PNG");
            assert!(
                bytes(&dir.join(&tiles[0])).len() < bytes(&dir.join("whole.exr")).len(),
                "a tile holds its part only"
            );
        }
    }
}

#[test]
fn merge_refuses_missing_doubled_and_mismatched_tiles() {
    let dir = TempDir::new("merge-errors");
    render(&dir, &["--frame", "2", "--tile", "1/3", "-o", "a1.exr"]);
    render(&dir, &["--frame", "2", "--tile", "2/3", "-o", "a2.exr"]);
    render(&dir, &["--frame", "2", "--tile", "3/3", "-o", "a3.exr"]);
    render(&dir, &["--frame", "3", "--tile", "2/3", "-o", "frame3.exr"]);
    render(&dir, &["--frame", "2", "--tile", "2/2", "-o", "half.exr"]);
    render(&dir, &["--frame", "2", "-o", "whole.exr"]);
    let merge = |tiles: &[&str]| {
        let mut args = vec!["merge"];
        args.extend(tiles);
        args.extend(["-o", "out.exr"]);
        streak(&dir.0, args)
    };
    assert_one_line_errors(&merge(&["a1.exr", "a3.exr"]), &["missing tiles 2/3"]);
    assert_one_line_errors(&merge(&["a1.exr", "a2.exr", "a2.exr", "a3.exr"]), &["a2.exr", "given twice"]);
    assert_one_line_errors(
        &merge(&["a1.exr", "frame3.exr", "a3.exr"]),
        &["frame3.exr", "another render", "frame=3 vs frame=2"],
    );
    assert_one_line_errors(&merge(&["a1.exr", "half.exr", "a3.exr"]), &["half.exr", "tile 2/2"]);
    assert_one_line_errors(&merge(&["a1.exr", "whole.exr"]), &["whole.exr", "not a tile"]);
    assert_one_line_errors(&merge(&["a1.exr", "nothere.exr"]), &["nothere.exr"]);
    std::fs::write(dir.join("junk.exr"), b"not an exr").expect("write");
    assert_one_line_errors(&merge(&["junk.exr"]), &["junk.exr"]);
    assert!(!dir.join("out.exr").exists(), "a refused merge writes nothing");
    let rows = streak(
        &dir.0,
        ["render", fixture("features.usda").to_str().expect("utf-8"), "--res", "96x72", "--tile", "4/4"],
    );
    assert_one_line_errors(&rows, &["at most 3 tiles"]);
}

/// The scripts `--dry-run` prints: (sbatch options, script) pairs.
fn scripts(dry_run: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut lines = dry_run.lines();
    while let Some(line) = lines.next() {
        if let Some(command) = line.strip_prefix("# sbatch ") {
            let script: Vec<&str> = lines.by_ref().take_while(|l| *l != "# EOF").collect();
            out.push((command.to_owned(), script.join("\n") + "\n"));
        }
    }
    out
}

#[test]
fn slurm_scripts_render_the_shot_exactly_when_run_as_slurm_would() {
    // No Slurm here: run the printed scripts with bash, as sbatch would, one array
    // task at a time, then the merges; the frames must be the local renders' bytes.
    let dir = TempDir::new("slurm-dry-run");
    let scene = fixture("features.usda");
    let scene = scene.to_str().expect("utf-8");
    // The shot: 3 frames of 2 tiles, into shot/, with `extra` options.
    let shot = |extra: &[&str]| {
        let mut args = vec!["submit", "slurm", scene, "--frames", "1-3", "--tiles", "2", "-o", "shot/f.####.exr"];
        args.extend(["--res", "96x72"]);
        args.extend(extra);
        streak(&dir.0, args)
    };
    let out = shot(&[
        "--png",
        "shot/f.####.png",
        "--spp",
        "4",
        "--shading",
        "regular",
        "--partition",
        "render",
        "--time",
        "10:00",
        "--dry-run",
    ]);
    assert_success(&out);
    let printed = text(&out.stdout);
    let jobs = scripts(&printed);
    assert_eq!(jobs.len(), 4, "one array and a merge per frame:\n{printed}");
    let (array_command, array) = &jobs[0];
    assert!(array_command.starts_with("--parsable"), "{array_command}");
    for needle in
        ["#SBATCH --array=0-5", "#SBATCH --partition=render", "#SBATCH --time=10:00", "FRAMES=(1 2 3)", "TILES=2"]
    {
        assert!(array.contains(needle), "{needle} not in\n{array}");
    }
    assert!(
        array.contains(&format!("exec {} render", STREAK)),
        "the script runs this binary by absolute path:\n{array}"
    );
    assert!(array.contains(&format!("#SBATCH --chdir={}", dir.0.display())), "{array}");
    assert!(array.contains("--shading regular") && array.contains("--spp 4"), "render options are passed on:\n{array}");
    for (k, (command, merge)) in jobs[1..].iter().enumerate() {
        let deps = format!("--dependency=afterok:ARRAY_{}:ARRAY_{} --kill-on-invalid-dep=yes", 2 * k, 2 * k + 1);
        assert!(command.contains(&deps), "merge of frame {}: {command}", k + 1);
        assert!(merge.contains(" merge "), "{merge}");
    }
    std::fs::create_dir_all(dir.join("shot")).expect("mkdir");
    let bash = |script: &str, task: Option<usize>| {
        let mut c = Command::new("bash");
        c.arg("-c").arg(script).current_dir(&dir.0);
        if let Some(t) = task {
            c.env("SLURM_ARRAY_TASK_ID", t.to_string());
        }
        let out = c.output().expect("run bash");
        assert_success(&out);
    };
    for task in 0..6 {
        bash(array, Some(task));
    }
    assert!(dir.join("shot/f.0002.tile2of2.exr").exists());
    for (_, merge) in &jobs[1..] {
        bash(merge, None);
    }
    assert!(!dir.join("shot/f.0002.tile2of2.exr").exists(), "a merge removes its tiles");
    for frame in 1..=3 {
        let f = frame.to_string();
        render(&dir, &["--frame", &f, "--shading", "regular", "-o", "local.exr", "--png", "local.png"]);
        assert!(bytes(&dir.join(&format!("shot/f.{frame:04}.exr"))) == bytes(&dir.join("local.exr")), "frame {frame}");
        assert!(bytes(&dir.join(&format!("shot/f.{frame:04}.png"))) == bytes(&dir.join("local.png")), "frame {frame}");
    }

    // --resume: frames whose output exists complete are not submitted again.
    std::fs::remove_file(dir.join("shot/f.0002.exr")).expect("rm");
    let out = shot(&["--resume", "--dry-run"]);
    assert_success(&out);
    let resumed = scripts(&text(&out.stdout));
    assert_eq!(resumed.len(), 2, "{}", text(&out.stdout));
    assert!(resumed[0].1.contains("FRAMES=(2)") && resumed[0].1.contains("--array=0-1"), "{}", resumed[0].1);
    assert!(text(&out.stderr).contains("skipping 2 complete frames: 1 3"), "{}", text(&out.stderr));
}

#[test]
fn submit_checks_its_arguments_before_submitting() {
    let dir = TempDir::new("slurm-errors");
    let scene = fixture("features.usda");
    let scene = scene.to_str().expect("utf-8");
    let run = |extra: &[&str]| {
        let mut args = vec!["submit", "slurm", scene, "--dry-run"];
        args.extend(extra);
        streak(&dir.0, args)
    };
    assert_one_line_error(&run(&["-o", "f.####.exr"]), "--frames");
    assert_one_line_errors(&run(&["--frames", "1-3", "-o", "plain.exr"]), &["plain.exr", "frame pattern"]);
    assert_one_line_errors(&run(&["--frames", "1-3", "-o", "f.####.exr", "--tile", "1/2"]), &["--tiles"]);
    assert_one_line_errors(
        &run(&["--frames", "1-3", "-o", "f.####.exr", "--res", "96x72", "--tiles", "9"]),
        &["at most 3 tiles"],
    );
    let missing =
        streak(&dir.0, ["submit", "slurm", "nothere.usda", "--frames", "1-2", "-o", "f.####.exr", "--dry-run"]);
    assert_one_line_error(&missing, "nothere.usda");
}
