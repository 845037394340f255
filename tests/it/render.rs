//! Tests of the off-screen renderer and the video writer (feature `render`).
//!
//! They render for real on whatever adapter wgpu finds — on a machine without
//! a GPU, Mesa's llvmpipe — and assert on pixel values and on the MP4 boxes,
//! never on golden files. Set `ADPSIM_RENDER_TEST_OUT=dir` to keep the
//! rendered images for a look.

use adpsim::model::{forward_kinematics, Data, Model};
use adpsim::render::{
    CameraKind, FrameSink, FrameState, RenderConfig, RenderError, Renderer, VideoWriter,
};
use image::RgbaImage;
use std::path::{Path, PathBuf};

fn model() -> Model {
    Model::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap()
}

fn small(width: u32, height: u32) -> RenderConfig {
    RenderConfig {
        width,
        height,
        overlay: false,
        ..RenderConfig::default()
    }
}

/// A pose whose second link points towards the default camera (on the +x,
/// +y side), so the end-effector sphere's outer half — the part not inside
/// the link's 0.05 m box — faces it.
const Q_A: [f64; 2] = [0.3, 1.5];
/// The task's pose: end effector at (0.3, 0.5), elbow on the +x side.
const Q_TASK: [f64; 2] = [0.0824, 1.8965];

fn frame(q: &[f64]) -> FrameState {
    FrameState {
        t: 0.0,
        q: q.to_vec(),
        surface_x: Some(0.0),
        x_d: Some([0.03, 0.5, 0.0]),
        x_r: Some([0.05, 0.5, 0.0]),
        force: [0.0; 3],
    }
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("adpsim-render-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn keep(img: &RgbaImage, name: &str) {
    if let Ok(dir) = std::env::var("ADPSIM_RENDER_TEST_OUT") {
        std::fs::create_dir_all(&dir).unwrap();
        img.save(Path::new(&dir).join(name)).unwrap();
    }
}

/// End-effector position and the unit direction of the last link, world.
fn ee_and_link_dir(m: &Model, q: &[f64]) -> ([f64; 3], [f64; 3]) {
    let mut d = Data::new(m);
    forward_kinematics(m, &mut d, q);
    let ee = d.ee_position;
    let elbow = d.joint_origin[m.dof() - 1];
    let u = (ee - elbow).normalize();
    ([ee.x, ee.y, ee.z], [u.x, u.y, u.z])
}

fn pixel_at(img: &RgbaImage, p: [f64; 2]) -> [u8; 4] {
    assert!(
        p[0] >= 0.0 && p[1] >= 0.0 && p[0] < img.width() as f64 && p[1] < img.height() as f64,
        "{p:?} outside the image"
    );
    img.get_pixel(p[0] as u32, p[1] as u32).0
}

fn is_red(c: [u8; 4]) -> bool {
    c[0] >= 100 && c[0] as u32 >= 2 * c[1] as u32 + 20 && c[0] as u32 >= 2 * c[2] as u32 + 20
}

fn background_u8(cfg: &RenderConfig) -> [u8; 3] {
    [0, 1, 2].map(|k| (cfg.background[k] * 255.0).round() as u8)
}

fn close(a: [u8; 4], b: [u8; 3], tol: u8) -> bool {
    (0..3).all(|k| a[k].abs_diff(b[k]) <= tol)
}

#[test]
fn adapter_is_found_and_serialises() {
    let r = Renderer::new(&model(), &small(64, 48))
        .expect("an adapter (llvmpipe on a CPU-only machine)");
    let a = r.adapter();
    eprintln!("adapter: {a:?}");
    assert!(!a.name.is_empty());
    assert!(
        ["vulkan", "gl", "metal", "dx12"].contains(&a.backend.as_str()),
        "{a:?}"
    );
    let json = serde_json::to_string(a).unwrap();
    assert!(json.contains("\"device_type\""), "{json}");
}

/// Zoomed onto the end effector, the pixel over its outer half is red (the
/// URDF's 0.9, 0.1, 0.1, shaded), for both cameras and an odd image width
/// (rows padded to 256 bytes on readback).
#[test]
fn end_effector_pixel_has_its_colour() {
    let m = model();
    let (ee, u) = ee_and_link_dir(&m, &Q_A);
    let r_ee = m.ee.sphere_radius.unwrap();
    let probe = [0, 1, 2].map(|k| ee[k] + 0.7 * r_ee * u[k]);
    for camera in [CameraKind::Perspective, CameraKind::TopDown] {
        for width in [160, 161] {
            let cfg = RenderConfig {
                camera,
                view_center: Some(ee),
                view_radius: Some(0.08),
                ..small(width, 120)
            };
            let mut r = Renderer::new(&m, &cfg).unwrap();
            let img = r.render(&frame(&Q_A)).unwrap();
            keep(&img, &format!("ee_{camera:?}_{width}.png"));
            assert_eq!((img.width(), img.height()), (width, 120));
            let c = pixel_at(&img, r.project(probe).unwrap());
            assert!(
                is_red(c),
                "{camera:?} {width}: pixel {c:?} at the end effector is not red"
            );
        }
    }
}

/// In the full default view: the end effector is red where it is projected,
/// the top corners far from the arm are the background colour, and the
/// image changes when the arm moves.
#[test]
fn full_view_pixels() {
    let m = model();
    for (width, height) in [(160, 120), (161, 120)] {
        let cfg = small(width, height);
        let mut r = Renderer::new(&m, &cfg).unwrap();
        let a = r.render(&frame(&Q_A)).unwrap();
        keep(&a, &format!("full_{width}_a.png"));
        let (ee, u) = ee_and_link_dir(&m, &Q_A);
        let probe = [0, 1, 2].map(|k| ee[k] + 0.5 * 0.02 * u[k]);
        let c = pixel_at(&a, r.project(probe).unwrap());
        assert!(
            is_red(c),
            "{width}: pixel {c:?} at the end effector is not red"
        );

        let bg = background_u8(&cfg);
        for (x, y) in [(1, 1), (width - 2, 1), (width / 2, 0)] {
            let c = a.get_pixel(x, y).0;
            assert!(
                close(c, bg, 2),
                "{width}: ({x},{y}) = {c:?}, background {bg:?}"
            );
        }
        for p in a.pixels() {
            assert_eq!(p.0[3], 255, "images are opaque");
        }

        let b = r.render(&frame(&Q_TASK)).unwrap();
        keep(&b, &format!("full_{width}_b.png"));
        let changed = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
        assert!(
            changed > 50,
            "{width}: only {changed} pixels changed when the arm moved"
        );
        // Rendering the same state again gives the same image.
        let a2 = r.render(&frame(&Q_A)).unwrap();
        assert_eq!(a, a2, "{width}: rendering is not repeatable");
        assert_eq!(r.frames_rendered(), 3);
    }
}

/// Markers, plate, force arrow and overlay each change the image.
#[test]
fn scene_elements_show() {
    let m = model();
    let cfg = RenderConfig {
        view_center: Some([0.15, 0.5, 0.0]),
        view_radius: Some(0.25),
        ..small(200, 150)
    };
    let mut r = Renderer::new(&m, &cfg).unwrap();
    let bare = FrameState {
        q: Q_TASK.to_vec(),
        ..FrameState::default()
    };
    let base = r.render(&bare).unwrap();
    let diff = |img: &RgbaImage| {
        base.pixels()
            .zip(img.pixels())
            .filter(|(p, q)| p != q)
            .count()
    };

    let plate = r
        .render(&FrameState {
            surface_x: Some(0.03),
            ..bare.clone()
        })
        .unwrap();
    keep(&plate, "plate.png");
    assert!(diff(&plate) > 100, "plate: {}", diff(&plate));
    // The plate's face at x = 0.03 is between x = 0 and x = 0.03 at y = 0.5.
    let c = pixel_at(&plate, r.project([0.02, 0.45, 0.0]).unwrap());
    let c0 = pixel_at(&base, r.project([0.02, 0.45, 0.0]).unwrap());
    assert_ne!(c, c0, "no plate where it should be");

    let xd = r
        .render(&FrameState {
            x_d: Some([0.2, 0.4, 0.0]),
            ..bare.clone()
        })
        .unwrap();
    let c = pixel_at(&xd, r.project([0.2, 0.4, 0.0]).unwrap());
    assert!(
        c[1] > c[0] + 40 && c[1] > c[2] + 40,
        "x_d marker pixel {c:?} is not green"
    );

    let xr = r
        .render(&FrameState {
            x_r: Some([0.2, 0.4, 0.0]),
            ..bare.clone()
        })
        .unwrap();
    let c = pixel_at(&xr, r.project([0.2, 0.4, 0.0]).unwrap());
    assert!(
        c[0] > c[1] + 40 && c[2] > c[1] + 40,
        "x_r marker pixel {c:?} is not magenta"
    );

    let (ee, _) = ee_and_link_dir(&m, &Q_TASK);
    let f = r
        .render(&FrameState {
            force: [0.02, 0.0, 0.0],
            ..bare.clone()
        })
        .unwrap();
    keep(&f, "force.png");
    // 0.02 N × 5 m/N = 0.1 m arrow along +x: its middle is yellow.
    let c = pixel_at(&f, r.project([ee[0] + 0.05, ee[1], ee[2]]).unwrap());
    assert!(
        c[0] > 150 && c[1] > 120 && c[2] < 90,
        "force arrow pixel {c:?} is not yellow"
    );

    let mut with_overlay = Renderer::new(
        &m,
        &RenderConfig {
            overlay: true,
            ..cfg.clone()
        },
    )
    .unwrap();
    let o = with_overlay
        .render(&FrameState {
            t: 1.25,
            ..bare.clone()
        })
        .unwrap();
    keep(&o, "overlay.png");
    let top_left = (0..40).flat_map(|x| (0..20).map(move |y| (x, y)));
    assert!(
        top_left
            .filter(|&(x, y)| o.get_pixel(x, y) != base.get_pixel(x, y))
            .count()
            > 50
    );
}

/// With `ADPSIM_RENDER_TEST_OUT` set: full-size frames of both cameras for a look.
#[test]
fn showcase_when_asked() {
    if std::env::var("ADPSIM_RENDER_TEST_OUT").is_err() {
        return;
    }
    let m = model();
    for camera in [CameraKind::Perspective, CameraKind::TopDown] {
        let cfg = RenderConfig {
            camera,
            ..RenderConfig::default()
        };
        let mut r = Renderer::new(&m, &cfg).unwrap();
        let mut f = frame(&Q_TASK);
        f.t = 3.5;
        f.force = [0.03, 0.0, 0.0];
        f.surface_x = Some(0.28);
        keep(&r.render(&f).unwrap(), &format!("showcase_{camera:?}.png"));
    }
}

#[test]
fn missing_backend_is_an_error_not_a_panic() {
    let cfg = RenderConfig {
        backends: "metal".into(), // never present on Linux
        ..small(32, 32)
    };
    match Renderer::new(&model(), &cfg) {
        Err(e @ RenderError::NoAdapter { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("apt-get install"), "{msg}");
            assert!(msg.contains("metal"), "{msg}");
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(r) => panic!("got an adapter on 'metal': {:?}", r.adapter()),
    }
    let bogus = RenderConfig {
        backends: "glide".into(),
        ..small(32, 32)
    };
    assert!(matches!(
        Renderer::new(&model(), &bogus),
        Err(RenderError::Config(e)) if e.key == "backends"
    ));
}

#[test]
fn bad_frames_are_errors() {
    let mut r = Renderer::new(&model(), &small(32, 32)).unwrap();
    assert!(matches!(
        r.render(&frame(&[0.1])),
        Err(RenderError::Frame(_))
    ));
    assert!(matches!(
        r.render(&frame(&[f64::NAN, 0.0])),
        Err(RenderError::Frame(_))
    ));
    assert!(r.render(&frame(&[0.1, 0.2])).is_ok());
    assert!(matches!(
        Renderer::new(&model(), &small(0, 32)),
        Err(RenderError::Config(e)) if e.key == "width"
    ));
}

/// A binary STL file is drawn (a 0.2 m wedge, fixed to the world), in its
/// URDF colour.
#[test]
fn mesh_visuals() {
    let dir = tmp_dir("mesh");
    // A 0.2 m tetrahedron-ish wedge (binary STL), fixed to the world at (0.5, -0.5).
    let tris: [[[f32; 3]; 3]; 4] = [
        [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.2, 0.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 0.2], [0.2, 0.0, 0.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.2]],
        [[0.2, 0.0, 0.0], [0.0, 0.0, 0.2], [0.0, 0.2, 0.0]],
    ];
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in &tris {
        stl.extend_from_slice(&[0u8; 12]);
        for v in t {
            for c in v {
                stl.extend_from_slice(&c.to_le_bytes());
            }
        }
        stl.extend_from_slice(&[0, 0]);
    }
    std::fs::write(dir.join("wedge.stl"), &stl).unwrap();
    let urdf = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap();
    let extra = r#"<link name="base_link">
    <visual><origin xyz="0.5 -0.5 0"/><geometry><mesh filename="wedge.stl"/></geometry><material name="ee_red"/></visual>"#;
    let urdf = urdf.replacen("<link name=\"base_link\">", extra, 1);
    let m = Model::from_urdf_str(&urdf, Some(&dir)).unwrap();
    let cfg = RenderConfig {
        camera: CameraKind::TopDown,
        ..small(160, 160)
    };
    let mut r = Renderer::new(&m, &cfg).unwrap();
    let img = r.render(&frame(&Q_TASK)).unwrap();
    keep(&img, "mesh.png");
    let c = pixel_at(&img, r.project([0.55, -0.45, 0.0]).unwrap());
    assert!(is_red(c), "wedge pixel {c:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn mesh_fixture(name: &str) -> String {
    format!(
        "{}/tests/fixtures/meshes/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// The fixture arm drawn with mesh files (tests/fixtures/meshes): link 1
/// an STL box found through `package://` by walking up, in the URDF's
/// orange; link 2 a COLLADA box in the file's own green; the base an OBJ
/// tetrahedron in its `.mtl` blue.
#[test]
fn mesh_arm_renders_stl_dae_and_obj_in_their_colours() {
    let m = Model::from_urdf_file(mesh_fixture("mesh_arm.urdf")).unwrap();
    let cfg = RenderConfig {
        camera: CameraKind::TopDown,
        ..small(240, 240)
    };
    let mut r = Renderer::new(&m, &cfg).unwrap();
    let img = r.render(&frame(&Q_TASK)).unwrap();
    keep(&img, "mesh_arm.png");
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &Q_TASK);
    let elbow = d.joint_origin[1];
    let ee = d.ee_position;
    let at = |p: nalgebra::Vector3<f64>| pixel_at(&img, r.project([p.x, p.y, p.z]).unwrap());
    let link1 = at(0.5 * elbow);
    let link2 = at(0.5 * (elbow + ee));
    let (c1, c2) = (link1.map(i32::from), link2.map(i32::from));
    // URDF orange (0.95, 0.55, 0.1), shaded.
    assert!(
        c1[0] > c1[1] + 30 && c1[1] > c1[2] + 30,
        "link 1 pixel {link1:?} is not orange"
    );
    // The DAE's green (0.1, 0.8, 0.1), shaded.
    assert!(
        c2[1] > c2[0] + 60 && c2[1] > c2[2] + 60,
        "link 2 pixel {link2:?} is not green"
    );
    // The OBJ's blue (0.1, 0.2, 0.8), at the tetrahedron's slanted face
    // (the base's joint cylinder covers its corner at the origin).
    let base = at(nalgebra::Vector3::new(-0.04, -0.04, 0.0));
    let c0 = base.map(i32::from);
    assert!(
        c0[2] > c0[0] + 60 && c0[2] > c0[1] + 40,
        "base pixel {base:?} is not blue"
    );
}

/// A mesh that is nowhere: the model loads (headless), rendering is an
/// error naming the link, the filename and every place looked.
#[test]
fn a_missing_mesh_is_a_render_error_naming_where_it_looked() {
    let m = Model::from_urdf_file(mesh_fixture("missing_mesh.urdf")).unwrap();
    let cfg = small(64, 48);
    for e in [
        Renderer::new(&m, &cfg)
            .err()
            .expect("rendered a missing mesh"),
        Renderer::check(&m, &cfg).unwrap_err(),
    ] {
        let RenderError::MeshNotFound {
            link,
            filename,
            why,
        } = &e
        else {
            panic!("{e}")
        };
        assert_eq!(link, "link2");
        assert_eq!(
            filename,
            "package://adpsim_no_such_package/meshes/link2.stl"
        );
        assert!(!why.looked().is_empty());
        let text = e.to_string();
        for want in [
            "link2",
            "package://adpsim_no_such_package/meshes/link2.stl",
            &mesh_fixture(""),
        ] {
            assert!(
                text.contains(want.trim_end_matches('/')),
                "{want} not in: {text}"
            );
        }
    }
    assert!(Renderer::check(&model(), &cfg).is_ok());
}

// ---------------------------------------------------------------------------
// MP4 reading, independent of the writer: just enough ISO-BMFF to check the
// container and pull out the samples.

struct Mp4Track {
    timescale: u32,
    duration: u64,
    width: u32,
    height: u32,
    codec: [u8; 4],
    sps: Vec<u8>,
    pps: Vec<u8>,
    sample_sizes: Vec<u32>,
    stts: Vec<(u32, u32)>,
    chunk_offsets: Vec<u64>,
    stsc: Vec<(u32, u32)>,
    sync: Option<Vec<u32>>,
}

fn be32(b: &[u8]) -> u32 {
    u32::from_be_bytes([b[0], b[1], b[2], b[3]])
}

/// The child boxes `(type, body)` of a box body.
fn boxes(mut b: &[u8]) -> Vec<([u8; 4], &[u8])> {
    let mut out = Vec::new();
    while b.len() >= 8 {
        let mut size = be32(b) as usize;
        let kind = [b[4], b[5], b[6], b[7]];
        let mut header = 8;
        if size == 1 {
            size = u64::from_be_bytes(b[8..16].try_into().unwrap()) as usize;
            header = 16;
        } else if size == 0 {
            size = b.len();
        }
        assert!(size >= header && size <= b.len(), "bad box size");
        out.push((kind, &b[header..size]));
        b = &b[size..];
    }
    out
}

fn child<'a>(b: &'a [u8], kind: &[u8; 4]) -> &'a [u8] {
    boxes(b)
        .into_iter()
        .find(|(k, _)| k == kind)
        .map(|(_, v)| v)
        .unwrap_or_else(|| panic!("no {} box", String::from_utf8_lossy(kind)))
}

fn read_mp4(file: &[u8]) -> (Vec<[u8; 4]>, Mp4Track) {
    let top: Vec<[u8; 4]> = boxes(file).iter().map(|(k, _)| *k).collect();
    let moov = child(file, b"moov");
    let trak = child(moov, b"trak");
    let tkhd = child(trak, b"tkhd");
    let n = tkhd.len();
    let (tw, th) = (be32(&tkhd[n - 8..]) >> 16, be32(&tkhd[n - 4..]) >> 16);
    let mdia = child(trak, b"mdia");
    let mdhd = child(mdia, b"mdhd");
    let (timescale, duration) = if mdhd[0] == 1 {
        (
            be32(&mdhd[20..]),
            u64::from_be_bytes(mdhd[24..32].try_into().unwrap()),
        )
    } else {
        (be32(&mdhd[12..]), be32(&mdhd[16..]) as u64)
    };
    let stbl = child(child(mdia, b"minf"), b"stbl");
    let stsd = child(stbl, b"stsd");
    let entry = &stsd[8..];
    let codec = [entry[4], entry[5], entry[6], entry[7]];
    let sample_entry = &entry[8..be32(entry) as usize];
    // VisualSampleEntry: 6 reserved + 2 index + 16 pre-defined, then width, height.
    let width = u16::from_be_bytes([sample_entry[24], sample_entry[25]]) as u32;
    let height = u16::from_be_bytes([sample_entry[26], sample_entry[27]]) as u32;
    assert_eq!((width, height), (tw, th), "tkhd and avc1 sizes differ");
    let avcc = child(&sample_entry[78..], b"avcC");
    let mut p = 5;
    let nsps = (avcc[p] & 0x1f) as usize;
    p += 1;
    let mut sps = Vec::new();
    for _ in 0..nsps {
        let l = u16::from_be_bytes([avcc[p], avcc[p + 1]]) as usize;
        sps = avcc[p + 2..p + 2 + l].to_vec();
        p += 2 + l;
    }
    let npps = avcc[p] as usize;
    p += 1;
    let mut pps = Vec::new();
    for _ in 0..npps {
        let l = u16::from_be_bytes([avcc[p], avcc[p + 1]]) as usize;
        pps = avcc[p + 2..p + 2 + l].to_vec();
        p += 2 + l;
    }
    let stsz = child(stbl, b"stsz");
    let (fixed, count) = (be32(&stsz[4..]), be32(&stsz[8..]) as usize);
    let sample_sizes = if fixed != 0 {
        vec![fixed; count]
    } else {
        (0..count).map(|i| be32(&stsz[12 + 4 * i..])).collect()
    };
    let stts_b = child(stbl, b"stts");
    let stts = (0..be32(&stts_b[4..]) as usize)
        .map(|i| (be32(&stts_b[8 + 8 * i..]), be32(&stts_b[12 + 8 * i..])))
        .collect();
    let stsc_b = child(stbl, b"stsc");
    let stsc = (0..be32(&stsc_b[4..]) as usize)
        .map(|i| (be32(&stsc_b[8 + 12 * i..]), be32(&stsc_b[12 + 12 * i..])))
        .collect();
    let chunk_offsets = match boxes(stbl)
        .into_iter()
        .find(|(k, _)| k == b"stco" || k == b"co64")
    {
        Some((k, b)) if &k == b"stco" => (0..be32(&b[4..]) as usize)
            .map(|i| be32(&b[8 + 4 * i..]) as u64)
            .collect(),
        Some((_, b)) => (0..be32(&b[4..]) as usize)
            .map(|i| u64::from_be_bytes(b[8 + 8 * i..16 + 8 * i].try_into().unwrap()))
            .collect(),
        None => panic!("no chunk offsets"),
    };
    let sync = boxes(stbl)
        .into_iter()
        .find(|(k, _)| k == b"stss")
        .map(|(_, b)| {
            (0..be32(&b[4..]) as usize)
                .map(|i| be32(&b[8 + 4 * i..]))
                .collect()
        });
    (
        top,
        Mp4Track {
            timescale,
            duration,
            width,
            height,
            codec,
            sps,
            pps,
            sample_sizes,
            stts,
            chunk_offsets,
            stsc,
            sync,
        },
    )
}

impl Mp4Track {
    /// File offset of every sample, from the chunk tables.
    fn sample_offsets(&self) -> Vec<u64> {
        let mut out = Vec::new();
        let mut sample = 0usize;
        for (ci, &off) in self.chunk_offsets.iter().enumerate() {
            let chunk = ci as u32 + 1;
            let per = self
                .stsc
                .iter()
                .rev()
                .find(|(first, _)| *first <= chunk)
                .map(|(_, n)| *n)
                .unwrap();
            let mut o = off;
            for _ in 0..per {
                if sample >= self.sample_sizes.len() {
                    break;
                }
                out.push(o);
                o += self.sample_sizes[sample] as u64;
                sample += 1;
            }
        }
        out
    }
}

/// AVCC sample (4-byte lengths) → Annex B (start codes).
fn to_annex_b(sample: &[u8], out: &mut Vec<u8>) {
    let mut p = 0;
    while p + 4 <= sample.len() {
        let l = be32(&sample[p..]) as usize;
        out.extend_from_slice(&[0, 0, 0, 1]);
        out.extend_from_slice(&sample[p + 4..p + 4 + l]);
        p += 4 + l;
    }
}

fn psnr_rgb(a: &[u8], b: &[u8]) -> f64 {
    // a, b: RGBA; alpha ignored.
    let mut se = 0.0f64;
    let mut n = 0usize;
    for (pa, pb) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        for k in 0..3 {
            let d = pa[k] as f64 - pb[k] as f64;
            se += d * d;
            n += 1;
        }
    }
    let mse = se / n as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

fn render_sequence(n: usize, width: u32, height: u32, overlay: bool) -> Vec<RgbaImage> {
    let cfg = RenderConfig {
        overlay,
        ..small(width, height)
    };
    let mut r = Renderer::new(&model(), &cfg).unwrap();
    (0..n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let mut f = frame(&[Q_TASK[0] + 0.3 * s, Q_TASK[1] - 0.4 * s]);
            f.t = i as f64 / cfg.fps;
            f.force = [0.01 + 0.02 * s, 0.0, 0.0];
            r.render(&f).unwrap()
        })
        .collect()
}

#[test]
fn video_container_and_first_frame() {
    let dir = tmp_dir("video");
    let path = dir.join("run.mp4");
    let (w, h, fps) = (160u32, 128u32, 25.0);
    let frames = render_sequence(10, w, h, true);
    keep(&frames[0], "video_frame0.png");
    let mut v = VideoWriter::create(&path, w, h, fps).unwrap();
    for f in &frames {
        v.push(f).unwrap();
    }
    assert!(!path.exists(), "the final name appears only on finish");
    let info = v.finish().unwrap();
    assert_eq!((info.frames, info.width, info.height), (10, w, h));
    assert_eq!(info.skipped_frames, 0);
    assert!((info.duration_s - 0.4).abs() < 1e-9);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        leftovers,
        vec![std::ffi::OsString::from("run.mp4")],
        "temporary file left behind"
    );

    let file = std::fs::read(&path).unwrap();
    assert_eq!(info.bytes, file.len() as u64);
    let (top, t) = read_mp4(&file);
    assert_eq!(top[0], *b"ftyp");
    let pos = |k: &[u8; 4]| top.iter().position(|x| x == k).unwrap();
    assert!(
        pos(b"moov") < pos(b"mdat"),
        "moov should precede mdat (fast start): {top:?}"
    );
    assert_eq!(&t.codec, b"avc1");
    assert_eq!((t.width, t.height), (w, h));
    assert_eq!(t.sample_sizes.len(), 10, "frame count");
    let total: u32 = t.stts.iter().map(|(n, _)| n).sum();
    assert_eq!(total, 10);
    for &(_, delta) in &t.stts {
        let rate = t.timescale as f64 / delta as f64;
        assert!((rate - fps).abs() < 1e-6, "frame rate {rate}");
    }
    let dur = t.duration as f64 / t.timescale as f64;
    assert!((dur - 0.4).abs() < 1e-3, "duration {dur}");
    assert_eq!(t.sps[0] & 0x1f, 7, "SPS");
    assert_eq!(t.pps[0] & 0x1f, 8, "PPS");
    // 4:2:0 chroma in the SPS: baseline/main profiles imply it (no chroma_format_idc).
    assert!(
        [66, 77, 100].contains(&t.sps[1]),
        "profile_idc {}",
        t.sps[1]
    );
    if let Some(sync) = &t.sync {
        assert_eq!(sync[0], 1, "first sample is a sync sample");
    }

    // Decode the first frame and compare with what was rendered.
    let offsets = t.sample_offsets();
    assert_eq!(offsets.len(), 10);
    let mut annex_b = Vec::new();
    for nal in [&t.sps, &t.pps] {
        annex_b.extend_from_slice(&[0, 0, 0, 1]);
        annex_b.extend_from_slice(nal);
    }
    let s0 = &file[offsets[0] as usize..(offsets[0] + t.sample_sizes[0] as u64) as usize];
    to_annex_b(s0, &mut annex_b);
    let mut dec = openh264::decoder::Decoder::new().unwrap();
    use openh264::formats::YUVSource;
    let decoded = match dec.decode(&annex_b).unwrap() {
        Some(y) => y,
        None => {
            let mut rest = dec.flush_remaining().unwrap();
            assert!(!rest.is_empty(), "decoder gave no picture");
            rest.remove(0)
        }
    };
    assert_eq!(decoded.dimensions(), (w as usize, h as usize));
    let mut rgba = vec![0u8; (w * h * 4) as usize];
    decoded.write_rgba8(&mut rgba);
    let psnr = psnr_rgb(&rgba, frames[0].as_raw());
    eprintln!("first frame PSNR {psnr:.1} dB, file {} bytes", file.len());
    assert!(psnr >= 30.0, "PSNR {psnr:.1} dB < 30 dB");

    // Every frame, the predicted ones included, decodes close to what was
    // rendered (the encoder runs at low complexity for speed).
    let mut dec = openh264::decoder::Decoder::new().unwrap();
    let mut pictures: Vec<Vec<u8>> = Vec::new();
    let to_rgba = |y: &openh264::decoder::DecodedYUV| {
        let mut rgba = vec![0u8; (w * h * 4) as usize];
        y.write_rgba8(&mut rgba);
        rgba
    };
    for (i, (&off, &size)) in offsets.iter().zip(&t.sample_sizes).enumerate() {
        let mut nal = Vec::new();
        if i == 0 {
            for ps in [&t.sps, &t.pps] {
                nal.extend_from_slice(&[0, 0, 0, 1]);
                nal.extend_from_slice(ps);
            }
        }
        to_annex_b(&file[off as usize..(off + size as u64) as usize], &mut nal);
        if let Some(y) = dec.decode(&nal).unwrap() {
            pictures.push(to_rgba(&y));
        }
    }
    for y in dec.flush_remaining().unwrap() {
        pictures.push(to_rgba(&y));
    }
    assert_eq!(pictures.len(), frames.len(), "decoded picture count");
    let worst = pictures
        .iter()
        .zip(&frames)
        .map(|(p, f)| psnr_rgb(p, f.as_raw()))
        .fold(f64::INFINITY, f64::min);
    eprintln!("worst frame PSNR {worst:.1} dB");
    assert!(worst >= 30.0, "a frame decodes at {worst:.1} dB < 30 dB");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn video_rejects_odd_sizes_and_cleans_up() {
    let dir = tmp_dir("video-odd");
    assert!(matches!(
        VideoWriter::create(dir.join("a.mp4"), 161, 120, 50.0),
        Err(RenderError::Video { .. })
    ));
    {
        let mut v = VideoWriter::create(dir.join("b.mp4"), 64, 48, 50.0).unwrap();
        v.push(&RgbaImage::new(64, 48)).unwrap();
        assert!(v.push(&RgbaImage::new(32, 48)).is_err());
        // Dropped without finish.
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "partial file left behind"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn frame_sink_writes_pngs_and_video() {
    let dir = tmp_dir("sink");
    let frames = render_sequence(6, 96, 64, true);
    let mut sink = FrameSink::new(
        Some(&dir.join("frames")),
        Some(&dir.join("out.mp4")),
        96,
        64,
        50.0,
    )
    .unwrap();
    let progress = sink.progress();
    for f in &frames {
        sink.push(f.clone()).unwrap();
    }
    assert!(
        sink.push(RgbaImage::new(10, 10)).is_err(),
        "wrong size accepted"
    );
    assert_eq!(sink.frames_pushed(), 6);
    // Written images come back for reuse, oldest first.
    let start = std::time::Instant::now();
    while sink.frames_done() < 6 && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    assert_eq!(sink.frames_done(), 6);
    assert_eq!(sink.take_buffer(), frames[0], "first written frame back");
    assert_eq!(sink.take_buffer().dimensions(), (96, 64));
    let summary = sink.finish().unwrap();
    assert_eq!(summary.frames, 6);
    assert_eq!(progress.load(std::sync::atomic::Ordering::Acquire), 6);
    let video = summary.video.unwrap();
    assert_eq!(video.frames, 6);
    assert!(dir.join("out.mp4").is_file());
    for (i, f) in frames.iter().enumerate() {
        let p = dir.join("frames").join(format!("frame_{i:05}.png"));
        let back = image::open(&p).unwrap().to_rgba8();
        assert_eq!(&back, f, "{} differs from the pushed frame", p.display());
    }
    assert!(!dir.join("frames").join("frame_00006.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn config_defaults_from_json() {
    let cfg: RenderConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(cfg, RenderConfig::default());
    assert_eq!((cfg.width, cfg.height, cfg.fps), (1280, 720, 50.0));
    let cfg: RenderConfig =
        serde_json::from_str(r#"{"camera": "top_down", "width": 640}"#).unwrap();
    assert_eq!(cfg.camera, CameraKind::TopDown);
    assert!(serde_json::from_str::<RenderConfig>(r#"{"widht": 640}"#).is_err());
    // The same struct is a scenario's `[render]` table.
    let cfg: RenderConfig = toml::from_str("camera = \"top_down\"\nbackends = \"gl\"").unwrap();
    assert_eq!(
        (cfg.camera, cfg.backends.as_str()),
        (CameraKind::TopDown, "gl")
    );
    assert!(toml::from_str::<RenderConfig>("camera = \"side\"").is_err());
}

#[test]
fn handles_can_move_to_other_threads() {
    fn send<T: Send>() {}
    send::<Renderer>();
    send::<VideoWriter>();
    send::<FrameSink>();
}

// ---- The command line: `adpsim run --video` ----

fn adpsim_run(out: &Path, extra: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .args([
            "run",
            "--plant",
            "analytic",
            "--set",
            "timing.duration=0.2",
            "--set",
            "output.plots=false",
            "--set",
            "render.width=160",
            "--set",
            "render.height=96",
            "--set",
            "render.fps=25",
        ])
        .args(extra)
        .arg("--video")
        .arg("--out")
        .arg(out)
        // As on a server or in a container: no session, no runtime directory.
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap()
}

/// Mesa's Vulkan device-selection layer, where installed, probes for a
/// Wayland display, and libwayland complains on stderr when there is no
/// `XDG_RUNTIME_DIR`; [`adpsim::render::use_private_runtime_dir`] at the
/// start of `main` keeps it quiet. (Only exercised where that layer is
/// installed, i.e. with Mesa's Vulkan drivers.)
fn assert_no_wayland_probe_noise(stderr: &str) {
    assert!(
        !stderr.contains("XDG_RUNTIME_DIR"),
        "Mesa's Wayland probe reached stderr (main must call \
         adpsim::render::use_private_runtime_dir() before any thread starts):\n{stderr}"
    );
}

fn summary_json(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

/// Frames `adpsim run` renders at `fps` for the recorded times in
/// `timeseries.csv`: one every `1/fps` s from 0 up to the last time.
fn expected_frames(dir: &Path, fps: f64) -> u64 {
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let ti = header
        .iter()
        .position(|c| *c == "t_s")
        .expect("no t column");
    let last = lines.last().unwrap().split(',').nth(ti).unwrap();
    let t_end: f64 = last.parse().unwrap();
    assert!(t_end > 0.15 && t_end <= 0.2, "last time {t_end}");
    (t_end * fps + 1e-9).floor() as u64 + 1
}

#[test]
fn cli_run_writes_the_video() {
    let dir = tmp_dir("cli-video");
    let out = adpsim_run(&dir, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("rendering with"), "{stderr}");
    assert_no_wayland_probe_noise(&stderr);

    let frames = expected_frames(&dir, 25.0);
    assert_eq!(frames, 5, "0.2 s at 25 frames/s");
    let file = std::fs::read(dir.join("video.mp4")).unwrap();
    let (top, t) = read_mp4(&file);
    assert!(top.contains(b"moov") && top.contains(b"mdat"), "{top:?}");
    assert_eq!(&t.codec, b"avc1");
    assert_eq!((t.width, t.height), (160, 96));
    let summary = summary_json(&dir);
    let r = &summary["render"];
    assert!(r.get("error").is_none(), "{r}");
    assert_eq!(r["frames"], frames);
    let skipped = r["video"]["skipped_frames"].as_u64().unwrap();
    assert_eq!(t.sample_sizes.len() as u64, frames - skipped, "samples");
    assert_eq!(skipped, 0, "frames skipped by rate control");
    for &(_, delta) in &t.stts {
        let rate = t.timescale as f64 / delta as f64;
        assert!((rate - 25.0).abs() < 1e-6, "frame rate {rate}");
    }
    let dur = t.duration as f64 / t.timescale as f64;
    assert!((dur - frames as f64 / 25.0).abs() < 1e-3, "duration {dur}");
    assert_eq!(r["video"]["width"], 160);
    assert_eq!(r["video"]["height"], 96);
    assert_eq!(r["video"]["bytes"], file.len() as u64);

    // The adapter is recorded; only the video is kept.
    let a = &r["adapter"];
    assert!(!a["name"].as_str().unwrap().is_empty(), "{a}");
    assert!(
        ["vulkan", "gl", "metal", "dx12"].contains(&a["backend"].as_str().unwrap()),
        "{a}"
    );
    assert!(a["device_type"].is_string(), "{a}");
    assert!(r["frames_per_second"].as_f64().unwrap() > 0.0);
    assert!(r["frames_dir"].is_null(), "{r}");
    assert!(
        !dir.join("frames").exists(),
        "frames/ kept without --render"
    );
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "provenance.json",
            "scenario.toml",
            "summary.json",
            "timeseries.csv",
            "video.mp4",
            "weights.csv"
        ],
        "output files"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_run_without_the_backend_still_writes_its_data() {
    let dir = tmp_dir("cli-no-backend");
    // Metal never exists on Linux; elsewhere pick what is surely absent.
    let absent = if cfg!(target_os = "macos") {
        "dx12"
    } else {
        "metal"
    };
    let setting = format!("render.backends=\"{absent}\"");
    let out = adpsim_run(&dir, &["--set", &setting]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}: {stderr}", out.status);
    assert!(stderr.contains("no frames or video"), "{stderr}");
    assert!(stderr.contains("no graphics adapter"), "{stderr}");
    assert!(stderr.contains(absent), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");

    let summary = summary_json(&dir);
    assert_eq!(summary["completed"], true, "{summary}");
    let err = summary["render"]["error"].as_str().expect("render.error");
    assert!(err.contains("no graphics adapter"), "{err}");
    assert!(err.contains(absent), "{err}");
    assert!(expected_frames(&dir, 25.0) > 0, "timeseries written");
    assert!(dir.join("weights.csv").is_file());
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !names.iter().any(|n| n.contains("mp4") || n == "frames"),
        "video or frames left: {names:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A mesh that is nowhere: `adpsim run` without rendering completes and
/// says nothing of it; with `--video` it is refused before the run (exit
/// 1, no output folder), naming the link, the filename and every place
/// looked — among them the folders of `ROS_PACKAGE_PATH`, read from the
/// child process's environment.
#[test]
fn cli_run_with_a_missing_mesh_fails_only_when_it_renders() {
    let dir = tmp_dir("cli-missing-mesh");
    let urdf = format!("robot.urdf={}", mesh_fixture("missing_mesh.urdf"));
    let run = |out: &Path, video: bool| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_adpsim"));
        c.args(["run", "--plant", "analytic", "--set", "timing.duration=0.2"])
            .args(["--set", "output.plots=false", "--set", &urdf]);
        if video {
            c.arg("--video");
        }
        c.arg("--out").arg(out);
        c
    };
    let headless = dir.join("headless");
    let out = run(&headless, false).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(summary_json(&headless)["completed"], true);
    assert!(
        !stderr.to_lowercase().contains("mesh") && !stderr.contains("adpsim_no_such_package"),
        "a headless run spoke of meshes: {stderr}"
    );

    let ros = [dir.join("ros_a"), dir.join("ros_b")];
    for f in &ros {
        std::fs::create_dir_all(f).unwrap();
    }
    let rendered = dir.join("rendered");
    let out = run(&rendered, true)
        .env("ROS_PACKAGE_PATH", std::env::join_paths(&ros).unwrap())
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let places = [
        ros[0].display().to_string(),
        ros[1].display().to_string(),
        mesh_fixture("").trim_end_matches('/').to_string(),
    ];
    for want in [
        "`link2`",
        "package://adpsim_no_such_package/meshes/link2.stl",
        "ROS_PACKAGE_PATH",
    ]
    .into_iter()
    .chain(places.iter().map(String::as_str))
    {
        assert!(stderr.contains(want), "{want} not in: {stderr}");
    }
    assert!(!rendered.exists(), "an output folder for a refused run");
    // `reproduce` renders its video at the end: it refuses before its runs.
    let reproduced = dir.join("reproduce");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .args(["reproduce", "--set", &urdf, "--out"])
        .arg(&reproduced)
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("package://adpsim_no_such_package/meshes/link2.stl"),
        "{stderr}"
    );
    assert!(
        !reproduced.exists(),
        "an output folder for a refused reproduction"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `adpsim run --video` with the mesh arm writes its video.
#[test]
fn cli_run_renders_the_mesh_arm() {
    let dir = tmp_dir("cli-mesh-arm");
    let urdf = format!("robot.urdf={}", mesh_fixture("mesh_arm.urdf"));
    let out = adpsim_run(&dir, &["--set", &urdf]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let r = &summary_json(&dir)["render"];
    assert!(r.get("error").is_none(), "{r}");
    assert!(r["frames"].as_u64().unwrap() > 0, "{r}");
    assert!(dir.join("video.mp4").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}
