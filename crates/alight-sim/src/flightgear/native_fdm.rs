//! FlightGear's native FDM packet (`FGNetFDM`, version 24 as FlightGear 2020.3 has it): the
//! aircraft's place and attitude that an external flight model hands FlightGear's view, in
//! network byte order. The layout is the C struct's: 64-bit values at their natural alignment,
//! the whole padded to a multiple of 8 bytes (408 bytes, the stride of FlightGear 2020.3's own output).

/// The struct's version FlightGear 2020.3 accepts (packets of any other are ignored).
pub const VERSION: u32 = 24;
/// Size of one packet, bytes (`sizeof(FGNetFDM)`).
pub const SIZE: usize = at::END.div_ceil(8) * 8;

const ENGINES: usize = 4;
const WHEELS: usize = 3;
const TANKS: usize = 4;

/// Offsets of the fields this module reads or writes, bytes.
mod at {
    pub const VERSION: usize = 0;
    pub const LONGITUDE: usize = 8;
    pub const LATITUDE: usize = 16;
    pub const ALTITUDE: usize = 24;
    pub const AGL: usize = 32;
    pub const PHI: usize = 36;
    pub const THETA: usize = 40;
    pub const PSI: usize = 44;
    pub const STALL_WARNING: usize = 112;
    /// `num_engines`, after 22 floats from `agl`.
    pub const NUM_ENGINES: usize = 120;
    /// `num_tanks`, after the engines' state and nine arrays of four floats.
    pub const NUM_TANKS: usize = NUM_ENGINES + 4 + 4 * super::ENGINES * 10;
    /// `num_wheels`, after the tanks' quantities.
    pub const NUM_WHEELS: usize = NUM_TANKS + 4 + 4 * super::TANKS;
    /// `cur_time`, after the wheels' four arrays.
    pub const CUR_TIME: usize = NUM_WHEELS + 4 + 4 * super::WHEELS * 4;
    /// `visibility`, after `cur_time` and `warp`.
    pub const VISIBILITY: usize = CUR_TIME + 8;
    /// The end of `spoilers`, the last field.
    pub const END: usize = VISIBILITY + 4 * 11;
}

/// What alight tells FlightGear's view each frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Geodetic longitude, radians.
    pub lon: f64,
    /// Geodetic latitude, radians.
    pub lat: f64,
    /// Height above sea level, metres.
    pub altitude_m: f64,
    /// Roll, pitch and true heading against the local NED frame, radians (Z-Y-X).
    pub phi: f64,
    /// Pitch, radians.
    pub theta: f64,
    /// True heading, radians.
    pub psi: f64,
    /// A frame counter carried in the stall-warning field, which FlightGear stores as it comes
    /// (`/sim/alarms/stall-warning`), echoes in its own output and draws nothing from (its
    /// flight-model start resets the airspeed field, so that one cannot carry it): how a caller
    /// tells which placement a returned packet has seen. Exact below 2^24.
    pub tag: u32,
}

/// The packet for `p`: engines, tanks and wheels none, the height above ground left for
/// FlightGear to compute from its scenery (`agl` = -9999).
pub fn encode(p: &Placement) -> [u8; SIZE] {
    let mut b = [0u8; SIZE];
    put_u32(&mut b, at::VERSION, VERSION);
    put_f64(&mut b, at::LONGITUDE, p.lon);
    put_f64(&mut b, at::LATITUDE, p.lat);
    put_f64(&mut b, at::ALTITUDE, p.altitude_m);
    put_f32(&mut b, at::AGL, -9999.0);
    put_f32(&mut b, at::PHI, p.phi as f32);
    put_f32(&mut b, at::THETA, p.theta as f32);
    put_f32(&mut b, at::PSI, p.psi as f32);
    put_f32(&mut b, at::STALL_WARNING, p.tag as f32);
    b
}

/// What FlightGear's own output packet says (its `native-fdm` output channel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Echo {
    /// The struct's version.
    pub version: u32,
    /// Longitude, radians.
    pub lon: f64,
    /// Latitude, radians.
    pub lat: f64,
    /// Height above sea level, metres.
    pub altitude_m: f64,
    /// Height above FlightGear's scenery, metres.
    pub agl_m: f64,
    /// The placement's tag (see [`Placement::tag`]).
    pub tag: u32,
}

/// Reads an output packet; `None` when `b` is not one of version 24.
pub fn decode(b: &[u8]) -> Option<Echo> {
    if b.len() != SIZE {
        return None;
    }
    let version = get_u32(b, at::VERSION);
    if version != VERSION {
        return None;
    }
    let tag = get_f32(b, at::STALL_WARNING);
    Some(Echo {
        version,
        lon: get_f64(b, at::LONGITUDE),
        lat: get_f64(b, at::LATITUDE),
        altitude_m: get_f64(b, at::ALTITUDE),
        agl_m: get_f32(b, at::AGL) as f64,
        tag: if tag.is_finite() && tag >= 0.0 {
            tag.round() as u32
        } else {
            u32::MAX
        },
    })
}

fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_be_bytes());
}

fn put_f32(b: &mut [u8], at: usize, v: f32) {
    b[at..at + 4].copy_from_slice(&v.to_be_bytes());
}

fn put_f64(b: &mut [u8], at: usize, v: f64) {
    b[at..at + 8].copy_from_slice(&v.to_be_bytes());
}

fn get_u32(b: &[u8], at: usize) -> u32 {
    u32::from_be_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn get_f32(b: &[u8], at: usize) -> f32 {
    f32::from_be_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn get_f64(b: &[u8], at: usize) -> f64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&b[at..at + 8]);
    f64::from_be_bytes(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_is_the_c_structs() {
        // src/Network/net_fdm.hxx of 2020.3: 2 u32, 3 f64, 22 f32 (agl to slip_deg), then the
        // arrays; FlightGear 2020.3's output channel writes packets 408 bytes apart
        assert_eq!(at::AGL, 32);
        assert_eq!(at::NUM_ENGINES, 32 + 22 * 4);
        assert_eq!(at::NUM_TANKS, 284);
        assert_eq!(at::NUM_WHEELS, 304);
        assert_eq!(at::CUR_TIME, 356);
        assert_eq!(at::END, 408);
        assert_eq!(SIZE, 408);
    }

    #[test]
    fn a_placement_reads_back_from_its_packet() {
        let p = Placement {
            lon: (-157.9071f64).to_radians(),
            lat: 21.3252f64.to_radians(),
            altitude_m: 60.5,
            phi: 0.1,
            theta: -0.05,
            psi: 4.71,
            tag: 123_456,
        };
        let b = encode(&p);
        assert_eq!(&b[0..4], &[0, 0, 0, 24]);
        let e = decode(&b).unwrap();
        assert_eq!((e.lon, e.lat, e.altitude_m), (p.lon, p.lat, p.altitude_m));
        assert_eq!(e.tag, 123_456);
        assert_eq!(e.agl_m, -9999.0);
        assert_eq!(decode(&b[..SIZE - 1]), None);
        let mut other = b;
        other[3] = 25;
        assert_eq!(decode(&other), None);
    }
}
