//! Frames and videos of a recorded run (feature `render`): the recorded
//! states are replayed through the off-screen renderer at the scenario's
//! frame rate; PNG writing and H.264 encoding run on a worker thread.

use super::AppError;
use crate::model::Model;
use crate::plant::Surface;
use crate::render::{FrameSink, FrameState, Renderer, Timeline};
use crate::scenario::Scenario;
use crate::sim::{CancelToken, Record};
use serde::Serialize;
use std::path::Path;

/// What rendering a run produced (`summary.json`'s `render`).
#[derive(Debug, Clone, Serialize)]
pub struct RenderReport {
    /// The adapter used.
    pub adapter: crate::render::AdapterSummary,
    /// Frames rendered.
    pub frames: u64,
    /// Frames the run's span holds at `render.fps`: `frames` unless
    /// interrupted.
    pub frames_planned: u64,
    /// Whether Ctrl-C stopped the rendering (the frames and the video hold
    /// those rendered before it).
    pub interrupted: bool,
    /// Folder of the PNG frames, if kept.
    pub frames_dir: Option<String>,
    /// The MP4, if written.
    pub video: Option<crate::render::VideoInfo>,
    /// Time of the first frame, s (`run --video-from`).
    pub from_s: f64,
    /// Wall time from creating the renderer to the closed video, s.
    pub wall_time_s: f64,
    /// Frames per second achieved: `frames / wall_time_s` (start-up, render,
    /// readback and writing).
    pub frames_per_second: f64,
}

/// The run over `[from, end]` for the renderer's live plots and force
/// scale: `F_x`, `|F|`, `x − x_r` and the contact flag by time.
///
/// `record` is every row, or the run's envelope
/// ([`plot_envelope`](crate::analysis::plot_envelope)), whose derived
/// `|F|` and `x − x_r` columns are read where present (the envelope of a
/// norm is not the norm of the envelopes).
///
/// On a turned face (`normal` not along `+x`) the force and the error are
/// taken along its normal.
pub fn timeline(
    record: &Record,
    from: f64,
    normal: Option<[f64; 3]>,
) -> Result<Timeline, AppError> {
    let col = |n: &str| record.column(n);
    let t = col("t")?;
    let zeros = || vec![0.0; t.len()];
    let turned = normal.filter(|n| !Surface::is_x_normal(n));
    let force_norm = col(crate::analysis::FORCE_NORM).unwrap_or_else(|_| {
        let f: Vec<Vec<f64>> = ["fx", "fy", "fz"]
            .iter()
            .map(|k| col(k).unwrap_or_else(|_| zeros()))
            .collect();
        (0..t.len())
            .map(|i| (f[0][i] * f[0][i] + f[1][i] * f[1][i] + f[2][i] * f[2][i]).sqrt())
            .collect()
    });
    let (fx, error_x) = match turned {
        Some(n) => {
            // Along the turned face's normal, from the components.
            let along = |names: [&str; 3]| -> Option<Vec<f64>> {
                let c: Vec<Vec<f64>> = names.iter().map(|k| col(k).ok()).collect::<Option<_>>()?;
                Some(
                    (0..t.len())
                        .map(|i| c[0][i] * n[0] + c[1][i] * n[1] + c[2][i] * n[2])
                        .collect(),
                )
            };
            // A planar task has no z_r: its tip's own height.
            let zr = if col("z_r").is_ok() { "z_r" } else { "z" };
            // The plot envelope's own columns where present: taken row by
            // row before bucketing (the envelope of F·n is not n dotted
            // with the envelopes of F's components).
            use crate::analysis::TaskSignal;
            (
                col(TaskSignal::ForceNormal.name())
                    .ok()
                    .or_else(|| along(["fx", "fy", "fz"]))
                    .unwrap_or_else(zeros),
                col(TaskSignal::ErrorNormal.name()).ok().or_else(|| {
                    along(["x", "y", "z"])
                        .zip(along(["x_r", "y_r", zr]))
                        .map(|(p, r)| p.iter().zip(&r).map(|(a, b)| a - b).collect())
                }),
            )
        }
        None => (
            col("fx").unwrap_or_else(|_| zeros()),
            col("x-x_r").ok().or_else(|| {
                col("x")
                    .ok()
                    .zip(col("x_r").ok())
                    .map(|(x, xr)| x.iter().zip(&xr).map(|(a, b)| a - b).collect())
            }),
        ),
    };
    let contact = col("contact")
        .ok()
        .map(|c| c.iter().map(|v| *v > 0.5).collect());
    let end = t.last().copied().unwrap_or(0.0);
    // The face before anything touches it (it moves on Rapier).
    let surface_rest_x = col("surface_x")
        .ok()
        .and_then(|s| s.into_iter().find(|v| v.is_finite()));
    Ok(Timeline {
        surface_rest_x,
        span: [from.min(end), end],
        t,
        force_x: fx,
        force_norm,
        error_x,
        contact,
        turned: turned.is_some(),
    })
}

/// Render a run from time `from` (s) into `out/frames/` (if `frames`)
/// and `out/video.mp4` (if `video`), with a progress bar on a terminal:
/// each frame shows the row of `record` nearest its time (`record` holds
/// every row, or those a [`Sampler`](crate::sim::Sampler) kept at the
/// frame times); the live strip is drawn from `timeline_record` (see
/// [`timeline`]). `cancel` stops it between two frames: the frames
/// rendered are kept and the video closed with them (none rendered: no
/// video).
#[allow(clippy::too_many_arguments)]
pub fn render_record(
    s: &Scenario,
    model: &Model,
    (record, timeline_record): (&Record, &Record),
    out: &Path,
    frames: bool,
    video: bool,
    from: f64,
    cancel: &CancelToken,
) -> Result<RenderReport, AppError> {
    let mut cfg = s.render.clone();
    cfg.face = s.surface.surface().map(|f| (f.point, f.normal));
    let cfg = &cfg;
    let start = std::time::Instant::now();
    let mut renderer = Renderer::new(model, cfg)?;
    renderer.set_timeline(&timeline(timeline_record, from, cfg.face.map(|f| f.1))?);
    eprintln!(
        "rendering with {} ({}, {})",
        renderer.adapter().name,
        renderer.adapter().backend,
        renderer.adapter().device_type
    );
    let frames_dir = out.join("frames");
    let video_path = out.join("video.mp4");
    let mut sink = FrameSink::new(
        frames.then_some(frames_dir.as_path()),
        video.then_some(video_path.as_path()),
        cfg.width,
        cfg.height,
        cfg.fps,
    )?;
    let col = |n: &str| record.column(n);
    let n = model.dof();
    let t = col("t")?;
    let qs: Vec<Vec<f64>> = (0..n)
        .map(|i| col(&format!("q{i}")))
        .collect::<Result<_, _>>()?;
    let (fx, fy, fz) = (
        col("fx").unwrap_or_default(),
        col("fy").unwrap_or_default(),
        col("fz").unwrap_or_default(),
    );
    let sx = col("surface_x").unwrap_or_default();
    // A planar task has no z_d, z_r: it stays at its tip's height.
    let z_or = |name: &str| col(name).or_else(|_| col("z")).unwrap_or_default();
    let (zd, zr) = (z_or("z_d"), z_or("z_r"));
    let xd = col("x_d").ok().zip(col("y_d").ok());
    let xr = col("x_r").ok().zip(col("y_r").ok());
    let rows = t.len();
    let end = timeline_record
        .column("t")
        .ok()
        .and_then(|t| t.last().copied())
        .or(t.last().copied())
        .unwrap_or(0.0);
    // Frames at k / fps from the first one at or after `from`.
    let first = (from * cfg.fps - 1e-9).ceil().max(0.0) as u64;
    let last = (end * cfg.fps + 1e-9).floor() as u64;
    let count = (last + 1).saturating_sub(first);
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let b = indicatif::ProgressBar::new(count);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} frames, {per_sec}, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let mut frame = FrameState {
        q: vec![0.0; n],
        ..FrameState::default()
    };
    let mut interrupted = false;
    for k in 0..count {
        let tf = (first + k) as f64 / cfg.fps;
        if rows == 0 {
            break;
        }
        if cancel.is_cancelled() {
            interrupted = true;
            break;
        }
        // The row nearest the frame's time.
        let after = t.partition_point(|&v| v < tf).min(rows - 1);
        let i = if after > 0 && tf - t[after - 1] < t[after] - tf {
            after - 1
        } else {
            after
        };
        frame.t = t[i];
        for j in 0..n {
            frame.q[j] = qs[j][i];
        }
        frame.surface_x = sx.get(i).copied().filter(|v| v.is_finite());
        frame.x_d = xd
            .as_ref()
            .map(|(x, y)| [x[i], y[i], zd.get(i).copied().unwrap_or(0.0)]);
        frame.x_r = xr
            .as_ref()
            .map(|(x, y)| [x[i], y[i], zr.get(i).copied().unwrap_or(0.0)]);
        frame.force = [fx[i], fy[i], fz[i]];
        let mut img = sink.take_buffer();
        renderer.render_into(&frame, &mut img)?;
        sink.push(img)?;
        if let Some(b) = &bar {
            b.inc(1);
        } else if k % 250 == 0 {
            eprintln!("  frame {k}/{count}");
        }
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let summary = if interrupted && sink.frames_pushed() == 0 {
        // No frame to close a video with: dropping the sink removes its
        // partial file.
        drop(sink);
        crate::render::SinkSummary {
            frames: 0,
            frames_dir: frames.then_some(frames_dir),
            video: None,
        }
    } else {
        sink.finish()?
    };
    if interrupted {
        eprintln!(
            "  rendering interrupted after {} of {count} frames{}",
            summary.frames,
            match &summary.video {
                Some(v) => format!(": {} holds them", v.path.display()),
                None if video => ": no video (no frame)".to_string(),
                None => String::new(),
            }
        );
    }
    let wall = start.elapsed().as_secs_f64();
    Ok(RenderReport {
        adapter: renderer.adapter().clone(),
        frames: summary.frames,
        frames_planned: count,
        interrupted,
        from_s: first as f64 / cfg.fps,
        frames_dir: summary.frames_dir.map(|p| p.display().to_string()),
        video: summary.video,
        wall_time_s: wall,
        frames_per_second: summary.frames as f64 / wall.max(1e-9),
    })
}
