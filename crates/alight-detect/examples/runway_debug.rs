//! Runs the runway detector over a rendered set and prints each frame's errors against its truth:
//! `cargo run --release -p alight-detect --example runway_debug -- DIR [FRAME]`.
use alight_detect::runway::{search::SearchParams, RunwayDetector, RunwayParams};
use alight_geometry::Camera;

fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).expect("usage: runway_debug DIR"));
    let only = std::env::args().nth(2);
    let cam =
        Camera::from_toml_str(&std::fs::read_to_string(dir.join("camera.toml")).unwrap()).unwrap();
    let mut params = RunwayParams::default();
    if let Ok(w) = std::env::var("HZW") {
        params.refine.horizon_weight = w.parse().unwrap();
    }
    if let Ok(w) = std::env::var("SIGMA") {
        params.edge_sigma_px = w.parse().unwrap();
    }
    let mut det = RunwayDetector::new(params, cam);
    let text = std::fs::read_to_string(dir.join("truth.jsonl")).unwrap();
    let _ = SearchParams::default();
    let mut stats: Vec<[f64; 5]> = Vec::new();
    let mut total = 0;
    for line in text.lines() {
        let t: serde_json::Value = serde_json::from_str(line).unwrap();
        let frame = t["frame"].as_str().unwrap();
        if only.as_deref().is_some_and(|o| o != frame) {
            continue;
        }
        let img = alight_image::io::read_gray(&dir.join(frame)).unwrap();
        if std::env::var("STRIPS").is_ok() {
            let mut hd = alight_detect::horizon::region::RegionDetector::new(
                Default::default(),
                cam.width,
                cam.height,
            );
            let hz = hd.detect(&img).unwrap();
            println!("horizon {:?}", hz.as_ref().map(|h| h.line));
            if let Some(hz) = hz {
                let hf = alight_detect::runway::horizon_frame(&hz, &cam).unwrap();
                let mut ss = alight_detect::runway::search::StripSearch::new(
                    SearchParams {
                        strips: 8,
                        ..Default::default()
                    },
                    cam.width,
                    cam.height,
                );
                for s in ss.strips(&img, &hf) {
                    println!(
                        "  strip vp=({:.1},{:.1}) tl=({:.1},{:.1}) tr=({:.1},{:.1}) score={:.0}",
                        s.vp.x,
                        s.vp.y,
                        s.threshold_left.x,
                        s.threshold_left.y,
                        s.threshold_right.x,
                        s.threshold_right.y,
                        s.score
                    );
                }
            }
            println!(
                "  truth corners {} vp {}",
                t["corners_px"], t["vanishing_point_px"]
            );
        }
        let r = if std::env::var("TRACK").is_ok() {
            det.track(&img).unwrap()
        } else {
            det.detect(&img).unwrap()
        };
        let c = &t["corners_px"];
        let present = t["present"].as_bool().unwrap();
        total += present as usize;
        match r {
            None => println!(
                "{frame} present={present} NOT FOUND d={:.0}",
                t["distance_m"].as_f64().unwrap()
            ),
            Some(r) => {
                let e = |k: usize| {
                    let p = r.corners_px[k].1;
                    ((p.x - c[k][0].as_f64().unwrap()).powi(2)
                        + (p.y - c[k][1].as_f64().unwrap()).powi(2))
                    .sqrt()
                };
                let s = r.state;
                if std::env::var("BIAS").is_ok() {
                    use alight_geometry::runway::{RunwayModel, RunwayPose};
                    let rows = &t["R_cam_from_runway"];
                    let m = nalgebra::Matrix3::from_fn(|i, j| rows[i][j].as_f64().unwrap());
                    let tt = &t["t_cam_m"];
                    let pose = RunwayPose {
                        rotation: nalgebra::Rotation3::from_matrix_unchecked(m),
                        translation: nalgebra::Vector3::new(
                            tt[0].as_f64().unwrap(),
                            tt[1].as_f64().unwrap(),
                            tt[2].as_f64().unwrap(),
                        ),
                    };
                    let model = RunwayModel {
                        width_m: 30.0,
                        length_m: 1000.0,
                    };
                    if let Some(hz) = &r.horizon {
                        let h = t["height_m"].as_f64().unwrap();
                        let dip = alight_geometry::frames::dip_angle(h);
                        let mut off = Vec::new();
                        for k in -20..=20 {
                            let a = (k as f64).to_radians();
                            let ray = nalgebra::Vector3::new(
                                a.cos() * dip.cos(),
                                a.sin() * dip.cos(),
                                dip.sin(),
                            );
                            if let Some(q) =
                                alight_geometry::runway::ideal_project(&cam, &(pose.rotation * ray))
                            {
                                if cam.contains(&q) {
                                    off.push(
                                        hz.line.signed_distance(&q)
                                            * hz.sky_normal().dot(&hz.line.normal()).signum(),
                                    );
                                }
                            }
                        }
                        off.sort_by(f64::total_cmp);
                        println!(
                            "   horizon: true horizon is {:+.2} px skyward of the detected",
                            off[off.len() / 2]
                        );
                    }
                    for (b, pts) in &r.edge_points {
                        let (p0, d) = model.boundary(*b);
                        let l = pose.project_line(&cam, &p0, &d).unwrap();
                        // outward sign: positive when the point lies outward of the true line
                        let out = match b {
                            alight_geometry::runway::Boundary::Left => -nalgebra::Vector3::y(),
                            alight_geometry::runway::Boundary::Right => nalgebra::Vector3::y(),
                            _ => -nalgebra::Vector3::x(),
                        };
                        let q0 = pose.project(&cam, &p0).unwrap();
                        let q1 = pose.project(&cam, &(p0 + out)).unwrap();
                        let sign = l.signed_distance(&q1).signum()
                            * if l.signed_distance(&q0).abs() < 1e9 {
                                1.0
                            } else {
                                1.0
                            };
                        let mut ds: Vec<f64> =
                            pts.iter().map(|p| sign * l.signed_distance(p)).collect();
                        ds.sort_by(f64::total_cmp);
                        if std::env::var("BIAS").unwrap() == "2" {
                            println!(
                                "   {:?}",
                                pts.iter()
                                    .map(|p| format!(
                                        "({:.0},{:.0}):{:+.2}",
                                        p.x,
                                        p.y,
                                        sign * l.signed_distance(p)
                                    ))
                                    .collect::<Vec<_>>()
                            );
                        }
                        if !ds.is_empty() {
                            println!(
                                "   {b:?}: n={} median outward offset {:+.2} px",
                                ds.len(),
                                ds[ds.len() / 2]
                            );
                        }
                    }
                }
                let d = t["distance_m"].as_f64().unwrap();
                stats.push([
                    e(0).max(e(1)),
                    (s.heading.to_degrees() - t["heading_deg"].as_f64().unwrap()).abs(),
                    (s.elevation.to_degrees() - t["elevation_deg"].as_f64().unwrap()).abs(),
                    (s.lateral.to_degrees() - t["lateral_deg"].as_f64().unwrap()).abs(),
                    (s.distance_m.unwrap() / d - 1.0).abs() * 100.0,
                ]);
                if std::env::var("QUIET").is_err() {
                    println!(
                    "{frame} sigma={:.2} present={present} conf={:.2} corner_err={:.2},{:.2} d={:.0} derr={:+.1}% head={:+.2} elev={:+.3} lat={:+.3} rms={:.2} n={} doc: head={:+.2} elev={:+.3} lat={:+.3}",
                    r.edge_sigma_px, r.confidence,
                    e(0),
                    e(1),
                    d,
                    100.0 * (s.distance_m.unwrap() / d - 1.0),
                    s.heading.to_degrees() - t["heading_deg"].as_f64().unwrap(),
                    s.elevation.to_degrees() - t["elevation_deg"].as_f64().unwrap(),
                    s.lateral.to_degrees() - t["lateral_deg"].as_f64().unwrap(),
                    r.fit.rms_px,
                    r.fit.points,
                    r.document_state.map_or(f64::NAN, |s| s.heading.to_degrees() - t["heading_deg"].as_f64().unwrap()),
                    r.document_state.map_or(f64::NAN, |s| s.elevation.to_degrees() - t["elevation_deg"].as_f64().unwrap()),
                    r.document_state.map_or(f64::NAN, |s| s.lateral.to_degrees() - t["lateral_deg"].as_f64().unwrap()),
                );
                }
            }
        }
    }
    let med = |k: usize| {
        let mut v: Vec<f64> = stats.iter().map(|s| s[k]).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    println!(
        "found {}/{} | median: worse corner {:.2} px, heading {:.3} deg, elevation {:.3} deg, lateral {:.3} deg, distance {:.2}%",
        stats.len(), total, med(0), med(1), med(2), med(3), med(4)
    );
}
