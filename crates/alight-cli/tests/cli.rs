//! The `alight` binary end to end: outputs, the JSON contract, and errors on bad input.

mod common;

use common::{alight, json_lines, run_ok, tmp};
use std::path::{Path, PathBuf};

fn small_camera(dir: &Path) -> PathBuf {
    let p = dir.join("cam.toml");
    std::fs::write(&p, "width = 160\nheight = 120\nhfov_deg = 60.0\n").unwrap();
    p
}

fn truth_lines(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("truth.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn render_writes_frames_camera_and_truth_for_each_kind() {
    for (kind, keys) in [
        (
            "horizon",
            &[
                "frame",
                "present",
                "line",
                "roll_deg",
                "pitch_deg",
                "height_m",
            ][..],
        ),
        (
            "runway",
            &[
                "frame",
                "present",
                "corners_px",
                "R_cam_from_runway",
                "t_cam_m",
                "heading_deg",
                "elevation_deg",
                "lateral_deg",
                "distance_m",
            ][..],
        ),
        (
            "target",
            &[
                "frame",
                "present",
                "outline_px",
                "origin_px",
                "R_cam_from_target",
                "t_cam_m",
                "yaw_deg",
            ][..],
        ),
    ] {
        let dir = tmp(kind);
        let out = dir.join("out");
        let st = alight()
            .args([
                "render",
                kind,
                "--count",
                "3",
                "--seed",
                "4",
                "--supersample",
                "2",
                "--overlay",
                "--out",
            ])
            .arg(&out)
            .arg("--camera")
            .arg(small_camera(&dir))
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{kind}: {}",
            String::from_utf8_lossy(&st.stderr)
        );
        for i in 0..3 {
            let f = out.join(format!("{i:04}.png"));
            let img = image::open(&f).unwrap();
            assert_eq!((img.width(), img.height()), (160, 120));
            assert!(out.join("overlay").join(format!("{i:04}.png")).exists());
        }
        let cam = std::fs::read_to_string(out.join("camera.toml")).unwrap();
        assert!(cam.contains("width = 160") && cam.contains("fx = "));
        let truth = truth_lines(&out);
        assert_eq!(truth.len(), 3);
        for (i, t) in truth.iter().enumerate() {
            assert_eq!(t["frame"], format!("{i:04}.png"));
            for k in keys {
                assert!(t.get(*k).is_some(), "{kind}: missing {k} in {t}");
            }
        }
        // same seed, same truth
        let again = dir.join("again");
        let st = alight()
            .args([
                "render",
                kind,
                "--count",
                "3",
                "--seed",
                "4",
                "--supersample",
                "2",
                "--out",
            ])
            .arg(&again)
            .arg("--camera")
            .arg(small_camera(&dir))
            .output()
            .unwrap();
        assert!(st.status.success());
        assert_eq!(truth_lines(&again), truth);
        assert_eq!(
            std::fs::read(out.join("0002.png")).unwrap(),
            std::fs::read(again.join("0002.png")).unwrap()
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn bad_input_gives_one_line_error_naming_it_and_exit_2() {
    let dir = tmp("bad");
    let cases: Vec<(String, Vec<String>)> = vec![
        ("nonsense camera".into(), vec!["fx = -3".into()]),
        ("missing camera".into(), vec![]),
        (
            "nan camera".into(),
            vec!["width = 160\nheight = 120\nfx = nan\nfy = 100\ncx = 80\ncy = 60".into()],
        ),
        (
            "off-image principal point".into(),
            vec!["width = 160\nheight = 120\nfx = 100\nfy = 100\ncx = 500\ncy = 60".into()],
        ),
    ];
    for (what, content) in cases {
        let cam = dir.join(format!("{}.toml", what.replace(' ', "_")));
        if let Some(c) = content.first() {
            std::fs::write(&cam, c).unwrap();
        }
        let out = alight()
            .args(["render", "horizon", "--count", "1", "--out"])
            .arg(dir.join("o"))
            .arg("--camera")
            .arg(&cam)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{what}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: {err}");
        assert!(
            err.contains(cam.file_name().unwrap().to_str().unwrap()),
            "{what}: {err}"
        );
        assert!(!err.contains("panicked"), "{what}: {err}");
    }
    for args in [
        &["render", "horizon", "--no-horizon-fraction", "2"][..],
        &["render", "horizon", "--sequence-length", "0"][..],
        &["render", "horizon", "--count", "0"][..],
        &["render", "horizon", "--noise-sigma", "nan"][..],
        &["render", "horizon", "--blur-sigma-px=-1"][..],
        &["render", "teapot"][..],
        &["render", "target", "--altitude-range-m", "5,2"][..],
    ] {
        let out = alight()
            .args(args)
            .arg("--out")
            .arg(dir.join("o2"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
    }
    // a nonsense prior error names the option and stops before any frame
    for e in ["nan", "-1", "90"] {
        let out = alight()
            .args(["horizon", "--prior-error-deg", e, "missing.png"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "--prior-error-deg {e}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--prior-error-deg") && err.trim_end().lines().count() == 1,
            "{err}"
        );
    }
    // so does a nonsense prior attitude, or half of one
    let h = ["--height-m", "20"];
    for (args, name) in [
        (
            vec!["--prior-pitch-deg", "nan", "--prior-roll-deg", "0"],
            "--prior-pitch-deg",
        ),
        (
            vec!["--prior-pitch-deg", "1", "--prior-roll-deg", "400"],
            "--prior-roll-deg",
        ),
        (vec!["--prior-pitch-deg", "1"], "--prior-roll-deg"),
    ] {
        let out = alight()
            .arg("horizon")
            .args(&args)
            .args(h)
            .arg("missing.png")
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(name) && err.trim_end().lines().count() == 1,
            "{args:?}: {err}"
        );
    }
    let out = alight()
        .args([
            "horizon",
            "--prior-pitch-deg",
            "1",
            "--prior-roll-deg",
            "2",
            "missing.png",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--height-m"), "no height: {err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn horizon_prints_the_json_contract_and_keeps_output_on_bad_input() {
    let dir = tmp("horizon-json");
    let out = dir.join("scenes");
    let st = alight()
        .args([
            "render",
            "horizon",
            "--count",
            "2",
            "--seed",
            "3",
            "--supersample",
            "2",
            "--occlusion",
            "none",
            "--look",
            "visible",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let bad = dir.join("broken.png");
    std::fs::write(&bad, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let run = alight()
        .args(["horizon", "--json", "--camera"])
        .arg(out.join("camera.toml"))
        .arg(out.join("0000.png"))
        .arg(&bad)
        .arg(out.join("0001.png"))
        .output()
        .unwrap();
    assert_eq!(
        run.status.code(),
        Some(2),
        "an unreadable input gives exit 2"
    );
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("broken.png") && !err.contains("panicked"),
        "{err}"
    );
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&run.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        lines.len(),
        2,
        "the good frames before and after the bad one keep their output"
    );
    for (l, name) in lines.iter().zip(["0000.png", "0001.png"]) {
        assert_eq!(l["frame"], name);
        assert_eq!(l["found"], true, "{l}");
        for k in ["line", "roll_deg", "pitch_deg", "confidence", "method"] {
            assert!(l.get(k).is_some(), "missing {k}: {l}");
        }
        for k in ["rho", "theta", "p0", "p1"] {
            assert!(l["line"].get(k).is_some(), "missing line.{k}: {l}");
        }
    }
    // the set's folder is its frames in name order (its camera and truth files passed over)
    let files = run_ok(
        alight()
            .args(["horizon", "--json", "--camera"])
            .arg(out.join("camera.toml"))
            .arg(out.join("0000.png"))
            .arg(out.join("0001.png")),
    );
    let folder = run_ok(
        alight()
            .args(["horizon", "--json", "--camera"])
            .arg(out.join("camera.toml"))
            .arg(&out),
    );
    assert_eq!(folder.stdout, files.stdout);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn horizon_reads_a_y4m_stream_and_names_the_broken_frame() {
    use std::io::Write;
    let dir = tmp("y4m");
    let out = dir.join("scenes");
    let st = alight()
        .args([
            "render",
            "horizon",
            "--count",
            "2",
            "--seed",
            "5",
            "--supersample",
            "2",
            "--occlusion",
            "none",
            "--out",
        ])
        .arg(&out)
        .arg("--camera")
        .arg(small_camera(&dir))
        .output()
        .unwrap();
    assert!(st.status.success());
    let mut stream = b"YUV4MPEG2 W160 H120 F25:1 Cmono\n".to_vec();
    for i in 0..2 {
        stream.extend_from_slice(b"FRAME\n");
        stream.extend_from_slice(
            image::open(out.join(format!("{i:04}.png")))
                .unwrap()
                .to_luma8()
                .as_raw(),
        );
    }
    stream.extend_from_slice(b"FRAME\n");
    stream.extend_from_slice(&[7u8; 100]); // truncated third frame
    let mut child = alight()
        .args(["horizon", "--json", "--track", "-"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&stream).unwrap();
    let run = child.wait_with_output().unwrap();
    assert_eq!(run.status.code(), Some(2));
    let stdout = String::from_utf8_lossy(&run.stdout);
    let frames: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        frames
            .iter()
            .map(|f| f["frame"].as_str().unwrap().to_string())
            .collect::<Vec<_>>(),
        vec!["0", "1"]
    );
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("-: frame 2"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_horizon_sequence_is_one_scene_vibrating() {
    // two sequences of three frames: within one, the same world and reported attitude, the
    // camera's own attitude moving by the vibration (+-0.5 deg of roll); the first frame of
    // the second sequence is the independent set's frame 1
    let dir = tmp("sequence");
    let truths = |d: &Path| -> Vec<serde_json::Value> {
        std::fs::read_to_string(d.join("truth.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    };
    let render = |out: &Path, extra: &[&str]| {
        run_ok(
            alight()
                .args(["render", "horizon", "--supersample", "1", "--out"])
                .arg(out)
                .args(extra),
        );
    };
    render(
        &dir.join("seq"),
        &["--count", "6", "--sequence-length", "3"],
    );
    render(&dir.join("ind"), &["--count", "2"]);
    let seq = truths(&dir.join("seq"));
    let ind = truths(&dir.join("ind"));
    assert_eq!(seq.len(), 6);
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    for s in [&seq[0..3], &seq[3..6]] {
        for k in ["prior_roll_deg", "prior_pitch_deg", "height_m", "yaw_deg"] {
            assert!(s.iter().all(|t| f(t, k) == f(&s[0], k)), "{k} moved: {s:?}");
        }
        for t in s {
            assert!((f(t, "roll_deg") - f(t, "prior_roll_deg")).abs() <= 0.5 + 1e-9);
        }
        assert!(s
            .windows(2)
            .all(|w| f(&w[0], "roll_deg") != f(&w[1], "roll_deg")));
    }
    assert_eq!(f(&seq[3], "prior_roll_deg"), f(&ind[1], "prior_roll_deg"));
    assert_ne!(f(&seq[0], "prior_roll_deg"), f(&seq[3], "prior_roll_deg"));
}

#[test]
fn an_opencv_or_ros_calibration_file_is_the_same_camera_as_its_toml() {
    let dir = tmp("calibration-yaml");
    let cam = small_camera(&dir);
    run_ok(
        alight()
            .args(["render", "horizon", "--count", "1", "--seed", "2"])
            .args(["--no-horizon-fraction", "0", "--camera"])
            .arg(&cam)
            .arg("--out")
            .arg(dir.join("set")),
    );
    let c =
        alight_geometry::Camera::from_toml_str(&std::fs::read_to_string(&cam).unwrap()).unwrap();
    let k = format!("[{}, 0, {}, 0, {}, {}, 0, 0, 1]", c.fx, c.cx, c.fy, c.cy);
    let ros = format!(
        "image_width: {}\nimage_height: {}\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: {k}\n\
         distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]\n",
        c.width, c.height
    );
    let opencv = format!(
        "%YAML:1.0\n---\nimage_width: {}\nimage_height: {}\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: {k}\n",
        c.width, c.height
    );
    std::fs::write(dir.join("ros.yaml"), ros).unwrap();
    std::fs::write(dir.join("opencv.yml"), opencv).unwrap();
    let frame = dir.join("set").join("0000.png");
    let run = |camera: &Path| {
        json_lines(
            alight()
                .args(["horizon", "--json", "--camera"])
                .arg(camera)
                .arg(&frame),
        )
    };
    let toml = run(&cam);
    assert_eq!(toml[0]["found"], true);
    assert_eq!(run(&dir.join("ros.yaml")), toml);
    assert_eq!(run(&dir.join("opencv.yml")), toml);
}
