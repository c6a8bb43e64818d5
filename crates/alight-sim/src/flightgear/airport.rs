//! Runways from FlightGear's airport data (`Airports/apt.dat.gz`, X-Plane's format 1000+): each
//! land runway's two ends, its width and displaced thresholds, from which the runway frame of
//! CONVENTIONS.md is placed on the earth.

use alight_geometry::geodesy::{Geodetic, TangentFrame};
use std::io::BufRead;

/// One landing direction of a runway.
#[derive(Clone, Debug, PartialEq)]
pub struct RunwayEnd {
    /// Airport ICAO code.
    pub airport: String,
    /// Runway designator (`26R`).
    pub ident: String,
    /// Width, metres.
    pub width_m: f64,
    /// The landing threshold's centre (the runway's end moved in by its displacement), height
    /// 0 (the caller sets it from the scenery).
    pub threshold: Geodetic,
    /// The far end's centre (the opposite end of the pavement).
    pub far_end: Geodetic,
    /// The airport's elevation, metres above sea level.
    pub airport_elevation_m: f64,
}

impl RunwayEnd {
    /// The runway frame: origin at the threshold's centre, x toward the far end.
    pub fn frame(&self) -> TangentFrame {
        TangentFrame::toward(self.threshold, &self.far_end)
    }

    /// From the threshold to the far end along the frame's x axis, metres.
    pub fn length_m(&self) -> f64 {
        self.frame().from_ecef(&self.far_end.to_ecef()).x
    }
}

/// Why a runway could not be found.
#[derive(Debug, thiserror::Error)]
pub enum AirportError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
    /// No such airport or runway.
    #[error("{what} is not in {path}")]
    Missing {
        /// The airport or runway sought.
        what: String,
        /// The file.
        path: String,
    },
    /// A runway line that does not parse.
    #[error("{path}: line {line}: {reason}")]
    Malformed {
        /// The file.
        path: String,
        /// Its line number.
        line: usize,
        /// What was wrong.
        reason: String,
    },
}

/// Every land runway direction of `airport` in an `apt.dat` stream (`path` names it in errors).
///
/// # Errors
/// [`AirportError`] when the stream cannot be read, the airport is not there or one of its
/// runway lines is malformed.
pub fn runways(
    reader: impl BufRead,
    path: &str,
    airport: &str,
) -> Result<Vec<RunwayEnd>, AirportError> {
    let mut inside = false;
    let mut elevation_m = 0.0;
    let mut out = Vec::new();
    // names are in Latin-1: the lines are read as bytes, the fields used are ASCII
    for (i, line) in reader.split(b'\n').enumerate() {
        let line = line.map_err(|source| AirportError::Read {
            path: path.to_string(),
            source,
        })?;
        let line = String::from_utf8_lossy(&line);
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.first().copied() {
            // an airport (1), seaplane base (16) or heliport (17) header starts a new record
            Some("1") | Some("16") | Some("17") => {
                if inside {
                    break;
                }
                inside = f.len() > 4 && f[4].eq_ignore_ascii_case(airport);
                if inside {
                    elevation_m = f[1].parse::<f64>().unwrap_or(0.0) * 0.3048;
                }
            }
            Some("100") if inside => {
                let bad = |reason: &str| AirportError::Malformed {
                    path: path.to_string(),
                    line: i + 1,
                    reason: reason.to_string(),
                };
                if f.len() < 26 {
                    return Err(bad("a land runway line has 26 fields"));
                }
                let num = |k: usize| -> Result<f64, AirportError> {
                    f[k].parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad(&format!("field {} is not a number: {}", k + 1, f[k])))
                };
                let width_m = num(1)?;
                let end = |k: usize| -> Result<(String, Geodetic, f64), AirportError> {
                    Ok((
                        f[k].to_string(),
                        Geodetic::from_degrees(num(k + 1)?, num(k + 2)?, 0.0),
                        num(k + 3)?,
                    ))
                };
                let (a, b) = (end(8)?, end(17)?);
                for (near, far) in [(&a, &b), (&b, &a)] {
                    let (ident, pos, displaced_m) = near;
                    let frame = TangentFrame::toward(*pos, &far.1);
                    let moved = frame.to_ecef(&nalgebra::Vector3::new(*displaced_m, 0.0, 0.0));
                    let mut threshold = Geodetic::from_ecef(&moved);
                    threshold.height_m = 0.0;
                    out.push(RunwayEnd {
                        airport: airport.to_uppercase(),
                        ident: ident.clone(),
                        width_m,
                        threshold,
                        far_end: far.1,
                        airport_elevation_m: elevation_m,
                    });
                }
            }
            _ => {}
        }
    }
    if !inside && out.is_empty() {
        return Err(AirportError::Missing {
            what: format!("airport {airport}"),
            path: path.to_string(),
        });
    }
    Ok(out)
}

/// The runway direction `ident` of `airport` in the gzipped `apt.dat` at `path`.
///
/// # Errors
/// [`AirportError`] as [`runways`], or when the airport has no such runway.
pub fn runway(
    path: &std::path::Path,
    airport: &str,
    ident: &str,
) -> Result<RunwayEnd, AirportError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| AirportError::Read {
        path: name.clone(),
        source,
    })?;
    let reader = std::io::BufReader::new(flate2::read::MultiGzDecoder::new(file));
    let all = runways(reader, &name, airport)?;
    let known: Vec<&str> = all.iter().map(|r| r.ident.as_str()).collect();
    let missing = AirportError::Missing {
        what: format!("runway {ident} of {airport} (it has {})", known.join(", ")),
        path: name.clone(),
    };
    all.iter()
        .find(|r| r.ident.eq_ignore_ascii_case(ident))
        .cloned()
        .ok_or(missing)
}

#[cfg(test)]
mod tests {
    use super::*;

    // PHNL's 08L/26R as FlightGear 2020.3's apt.dat has it: 45.72 m wide, 26R's end at
    // 21.325244 N 157.907094 W with 199.64 m of blast pad and no displacement
    const PHNL: &str = "\
1     10 0 0 LFPO Orly #t#
1     13 1 0 PHNL Daniel K Inouye Intl
100   45.72   1   0 0.25 0 2 1 08L  21.32524700 -157.94323300    0.00  304.80 3  7 0 0 26R  21.32524400 -157.90709400    0.00  199.64 3  0 0 1
100   45.72   1   0 0.25 0 2 1 04R  21.31391700 -157.92713600   30.00   60.96 3  7 0 1 22L  21.32882200 -157.90601100    0.00   65.53 3  0 0 1
1     20 1 0 PHOG Kahului
100   45.72   1   0 0.25 0 2 1 02  20.88 -156.44 0 0 3 0 0 0 20  20.90 -156.43 0 0 3 0 0 0
";

    /// The sample with a Latin-1 name in it (each '#' an e acute, byte 0xe9), as apt.dat has
    /// them.
    fn phnl() -> Vec<u8> {
        PHNL.bytes()
            .map(|b| if b == b'#' { 0xe9 } else { b })
            .collect()
    }

    #[test]
    fn both_directions_of_each_runway_are_read() {
        let r = runways(&phnl()[..], "apt.dat", "phnl").unwrap();
        let ids: Vec<&str> = r.iter().map(|e| e.ident.as_str()).collect();
        assert_eq!(ids, ["08L", "26R", "04R", "22L"]);
        let rw26 = &r[1];
        assert_eq!(rw26.width_m, 45.72);
        assert!((rw26.airport_elevation_m - 13.0 * 0.3048).abs() < 1e-9);
        // 26R lands west: its frame's x axis points a hair off 270 deg true
        let b = rw26.frame().bearing.to_degrees().rem_euclid(360.0);
        assert!((b - 270.0).abs() < 0.05, "{b}");
        // 0.036139 deg of longitude at 21.325 N: 3,749 m (111,320 m cos(lat) a degree, +-0.3%)
        let l = rw26.length_m();
        assert!((l - 3749.0).abs() < 15.0, "{l}");
    }

    #[test]
    fn a_displaced_threshold_is_moved_in_along_the_runway() {
        let r = runways(&phnl()[..], "apt.dat", "PHNL").unwrap();
        let (rw04, rw22) = (&r[2], &r[3]);
        let full = rw22.length_m();
        assert!((full - rw04.length_m() - 30.0).abs() < 1e-3, "{full}");
    }

    #[test]
    fn missing_and_malformed_are_errors() {
        assert!(matches!(
            runways(&phnl()[..], "apt.dat", "KSFO"),
            Err(AirportError::Missing { .. })
        ));
        let bad = "1 13 1 0 PHNL x\n100 wide 1 0\n";
        assert!(matches!(
            runways(bad.as_bytes(), "apt.dat", "PHNL"),
            Err(AirportError::Malformed { line: 2, .. })
        ));
    }
}
