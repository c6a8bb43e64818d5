//! Whose world draws the frames (`--world`) and what a FlightGear world needs
//! (`--runway`, `--fg-root`, ...), as `alight render` and `alight simulate` take them.

use alight_geometry::Camera;
use alight_sim::flightgear::session::ViewParams;
use alight_sim::flightgear::{airport, elevation, Runway};
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// Whose world draws the frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum WorldArg {
    /// alight's own renderer.
    Builtin,
    /// FlightGear's rendered view.
    Flightgear,
}

/// What a FlightGear world needs beside the render's own options.
#[derive(Args, Debug, Clone)]
pub struct FlightGearArgs {
    /// FlightGear: a runway as AIRPORT:RUNWAY (repeat for several; frames go to each in turn;
    /// default PHNL:26R).
    #[arg(long = "runway")]
    pub runways: Vec<String>,
    /// FlightGear: its data folder (default $FG_ROOT, else Debian's /usr/share/games/flightgear).
    #[arg(long)]
    pub fg_root: Option<PathBuf>,
    /// FlightGear: visibility, metres (default 20000).
    #[arg(long)]
    pub visibility_m: Option<f64>,
    /// FlightGear: date and time UTC as yyyy:mm:dd:hh:mm:ss, the sun's place (default
    /// 2025:06:21:22:00:00, noon in Hawaii).
    #[arg(long)]
    pub date_gmt: Option<String>,
    /// FlightGear: draw each frame this many times larger each way and average it back down
    /// (sharper markings far along the ground; the square of it in pixels drawn).
    #[arg(long, default_value_t = DEFAULT_SUPERSAMPLE, value_parser = clap::value_parser!(u32).range(1..=4))]
    pub fg_supersample: u32,
}

/// FlightGear's supersampling unless `--fg-supersample` says otherwise.
pub const DEFAULT_SUPERSAMPLE: u32 = 1;

impl FlightGearArgs {
    /// Whether any FlightGear option was given (they mean nothing to the built-in world).
    pub fn any_given(&self) -> bool {
        !self.runways.is_empty()
            || self.fg_root.is_some()
            || self.visibility_m.is_some()
            || self.date_gmt.is_some()
            || self.fg_supersample != DEFAULT_SUPERSAMPLE
    }

    /// FlightGear's view for `camera` (named `camera_name` in errors) with these options.
    pub fn view(&self, camera: &Camera, camera_name: &str) -> Result<ViewParams> {
        let hfov_deg = check_camera(camera, camera_name)?;
        let mut view = ViewParams::new(self.fg_root(), camera.width, camera.height, hfov_deg);
        if let Some(v) = self.visibility_m {
            if !(v.is_finite() && v > 0.0) {
                bail!("--visibility-m {v}: must be a positive distance");
            }
            view.visibility_m = v;
        }
        if let Some(d) = &self.date_gmt {
            view.date_gmt = d.clone();
        }
        view.supersample = self.fg_supersample;
        Ok(view)
    }

    /// FlightGear's data folder.
    pub fn fg_root(&self) -> PathBuf {
        self.fg_root
            .clone()
            .or_else(|| std::env::var_os("FG_ROOT").map(PathBuf::from))
            .unwrap_or_else(|| PathBuf::from("/usr/share/games/flightgear"))
    }

    /// The runways named, placed on FlightGear's scenery.
    pub fn runways(&self) -> Result<Vec<Runway>> {
        let root = self.fg_root();
        let apt = root.join("Airports/apt.dat.gz");
        let mut out = Vec::new();
        let default = ["PHNL:26R".to_string()];
        let specs = if self.runways.is_empty() {
            &default[..]
        } else {
            &self.runways[..]
        };
        for spec in specs {
            let Some((icao, ident)) = spec.split_once(':') else {
                bail!("--runway {spec:?}: expected AIRPORT:RUNWAY, e.g. PHNL:26R");
            };
            let end =
                airport::runway(&apt, icao, ident).with_context(|| format!("--runway {spec}"))?;
            let h = elevation::scenery_heights(&root, &[end.threshold, end.far_end])
                .with_context(|| format!("--runway {spec}: the scenery's heights"))?;
            out.push(Runway::new(end, h[0], h[1]));
        }
        Ok(out)
    }
}

/// The horizontal field of view of `c`, degrees, when FlightGear can render it: square pixels,
/// centred, no distortion (its view is a symmetric frustum); else an error naming `name`.
pub fn check_camera(c: &Camera, name: &str) -> Result<f64> {
    let centred = (c.cx - (c.width as f64 - 1.0) / 2.0).abs() < 1e-6
        && (c.cy - (c.height as f64 - 1.0) / 2.0).abs() < 1e-6;
    if (c.fx - c.fy).abs() > 1e-9 * c.fx || !centred || !c.dist.is_zero() {
        bail!("{name}: FlightGear renders square-pixel, centred pinhole views without distortion (give hfov_deg)");
    }
    Ok((2.0 * ((c.width as f64 / 2.0) / c.fx).atan()).to_degrees())
}
