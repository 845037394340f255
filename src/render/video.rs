//! H.264 encoding (openh264) and MP4 muxing (muxide), in-process.

use super::RenderError;
use image::RgbaImage;
use openh264::encoder::{
    Complexity, Encoder, EncoderConfig, FrameType, IntraFramePeriod, QpRange, VuiConfig,
};
use openh264::formats::{RgbaSliceU8, YUVBuffer};
use openh264::OpenH264API;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// What a finished video holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VideoInfo {
    /// The MP4 file.
    pub path: PathBuf,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frame rate, frames per second.
    pub fps: f64,
    /// Number of frames pushed (the video lasts `frames / fps` s).
    pub frames: u64,
    /// Frames the encoder's rate control dropped (the previous frame is
    /// shown instead); the MP4 holds `frames − skipped_frames` samples.
    /// Rare at the default bit rate.
    pub skipped_frames: u64,
    /// Duration, s (`frames / fps`).
    pub duration_s: f64,
    /// File size, bytes.
    pub bytes: u64,
    /// Target bit rate given to the encoder, bit/s.
    pub bitrate_bps: u32,
    /// Codec description: `"h264 (avc1, yuv420p)"`.
    pub codec: String,
}

/// Writes RGBA frames as an H.264 MP4 file (`avc1`, YUV 4:2:0, BT.601
/// limited range signalled in the stream, `moov` before `mdat` so it plays
/// while downloading), encoded with openh264 and muxed in-process.
///
/// Frames go to a temporary file `.<name>.partial` in the same folder, which
/// [`finish`](VideoWriter::finish) renames to the final name; a writer
/// dropped without `finish` removes it, so no half-written video is left.
/// The muxer keeps the encoded frames in memory until `finish` (about the
/// size of the final file).
///
/// Encoder settings: openh264's quality rate control at the target bit rate
/// with frame skipping allowed (a skipped frame is counted in
/// [`VideoInfo::skipped_frames`] and the previous one stays on screen),
/// `max_frame_rate = fps`, an IDR frame every 2 s, QP 4–36, BT.601
/// limited-range colour (matching openh264's RGB → YUV conversion),
/// low complexity (cheaper frames for a slightly larger file at the same
/// picture quality), one encoder thread (openh264's automatic threading
/// does not speed up these single-slice frames, and extra threads would
/// compete with the renderer's).
pub struct VideoWriter {
    encoder: Encoder,
    muxer: Option<muxide::api::Muxer<BufWriter<File>>>,
    yuv: YUVBuffer,
    bitstream: Vec<u8>,
    path: PathBuf,
    tmp_path: PathBuf,
    width: u32,
    height: u32,
    fps: f64,
    bitrate: u32,
    frames: u64,
    skipped: u64,
}

impl VideoWriter {
    /// Default target bit rate for a `width × height` video at `fps`, bit/s:
    /// 0.12 bit per pixel per frame, clamped to 1–16 Mbit/s (5.5 Mbit/s at
    /// 1280×720, 50 fps).
    pub fn default_bitrate(width: u32, height: u32, fps: f64) -> u32 {
        (width as f64 * height as f64 * fps * 0.12).clamp(1.0e6, 16.0e6) as u32
    }

    /// Start a video at `path` of `width × height` pixels (both even, at
    /// most 3840×2160) at `fps` frames per second, with the
    /// [default bit rate](VideoWriter::default_bitrate).
    pub fn create(
        path: impl AsRef<Path>,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<VideoWriter, RenderError> {
        Self::with_bitrate(
            path,
            width,
            height,
            fps,
            Self::default_bitrate(width, height, fps),
        )
    }

    /// [`create`](VideoWriter::create) with an explicit target bit rate, bit/s.
    pub fn with_bitrate(
        path: impl AsRef<Path>,
        width: u32,
        height: u32,
        fps: f64,
        bitrate_bps: u32,
    ) -> Result<VideoWriter, RenderError> {
        let path = path.as_ref().to_path_buf();
        let err = |m: String| RenderError::Video {
            path: path.display().to_string(),
            message: m,
        };
        if width == 0 || height == 0 || width % 2 != 0 || height % 2 != 0 {
            return Err(err(format!(
                "frame size {width}x{height}: H.264 4:2:0 needs an even, positive width and height"
            )));
        }
        if width.max(height) > 3840 || width.min(height) > 2160 {
            return Err(err(format!(
                "frame size {width}x{height} exceeds 3840x2160"
            )));
        }
        if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
            return Err(err(format!("frame rate {fps} must be in (0, 1000]")));
        }
        let config = EncoderConfig::new()
            .bitrate(openh264::encoder::BitRate::from_bps(
                bitrate_bps.max(10_000),
            ))
            .max_frame_rate(openh264::encoder::FrameRate::from_hz(fps as f32))
            .skip_frames(true)
            .intra_frame_period(IntraFramePeriod::from_num_frames(
                (2.0 * fps).round().max(1.0) as u32,
            ))
            .qp(QpRange::new(4, 36))
            .vui(VuiConfig::bt601())
            .complexity(Complexity::Low)
            .num_threads(1);
        let encoder = Encoder::with_api_config(OpenH264API::from_source(), config)
            .map_err(|e| err(format!("creating the H.264 encoder: {e}")))?;
        let name = path
            .file_name()
            .ok_or_else(|| err("not a file path".to_string()))?
            .to_string_lossy()
            .to_string();
        let tmp_path = path.with_file_name(format!(".{name}.partial"));
        let file = File::create(&tmp_path).map_err(|e| RenderError::io(&tmp_path, e))?;
        let muxer = muxide::api::MuxerBuilder::new(BufWriter::new(file))
            .video(muxide::api::VideoCodec::H264, width, height, fps)
            .with_fast_start(true)
            .build()
            .map_err(|e| err(format!("creating the MP4 muxer: {e}")))?;
        Ok(VideoWriter {
            encoder,
            muxer: Some(muxer),
            yuv: YUVBuffer::new(width as usize, height as usize),
            bitstream: Vec::new(),
            path,
            tmp_path,
            width,
            height,
            fps,
            bitrate: bitrate_bps,
            frames: 0,
            skipped: 0,
        })
    }

    fn err(&self, m: String) -> RenderError {
        RenderError::Video {
            path: self.path.display().to_string(),
            message: m,
        }
    }

    /// Frames pushed so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Encode one frame (must be `width × height`); it is shown for `1/fps` s
    /// from time `n/fps`, `n` = frames pushed before it.
    pub fn push(&mut self, img: &RgbaImage) -> Result<(), RenderError> {
        if img.width() != self.width || img.height() != self.height {
            return Err(self.err(format!(
                "frame {} is {}x{}, the video is {}x{}",
                self.frames,
                img.width(),
                img.height(),
                self.width,
                self.height
            )));
        }
        self.yuv.read_rgba8(RgbaSliceU8::new(
            img.as_raw(),
            (self.width as usize, self.height as usize),
        ));
        let ts_ms = (self.frames as f64 * 1000.0 / self.fps).round() as u64;
        let (keyframe, res) = match self
            .encoder
            .encode_at(&self.yuv, openh264::Timestamp::from_millis(ts_ms))
        {
            Ok(bs) => {
                self.bitstream.clear();
                bs.write_vec(&mut self.bitstream);
                (
                    matches!(bs.frame_type(), FrameType::IDR | FrameType::I),
                    Ok(()),
                )
            }
            Err(e) => (false, Err(e)),
        };
        res.map_err(|e| self.err(format!("encoding frame {}: {e}", self.frames)))?;
        if self.bitstream.is_empty() {
            // Rate control skipped this frame: the previous one stays on
            // screen until the next sample's time stamp.
            if self.frames == 0 {
                return Err(self.err("the encoder produced no data for the first frame".into()));
            }
            self.skipped += 1;
            self.frames += 1;
            return Ok(());
        }
        let pts = self.frames as f64 / self.fps;
        let muxer = self.muxer.as_mut().ok_or_else(|| RenderError::Video {
            path: self.path.display().to_string(),
            message: "already finished".into(),
        })?;
        if let Err(e) = muxer.write_video(pts, &self.bitstream, keyframe) {
            return Err(self.err(format!("muxing frame {}: {e}", self.frames)));
        }
        self.frames += 1;
        Ok(())
    }

    /// Write the MP4 index, close the file and move it to its final name.
    /// On error the partial file is removed.
    pub fn finish(mut self) -> Result<VideoInfo, RenderError> {
        let result = self.finish_inner();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.tmp_path);
        }
        result
    }

    fn finish_inner(&mut self) -> Result<VideoInfo, RenderError> {
        let mut muxer = self
            .muxer
            .take()
            .ok_or_else(|| self.err("already finished".into()))?;
        if self.frames == 0 {
            return Err(self.err("no frames were pushed".into()));
        }
        muxer
            .finish_in_place()
            .map_err(|e| self.err(format!("finishing the MP4: {e}")))?;
        let mut w = muxer.into_writer();
        w.flush().map_err(|e| RenderError::io(&self.tmp_path, e))?;
        let file = w
            .into_inner()
            .map_err(|e| RenderError::io(&self.tmp_path, e.into_error()))?;
        file.sync_all()
            .map_err(|e| RenderError::io(&self.tmp_path, e))?;
        drop(file);
        std::fs::rename(&self.tmp_path, &self.path).map_err(|e| RenderError::io(&self.path, e))?;
        let bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
        Ok(VideoInfo {
            path: self.path.clone(),
            width: self.width,
            height: self.height,
            fps: self.fps,
            frames: self.frames,
            skipped_frames: self.skipped,
            duration_s: self.frames as f64 / self.fps,
            bytes,
            bitrate_bps: self.bitrate,
            codec: "h264 (avc1, yuv420p)".to_string(),
        })
    }
}

impl Drop for VideoWriter {
    fn drop(&mut self) {
        if self.muxer.is_some() {
            // Not finished: drop the muxer (closing the file), remove the partial file.
            self.muxer = None;
            let _ = std::fs::remove_file(&self.tmp_path);
        }
    }
}
