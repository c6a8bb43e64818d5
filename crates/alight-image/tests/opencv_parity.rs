//! Parity with OpenCV on golden files made by `tools/opencv_fixtures.py` (OpenCV version in
//! `fixtures/opencv/manifest.json`). A missing fixture fails the test: regenerate with that script.
//! Tolerances, per the foundation issue: Otsu equal, Hu 1e-9 relative, median and morphology
//! bit-exact, Canny >= 99% identical pixels, Hough top lines within one bin.

use alight_image::{
    border::Border,
    canny::{Canny, CannyParams, Norm},
    components::{Components, Connectivity},
    gaussian::{GaussianParams, Separable},
    hough::{HoughAccumulator, HoughParams, PeakParams, Suppression},
    io::read_gray,
    median::median_filter,
    moments::{Moments, Weights},
    morphology::{Element, Morphology},
    sobel::sobel,
    threshold::{otsu_level, AdaptiveMean},
    Gray16, GrayImage,
};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/opencv")
        .join(name);
    assert!(
        p.exists(),
        "missing fixture {}: run tools/opencv_fixtures.py",
        p.display()
    );
    p
}

fn img(name: &str) -> GrayImage {
    read_gray(&fixture(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn manifest() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(fixture("manifest.json")).unwrap()).unwrap()
}

fn i16_fixture(name: &str, w: u32, h: u32) -> Gray16 {
    let bytes = std::fs::read(fixture(name)).unwrap();
    let v: Vec<i16> = bytes
        .chunks_exact(2)
        .map(|b| i16::from_le_bytes([b[0], b[1]]))
        .collect();
    Gray16::from_raw(w, h, v).expect("fixture size")
}

fn assert_same(a: &GrayImage, b: &GrayImage, what: &str) {
    assert_eq!(a.dimensions(), b.dimensions(), "{what}: size");
    let diff = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .filter(|(x, y)| x != y)
        .count();
    assert_eq!(diff, 0, "{what}: {diff} pixels differ");
}

fn identical_fraction(a: &GrayImage, b: &GrayImage) -> f64 {
    let same = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .filter(|(x, y)| x == y)
        .count();
    same as f64 / a.as_raw().len() as f64
}

#[test]
fn gray_conversion_is_bit_exact() {
    assert_same(&img("color.png"), &img("color_gray.png"), "gray");
}

#[test]
fn median_is_bit_exact() {
    let s = img("scene.png");
    for k in [3, 5, 7] {
        let mut d = GrayImage::new(s.width(), s.height());
        median_filter(&s, &mut d, k).unwrap();
        assert_same(&d, &img(&format!("median{k}.png")), &format!("median {k}"));
    }
}

#[test]
fn gaussian_within_one_level() {
    let s = img("scene.png");
    let mut d = GrayImage::new(s.width(), s.height());
    Separable::gaussian(&GaussianParams {
        sigma_px: 1.5,
        radius_px: Some(5),
    })
    .unwrap()
    .apply_u8(&s, &mut d)
    .unwrap();
    let reference = img("gauss_s1.5.png");
    let worst = d
        .as_raw()
        .iter()
        .zip(reference.as_raw())
        .map(|(&a, &b)| (a as i32 - b as i32).abs())
        .max()
        .unwrap();
    assert!(worst <= 1, "worst difference {worst}");
}

#[test]
fn sobel_is_exact() {
    let s = img("scene.png");
    let (mut gx, mut gy) = (
        Gray16::new(s.width(), s.height()),
        Gray16::new(s.width(), s.height()),
    );
    sobel(&s, &mut gx, &mut gy, Border::Reflect101).unwrap();
    assert_eq!(gx, i16_fixture("sobel_dx.i16", s.width(), s.height()));
    assert_eq!(gy, i16_fixture("sobel_dy.i16", s.width(), s.height()));
}

#[test]
fn canny_at_least_99_percent_identical() {
    for (input, out, low, high, norm) in [
        ("scene.png", "canny_l1_50_150.png", 50.0, 150.0, Norm::L1),
        ("scene.png", "canny_l2_40_120.png", 40.0, 120.0, Norm::L2),
        (
            "scene_blur.png",
            "canny_blur_l1_20_60.png",
            20.0,
            60.0,
            Norm::L1,
        ),
    ] {
        let s = img(input);
        let mut d = GrayImage::new(s.width(), s.height());
        Canny::new(s.width(), s.height())
            .detect(&s, &mut d, &CannyParams { low, high, norm })
            .unwrap();
        let f = identical_fraction(&d, &img(out));
        assert!(f >= 0.99, "{out}: {f}");
        let edges = d.as_raw().iter().filter(|&&p| p > 0).count();
        assert!(
            edges > 200,
            "{out}: a meaningful edge map ({edges} edge pixels)"
        );
    }
}

#[test]
fn otsu_levels_equal() {
    let m = manifest();
    for name in ["scene", "scene_blur", "bimodal"] {
        let level = otsu_level(&img(&format!("{name}.png"))).unwrap();
        assert_eq!(level as u64, m["otsu"][name].as_u64().unwrap(), "{name}");
    }
}

#[test]
fn adaptive_mean_matches() {
    let s = img("scene.png");
    let mut d = GrayImage::new(s.width(), s.height());
    AdaptiveMean::new(s.width(), s.height())
        .apply(&s, &mut d, 11, 5.0, 255)
        .unwrap();
    let f = identical_fraction(&d, &img("adaptive_mean_11_5.png"));
    assert!(f >= 0.999, "{f}");
}

#[test]
fn morphology_is_bit_exact() {
    let s = img("scene.png");
    let mut m = Morphology::new(s.width(), s.height());
    let mut d = GrayImage::new(s.width(), s.height());
    for (name, e) in [
        (
            "rect3",
            Element::Rect {
                width: 3,
                height: 3,
            },
        ),
        (
            "rect5x3",
            Element::Rect {
                width: 5,
                height: 3,
            },
        ),
        (
            "cross5",
            Element::Cross {
                width: 5,
                height: 5,
            },
        ),
    ] {
        m.dilate(&s, &mut d, e).unwrap();
        assert_same(
            &d,
            &img(&format!("dilate_{name}.png")),
            &format!("dilate {name}"),
        );
        m.erode(&s, &mut d, e).unwrap();
        assert_same(
            &d,
            &img(&format!("erode_{name}.png")),
            &format!("erode {name}"),
        );
    }
}

#[test]
fn components_stats_match() {
    let m = manifest();
    let blobs = img("blobs.png");
    let mut c = Components::new();
    for (conn, key) in [(Connectivity::Four, "4"), (Connectivity::Eight, "8")] {
        // OpenCV numbers 8-connected components in its block-scan order, not raster order:
        // compare the sets, both sorted by bounding box.
        let mut ours = c.label(&blobs, conn).to_vec();
        ours.sort_by_key(|s| (s.top, s.left, s.width, s.height, s.area_px));
        let mut theirs = m["components"][key].as_array().unwrap().clone();
        let k = |t: &serde_json::Value| {
            ["top", "left", "width", "height", "area"].map(|f| t[f].as_u64().unwrap())
        };
        theirs.sort_by_key(k);
        assert_eq!(ours.len(), theirs.len(), "count, {key}-connected");
        for (o, t) in ours.iter().zip(&theirs) {
            assert_eq!(
                (o.left, o.top, o.width, o.height, o.area_px),
                (
                    t["left"].as_u64().unwrap() as u32,
                    t["top"].as_u64().unwrap() as u32,
                    t["width"].as_u64().unwrap() as u32,
                    t["height"].as_u64().unwrap() as u32,
                    t["area"].as_u64().unwrap() as u32
                ),
                "label {} ({key}-connected)",
                o.label
            );
            assert!((o.centroid.0 - t["cx"].as_f64().unwrap()).abs() < 1e-9);
            assert!((o.centroid.1 - t["cy"].as_f64().unwrap()).abs() < 1e-9);
        }
    }
}

#[test]
fn hu_moments_within_1e9_relative() {
    let m = manifest();
    for (name, binary) in [
        ("t_upright", Weights::Binary),
        ("t_rot37", Weights::Binary),
        ("t_skew", Weights::Binary),
        ("disc", Weights::Binary),
        ("bar", Weights::Binary),
        ("scene_gray", Weights::Gray),
    ] {
        let file = if name == "scene_gray" {
            "scene.png".to_string()
        } else {
            format!("shape_{name}.png")
        };
        let ours = Moments::of_image(&img(&file), binary);
        let t = &m["moments"][name];
        for (key, v) in [
            ("m00", ours.m00),
            ("m10", ours.m10),
            ("m01", ours.m01),
            ("mu20", ours.mu20),
            ("mu11", ours.mu11),
            ("mu02", ours.mu02),
            ("nu30", ours.nu30),
            ("nu03", ours.nu03),
        ] {
            let r = t[key].as_f64().unwrap();
            assert!(
                (v - r).abs() <= 1e-9 * r.abs().max(1e-12),
                "{name}.{key}: {v} vs {r}"
            );
        }
        let hu = ours.hu();
        let scale = hu[0].abs();
        for (i, r) in t["hu"].as_array().unwrap().iter().enumerate() {
            let r = r.as_f64().unwrap();
            // relative 1e-9, with a floor far below any invariant that carries information
            // (symmetric shapes have odd invariants that are zero up to rounding)
            let tol = 1e-9 * r.abs().max(1e-12 * scale.powi(i as i32 + 1));
            assert!((hu[i] - r).abs() <= tol, "{name}.hu[{i}]: {} vs {r}", hu[i]);
        }
    }
}

#[test]
fn hough_top_lines_within_one_bin() {
    let m = manifest();
    let edges = img("hough_edges.png");
    for (key, params, min_votes) in [
        ("hough", HoughParams::default(), 40.0),
        (
            "hough_fine_window",
            HoughParams {
                rho_res_px: 0.5,
                theta_res_rad: std::f64::consts::PI / 720.0,
                theta_min_rad: 0.2,
                theta_max_rad: 2.0,
            },
            30.0,
        ),
    ] {
        let mut acc = HoughAccumulator::new(params, edges.width(), edges.height()).unwrap();
        acc.accumulate(&edges).unwrap();
        let theirs = m[key].as_array().unwrap();
        let ours = acc.peaks(&PeakParams {
            min_votes,
            max_lines: theirs.len(),
            suppression: Suppression::OpenCv,
        });
        assert_eq!(ours.len(), theirs.len(), "{key}");
        for (o, t) in ours.iter().zip(theirs) {
            let (tr, tt, tv) = (
                t["rho"].as_f64().unwrap(),
                t["theta"].as_f64().unwrap(),
                t["votes"].as_f64().unwrap(),
            );
            assert!(
                (o.rho_px - tr).abs() <= params.rho_res_px + 1e-6,
                "{key}: {o:?} vs {t}"
            );
            assert!(
                (o.theta_rad - tt).abs() <= params.theta_res_rad + 1e-6,
                "{key}: {o:?} vs {t}"
            );
            assert!(
                (o.votes as f64 - tv).abs() <= 0.05 * tv + 2.0,
                "{key}: {o:?} vs {t}"
            );
        }
    }
}
