//! Reading and writing camera files at the edge of the program: our TOML (CONVENTIONS.md), and
//! the YAML that calibration tools write, told apart by their keys:
//! - OpenCV's calibration output (`cv::FileStorage`: a `%YAML:1.0` header, `image_width`,
//!   `image_height`, `camera_matrix` and `distortion_coefficients` as `!!opencv-matrix` with
//!   `rows`, `cols`, `dt`, `data`);
//! - ROS `camera_info` (camera_calibration_parsers: the same names, the matrices as `rows`,
//!   `cols`, `data`, and `distortion_model`).
//!
//! The distortion must be OpenCV's five-term model (ROS `plumb_bob` or `radtan`; four terms take
//! k3 = 0; longer lists only with the extra terms zero): a fisheye or rational model is refused
//! by name, not read as something else.

use alight_geometry::{Camera, Distortion};
use anyhow::{bail, Context, Result};
use std::path::Path;
use yaml_rust2::{Yaml, YamlLoader};

/// Reads and validates a camera file (TOML, or OpenCV or ROS YAML by its `.yaml`/`.yml` name or
/// its `%YAML` header); errors name the file.
pub fn read(path: &Path) -> Result<Camera> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read camera file", path.display()))?;
    let yaml = matches!(
        path.extension().and_then(|e| e.to_str()),
        Some("yaml" | "yml")
    ) || text.trim_start().starts_with("%YAML");
    let cam = if yaml {
        from_calibration_yaml(&text)
    } else {
        Camera::from_toml_str(&text).map_err(anyhow::Error::from)
    };
    cam.with_context(|| format!("{}", path.display()))
}

/// Reads `--camera` when one is given.
pub fn read_opt(path: &Option<std::path::PathBuf>) -> Result<Option<Camera>> {
    path.as_ref().map(|p| read(p)).transpose()
}

/// The camera to use for a frame size: the file's, or the documented default (said once).
pub fn camera_for(file: &Option<Camera>, w: u32, h: u32, said: &mut bool) -> Result<Camera> {
    match file {
        Some(c) => {
            if (c.width, c.height) != (w, h) {
                bail!(
                    "camera file is {}x{} but the frame is {w}x{h}",
                    c.width,
                    c.height
                );
            }
            Ok(*c)
        }
        None => {
            if !*said {
                eprintln!("alight: no --camera: assuming a centred principal point and a 60 deg horizontal field of view");
                *said = true;
            }
            Ok(Camera::from_hfov(w, h, 60.0)?)
        }
    }
}

/// Writes a camera file.
pub fn write(camera: &Camera, path: &Path) -> Result<()> {
    std::fs::write(path, camera.to_toml_string())
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// A matrix's numbers, row-major, checked against its `rows` x `cols`.
fn matrix(doc: &Yaml, key: &str) -> Result<Vec<f64>> {
    let m = &doc[key];
    if m.is_badvalue() {
        bail!("no {key}");
    }
    let dim = |k: &str| m[k].as_i64().filter(|v| *v > 0);
    let data = m["data"]
        .as_vec()
        .with_context(|| format!("{key}: no data list"))?
        .iter()
        .map(|v| match v {
            Yaml::Real(_) => v.as_f64(),
            Yaml::Integer(i) => Some(*i as f64),
            _ => None,
        })
        .collect::<Option<Vec<f64>>>()
        .with_context(|| format!("{key}: data holds something that is not a number"))?;
    if let (Some(r), Some(c)) = (dim("rows"), dim("cols")) {
        if (r * c) as usize != data.len() {
            bail!("{key}: {r}x{c} but {} numbers", data.len());
        }
    }
    Ok(data)
}

/// A camera from OpenCV's or ROS's calibration YAML.
///
/// # Errors
/// A message naming the missing or bad key, or the unsupported distortion model.
pub fn from_calibration_yaml(text: &str) -> Result<Camera> {
    // OpenCV writes a `%YAML:1.0` directive (YAML 1.1 wants `%YAML 1.0`) and tags its matrices
    // `!!opencv-matrix`; neither carries a value
    let cleaned: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("%YAML"))
        .map(|l| l.replace("!!opencv-matrix", ""))
        .collect::<Vec<_>>()
        .join("\n");
    let docs = YamlLoader::load_from_str(&cleaned).context("not YAML")?;
    let doc = docs.first().context("an empty YAML file")?;
    let size = |k: &str| -> Result<u32> {
        doc[k]
            .as_i64()
            .and_then(|v| u32::try_from(v).ok())
            .with_context(|| format!("no {k} (a whole number of pixels)"))
    };
    let (width, height) = (size("image_width")?, size("image_height")?);
    let k = matrix(doc, "camera_matrix")?;
    if k.len() != 9 {
        bail!("camera_matrix: expected 3x3, got {} numbers", k.len());
    }
    if k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        bail!("camera_matrix: expected [fx, 0, cx, 0, fy, cy, 0, 0, 1] (no skew)");
    }
    if let Some(model) = doc["distortion_model"].as_str() {
        if !matches!(model, "plumb_bob" | "radtan" | "radial-tangential") {
            bail!("distortion_model {model}: only plumb_bob (OpenCV's k1, k2, p1, p2, k3) is supported");
        }
    }
    let d = if doc["distortion_coefficients"].is_badvalue() {
        vec![]
    } else {
        matrix(doc, "distortion_coefficients")?
    };
    let term = |i: usize| d.get(i).copied().unwrap_or(0.0);
    if d.len() > 5 && d[5..].iter().any(|x| *x != 0.0) {
        bail!(
            "distortion_coefficients: {} terms; only OpenCV's first five (k1, k2, p1, p2, k3) are supported",
            d.len()
        );
    }
    if !(d.is_empty() || d.len() >= 4) {
        bail!(
            "distortion_coefficients: {} terms; expected 4 or 5",
            d.len()
        );
    }
    let cam = Camera {
        width,
        height,
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
        dist: Distortion {
            k1: term(0),
            k2: term(1),
            p1: term(2),
            p2: term(3),
            k3: term(4),
        },
    };
    cam.validate()?;
    Ok(cam)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// As OpenCV's calibration sample writes it (cv::FileStorage, YAML).
    const OPENCV: &str = "%YAML:1.0
---
calibration_time: \"Tue 22 Dec 2026 10:00:00 UTC\"
nr_of_frames: 25
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 2.5e-02
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0.,
       5.3591573396163199e+02, 2.3557082909788173e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.6637260909660682e-01, -3.8588898922304653e-02,
       1.7831947042852964e-03, -2.8122100441115472e-04,
       2.3839153080878486e-01 ]
avg_reprojection_error: 3.9259098975581364e-01
";

    /// As ROS's camera_calibration writes it (camera_info YAML).
    const ROS: &str = "image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [535.915733961632, 0, 342.2831547330837, 0, 535.915733961632, 235.5708290978817, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.2663726090966068, -0.03858889892230465, 0.001783194704285296, -0.0002812210044111547, 0.2383915308087849]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [444.2, 0, 343.1, 0, 0, 470.0, 234.9, 0, 0, 0, 1, 0]
";

    #[test]
    fn opencv_and_ros_files_give_the_camera_their_numbers_say() {
        let a = from_calibration_yaml(OPENCV).unwrap();
        let b = from_calibration_yaml(ROS).unwrap();
        for c in [&a, &b] {
            assert_eq!((c.width, c.height), (640, 480));
            assert!((c.fx - 535.915733961632).abs() < 1e-9 && (c.fy - c.fx).abs() < 1e-9);
            assert!((c.cx - 342.2831547330837).abs() < 1e-9);
            assert!((c.cy - 235.5708290978817).abs() < 1e-9);
            assert!((c.dist.k1 + 0.2663726090966068).abs() < 1e-12);
            assert!((c.dist.p2 + 0.0002812210044111547).abs() < 1e-12);
            assert!((c.dist.k3 - 0.2383915308087849).abs() < 1e-12);
        }
        // and the same camera as our TOML writes it
        let t = Camera::from_toml_str(&a.to_toml_string()).unwrap();
        assert_eq!(t, a);
    }

    #[test]
    fn other_models_and_broken_files_are_refused_by_name() {
        let fisheye = ROS.replace("plumb_bob", "equidistant");
        let e = from_calibration_yaml(&fisheye).unwrap_err().to_string();
        assert!(e.contains("equidistant"), "{e}");
        let rational = OPENCV.replace("rows: 5", "rows: 8").replace(
            "2.3839153080878486e-01 ]",
            "2.3839153080878486e-01, 0.1, 0., 0. ]",
        );
        let e = from_calibration_yaml(&rational).unwrap_err().to_string();
        assert!(e.contains("8 terms"), "{e}");
        let e = from_calibration_yaml(&ROS.replace("image_width: 640\n", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("image_width"), "{e}");
        let e =
            from_calibration_yaml(&ROS.replace("cols: 3\n  data: [535", "cols: 2\n  data: [535"))
                .unwrap_err()
                .to_string();
        assert!(e.contains("3x2"), "{e}");
        // a principal point off the image is the camera's own check
        assert!(from_calibration_yaml(&ROS.replace("342.2831547330837", "9342.28")).is_err());
        assert!(from_calibration_yaml("::: not yaml [").is_err());
    }
}
