//! A second thread that writes PNG frames and/or the video, fed through a
//! bounded channel.

use super::video::{VideoInfo, VideoWriter};
use super::RenderError;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageEncoder, RgbaImage};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Frames the channel holds before [`FrameSink::push`] blocks. Default of
/// [`FrameSink::new`].
pub const DEFAULT_SINK_CAPACITY: usize = 4;

/// What a [`FrameSink`] wrote.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SinkSummary {
    /// Frames written (to every output that was asked for).
    pub frames: u64,
    /// Folder of the PNG frames `frame_00000.png`, …; `None` if none were written.
    pub frames_dir: Option<PathBuf>,
    /// The video, if one was written.
    pub video: Option<VideoInfo>,
}

/// Writes frames on a worker thread: PNGs named `frame_00000.png`,
/// `frame_00001.png`, … (fast compression) into a folder, and/or an MP4
/// video through [`VideoWriter`].
///
/// [`push`](FrameSink::push) hands a frame over through a bounded channel
/// (blocking while [`DEFAULT_SINK_CAPACITY`] frames are queued), so
/// encoding overlaps with rendering and simulating. Images the worker has
/// written come back through [`take_buffer`](FrameSink::take_buffer), so a
/// render loop (`take_buffer`,
/// [`Renderer::render_into`](super::Renderer::render_into), `push`)
/// allocates only the few images in flight instead of one per frame.
/// [`finish`](FrameSink::finish) waits for the queue to drain and closes the
/// video. Dropping the sink without `finish` also drains the queue and closes
/// the video (a valid file of the frames so far).
pub struct FrameSink {
    tx: Option<SyncSender<RgbaImage>>,
    spare: Receiver<RgbaImage>,
    worker: Option<JoinHandle<Result<SinkSummary, RenderError>>>,
    done: Arc<AtomicU64>,
    pushed: u64,
    width: u32,
    height: u32,
}

impl FrameSink {
    /// Start a sink for `width × height` frames at `fps` (frames per second
    /// of the video). `frames_dir`: folder for PNG frames (created if
    /// missing); `video`: path of the MP4 (its folder must exist; width and
    /// height must be even). With neither, frames are only counted.
    /// Errors (bad folder, odd size, …) are reported here, before any frame.
    pub fn new(
        frames_dir: Option<&Path>,
        video: Option<&Path>,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<FrameSink, RenderError> {
        Self::with_capacity(frames_dir, video, width, height, fps, DEFAULT_SINK_CAPACITY)
    }

    /// [`new`](FrameSink::new) with a queue of `capacity` frames (≥ 1).
    pub fn with_capacity(
        frames_dir: Option<&Path>,
        video: Option<&Path>,
        width: u32,
        height: u32,
        fps: f64,
        capacity: usize,
    ) -> Result<FrameSink, RenderError> {
        if let Some(d) = frames_dir {
            std::fs::create_dir_all(d).map_err(|e| RenderError::io(d, e))?;
        }
        let writer = match video {
            Some(p) => Some(VideoWriter::create(p, width, height, fps)?),
            None => None,
        };
        let frames_dir = frames_dir.map(Path::to_path_buf);
        let (tx, rx) = sync_channel::<RgbaImage>(capacity.max(1));
        // Written images go back for reuse; beyond what the queue can hold
        // they are dropped.
        let (spare_tx, spare) = sync_channel::<RgbaImage>(capacity.max(1) + 2);
        let done = Arc::new(AtomicU64::new(0));
        let done_w = done.clone();
        let worker = std::thread::Builder::new()
            .name("adpsim-frame-sink".into())
            .spawn(move || -> Result<SinkSummary, RenderError> {
                let mut writer = writer;
                let mut n: u64 = 0;
                let mut png = Vec::new();
                for img in rx {
                    if let Some(dir) = &frames_dir {
                        let path = dir.join(format!("frame_{n:05}.png"));
                        write_png(&path, &img, &mut png)?;
                    }
                    if let Some(w) = writer.as_mut() {
                        w.push(&img)?;
                    }
                    n += 1;
                    done_w.store(n, Ordering::Release);
                    let _ = spare_tx.try_send(img);
                }
                let video = match writer {
                    Some(w) => Some(w.finish()?),
                    None => None,
                };
                Ok(SinkSummary {
                    frames: n,
                    frames_dir,
                    video,
                })
            })
            .map_err(|e| RenderError::Sink(format!("cannot start the worker thread: {e}")))?;
        Ok(FrameSink {
            tx: Some(tx),
            spare,
            worker: Some(worker),
            done,
            pushed: 0,
            width,
            height,
        })
    }

    /// Queue a frame (blocks while the queue is full). If the worker has
    /// stopped on an error, that error is returned.
    pub fn push(&mut self, img: RgbaImage) -> Result<(), RenderError> {
        if img.width() != self.width || img.height() != self.height {
            return Err(RenderError::Sink(format!(
                "frame {} is {}x{}, the sink expects {}x{}",
                self.pushed,
                img.width(),
                img.height(),
                self.width,
                self.height
            )));
        }
        let tx = self
            .tx
            .as_ref()
            .ok_or_else(|| RenderError::Sink("already finished".into()))?;
        if tx.send(img).is_err() {
            // The worker hung up: it returned an error (or panicked).
            self.tx = None;
            return Err(self
                .join()
                .err()
                .unwrap_or_else(|| RenderError::Sink("worker stopped".into())));
        }
        self.pushed += 1;
        Ok(())
    }

    /// A `width × height` image to render the next frame into: one the
    /// worker has finished writing (holding that old frame), or a new
    /// (black, transparent) one if none has come back yet. Never blocks.
    pub fn take_buffer(&mut self) -> RgbaImage {
        match self.spare.try_recv() {
            Ok(img) if img.width() == self.width && img.height() == self.height => img,
            _ => RgbaImage::new(self.width, self.height),
        }
    }

    /// Frames queued so far.
    pub fn frames_pushed(&self) -> u64 {
        self.pushed
    }

    /// Frames fully written so far (readable from any thread through
    /// [`progress`](FrameSink::progress)).
    pub fn frames_done(&self) -> u64 {
        self.done.load(Ordering::Acquire)
    }

    /// Shared counter of frames fully written, for progress reports.
    pub fn progress(&self) -> Arc<AtomicU64> {
        self.done.clone()
    }

    fn join(&mut self) -> Result<SinkSummary, RenderError> {
        match self.worker.take() {
            Some(h) => h
                .join()
                .unwrap_or_else(|_| Err(RenderError::Sink("the worker thread panicked".into()))),
            None => Err(RenderError::Sink("already finished".into())),
        }
    }

    /// Wait until every queued frame is written, close the video, and say
    /// what was written.
    pub fn finish(mut self) -> Result<SinkSummary, RenderError> {
        self.tx = None;
        self.join()
    }
}

impl Drop for FrameSink {
    fn drop(&mut self) {
        self.tx = None;
        if self.worker.is_some() {
            let _ = self.join();
        }
    }
}

/// Write `img` as a PNG with fast compression; `buf` is scratch space.
fn write_png(path: &Path, img: &RgbaImage, buf: &mut Vec<u8>) -> Result<(), RenderError> {
    buf.clear();
    PngEncoder::new_with_quality(&mut *buf, CompressionType::Fast, FilterType::Adaptive)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| RenderError::Png {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
    std::fs::write(path, &buf).map_err(|e| RenderError::io(path, e))
}
