//! The renderer's settings: the scenario's `[render]` section, defined,
//! defaulted and checked here. Plain data, compiled with or without the
//! `render` feature, so a scenario can be read and checked by a build that
//! cannot render.

use crate::config::{check, check_each, InvalidSetting};
use serde::{Deserialize, Serialize};

/// Which camera the renderer uses.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum CameraKind {
    /// Perspective view from above and in front of the arm — from the side it
    /// reaches towards in the task (`+x`, `+y`, `+z` of the base), looking
    /// back at the base, so the end effector's outer half and the plate's
    /// `+x` face are in view — framing the whole workspace (a disc of the
    /// arm's reach around its base) and the contact plate. World `+x` points
    /// to the left of the image. The default.
    #[default]
    Perspective,
    /// Orthographic view straight down the `−z` axis: world `+x` to the right
    /// of the image, `+y` up, framing the same region.
    TopDown,
}

impl CameraKind {
    /// Every camera, in the order [`names`](CameraKind::names) lists them.
    pub const ALL: [CameraKind; 2] = [CameraKind::Perspective, CameraKind::TopDown];

    /// The name a scenario file and the command line use: `"perspective"`,
    /// `"top_down"` (the same as serde's).
    pub fn as_str(self) -> &'static str {
        match self {
            CameraKind::Perspective => "perspective",
            CameraKind::TopDown => "top_down",
        }
    }

    /// The names of [`ALL`](CameraKind::ALL), for help texts and error messages.
    pub fn names() -> [&'static str; 2] {
        Self::ALL.map(CameraKind::as_str)
    }
}

impl std::fmt::Display for CameraKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for CameraKind {
    type Err = InvalidSetting;

    /// Parse a name of [`CameraKind::names`]; the error (key `camera`) lists them.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| {
                InvalidSetting::new(
                    "camera",
                    format!("{s:?}"),
                    format!("one of {}", Self::names().join(", ")),
                )
            })
    }
}

/// What [`RenderConfig::backends`] accepts, for error messages.
pub const BACKEND_NAMES: &str = "auto, all, or a comma-separated list of vulkan (vk), \
                                 gl (gles, opengl), metal (mtl), dx12 (d3d12)";

/// One graphics backend a [`RenderConfig::backends`] list names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Backend {
    Vulkan,
    Gl,
    Metal,
    Dx12,
}

/// A parsed [`RenderConfig::backends`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum BackendChoice {
    /// `$WGPU_BACKEND` if set, else all.
    Auto,
    /// Every backend wgpu was built with.
    All,
    /// These (at least one).
    Only(Vec<Backend>),
}

/// Parse a backends setting (case and surrounding spaces ignored; empty
/// means `auto`). The name check lives here, without wgpu, so that a build
/// without the `render` feature rejects the same settings; the renderer
/// turns the result into wgpu's flags. `key` names the setting in the error.
pub(crate) fn parse_backends(key: &str, text: &str) -> Result<BackendChoice, InvalidSetting> {
    let s = text.trim().to_ascii_lowercase();
    match s.as_str() {
        "" | "auto" => return Ok(BackendChoice::Auto),
        "all" => return Ok(BackendChoice::All),
        _ => {}
    }
    let mut list = Vec::new();
    for name in s.split(',').map(str::trim) {
        list.push(match name {
            "vulkan" | "vk" => Backend::Vulkan,
            "gl" | "gles" | "opengl" => Backend::Gl,
            "metal" | "mtl" => Backend::Metal,
            "dx12" | "d3d12" => Backend::Dx12,
            _ => return Err(InvalidSetting::new(key, format!("{text:?}"), BACKEND_NAMES)),
        });
    }
    Ok(BackendChoice::Only(list))
}

/// Settings of the renderer and of the frames it writes: the scenario's
/// `[render]` section.
///
/// Every field has a default, so an empty table (or JSON object `{}`) is a
/// valid configuration. [`validate`](RenderConfig::validate) checks the
/// values; settings that depend on the adapter (the largest image it can
/// draw, whether it has 4× MSAA) are checked when a renderer is created.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct RenderConfig {
    /// Image width, pixels, ≥ 1. Default 1280. Must be even for video output.
    pub width: u32,
    /// Image height, pixels, ≥ 1. Default 720. Must be even for video output.
    pub height: u32,
    /// Frames per second of simulated time (frame spacing `1/fps` s), also
    /// the video's frame rate, > 0. Default 50.
    pub fps: f64,
    /// Camera: `"perspective"` (default) or `"top_down"`.
    pub camera: CameraKind,
    /// Length of the force arrow per newton of sensed force in the full
    /// view, m/N, ≥ 0. Default 0: automatic — the run's steady contact force
    /// (the median |F| over the samples in contact) spans `force_fraction`
    /// of the view's radius (the arm's reach); 5 m/N where the renderer is
    /// not given the run's forces ([`Renderer::set_timeline`](super::Renderer::set_timeline)).
    /// The inset's arrow is the same fraction of its own radius.
    pub force_scale: f64,
    /// With `force_scale = 0`: the fraction of a view's radius that the
    /// steady contact force's arrow spans, > 0. Default 0.3.
    pub force_fraction: f64,
    /// Longest force arrow drawn in the full view, m, ≥ 0 (in the inset, the same
    /// fraction of its radius); longer ones are clipped to this. Default 0.4.
    pub force_max_length: f64,
    /// Graphics backends to try: `"auto"` (default: `$WGPU_BACKEND` if set,
    /// else all), `"all"`, or a comma list of `vulkan`/`vk`, `gl`/`gles`/
    /// `opengl`, `metal`, `dx12`. The best adapter found is used (a real GPU
    /// before a software one, Vulkan before GL).
    pub backends: String,
    /// Background (clear) colour, RGBA 0–1; alpha is ignored (images are
    /// opaque). Default `[0.96, 0.97, 0.99, 1]`.
    pub background: [f32; 4],
    /// Draw the text overlay (time and force) in the top-left corner. Default true.
    pub overlay: bool,
    /// Multisample anti-aliasing samples: 1 or 4 (any other value is refused). Default 4 (falls back to 1
    /// where the adapter lacks 4×).
    pub msaa: u32,
    /// Extent of the contact plate along world `y`, `[min, max]`, m. Default `[0, 1]`.
    pub surface_y: [f64; 2],
    /// Extent of the contact plate along world `z`, `[min, max]`, m. Default `[-0.1, 0.1]`.
    pub surface_z: [f64; 2],
    /// Thickness of the plate behind its face (towards `−x`), m, > 0. Default 0.02.
    pub surface_thickness: f64,
    /// Plate colour, RGBA 0–1; alpha below 1 draws it translucent. Default
    /// `[0.72, 0.74, 0.78, 0.55]`.
    pub surface_color: [f32; 4],
    /// The face drawn, `(point, unit normal)`, world frame: not a scenario
    /// key, the run sets it from `[surface]`. `None`, or a normal along
    /// `+x`: the paper's wall at the frame's `surface_x`. Another normal
    /// turns the plate as the Rapier plate is turned, centred on the point
    /// (`surface_y`, `surface_z` then give its spans along the turned `y`
    /// and `z` axes).
    #[serde(skip)]
    #[schemars(skip)]
    pub face: Option<([f64; 3], [f64; 3])>,
    /// Centre of the region the camera keeps in frame, world, m. Default
    /// `None`: the arm's base (first joint origin).
    pub view_center: Option<[f64; 3]>,
    /// Radius of the region the camera keeps in frame, m. Default `None`: the
    /// arm's reach (sum of link lengths), plus the plate.
    pub view_radius: Option<f64>,
    /// Show beside the full view an inset zoomed on the contact: looking
    /// down on the end effector, which it follows, `inset_radius` around
    /// it. Default true. (Frames under 480×270 px have neither inset nor
    /// plots.)
    pub inset: bool,
    /// Half-width of the region the inset shows around the end effector, m, > 0.
    /// Default 0.05.
    pub inset_radius: f64,
    /// Draw below the views a strip of live plots of the run — the force
    /// `F_x` and the tracking error `x − x_r` over time, with a cursor at
    /// the frame's time. Default true.
    pub plots: bool,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            fps: 50.0,
            camera: CameraKind::Perspective,
            force_scale: 0.0,
            force_fraction: 0.3,
            force_max_length: 0.4,
            backends: "auto".to_string(),
            background: [0.96, 0.97, 0.99, 1.0],
            overlay: true,
            msaa: 4,
            surface_y: [0.0, 1.0],
            surface_z: [-0.1, 0.1],
            surface_thickness: 0.02,
            surface_color: [0.72, 0.74, 0.78, 0.55],
            face: None,
            view_center: None,
            view_radius: None,
            inset: true,
            inset_radius: 0.05,
            plots: true,
        }
    }
}

impl RenderConfig {
    /// Check the settings; the error names the field by its bare key
    /// (`width`, `fps`, `backends`, …) for the scenario loader to prefix with
    /// `render.`.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        if self.width == 0 {
            return Err(InvalidSetting::new("width", self.width, "≥ 1 pixel"));
        }
        if self.height == 0 {
            return Err(InvalidSetting::new("height", self.height, "≥ 1 pixel"));
        }
        check("fps", self.fps, |v| v > 0.0, "> 0 frames/s")?;
        check(
            "force_scale",
            self.force_scale,
            |v| v >= 0.0,
            "≥ 0 m/N (0: automatic)",
        )?;
        check(
            "force_fraction",
            self.force_fraction,
            |v| v > 0.0 && v <= 1.0,
            "in (0, 1]",
        )?;
        check("inset_radius", self.inset_radius, |v| v > 0.0, "> 0 m")?;
        check(
            "force_max_length",
            self.force_max_length,
            |v| v >= 0.0,
            "≥ 0 m",
        )?;
        parse_backends("backends", &self.backends)?;
        if self.msaa != 1 && self.msaa != 4 {
            return Err(InvalidSetting::new("msaa", self.msaa, "1 or 4"));
        }
        if let Some(r) = self.view_radius {
            check("view_radius", r, |v| v > 0.0, "> 0 m")?;
        }
        if let Some(c) = self.view_center {
            check_each("view_center", &c, |_| true, "finite, m")?;
        }
        check(
            "surface_thickness",
            self.surface_thickness,
            |v| v > 0.0,
            "> 0 m",
        )?;
        for (key, [lo, hi]) in [("surface_y", self.surface_y), ("surface_z", self.surface_z)] {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(InvalidSetting::new(
                    key,
                    format!("[{lo}, {hi}]"),
                    "[min, max] with min < max, finite, m",
                ));
            }
        }
        for (key, colour) in [
            ("background", self.background),
            ("surface_color", self.surface_color),
        ] {
            let rgba = colour.map(f64::from);
            check_each(key, &rgba, |v| (0.0..=1.0).contains(&v), "in [0, 1]")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(RenderConfig::default().validate(), Ok(()));
    }

    #[test]
    fn each_check_names_its_field() {
        let key = |f: fn(&mut RenderConfig)| {
            let mut c = RenderConfig::default();
            f(&mut c);
            c.validate().unwrap_err().key
        };
        assert_eq!(key(|c| c.width = 0), "width");
        assert_eq!(key(|c| c.height = 0), "height");
        assert_eq!(key(|c| c.fps = 0.0), "fps");
        assert_eq!(key(|c| c.fps = f64::NAN), "fps");
        assert_eq!(key(|c| c.force_scale = -1.0), "force_scale");
        assert_eq!(key(|c| c.force_fraction = 0.0), "force_fraction");
        assert_eq!(key(|c| c.force_fraction = 1.5), "force_fraction");
        assert_eq!(key(|c| c.inset_radius = 0.0), "inset_radius");
        assert_eq!(
            key(|c| c.force_max_length = f64::INFINITY),
            "force_max_length"
        );
        assert_eq!(key(|c| c.msaa = 2), "msaa");
        assert_eq!(key(|c| c.view_radius = Some(0.0)), "view_radius");
        assert_eq!(key(|c| c.backends = "glide".into()), "backends");
    }

    #[test]
    fn backend_names() {
        use Backend::*;
        for (text, want) in [
            ("", BackendChoice::Auto),
            (" Auto ", BackendChoice::Auto),
            ("all", BackendChoice::All),
            ("vk", BackendChoice::Only(vec![Vulkan])),
            ("GL, vulkan", BackendChoice::Only(vec![Gl, Vulkan])),
            ("gles,opengl", BackendChoice::Only(vec![Gl, Gl])),
            (
                "metal,mtl,dx12,d3d12",
                BackendChoice::Only(vec![Metal, Metal, Dx12, Dx12]),
            ),
        ] {
            assert_eq!(parse_backends("backends", text), Ok(want), "{text:?}");
        }
        for bad in ["glide", "gl,", "all,gl", "vulkan;gl"] {
            let e = parse_backends("backends", bad).unwrap_err();
            assert_eq!(e.key, "backends");
            let msg = e.to_string();
            for name in [
                "auto", "all", "vulkan", "vk", "gl", "gles", "opengl", "metal", "dx12",
            ] {
                assert!(msg.contains(name), "{msg} lacks {name}");
            }
        }
    }

    #[test]
    fn camera_names_round_trip() {
        assert_eq!(CameraKind::names(), ["perspective", "top_down"]);
        for k in CameraKind::ALL {
            assert_eq!(k.as_str().parse::<CameraKind>(), Ok(k));
            assert_eq!(k.to_string(), k.as_str());
            // The same names as the scenario file's.
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.as_str()));
        }
        let e = "side".parse::<CameraKind>().unwrap_err();
        assert_eq!(e.key, "camera");
        let msg = e.to_string();
        assert!(
            msg.contains("perspective") && msg.contains("top_down"),
            "{msg}"
        );
    }
}
