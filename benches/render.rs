//! Frames per second of the off-screen renderer (feature `render`).
//!
//! `cargo bench --features render --bench render`. A plain timing loop: for
//! each configuration, 10 warm-up frames, then `ADPSIM_BENCH_FRAMES` (default
//! 150) frames of a moving arm; prints frames/s and ms/frame.
//!
//! Configurations: render + readback at 640×480 and 1280×720; 1280×720
//! without MSAA; H.264 encoding alone (of 50 pre-rendered frames, cycled);
//! render plus H.264 encoding in the rendering thread; render with encoding
//! (or PNG frames) on the [`FrameSink`] worker thread, the way `adpsim run
//! --video` does it (buffers recycled through [`FrameSink::take_buffer`]).
//! `ADPSIM_BENCH_ONLY=text` runs only the configurations whose name contains
//! `text`; `=name` matches a name exactly, and `a|b` runs either. The note
//! column gives the process's CPU time per frame (all threads; on a busy
//! machine a steadier figure than frames/s) and splits the renderer's wall
//! time per frame.

use adpsim::model::Model;
use adpsim::render::{FrameSink, FrameState, RenderConfig, Renderer, VideoWriter};
use std::time::Instant;

#[derive(Clone, Copy, PartialEq)]
enum Output {
    None,
    EncodeOnly,
    VideoInline,
    VideoSink,
    PngSink,
}

/// CPU time (user + system) of this process so far, s, from
/// `/proc/self/stat` (Linux); 0 elsewhere. Unlike wall time it is little
/// affected by other processes competing for the cores.
fn cpu_time() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name (which is in parentheses).
    let rest = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the line, 12 and 13 here; 100 ticks/s.
    (ticks(11) + ticks(12)) / 100.0
}

fn state(i: usize, fps: f64) -> FrameState {
    let t = i as f64 / fps;
    FrameState {
        t,
        q: vec![
            0.0824 + 0.3 * (t * 0.7).sin(),
            1.8965 - 0.4 * (t * 0.5).sin(),
        ],
        surface_x: Some(0.0),
        x_d: Some([0.03, 0.5, 0.0]),
        x_r: Some([0.05 + 0.02 * t.sin(), 0.5, 0.0]),
        force: [0.02 + 0.01 * t.sin(), 0.0, 0.0],
    }
}

fn run(
    model: &Model,
    width: u32,
    height: u32,
    msaa: u32,
    out: Output,
    frames: usize,
) -> (f64, String) {
    let cfg = RenderConfig {
        width,
        height,
        msaa,
        ..RenderConfig::default()
    };
    let mut r = Renderer::new(model, &cfg).expect("renderer");
    let dir = std::env::temp_dir().join(format!("adpsim-render-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let video_path = dir.join("bench.mp4");
    let mut img = image::RgbaImage::new(width, height);
    for i in 0..10 {
        r.render_into(&state(i, cfg.fps), &mut img).unwrap();
    }
    let pre: Vec<image::RgbaImage> = if out == Output::EncodeOnly {
        (0..50)
            .map(|i| r.render(&state(i, cfg.fps)).unwrap())
            .collect()
    } else {
        Vec::new()
    };
    let mut inline = matches!(out, Output::VideoInline | Output::EncodeOnly)
        .then(|| VideoWriter::create(&video_path, width, height, cfg.fps).unwrap());
    let mut sink = match out {
        Output::VideoSink => {
            Some(FrameSink::new(None, Some(&video_path), width, height, cfg.fps).unwrap())
        }
        Output::PngSink => {
            Some(FrameSink::new(Some(&dir.join("frames")), None, width, height, cfg.fps).unwrap())
        }
        _ => None,
    };
    let before = r.timings();
    let cpu0 = cpu_time();
    let start = Instant::now();
    for i in 0..frames {
        let s = state(i, cfg.fps);
        if let Some(sink) = sink.as_mut() {
            let mut buf = sink.take_buffer();
            r.render_into(&s, &mut buf).unwrap();
            sink.push(buf).unwrap();
        } else if let Some(v) = inline.as_mut().filter(|_| !pre.is_empty()) {
            v.push(&pre[i % pre.len()]).unwrap();
        } else {
            r.render_into(&s, &mut img).unwrap();
            if let Some(v) = inline.as_mut() {
                v.push(&img).unwrap();
            }
        }
    }
    let t = r.timings();
    let per = |a: f64, b: f64| (a - b) * 1000.0 / frames as f64;
    let mut note = format!(
        "scene {:.2} + gpu {:.2} + copy {:.2} + overlay {:.2} ms",
        per(t.scene_s, before.scene_s),
        per(t.gpu_s, before.gpu_s),
        per(t.copy_s, before.copy_s),
        per(t.overlay_s, before.overlay_s)
    );
    if let Some(v) = inline {
        let info = v.finish().unwrap();
        note += &format!(", {} kB", info.bytes / 1024);
    }
    if let Some(s) = sink {
        let sum = s.finish().unwrap();
        if let Some(v) = sum.video {
            note += &format!(", {} kB", v.bytes / 1024);
        }
    }
    let secs = start.elapsed().as_secs_f64();
    let cpu_ms = (cpu_time() - cpu0) * 1000.0 / frames as f64;
    let _ = std::fs::remove_dir_all(&dir);
    (frames as f64 / secs, format!("cpu {cpu_ms:5.1} ms; {note}"))
}

fn main() {
    // Before any thread starts (it sets an environment variable).
    adpsim::render::use_private_runtime_dir();
    let frames: usize = std::env::var("ADPSIM_BENCH_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(150);
    let model = Model::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap();
    let probe = Renderer::new(
        &model,
        &RenderConfig {
            width: 64,
            height: 64,
            ..RenderConfig::default()
        },
    )
    .expect("renderer");
    println!(
        "adapter: {}",
        serde_json::to_string(probe.adapter()).unwrap()
    );
    drop(probe);
    println!("{frames} frames each, 4x MSAA, overlay on");
    println!(
        "{:<44} {:>9} {:>9}  note",
        "configuration", "frames/s", "ms/frame"
    );
    let cases = [
        ("640x480 render+readback", 640, 480, 4, Output::None),
        ("1280x720 render+readback", 1280, 720, 4, Output::None),
        (
            "1280x720 render+readback, no MSAA",
            1280,
            720,
            1,
            Output::None,
        ),
        ("640x480 H.264 encode only", 640, 480, 4, Output::EncodeOnly),
        (
            "1280x720 H.264 encode only",
            1280,
            720,
            4,
            Output::EncodeOnly,
        ),
        (
            "640x480 + H.264 (same thread)",
            640,
            480,
            4,
            Output::VideoInline,
        ),
        (
            "1280x720 + H.264 (same thread)",
            1280,
            720,
            4,
            Output::VideoInline,
        ),
        (
            "640x480 + H.264 (FrameSink thread)",
            640,
            480,
            4,
            Output::VideoSink,
        ),
        (
            "1280x720 + H.264 (FrameSink thread)",
            1280,
            720,
            4,
            Output::VideoSink,
        ),
        (
            "1280x720 + PNG fast (FrameSink thread)",
            1280,
            720,
            4,
            Output::PngSink,
        ),
    ];
    let only = std::env::var("ADPSIM_BENCH_ONLY").ok();
    for (name, w, h, msaa, out) in cases {
        let wanted = |o: &str| {
            o.split('|').any(|o| match o.strip_prefix('=') {
                Some(exact) => name == exact,
                None => name.contains(o),
            })
        };
        if only.as_deref().is_some_and(|o| !wanted(o)) {
            continue;
        }
        let (fps, note) = run(&model, w, h, msaa, out, frames);
        println!("{name:<44} {fps:>9.1} {:>9.2}  {note}", 1000.0 / fps);
    }
}
