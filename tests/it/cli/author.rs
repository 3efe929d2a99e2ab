//! Authoring from the command line (issue 13): `new`, `edit`, `schema`,
//! `completions`, the diagnostics people act on, and an example on every `--help`.

use std::path::{Path, PathBuf};

use crate::util::{animaudio, sine_loop, write_mono, TempDir};

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> (bool, String, String) {
    let o = animaudio(args);
    (o.status.success(), text(&o.stdout), text(&o.stderr))
}

/// The car engine behaviour copied into `dir`, its bank made absolute.
fn engine_copy(dir: &TempDir) -> (PathBuf, String) {
    let src = std::fs::read_to_string(root().join("behaviors/car_engine.toml")).unwrap();
    let bank = root().join("samples/car_engine");
    let src = src.replace(
        "bank = \"../samples/car_engine\"",
        &format!("bank = {:?}", bank.to_str().unwrap()),
    );
    let path = dir.path("car_engine.toml");
    std::fs::write(&path, &src).unwrap();
    (path, src)
}

/// `animaudio new crossfader hum --clips CLIPS --dir OUT`.
fn new_hum(clips: &Path, out: &Path) -> (bool, String, String) {
    run(&[
        "new",
        "crossfader",
        "hum",
        "--clips",
        clips.to_str().unwrap(),
        "--dir",
        out.to_str().unwrap(),
    ])
}

/// A mono WAV with a `smpl` chunk looping frames `start..end`.
fn write_looped(path: &Path, frames: usize, start: u32, end: u32) {
    write_mono(path, &sine_loop(frames, 40, 0.5), 48_000);
    let mut bytes = std::fs::read(path).unwrap();
    let mut body = Vec::new();
    for v in [
        0u32,
        0,
        20_833,
        60,
        0,
        0,
        0,
        1,
        0,
        0,
        0,
        start,
        end - 1,
        0,
        0,
    ] {
        body.extend_from_slice(&v.to_le_bytes());
    }
    bytes.extend_from_slice(b"smpl");
    bytes.extend_from_slice(&(body.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&body);
    let riff = (bytes.len() - 8) as u32;
    bytes[4..8].copy_from_slice(&riff.to_le_bytes());
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn new_crossfader_reads_keys_sets_and_loops_from_the_clips() {
    let dir = TempDir::new("author-new-xf");
    let clips = dir.path("clips");
    std::fs::create_dir_all(&clips).unwrap();
    for (name, k) in [
        ("hum_on_1000", 0),
        ("hum_on_2000", 1),
        ("hum_off_1000", 2),
        ("hum_off_2000", 3),
    ] {
        write_looped(&clips.join(format!("{name}.wav")), 4800, 100 + k, 4700);
    }
    let out = dir.path("behaviors");
    let (ok, _, err) = new_hum(&clips, &out);
    assert!(ok, "{err}");
    let file = out.join("hum.toml");
    let t = std::fs::read_to_string(&file).unwrap();
    assert!(t.contains("# "), "commented:\n{t}");
    assert_eq!(t.matches("[[crossfader.layer]]").count(), 4, "{t}");
    assert!(
        t.contains("clip = \"hum_on_2000\"\nkey = 2000.0\nset = \"on\""),
        "{t}"
    );
    assert!(t.contains("sets = { off = 0.0, on = 1.0 }"), "{t}");
    assert!(
        t.contains("loop = [101, 4700]"),
        "the smpl loop is read:\n{t}"
    );
    assert!(t.contains("bank = \"../clips\""), "{t}");
    // It validates and renders at once.
    let (ok, _, err) = run(&["validate", file.to_str().unwrap()]);
    assert!(ok, "{err}");
    let wav = dir.path("hum.wav");
    let (ok, _, err) = run(&[
        "render",
        file.to_str().unwrap(),
        "-o",
        wav.to_str().unwrap(),
        "--seconds",
        "0.5",
        "--param",
        "intensity=1000..2000",
    ]);
    assert!(ok, "{err}");
    // A second `new` refuses to overwrite.
    let (ok, _, err) = new_hum(&clips, &out);
    assert!(!ok && err.contains("already exists"), "{err}");
}

/// `new` reads one level of subfolders too (as its documentation says), and one keyed
/// clip gives the driving parameter an octave either side of its key (a range of
/// one value would leave nothing to drive).
#[test]
fn new_crossfader_reads_a_subfolder_and_spans_a_single_key() {
    let dir = TempDir::new("author-new-sub");
    let clips = dir.path("clips");
    std::fs::create_dir_all(clips.join("on")).unwrap();
    write_looped(&clips.join("on").join("hum_3000.wav"), 4800, 100, 4700);
    let out = dir.path("behaviors");
    let (ok, _, err) = new_hum(&clips, &out);
    assert!(ok, "{err}");
    let t = std::fs::read_to_string(out.join("hum.toml")).unwrap();
    assert_eq!(t.matches("[[crossfader.layer]]").count(), 1, "{t}");
    assert!(t.contains("key = 3000.0"), "{t}");
    assert!(t.contains("min = 1500.0\nmax = 6000.0\n"), "{t}");
}

#[test]
fn new_particle_behaviours_from_the_footsteps_validate_and_render() {
    let dir = TempDir::new("author-new-particles");
    let clips = root().join("samples/footsteps");
    for (kind, trigger) in [("cycle", None), ("burst", Some("0.1")), ("flow", None)] {
        let (ok, _, err) = run(&[
            "new",
            kind,
            "x",
            "--clips",
            clips.to_str().unwrap(),
            "--dir",
            dir.0.to_str().unwrap(),
            "--force",
        ]);
        assert!(ok, "{kind}: {err}");
        let file = dir.path("x.toml");
        let t = std::fs::read_to_string(&file).unwrap();
        if kind == "cycle" {
            // gravel_03.wav → switch value `gravel`.
            assert!(
                t.contains("values = [\"gravel\", \"metal\", \"sand\", \"wood\"]"),
                "{t}"
            );
            assert!(t.contains("value = \"gravel\""), "{t}");
        }
        let wav = dir.path("x.wav");
        let mut args = vec![
            "render",
            file.to_str().unwrap(),
            "-o",
            wav.to_str().unwrap(),
            "--seconds",
            "1",
        ];
        if let Some(t) = trigger {
            args.extend(["--trigger", t]);
        }
        let (ok, _, err) = run(&args);
        assert!(ok, "{kind}: {err}\n{t}");
    }
}

/// A burst from clips named for their roles: `body_*` is the body and `tail_*` the
/// tail even when the body group is the largest (the largest group used to become
/// the particle pool, whatever its name), and the rest are the particles.
#[test]
fn new_burst_gives_clips_named_body_and_tail_those_roles() {
    let dir = TempDir::new("author-new-roles");
    let clips = dir.path("clips");
    std::fs::create_dir_all(&clips).unwrap();
    for (group, n) in [("body", 6), ("debris", 4), ("tail", 3)] {
        for i in 1..=n {
            let hit: Vec<f32> = (0..2400)
                .map(|k| (k as f32 * 0.05 * i as f32).sin() * (-(k as f32) / 400.0).exp() * 0.5)
                .collect();
            write_mono(&clips.join(format!("{group}_{i:02}.wav")), &hit, 48_000);
        }
    }
    let out = dir.path("behaviors");
    let (ok, _, err) = run(&[
        "new",
        "burst",
        "boom",
        "--clips",
        clips.to_str().unwrap(),
        "--dir",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let file = out.join("boom.toml");
    let t = std::fs::read_to_string(&file).unwrap();
    // The clip list of `[name]`.
    let table = |name: &str| {
        let head = format!("[{name}]\nclips = [");
        let start = t.find(&head).unwrap_or_else(|| panic!("no {name}: {t}")) + head.len();
        t[start..start + t[start..].find(']').unwrap()].to_owned()
    };
    assert!(
        table("burst.pool").contains("\"debris_01\"") && !table("burst.pool").contains("body"),
        "{t}"
    );
    assert!(table("burst.body").contains("\"body_06\""), "{t}");
    assert!(table("burst.tail").contains("\"tail_03\""), "{t}");
    assert!(!t.contains("Groups not used"), "{t}");
    let wav = dir.path("boom.wav");
    let (ok, _, err) = run(&[
        "render",
        file.to_str().unwrap(),
        "-o",
        wav.to_str().unwrap(),
        "--seconds",
        "1",
        "--trigger",
        "0.1",
    ]);
    assert!(ok && err.is_empty(), "{err}\n{t}");
    // A folder holding only body clips: they are the particles (the pool cannot be
    // empty), and there is no body or tail.
    let only = dir.path("only");
    std::fs::create_dir_all(&only).unwrap();
    for i in 1..=3 {
        std::fs::copy(
            clips.join(format!("body_{i:02}.wav")),
            only.join(format!("body_{i:02}.wav")),
        )
        .unwrap();
    }
    let (ok, out, err) = run(&[
        "new",
        "burst",
        "lone",
        "--clips",
        only.to_str().unwrap(),
        "--print",
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("[burst.pool]\nclips = [")
            && out.contains("\"body_03\"")
            && !out.contains("[burst.body]"),
        "{out}"
    );
}

#[test]
fn new_without_clips_writes_a_skeleton_and_new_patch_a_checked_patch() {
    let dir = TempDir::new("author-new-skeleton");
    let (ok, out, err) = run(&["new", "burst", "glass", "--print"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("algorithm = \"burst\"") && out.contains("CLIP_01"),
        "{out}"
    );
    let (ok, _, err) = run(&[
        "new",
        "patch",
        "modal",
        "bell",
        "--dir",
        dir.0.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let patch = dir.path("bell.toml");
    let t = std::fs::read_to_string(&patch).unwrap();
    assert!(
        t.contains("model = \"modal\"") && t.contains("Hz)"),
        "units in comments:\n{t}"
    );
    let (ok, _, err) = run(&["validate", patch.to_str().unwrap()]);
    assert!(ok, "{err}");
    let (ok, _, err) = run(&["new", "patch", "banjo", "x", "--print"]);
    assert!(!ok && err.contains("no model \"banjo\""), "{err}");
}

#[test]
fn edit_set_changes_only_the_value_and_keeps_everything_else() {
    let dir = TempDir::new("author-edit-set");
    let (file, before) = engine_copy(&dir);
    let f = file.to_str().unwrap();
    let (ok, _, err) = run(&["edit", f, "set", "crossfader.law", "equal-gain"]);
    assert!(ok, "{err}");
    let after = std::fs::read_to_string(&file).unwrap();
    assert_eq!(
        after,
        before.replacen("\nlaw = \"auto\"", "\nlaw = \"equal-gain\"", 1),
        "byte-identical but for the value"
    );
    let (ok, _, err) = run(&["edit", f, "set", "parameters.rpm.max", "7500"]);
    assert!(ok, "{err}");
    let again = std::fs::read_to_string(&file).unwrap();
    assert_eq!(again, after.replacen("max = 7000.0", "max = 7500.0", 1));
    let leftovers = std::fs::read_dir(&dir.0)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .count();
    assert_eq!(leftovers, 0, "atomic writes leave no temporary file");
}

#[test]
fn edit_add_remove_and_param_add() {
    let dir = TempDir::new("author-edit-add");
    let (file, before) = engine_copy(&dir);
    let f = file.to_str().unwrap();
    let layers = |t: &str| t.matches("[[crossfader.layer]]").count();
    let (ok, _, err) = run(&[
        "edit",
        f,
        "add",
        "layer",
        "clip=engine_on_7000",
        "key=8000",
        "set=on",
    ]);
    assert!(ok, "{err}");
    let t = std::fs::read_to_string(&file).unwrap();
    assert_eq!(layers(&t), layers(&before) + 1);
    assert!(
        t.contains("clip = \"engine_on_7000\"\nkey = 8000.0\nset = \"on\""),
        "{t}"
    );
    let (ok, _, err) = run(&["edit", f, "remove", "layer", "3"]);
    assert!(ok, "{err}");
    let t = std::fs::read_to_string(&file).unwrap();
    assert_eq!(layers(&t), layers(&before));
    assert!(
        !t.contains("clip = \"engine_on_4000\""),
        "layer 3 (from 0) is gone"
    );
    let (ok, _, err) = run(&[
        "edit",
        f,
        "param",
        "add",
        "speed",
        "--min",
        "0",
        "--max",
        "4",
        "--default",
        "1",
    ]);
    assert!(ok, "{err}");
    let t = std::fs::read_to_string(&file).unwrap();
    let at = t.find("[parameters.speed]").expect("added");
    assert!(
        at < t.find("[crossfader]").unwrap(),
        "beside the other parameters"
    );
    assert!(
        t[at..].starts_with("[parameters.speed]\nmin = 0.0\nmax = 4.0\ndefault = 1.0\n"),
        "{}",
        &t[at..at + 80]
    );
}

/// The temporary file goes beside the target, not into the working directory, so
/// the rename that replaces the target stays on one filesystem (atomic) wherever
/// `edit` is run from: here from a working directory that no longer exists, where
/// nothing can be created.
#[test]
fn edit_writes_beside_the_target_whatever_the_working_directory() {
    let dir = TempDir::new("author-edit-cwd");
    let (file, before) = engine_copy(&dir);
    let gone = dir.path("gone");
    std::fs::create_dir_all(&gone).unwrap();
    let o = std::process::Command::new("sh")
        .arg("-c")
        .arg(r#"cd "$1" && rmdir "$1" && exec "$2" edit "$3" set parameters.rpm.max 7500"#)
        .arg("sh")
        .arg(&gone)
        .arg(env!("CARGO_BIN_EXE_animaudio"))
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let after = std::fs::read_to_string(&file).unwrap();
    assert_eq!(after, before.replacen("max = 7000.0", "max = 7500.0", 1));
}

#[test]
fn an_invalid_edit_is_refused_and_the_file_left_alone() {
    let dir = TempDir::new("author-edit-refused");
    let (file, before) = engine_copy(&dir);
    let f = file.to_str().unwrap();
    let (ok, _, err) = run(&["edit", f, "set", "crossfader.law", "equal-gian"]);
    assert!(!ok);
    assert!(
        err.contains("crossfader.law") && err.contains("did you mean `equal-gain`?"),
        "{err}"
    );
    assert!(err.contains("unchanged"), "{err}");
    let (ok, _, err) = run(&["edit", f, "set", "parameters.rpm.min", "9000"]);
    assert!(!ok && err.contains("parameters.rpm"), "{err}");
    let (ok, _, err) = run(&[
        "edit",
        f,
        "add",
        "layer",
        "clip=no_such_clip",
        "key=9000",
        "set=on",
    ]);
    assert!(
        !ok && err.contains("no_such_clip"),
        "a missing clip is refused too: {err}"
    );
    let (ok, _, err) = run(&["edit", f, "set", "crossfader.nothing.here", "1"]);
    assert!(!ok && err.contains("crossfader.nothing"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), before, "untouched");
    // --dry-run prints the diff and writes nothing.
    let (ok, out, err) = run(&["edit", "--dry-run", f, "set", "crossfader.gain_db", "-3"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("-gain_db = 0.0") && out.contains("+gain_db = -3.0"),
        "{out}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), before, "dry run");
}

#[test]
fn errors_point_at_line_column_with_a_caret_and_a_suggestion() {
    let dir = TempDir::new("author-diagnostics");
    let (_, src) = engine_copy(&dir);
    let check = |name: &str, text: String, want: &[&str]| {
        let p = dir.path(name);
        std::fs::write(&p, text).unwrap();
        let (ok, _, err) = run(&["validate", p.to_str().unwrap()]);
        assert!(!ok, "{name} accepted");
        for w in want {
            assert!(err.contains(w), "{name}: missing {w:?} in\n{err}");
        }
    };
    let line = |needle: &str| src.lines().position(|l| l == needle).unwrap() + 1;
    let l = line("smoothing_ms = 40.0");
    check(
        "a.toml",
        src.replacen("smoothing_ms = 40.0", "smothing_ms = 40.0", 1),
        &[
            &format!("a.toml:{l}: parameters.rpm.smothing_ms"),
            &format!("a.toml:{l}:1"),
            &format!("{l} | smothing_ms = 40.0"),
            "| ^^^^^^^^^^^\n",
            "did you mean `smoothing_ms`?",
        ],
    );
    let l = line("drive = \"rpm\"");
    check(
        "b.toml",
        src.replacen("drive = \"rpm\"", "drive = \"rmp\"", 1),
        &[
            &format!("b.toml:{l}:9"),
            "|         ^^^^^",
            "did you mean `rpm`?",
        ],
    );
    check(
        "c.toml",
        src.replacen("\n[crossfader]\n", "\n[[crossfader]]\n", 1),
        &[
            "`[[crossfader]]` makes a list of tables",
            "write `[crossfader]`",
        ],
    );
    let one_layer = {
        let first = src.find("[[crossfader.layer]]").unwrap();
        let routes = src.find("# Routes").unwrap();
        let second = first + 1 + src[first + 1..].find("[[crossfader.layer]]").unwrap();
        format!("{}{}", &src[..second], &src[routes..]).replacen(
            "[[crossfader.layer]]",
            "[crossfader.layer]",
            1,
        )
    };
    check(
        "d.toml",
        one_layer,
        &[
            "`[crossfader.layer]` is one table",
            "write `[[crossfader.layer]]`",
        ],
    );
    check(
        "e.toml",
        src.replacen("clip = \"engine_on_3000\"", "clip = \"engine_on_300\"", 1),
        &[
            "crossfader.layer[2].clip",
            "file not found",
            "did you mean `engine_on_3000`?",
        ],
    );
}

#[test]
fn schema_prints_json_schemas_editors_can_use() {
    let (ok, out, err) = run(&["schema", "behaviour"]);
    assert!(ok, "{err}");
    let s: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert!(s["properties"]["algorithm"].is_object(), "{s}");
    assert!(out.contains("smoothing_ms") && out.contains("equal-gain"));
    let (ok, out, err) = run(&["schema", "patch"]);
    assert!(ok, "{err}");
    let s: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert!(
        s["properties"]["modal"]["properties"]["fundamental_hz"]["maximum"].is_number(),
        "{s}"
    );
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(
        readme.contains("#:schema"),
        "the README shows how to attach it"
    );
}

#[test]
fn completions_and_an_example_on_every_help() {
    for shell in ["bash", "zsh", "fish"] {
        let (ok, out, err) = run(&["completions", shell]);
        assert!(ok, "{err}");
        assert!(
            out.contains("animaudio") && out.contains("render"),
            "{shell}"
        );
    }
    for sub in [
        vec!["render"],
        vec!["play"],
        vec!["validate"],
        vec!["synth"],
        vec!["inspect"],
        vec!["new", "crossfader"],
        vec!["new", "patch"],
        vec!["edit"],
        vec!["schema"],
        vec!["completions"],
    ] {
        let mut args = sub.clone();
        args.push("--help");
        let (ok, out, err) = run(&args);
        assert!(ok, "{sub:?}: {err}");
        assert!(
            out.contains("Examples:") && out.contains("animaudio "),
            "{sub:?} --help has no example:\n{out}"
        );
    }
}

/// Decode a PNG: (width, height, RGB bytes).
fn decode_png(path: &Path) -> (usize, usize, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).expect("decodes");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width as usize, info.height as usize, buf)
}

#[test]
fn render_png_draws_lanes_that_follow_the_automation_and_marks_triggers() {
    use animaudio::picture::{
        GAP, LANE_COLOUR, LANE_HEIGHT, MARK_COLOUR, SPECTROGRAM_HEIGHT, WAVEFORM_HEIGHT,
    };
    let dir = TempDir::new("author-png-render");
    let (wav, pic) = (dir.path("e.wav"), dir.path("e.png"));
    let (ok, _, err) = run(&[
        "render",
        "behaviors/car_engine.toml",
        "-o",
        wav.to_str().unwrap(),
        "--seconds",
        "2",
        "--param",
        "rpm=800..7000",
        "--param",
        "load=0:1,1:0,2:1",
        "--png",
        pic.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (w, h, px) = decode_png(&pic);
    let lanes_top = SPECTROGRAM_HEIGHT + GAP + WAVEFORM_HEIGHT + GAP;
    assert_eq!((w, h), (1200, lanes_top + 2 * LANE_HEIGHT + GAP));
    let at = |x: usize, y: usize| {
        [
            px[3 * (y * w + x)],
            px[3 * (y * w + x) + 1],
            px[3 * (y * w + x) + 2],
        ]
    };
    // Where each lane's line is drawn in a column: the span of its pixels.
    let span = |lane: usize, x: usize| {
        let top = lanes_top + lane * (LANE_HEIGHT + GAP);
        let ys: Vec<usize> = (top..top + LANE_HEIGHT)
            .filter(|&y| at(x, y) == LANE_COLOUR)
            .collect();
        assert!(!ys.is_empty(), "lane {lane} has no line at column {x}");
        (ys[0] - top, ys[ys.len() - 1] - top)
    };
    let expect = |u: f64| (1.0 - u) * (LANE_HEIGHT - 1) as f64;
    for x in (0..w).step_by(50) {
        let t = (x as f64 + 0.5) / w as f64; // fraction of the render
                                             // rpm: 800 → 7000 over the render, on its range 800..7000.
        let (lo, hi) = span(0, x);
        let want = expect(t);
        assert!(
            lo as f64 - 1.0 <= want && want <= hi as f64 + 1.0,
            "rpm lane at {x}: {lo}..{hi}, want {want}"
        );
        // load: 1 → 0 → 1 (breakpoints at 0, 1, 2 s of a 2 s render).
        let (lo, hi) = span(1, x);
        let want = expect((1.0 - 2.0 * t).abs());
        assert!(
            lo as f64 - 1.0 <= want && want <= hi as f64 + 1.0,
            "load lane at {x}: {lo}..{hi}, want {want}"
        );
    }
    // A burst with triggers: a mark at each trigger's column.
    let pic = dir.path("x.png");
    let (ok, _, err) = run(&[
        "render",
        "behaviors/explosion.toml",
        "-o",
        wav.to_str().unwrap(),
        "--seconds",
        "2",
        "--trigger",
        "0.5",
        "--trigger",
        "1.5:0.5",
        "--png",
        pic.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (w, _, px) = decode_png(&pic);
    let red = |x: usize| [px[3 * x], px[3 * x + 1], px[3 * x + 2]] == MARK_COLOUR;
    assert!(red(300) && red(900), "marks at 0.5 s and 1.5 s of 2 s");
    assert_eq!(
        (0..w).filter(|&x| red(x)).count(),
        2,
        "one mark per trigger"
    );
}

#[test]
fn inspect_png_draws_a_clip_spectrogram_and_crossfade_gains() {
    use animaudio::picture::{CROSSFADE_HEIGHT, GAP, SPECTROGRAM_HEIGHT, WAVEFORM_HEIGHT};
    let dir = TempDir::new("author-png-inspect");
    let pic = dir.path("clip.png");
    let (ok, out, err) = run(&[
        "inspect",
        "samples/car_engine/engine_on_3000.wav",
        "--png",
        pic.to_str().unwrap(),
    ]);
    assert!(ok && out.contains("sample rate"), "{err}");
    let (w, h, px) = decode_png(&pic);
    assert_eq!((w, h), (1200, SPECTROGRAM_HEIGHT + GAP + WAVEFORM_HEIGHT));
    assert!(
        px.chunks(3)
            .filter(|p| p.iter().map(|&c| u32::from(c)).sum::<u32>() > 300)
            .count()
            > 10_000,
        "a bright spectrogram"
    );
    let pic = dir.path("gains.png");
    let (ok, _, err) = run(&[
        "inspect",
        "behaviors/car_engine.toml",
        "--png",
        pic.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (w, h, _) = decode_png(&pic);
    assert_eq!(
        (w, h),
        (1200, 2 * CROSSFADE_HEIGHT + GAP),
        "a panel per set (on, off)"
    );
    let (ok, _, err) = run(&[
        "inspect",
        "behaviors/explosion.toml",
        "--png",
        pic.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("only a crossfader"), "{err}");
}

/// `--png` over the file being inspected, over the render's own `-o`, or over an
/// existing file that is not a PNG is refused, and the file is left as it was:
/// `inspect x.wav --png x.wav` replaced the WAV with its picture.
#[test]
fn a_picture_never_replaces_the_audio_or_another_file() {
    let dir = TempDir::new("author-png-target");
    let wav = dir.path("hum.wav");
    std::fs::copy(root().join("samples/car_engine/engine_on_3000.wav"), &wav).unwrap();
    let before = std::fs::read(&wav).unwrap();
    let w = wav.to_str().unwrap();
    let (ok, _, err) = run(&["inspect", w, "--png", w]);
    assert!(!ok && err.contains("the same file as"), "{err}");
    assert_eq!(std::fs::read(&wav).unwrap(), before);
    // A render's picture under its own -o: refused before either is written.
    let out = dir.path("car.wav");
    let o = out.to_str().unwrap();
    let (ok, _, err) = run(&[
        "render",
        "behaviors/car_engine.toml",
        "-o",
        o,
        "--png",
        o,
        "--seconds",
        "0.1",
    ]);
    assert!(
        !ok && err.contains("which the picture would replace"),
        "{err}"
    );
    assert!(!out.exists());
    // An existing file that is not a PNG (here a behaviour).
    let keep = dir.path("notes.toml");
    std::fs::write(&keep, "name = \"mine\"\n").unwrap();
    let (ok, _, err) = run(&["inspect", w, "--png", keep.to_str().unwrap()]);
    assert!(!ok && err.contains("exists and is not a PNG"), "{err}");
    assert_eq!(std::fs::read_to_string(&keep).unwrap(), "name = \"mine\"\n");
    // The control: a PNG is replaced by a new one.
    let pic = dir.path("hum.png");
    for _ in 0..2 {
        let (ok, _, err) = run(&["inspect", w, "--png", pic.to_str().unwrap()]);
        assert!(ok, "{err}");
    }
    assert_eq!(decode_png(&pic).0, 1200);
}

#[test]
fn layer_gains_cross_between_neighbouring_keys() {
    let b = animaudio::Behavior::load(root().join("behaviors/car_engine.toml")).unwrap();
    let p = animaudio::Program::compile(&b, &animaudio::CompileOptions::default()).unwrap();
    assert!(p.drive().is_some());
    let g = p.layer_gains(2500.0);
    let on: Vec<_> = g
        .iter()
        .filter(|l| l.set == "on" && l.gain > 0.0)
        .map(|l| l.key)
        .collect();
    assert_eq!(on, vec![2000.0, 3000.0], "{g:?}");
    let at_key = p.layer_gains(3000.0);
    let on: Vec<_> = at_key
        .iter()
        .filter(|l| l.set == "on" && l.gain > 1e-9)
        .map(|l| l.key)
        .collect();
    assert_eq!(on, vec![3000.0]);
}

/// A one-layer crossfader over a 1 kHz sine loop, written into `dir`.
fn sine_behaviour(dir: &TempDir, gain_db: f64) -> PathBuf {
    write_mono(&dir.path("tone.wav"), &sine_loop(4800, 100, 0.5), 48_000);
    let path = dir.path("tone.toml");
    std::fs::write(
        &path,
        format!(
            "algorithm = \"crossfader\"\nbank = \".\"\n[parameters.rpm]\nmin = 500.0\nmax = 2000.0\ndefault = 1000.0\n\
             [crossfader]\ndrive = \"rpm\"\ngain_db = {gain_db:?}\n[[crossfader.layer]]\nclip = \"tone\"\nkey = 1000.0\n"
        ),
    )
    .unwrap();
    path
}

/// Make sure a poll sees `path` as changed, whatever the file system's clock.
fn touch(path: &Path, secs: u64) {
    let f = std::fs::OpenOptions::new().write(true).open(path).unwrap();
    f.set_modified(std::time::SystemTime::now() + std::time::Duration::from_secs(secs))
        .unwrap();
}

#[test]
fn watch_recompiles_on_a_change_and_reports_errors_once() {
    use animaudio::author::Watch;
    use animaudio::{Behavior, CompileOptions, Program};
    let dir = TempDir::new("author-watch");
    let path = sine_behaviour(&dir, 0.0);
    let program =
        Program::compile(&Behavior::load(&path).unwrap(), &CompileOptions::default()).unwrap();
    let mut watch = Watch::new(&path, CompileOptions::default())
        .track(&program)
        .with_settle(std::time::Duration::ZERO);
    assert_eq!(
        watch.files().len(),
        2,
        "the behaviour and its clip: {:?}",
        watch.files()
    );
    assert!(watch.poll().is_none(), "nothing changed");
    // The behaviour changes: a new program.
    sine_behaviour(&dir, -6.0);
    touch(&path, 10);
    let p = watch.poll().expect("a change").expect("it compiles");
    assert_eq!(p.name(), "tone");
    assert!(watch.poll().is_none(), "once per change");
    // A broken file: its errors, once; the caller keeps what it had.
    let good = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, good.replace("drive = \"rpm\"", "drive = \"rmp\"")).unwrap();
    touch(&path, 20);
    let e = watch
        .poll()
        .expect("a change")
        .expect_err("it does not compile");
    assert!(e.to_string().contains("did you mean `rpm`?"), "{e}");
    assert!(watch.poll().is_none(), "errors are reported once");
    // Fixed again, then a clip changes: recompiled each time.
    std::fs::write(&path, &good).unwrap();
    touch(&path, 30);
    assert!(watch.poll().expect("a change").is_ok());
    write_mono(&dir.path("tone.wav"), &sine_loop(4800, 50, 0.5), 48_000);
    touch(&dir.path("tone.wav"), 40);
    assert!(watch.poll().expect("the clip changed").is_ok());
}

#[test]
fn crossfade_to_swaps_programs_without_a_click() {
    use animaudio::author::crossfade_to;
    use animaudio::{Behavior, CompileOptions, Engine, EngineSettings, Program, StartOptions};
    let dir = TempDir::new("author-swap");
    let compile = |gain_db: f64| {
        let path = sine_behaviour(&dir, gain_db);
        Program::compile(&Behavior::load(&path).unwrap(), &CompileOptions::default()).unwrap()
    };
    let (a, b) = (compile(0.0), compile(-12.0));
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        max_instances: 4,
        max_voices: 4,
        ..EngineSettings::default()
    });
    let id = engine.load(a, 0).unwrap();
    let h = engine.start(id, StartOptions::default()).unwrap();
    let mut out = Vec::new();
    let mut block = vec![0.0f32; 2 * 256];
    for _ in 0..100 {
        renderer.process(&mut block);
        out.extend_from_slice(&block);
    }
    let steady = crate::util::max_jump(&crate::util::channel(&out[2 * 12_800..], 0));
    let before = crate::util::rms(&out[2 * 12_800..]);
    crossfade_to(&mut engine, h, b, StartOptions::default(), 0.1).unwrap();
    let swap_at = out.len();
    for _ in 0..100 {
        renderer.process(&mut block);
        out.extend_from_slice(&block);
        engine.update().for_each(drop);
    }
    let left = crate::util::channel(&out, 0);
    let jump = crate::util::max_jump(&left[swap_at / 2 - 10..]);
    assert!(
        jump <= steady * 1.01,
        "a click at the swap: {jump} > {steady}"
    );
    let after = crate::util::rms(&out[out.len() - 2 * 4800..]);
    let db = crate::util::db(after / before);
    assert!((db + 12.0).abs() < 0.5, "the new version plays: {db:.2} dB");
    assert!(!engine.is_alive(h), "the old instance is gone");
}
