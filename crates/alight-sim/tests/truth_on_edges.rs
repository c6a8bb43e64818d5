//! The truth written beside a rendered frame lands on the rendered edges, sub-pixel.
//!
//! Each scene is rendered with flat colours (two known radiances on either side of an edge). For a
//! small window of pixels across a truth edge, the sum of normalised pixel values is the area on the
//! bright side (the renderer box-filters); the same area follows analytically from the truth line.
//! Their difference divided by the edge's length inside the window is the edge's offset in pixels.

use alight_geometry::horizon::HorizonCurve;
use alight_geometry::{Camera, Line2};
use alight_image::GrayF32;
use alight_sim::render::{render_radiance, RenderParams};
use alight_sim::scenario::{
    frame_rng, horizon_scene, local_level, runway_scene, target_scene, HorizonOptions, Look,
    Occlusion, RunwayOptions, SensorChoice, Surface, TargetOptions,
};
use alight_sim::sky::Sky;
use alight_sim::surface::{Ground, Land, Runway, Sea};
use alight_sim::world::Haze;
use nalgebra::Point2;

const CLEAN: SensorChoice = SensorChoice {
    clean: true,
    noise_sigma: None,
    blur_sigma_px: None,
    jpeg_quality: None,
};

/// Area of the square `[u0 - r - 0.5, u0 + r + 0.5] x [..]` on the positive side of `line`, and the
/// length of the line inside it (Sutherland-Hodgman clip, shoelace area).
fn analytic(line: &Line2, u0: i64, v0: i64, r: i64) -> (f64, f64) {
    let (a, b) = (u0 as f64 - r as f64 - 0.5, u0 as f64 + r as f64 + 0.5);
    let (c, d) = (v0 as f64 - r as f64 - 0.5, v0 as f64 + r as f64 + 0.5);
    let square = [
        Point2::new(a, c),
        Point2::new(b, c),
        Point2::new(b, d),
        Point2::new(a, d),
    ];
    let side = |p: &Point2<f64>| line.signed_distance(p);
    let mut poly = Vec::new();
    let mut chord = Vec::new();
    for i in 0..4 {
        let (p, q) = (square[i], square[(i + 1) % 4]);
        let (sp, sq) = (side(&p), side(&q));
        if sp >= 0.0 {
            poly.push(p);
        }
        if (sp >= 0.0) != (sq >= 0.0) {
            let t = sp / (sp - sq);
            let x = p + (q - p) * t;
            poly.push(x);
            chord.push(x);
        }
    }
    let mut area = 0.0;
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        area += p.x * q.y - q.x * p.y;
    }
    let len = if chord.len() == 2 {
        (chord[0] - chord[1]).norm()
    } else {
        0.0
    };
    (area.abs() / 2.0, len)
}

/// Offset (pixels, along the line's normal) of the rendered edge from `line` near `(u0, v0)`;
/// `positive` is the radiance on the line's positive side, `negative` on the other.
fn edge_offset(
    img: &GrayF32,
    line: &Line2,
    u0: i64,
    v0: i64,
    r: i64,
    positive: f32,
    negative: f32,
) -> Option<f64> {
    if u0 - r < 0 || v0 - r < 0 || u0 + r >= img.width() as i64 || v0 + r >= img.height() as i64 {
        return None;
    }
    let mut measured = 0.0;
    for v in v0 - r..=v0 + r {
        for u in u0 - r..=u0 + r {
            measured +=
                ((img.get_pixel(u as u32, v as u32)[0] - negative) / (positive - negative)) as f64;
        }
    }
    let (area, chord) = analytic(line, u0, v0, r);
    (chord > r as f64).then(|| (area - measured) / chord)
}

fn render(
    world: &alight_sim::world::World,
    camera: &Camera,
    pose: &alight_sim::render::CameraPose,
) -> GrayF32 {
    let mut img = GrayF32::new(camera.width, camera.height);
    render_radiance(
        world,
        camera,
        pose,
        &RenderParams { supersample: 4 },
        &mut img,
    )
    .unwrap();
    img
}

const TOLERANCE_PX: f64 = 0.05;

/// A world of one sky radiance over one flat sea, without haze: its horizon is a clean edge.
fn plain_sea(world: &mut alight_sim::world::World, sky: f32, sea: f32) {
    world.sky = Sky {
        horizon: sky,
        zenith: sky,
        gradient_rad: 0.3,
        clouds: None,
    };
    world.ground = Ground::Sea(Sea {
        near: sea,
        far: sea,
        wave_contrast: 0.0,
        wavelength_m: 5.0,
        glint_azimuth_rad: 0.0,
        glint: 0.0,
    });
    world.haze = Haze {
        visibility_m: 1e15,
        radiance: sky,
    };
}

/// Checks the rendered sky-sea edge of `img` along the exact horizon `curve` (sky brighter on
/// the side of smaller v) to [`TOLERANCE_PX`]; how many points were checked.
fn check_horizon(img: &GrayF32, curve: &HorizonCurve, sky: f32, sea: f32, frame: u64) -> usize {
    let mut checked = 0;
    for k in (10..curve.points.len() - 10).step_by(curve.points.len() / 6) {
        // the curve's local tangent
        let (p, q) = (curve.points[k - 5], curve.points[k + 5]);
        let tangent = Line2::through(p, q).unwrap();
        let c = curve.points[k];
        let up = tangent.signed_distance(&Point2::new(c.x, c.y - 10.0)) > 0.0;
        let (pos, neg) = if up { (sky, sea) } else { (sea, sky) };
        let (u, v) = (c.x.round() as i64, c.y.round() as i64);
        if let Some(off) = edge_offset(img, &tangent, u, v, 3, pos, neg) {
            assert!(
                off.abs() < TOLERANCE_PX,
                "frame {frame} point {k}: horizon off by {off} px"
            );
            checked += 1;
        }
    }
    checked
}

#[test]
fn horizon_truth_lies_on_the_rendered_sea_horizon() {
    let camera = Camera::from_hfov(320, 240, 60.0).unwrap();
    let o = HorizonOptions {
        occlusion: Occlusion::None,
        look: Look::Visible,
        surface: Surface::Sea,
        sensor: CLEAN,
        ..HorizonOptions::default()
    };
    let mut checked = 0;
    for i in 0..4 {
        let mut rng = frame_rng(11, i);
        let (mut scene, truth) = horizon_scene(&camera, &o, &mut rng, "t");
        let (sky, sea) = (0.8f32, 0.3f32);
        plain_sea(&mut scene.world, sky, sea);
        let img = render(&scene.world, &camera, &scene.pose);
        let curve = alight_geometry::horizon::horizon_in_image(
            &camera,
            &scene.pose.world_from_cam,
            truth.height_m,
        )
        .unwrap();
        let l = truth.line.unwrap();
        assert!((Line2::new(l.rho, l.theta).angle_to(&curve.line)) < 1e-12);
        checked += check_horizon(&img, &curve, sky, sea, i);
    }
    assert!(checked >= 12, "checked {checked}");
}

#[test]
fn runway_corners_lie_on_the_rendered_runway() {
    let camera = Camera::from_hfov(720, 480, 50.0).unwrap();
    let o = RunwayOptions {
        distance_m: (150.0, 400.0),
        max_roll_deg: 10.0,
        max_heading_deg: 5.0,
        sensor: CLEAN,
        ..RunwayOptions::default()
    };
    let mut checked = 0;
    for i in 0..3 {
        let mut rng = frame_rng(5, i);
        let (mut scene, truth) = runway_scene(&camera, &o, &mut rng, "t");
        let (grass, pave) = (0.35f32, 0.85f32);
        scene.world.ground = Ground::Airfield {
            land: Land {
                mean: grass,
                field_contrast: 0.0,
                field_m: 100.0,
                texture_contrast: 0.0,
            },
            runway: Runway {
                width_m: o.width_m,
                length_m: o.length_m,
                asphalt: pave,
                paint: pave,
            },
        };
        scene.world.haze = Haze {
            visibility_m: 1e15,
            radiance: 0.7,
        };
        let img = render(&scene.world, &camera, &scene.pose);
        let c: Vec<Point2<f64>> = truth
            .corners_px
            .iter()
            .map(|p| Point2::new(p[0], p[1]))
            .collect();
        // threshold (corners 0-1), left edge (0-3), right edge (1-2); the runway lies on the side
        // of the far corners / of the other edge
        for (a, b, inside) in [(0, 1, 2), (0, 3, 1), (1, 2, 0)] {
            let line = Line2::through(c[a], c[b]).unwrap();
            let pos_is_runway = line.signed_distance(&c[inside]) > 0.0;
            let (pos, neg) = if pos_is_runway {
                (pave, grass)
            } else {
                (grass, pave)
            };
            // across the threshold at 30/50/70%; along the edges in their near part, where they
            // are far apart, but clear of the threshold corner
            let ts: [f64; 3] = if (a, b) == (0, 1) {
                [0.3, 0.5, 0.7]
            } else {
                [0.1, 0.2, 0.3]
            };
            for t in ts {
                let p = c[a] + (c[b] - c[a]) * t;
                if let Some(off) = edge_offset(
                    &img,
                    &line,
                    p.x.round() as i64,
                    p.y.round() as i64,
                    2,
                    pos,
                    neg,
                ) {
                    assert!(
                        off.abs() < TOLERANCE_PX,
                        "frame {i} edge {a}-{b} at {t}: off by {off} px"
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked >= 12, "checked {checked}");
}

#[test]
fn runway_sets_horizon_lies_on_the_rendered_horizon() {
    // the approach's sea-level horizon (what `alight eval horizon` scores on a runway set), on a
    // world of one sky and one flat ground: the ground is the sphere the renderer draws
    let camera = Camera::from_hfov(720, 480, 50.0).unwrap();
    let o = RunwayOptions {
        sensor: CLEAN,
        ..RunwayOptions::default()
    };
    let (sky, ground) = (0.8f32, 0.3f32);
    let mut checked = 0;
    for i in 0..3 {
        let (mut scene, truth) = runway_scene(&camera, &o, &mut frame_rng(9, i), "t");
        plain_sea(&mut scene.world, sky, ground);
        // the sea below the camera lies lower than at the threshold: the earth's curvature
        let drop_m = truth.distance_m.powi(2) / (2.0 * 6_371_000.0);
        assert!((truth.horizon_height_m - truth.height_m - drop_m).abs() < 0.01 * drop_m + 1e-6);
        let img = render(&scene.world, &camera, &scene.pose);
        let (height, turn) = local_level(&scene.pose.position_m, 0.0);
        assert!((height - truth.horizon_height_m).abs() < 1e-9);
        let curve = alight_geometry::horizon::horizon_in_image(
            &camera,
            &(turn * scene.pose.world_from_cam),
            height,
        )
        .unwrap();
        let l = truth.horizon.expect("an approach's horizon is in view");
        assert!((Line2::new(l.rho, l.theta).angle_to(&curve.line)) < 1e-12);
        checked += check_horizon(&img, &curve, sky, ground, i);
    }
    assert!(checked >= 9, "checked {checked}");
}

#[test]
fn target_outline_lies_on_the_rendered_t() {
    let camera = Camera::from_fov(737, 575, 95.0, 59.0).unwrap();
    let o = TargetOptions {
        no_target_fraction: 0.0,
        distractors: (0, 0),
        glare_fraction: 0.0,
        sensor: CLEAN,
        ..TargetOptions::default()
    };
    let mut checked = 0;
    for i in 0..3 {
        let mut rng = frame_rng(21, i);
        let (mut scene, truth) = target_scene(&camera, &o, &mut rng, "t");
        assert!(truth.fully_in_view);
        let (pad, paint) = (0.15f32, 0.9f32);
        if let Ground::Pad {
            radiance,
            markers,
            half_side_m,
            ..
        } = &mut scene.world.ground
        {
            *radiance = pad;
            *half_side_m = 50.0;
            markers[0].radiance = paint;
        }
        let img = render(&scene.world, &camera, &scene.pose);
        let out: Vec<Point2<f64>> = truth
            .outline_px
            .iter()
            .map(|p| Point2::new(p[0], p[1]))
            .collect();
        for k in 0..out.len() {
            let (a, b) = (out[k], out[(k + 1) % out.len()]);
            if (b - a).norm() < 10.0 {
                continue;
            }
            let line = Line2::through(a, b).unwrap();
            // the T is convex along each edge locally: its interior is on the side of the stem/bar
            let probe = Point2::from((a.coords + b.coords) / 2.0) - line.normal() * 2.0;
            let t_on_neg = line.signed_distance(&probe) < 0.0 && paint_at(&img, &probe) > 0.5;
            let (pos, neg) = if t_on_neg { (pad, paint) } else { (paint, pad) };
            let m = Point2::from((a.coords + b.coords) / 2.0);
            if let Some(off) = edge_offset(
                &img,
                &line,
                m.x.round() as i64,
                m.y.round() as i64,
                2,
                pos,
                neg,
            ) {
                assert!(
                    off.abs() < TOLERANCE_PX,
                    "frame {i} edge {k}: off by {off} px"
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 18, "checked {checked}");
}

fn paint_at(img: &GrayF32, p: &Point2<f64>) -> f32 {
    img.get_pixel(p.x.round() as u32, p.y.round() as u32)[0]
}

#[test]
fn scenes_are_pure_functions_of_seed_and_index() {
    let camera = Camera::from_hfov(160, 120, 60.0).unwrap();
    let o = HorizonOptions::default();
    let shot = |seed: u64, index: u64| {
        let mut rng = frame_rng(seed, index);
        let (scene, truth) = horizon_scene(&camera, &o, &mut rng, "f");
        let img = alight_sim::scenario::shoot(
            &scene,
            &camera,
            &RenderParams { supersample: 2 },
            &mut rng,
        )
        .unwrap();
        (img, serde_json::to_string(&truth).unwrap())
    };
    assert_eq!(shot(3, 7), shot(3, 7));
    assert_ne!(shot(3, 7).0, shot(3, 8).0);
    assert_ne!(shot(3, 7).0, shot(4, 7).0);
}

#[test]
fn no_horizon_frames_say_so() {
    let camera = Camera::from_hfov(160, 120, 60.0).unwrap();
    let o = HorizonOptions {
        no_horizon_fraction: 1.0,
        ..HorizonOptions::default()
    };
    for i in 0..20 {
        let (_, t) = horizon_scene(&camera, &o, &mut frame_rng(9, i), "f");
        assert!(!t.present, "frame {i}: {t:?}");
    }
    let clear = HorizonOptions {
        occlusion: Occlusion::None,
        ..HorizonOptions::default()
    };
    let shown = (0..20)
        .filter(|&i| {
            horizon_scene(&camera, &clear, &mut frame_rng(9, i), "f")
                .1
                .present
        })
        .count();
    assert!(shown >= 18, "{shown} of 20 clear frames have a horizon");
}

#[test]
fn runway_truth_is_self_consistent() {
    let camera = Camera::from_hfov(720, 480, 50.0).unwrap();
    for i in 0..20 {
        let (scene, t) = runway_scene(
            &camera,
            &RunwayOptions::default(),
            &mut frame_rng(2, i),
            "f",
        );
        let r = nalgebra::Matrix3::from_fn(|a, b| t.r_cam_from_runway[a][b]);
        let pos = -(r.transpose() * nalgebra::Vector3::from(t.t_cam_m));
        assert!((pos - scene.pose.position_m).norm() < 1e-9);
        assert!(
            (t.distance_m + pos.x).abs() < 1e-9
                && (t.lateral_m - pos.y).abs() < 1e-9
                && (t.height_m + pos.z).abs() < 1e-9
        );
        assert!((t.elevation_deg - t.height_m.atan2(t.distance_m).to_degrees()).abs() < 1e-9);
        assert!((2.0..=6.0).contains(&t.elevation_deg) && t.heading_deg.abs() <= 10.0);
        // the vanishing point of the runway axis lies on both edge lines' extensions
        if let (Some(vp), true) = (t.vanishing_point_px, t.present) {
            let c = t.corners_px;
            for (a, b) in [(0, 3), (1, 2)] {
                let l =
                    Line2::through(Point2::new(c[a][0], c[a][1]), Point2::new(c[b][0], c[b][1]))
                        .unwrap();
                // the far corners lie slightly below the tangent plane (earth curvature): allow 0.3 px
                assert!(
                    l.signed_distance(&Point2::new(vp[0], vp[1])).abs() < 0.3,
                    "frame {i}"
                );
            }
        }
    }
}
