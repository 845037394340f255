//! The video's composed frame (full view, inset on the contact, live plots)
//! and `adpsim run --video-from` (features `render` and `cli`).
//!
//! They render for real on whatever adapter wgpu finds (llvmpipe on a
//! machine without a GPU). Set `ADPSIM_RENDER_TEST_OUT=dir` to keep the
//! frames for a look.

use adpsim::model::{forward_kinematics, Data, Model};
use adpsim::render::{frame_layout, FrameState, RenderConfig, Renderer, Timeline};
use image::RgbaImage;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn model() -> Model {
    Model::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap()
}

/// The task's pose: end effector near (0.3, 0.5).
const Q_TASK: [f64; 2] = [0.0824, 1.8965];

fn ee(m: &Model, q: &[f64]) -> [f64; 3] {
    let mut d = Data::new(m);
    forward_kinematics(m, &mut d, q);
    [d.ee_position.x, d.ee_position.y, d.ee_position.z]
}

fn keep(img: &RgbaImage, name: &str) {
    if let Ok(dir) = std::env::var("ADPSIM_RENDER_TEST_OUT") {
        std::fs::create_dir_all(&dir).unwrap();
        img.save(Path::new(&dir).join(name)).unwrap();
    }
}

fn is_yellow(c: [u8; 4]) -> bool {
    c[0] > 150 && c[1] > 120 && c[2] < 90
}

/// A 10 s run that presses with 5 mN from 4 s on.
fn timeline(surface_x: f64) -> Timeline {
    let t: Vec<f64> = (0..=1000).map(|i| i as f64 * 0.01).collect();
    let f: Vec<f64> = t
        .iter()
        .map(|&t| if t >= 4.0 { 0.005 } else { 0.0 })
        .collect();
    Timeline {
        force_norm: f.clone(),
        force_x: f,
        error_x: Some(t.iter().map(|&t| 1e-3 * (t - 5.0).sin()).collect()),
        contact: Some(t.iter().map(|&t| t >= 4.0).collect()),
        span: [0.0, 10.0],
        surface_rest_x: Some(surface_x),
        turned: false,
        t,
    }
}

/// The composed frame: the full view, the inset centred on the end
/// effector, the strip of plots; the steady contact force's arrow is
/// `force_fraction` of each view's radius, so a few millinewtons show.
#[test]
fn the_contact_is_framed_and_its_force_shows() {
    let m = model();
    let (w, h) = (640, 360);
    let cfg = RenderConfig {
        width: w,
        height: h,
        ..RenderConfig::default()
    };
    let mut r = Renderer::new(&m, &cfg).unwrap();
    // Without the run's timeline: no strip, the old fixed 5 m/N.
    assert!(r.layout().strip.is_none());
    assert!(r.layout().inset.is_some());
    assert_eq!(r.force_scale(), 5.0);
    let p = ee(&m, &Q_TASK);
    r.set_timeline(&timeline(p[0] + 0.005));
    let layout = *r.layout();
    assert_eq!(layout, frame_layout(w, h, true, true));
    let reach = 1.0;
    // 5 mN spans 0.3 of the arm's reach: 60 m/N.
    assert!(
        (r.force_scale() - 0.3 * reach / 0.005).abs() < 1e-9,
        "{}",
        r.force_scale()
    );

    let frame = FrameState {
        t: 6.0,
        q: Q_TASK.to_vec(),
        surface_x: Some(p[0] + 0.005),
        x_d: Some([p[0] - 0.02, p[1], 0.0]),
        x_r: Some([p[0] + 0.002, p[1], 0.0]),
        force: [0.005, 0.0, 0.0],
    };
    let img = r.render(&frame).unwrap();
    keep(&img, "composed.png");

    // The full view's arrow: 0.15 m along +x from the end effector is yellow.
    let mid = r.project([p[0] + 0.15, p[1], p[2]]).unwrap();
    assert!(mid[0] < layout.main.w as f64 && mid[1] < layout.main.h as f64);
    let c = img.get_pixel(mid[0] as u32, mid[1] as u32).0;
    assert!(is_yellow(c), "full view arrow pixel {c:?}");

    // The inset looks down on the end effector, +x to the left (as the
    // full view): its centre is the end-effector dot, and the arrow runs
    // left from it for 0.3 of the inset's half-height.
    let ins = layout.inset.unwrap();
    let (cx, cy) = (ins.x + ins.w / 2, ins.y + ins.h / 2);
    let c = img.get_pixel(cx, cy).0;
    assert!(
        c[0] < 60 && c[1] < 60 && c[2] < 60,
        "end-effector dot {c:?}"
    );
    let arrow_px = 0.3 * ins.h as f64 / 2.0;
    let c = img.get_pixel(cx - (0.5 * arrow_px) as u32, cy).0;
    assert!(is_yellow(c), "inset arrow pixel {c:?}");
    let c = img.get_pixel(cx + (0.5 * arrow_px) as u32, cy).0;
    assert!(
        !is_yellow(c),
        "the arrow points along +x, to the left: {c:?}"
    );

    // The strip holds the plots: its cursor (red) at t = 6 s of 0–10 s in
    // each plot, and ink of both curves.
    let s = layout.strip.unwrap();
    let red = |x: u32, y: u32| {
        let c = img.get_pixel(x, y).0;
        c[0] > 180 && c[1] < 110 && c[2] < 110
    };
    let row = s.y + s.h / 2;
    let cursors: Vec<u32> = (s.x..s.right()).filter(|&x| red(x, row)).collect();
    assert!(cursors.len() >= 2, "a cursor in each plot: {cursors:?}");
    assert!(
        cursors[0] > s.w / 4 && cursors[0] < s.w / 2,
        "cursor at 6 s of the first plot: {cursors:?}"
    );
    // Nothing of the 3-D views reaches the strip: its pixels are the
    // plots' (white, light grey, ink), not the scene's background.
    let bg = [0, 1, 2].map(|k| (cfg.background[k] * 255.0).round() as u8);
    let scene_bg = (s.y..s.bottom())
        .flat_map(|y| (s.x..s.right()).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0[..3] == bg)
        .count();
    assert_eq!(scene_bg, 0, "scene background in the strip");
}

/// The inset follows the end effector: moving the arm keeps its centre on
/// the end-effector dot.
#[test]
fn the_inset_follows_the_tip() {
    let m = model();
    let cfg = RenderConfig {
        width: 640,
        height: 360,
        overlay: false,
        ..RenderConfig::default()
    };
    let mut r = Renderer::new(&m, &cfg).unwrap();
    let ins = r.layout().inset.unwrap();
    for q in [Q_TASK, [0.4, 1.5], [-0.2, 2.2]] {
        let img = r
            .render(&FrameState {
                q: q.to_vec(),
                ..FrameState::default()
            })
            .unwrap();
        let c = img.get_pixel(ins.x + ins.w / 2, ins.y + ins.h / 2).0;
        assert!(c[0] < 60 && c[1] < 60 && c[2] < 60, "{q:?}: centre {c:?}");
    }
}

// ---- `adpsim run --video-from` ----

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("adpsim-video-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn adpsim_run(out: &Path, extra: &[&str], tmpdir: Option<&Path>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_adpsim"));
    c.args([
        "run",
        "--plant",
        "analytic",
        "--set",
        "timing.duration=0.6",
        "--set",
        "output.plots=false",
        "--set",
        "render.width=480",
        "--set",
        "render.height=270",
        "--set",
        "render.fps=10",
    ])
    .args(extra)
    .arg("--out")
    .arg(out)
    // As on a server or in a container: no session, no runtime directory.
    .env_remove("XDG_RUNTIME_DIR");
    if let Some(d) = tmpdir {
        c.env("TMPDIR", d);
    }
    c.output().unwrap()
}

fn render_json(dir: &Path) -> serde_json::Value {
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    v["render"].clone()
}

#[test]
fn video_from_starts_the_frames_there() {
    let dir = tmp("from");
    let out = adpsim_run(&dir, &["--render", "--video-from", "0.35"], None);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let r = render_json(&dir);
    assert!(r.get("error").is_none(), "{r}");
    // Frames at 0.4, 0.5 (and 0.6 if the record reaches it) s: the first at
    // or after 0.35 s.
    assert!((r["from_s"].as_f64().unwrap() - 0.4).abs() < 1e-9, "{r}");
    let n = r["frames"].as_u64().unwrap();
    assert!((2..=3).contains(&n), "{n} frames: {r}");
    let pngs = std::fs::read_dir(dir.join("frames")).unwrap().count() as u64;
    assert_eq!(pngs, n);
    // The first frame's overlay says its time: it is not the frame at 0 s.
    let first = image::open(dir.join("frames/frame_00000.png"))
        .unwrap()
        .to_rgba8();
    assert_eq!((first.width(), first.height()), (480, 270));
    assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn video_from_outside_the_run_is_refused_by_name() {
    for (args, says) in [
        (vec!["--video", "--video-from", "0.6"], "[0, 0.6)"),
        (vec!["--video", "--video-from", "7"], "[0, 0.6)"),
        (vec!["--video", "--video-from", "-1"], "[0, 0.6)"),
        (vec!["--video", "--video-from", "nan"], "[0, 0.6)"),
        (vec!["--video-from", "0.2"], "--video or --render"),
    ] {
        let dir = tmp("from-bad");
        let out = adpsim_run(&dir, &args, None);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains("--video-from"), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!dir.exists(), "{args:?}: an output folder was made");
    }
    // Not a number: the argument parser refuses it, naming the flag.
    let dir = tmp("from-nan");
    let out = adpsim_run(&dir, &["--video", "--video-from", "soon"], None);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--video-from"), "{stderr}");
    assert!(!dir.exists());
}

/// Mesa's Vulkan device-selection layer, where installed, probes for a
/// Wayland display, and libwayland complains on stderr without a valid
/// `XDG_RUNTIME_DIR`. The binary points it at a private folder; where that
/// folder cannot be made private (here: another one of that name, open to
/// all, is in the way), at a path nobody can create. (Only exercised
/// where that layer is installed, i.e. with Mesa's Vulkan drivers.)
#[cfg(target_os = "linux")]
#[test]
fn no_wayland_noise_even_without_a_private_runtime_dir() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let base = tmp("xdg-base");
    std::fs::create_dir_all(&base).unwrap();
    let uid = std::fs::metadata("/proc/self").unwrap().uid();
    let taken = base.join(format!("adpsim-runtime-{uid}"));
    std::fs::create_dir_all(&taken).unwrap();
    std::fs::set_permissions(&taken, std::fs::Permissions::from_mode(0o755)).unwrap();
    let dir = base.join("run");
    let out = adpsim_run(&dir, &["--video"], Some(&base));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("rendering with"), "{stderr}");
    assert!(
        !stderr.contains("XDG_RUNTIME_DIR"),
        "Mesa's Wayland probe reached stderr:\n{stderr}"
    );
    let _ = std::fs::remove_dir_all(&base);
}

/// Ctrl-C while the frames are drawn stops the rendering at the next frame:
/// the frames drawn so far are kept, the video is closed with them, the
/// message is printed once for two Ctrl-Cs, and the run reads interrupted
/// (exit 130, `completed: false`), as an interrupted simulation does.
#[cfg(unix)]
#[test]
fn ctrl_c_while_rendering_stops_it_and_keeps_the_frames() {
    use std::io::BufRead;
    let dir = tmp("ctrl-c");
    // 4 s at 50 frames/s: 200 frames (0 to 3.98 s; the last row is at
    // 3.9995 s), seconds of llvmpipe's time.
    let mut child = Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .args([
            "run",
            "--plant",
            "analytic",
            "--render",
            "--video",
            "--set",
            "timing.duration=4",
            "--set",
            "output.plots=false",
            "--set",
            "render.width=480",
            "--set",
            "render.height=270",
            "--set",
            "render.fps=50",
            "--out",
        ])
        .arg(&dir)
        .env_remove("XDG_RUNTIME_DIR")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let pipe = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(pipe).lines() {
            if tx.send(line.unwrap_or_default()).is_err() {
                break;
            }
        }
    });
    let mut seen = Vec::new();
    // The renderer is up once it names its adapter; the frames follow.
    loop {
        let line = rx
            .recv_timeout(std::time::Duration::from_secs(120))
            .unwrap_or_else(|_| panic!("no `rendering with` line: {seen:?}"));
        let hit = line.starts_with("rendering with");
        seen.push(line);
        if hit {
            break;
        }
    }
    // A few frames written: the video has frames to be closed with.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !dir.join("frames/frame_00002.png").exists() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before its third frame: {seen:?}");
        }
        assert!(
            std::time::Instant::now() < deadline,
            "no frames after 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let pid = child.id() as libc::pid_t;
    // SAFETY: sending SIGINT to our own child process, twice.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    std::thread::sleep(std::time::Duration::from_millis(50));
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let status = child.wait().unwrap();
    seen.extend(rx.iter());
    let stderr = seen.join("\n");
    assert_eq!(status.code(), Some(130), "{stderr}");
    assert_eq!(
        seen.iter()
            .filter(|l| l.starts_with("interrupted:"))
            .count(),
        1,
        "{stderr}"
    );
    let sum: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(sum["completed"], false, "{sum}");
    let reason = sum["stop_reason"].as_str().unwrap();
    assert!(
        reason.starts_with("interrupted while rendering"),
        "{reason}"
    );
    let r = &sum["render"];
    assert_eq!(r["interrupted"], true, "{r}");
    assert_eq!(r["frames_planned"], 200, "{r}");
    let n = r["frames"].as_u64().unwrap();
    assert!(n < 200, "the render ran to its end: {r}");
    // The frames drawn before the stop are all there, and the video holds
    // them: a closed MP4 (its index written), no partial file left.
    assert!(n >= 3, "{r}");
    let pngs = std::fs::read_dir(dir.join("frames")).unwrap().count() as u64;
    assert_eq!(pngs, n, "{r}");
    assert_eq!(r["video"]["frames"], n, "{r}");
    let mp4 = std::fs::read(dir.join("video.mp4")).unwrap();
    assert!(mp4.windows(4).any(|w| w == b"moov"), "no MP4 index");
    assert!(!dir.join(".video.mp4.partial").exists());
    // The simulation's data are whole: every step's row.
    let rows = std::fs::read_to_string(dir.join("timeseries.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(rows as u64, sum["steps"].as_u64().unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}
