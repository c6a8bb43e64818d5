//! A FlightGear process driven as an image generator: headless under Xvfb in a network
//! namespace of its own, its flight model off (`--fdm=null`), each frame's place and attitude
//! written to it as a native FDM packet through a named pipe, and the frame read from Xvfb's
//! framebuffer file once FlightGear has rendered it.
//!
//! Lock-step: FlightGear's main loop reads one packet an iteration from a blocking pipe and
//! writes its state to the output pipe, so it draws one frame per packet and then waits. A
//! frame is two packets at the same place: the second one's echo (the packet's tag comes back
//! in the output) is written in the iteration after the first one's frame was drawn, and
//! whatever FlightGear draws meanwhile is the same place, so the framebuffer read then holds
//! the frame. Nothing
//! here listens on a socket; the namespace keeps FlightGear's own servers (and Xvfb's) off
//! every interface of the machine.

use super::native_fdm::{self, Placement};
use super::xwd;
use image::RgbImage;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Duration;

/// How FlightGear is started and what its view shows.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewParams {
    /// FlightGear's data folder (`$FG_ROOT`).
    pub fg_root: PathBuf,
    /// Frame size, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Horizontal field of view, degrees (FlightGear's `--fov`; square pixels).
    pub hfov_deg: f64,
    /// Visibility, metres.
    pub visibility_m: f64,
    /// The date and time, UTC, as FlightGear's `--start-date-gmt` spells it
    /// (`yyyy:mm:dd:hh:mm:ss`): the sun's place, so that a run is repeatable.
    pub date_gmt: String,
    /// Longest wait for one frame, seconds (FlightGear's first ones load the scenery).
    pub frame_timeout_s: f64,
    /// Frames in a row, a tenth of a second apart, that must be the same before the first
    /// frame is taken (the scenery has come in).
    pub warmup_frames: u32,
    /// FlightGear options given after alight's own (`--prop:/path=value` settings), so that
    /// they win.
    pub options: Vec<String>,
    /// FlightGear draws the view this many times larger each way and each pixel is the mean
    /// of its block (1: drawn at the frame's own size): markings at a grazing angle stay
    /// sharp without anisotropic filtering, at the square of the factor in fill.
    pub supersample: u32,
}

impl ViewParams {
    /// A view of `width` x `height` pixels with a horizontal field of view of `hfov_deg`, 20 km
    /// of visibility at local noon in Hawaii on the June solstice.
    pub fn new(fg_root: PathBuf, width: u32, height: u32, hfov_deg: f64) -> ViewParams {
        ViewParams {
            fg_root,
            width,
            height,
            hfov_deg,
            visibility_m: 20_000.0,
            date_gmt: "2025:06:21:22:00:00".to_string(),
            frame_timeout_s: 180.0,
            warmup_frames: 20,
            options: Vec::new(),
            supersample: 1,
        }
    }
}

/// Why FlightGear could not give a frame.
#[derive(Debug, thiserror::Error)]
pub enum FlightGearError {
    /// A program it needs is not installed.
    #[error("{program} is not installed ({hint})")]
    Missing {
        /// The program.
        program: String,
        /// How to get it.
        hint: String,
    },
    /// Starting or talking to the processes failed.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The reason.
        source: std::io::Error,
    },
    /// FlightGear stopped or went silent; its log says why.
    #[error("FlightGear {what} (its log: {log})")]
    Stopped {
        /// What happened.
        what: String,
        /// Its log file.
        log: String,
    },
    /// The framebuffer could not be read.
    #[error("Xvfb's framebuffer {path}: {source}")]
    Frame {
        /// The file.
        path: String,
        /// The reason.
        source: xwd::XwdError,
    },
}

/// The shell that runs inside the namespace: loopback up, Xvfb on a free display writing its
/// framebuffer to a file, then FlightGear under a session bus of its own (it aborts without one),
/// watched: the group is killed when FlightGear or alight (`$1`) is gone.
const LAUNCH: &str = r#"
ip link set lo up 2>/dev/null
parent=$1; fbdir=$2; size=$3; shift 3
Xvfb -displayfd 3 -screen 0 "${size}x24" -fbdir "$fbdir" -nolisten tcp 3>"$fbdir/display" &
i=0
while [ ! -s "$fbdir/display" ] && [ $i -lt 200 ]; do sleep 0.05; i=$((i+1)); done
DISPLAY=:$(cat "$fbdir/display")
export DISPLAY
dbus-run-session -- fgfs "$@" &
fg=$!
# the whole group goes when FlightGear ends or alight does (killed before it could stop it)
while kill -0 "$parent" 2>/dev/null && kill -0 "$fg" 2>/dev/null; do sleep 1; done
kill -KILL 0
"#;

/// A running FlightGear view; stopped (its whole process group) when dropped.
pub struct FlightGear {
    child: Child,
    poses: std::fs::File,
    echoes: Receiver<std::io::Result<Vec<u8>>>,
    framebuffer: PathBuf,
    log: PathBuf,
    tag: u32,
    timeout: Duration,
    size: (u32, u32),
    square: Square,
    warmup_frames: u32,
}

/// `program` on the `PATH` or in `/usr/games` (where Debian puts FlightGear).
fn find(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain([PathBuf::from("/usr/games")])
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

pub(crate) fn require(program: &str, package: &str) -> Result<PathBuf, FlightGearError> {
    find(program).ok_or_else(|| FlightGearError::Missing {
        program: program.to_string(),
        hint: format!("Debian package {package}"),
    })
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> FlightGearError {
    let what = what.into();
    move |source| FlightGearError::Io { what, source }
}

/// The files of one FlightGear: its folder, log and the two pipes.
struct Files<'a> {
    dir: &'a Path,
    log: &'a Path,
    state: &'a Path,
    pose: &'a Path,
}

/// FlightGear (`fgfs`) and its Xvfb started by [`LAUNCH`] in a network namespace of their own
/// (`unshare`), their output to the log, in a process group of their own.
fn launch(
    p: &ViewParams,
    square: &Square,
    first: &Placement,
    files: &Files,
    fgfs: &Path,
    unshare: &Path,
) -> Result<Child, FlightGearError> {
    let log_file =
        std::fs::File::create(files.log).map_err(io(format!("{}", files.log.display())))?;
    let mut cmd = Command::new(unshare);
    if !nix::unistd::geteuid().is_root() {
        cmd.args(["--user", "--map-root-user"]);
    }
    let fg_dir = fgfs
        .parent()
        .map(|d| d.display().to_string())
        .unwrap_or_default();
    let path = format!("{}:{fg_dir}", std::env::var("PATH").unwrap_or_default());
    cmd.args(["--net", "sh", "-c", LAUNCH, "alight-flightgear"])
        .arg(std::process::id().to_string())
        .arg(files.dir)
        .arg(format!("{0}x{0}", square.drawn()))
        .args(fg_args(p, square, first, files.state, files.pose))
        .env("HOME", files.dir.join("home"))
        .env("PATH", path)
        .env_remove("DISPLAY")
        .stdin(Stdio::null())
        .stdout(log_file.try_clone().map_err(io("the log"))?)
        .stderr(log_file);
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    cmd.spawn().map_err(io("starting FlightGear"))
}

/// FlightGear's output packets read from the pipe at `state` on a thread of their own: it
/// blocks until FlightGear opens its end and ends (and the channel with it) when FlightGear
/// closes it or a read fails (that error the last message).
fn echoes_of(state: PathBuf) -> Receiver<std::io::Result<Vec<u8>>> {
    let (tx, echoes) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut f = match std::fs::File::open(&state) {
            Ok(f) => f,
            Err(e) => {
                let _ = tx.send(Err(e));
                return;
            }
        };
        loop {
            let mut b = vec![0u8; native_fdm::SIZE];
            let r = f.read_exact(&mut b).map(|_| b);
            let stop = r.is_err();
            if tx.send(r).is_err() || stop {
                return;
            }
        }
    });
    echoes
}

impl FlightGear {
    /// Starts FlightGear in `work` (a folder of its own: pipes, framebuffer, log, home), its
    /// scenery loaded around `first`, and lets it settle there.
    ///
    /// # Errors
    /// [`FlightGearError`] when a program is missing, FlightGear does not start or stops.
    pub fn start(
        p: &ViewParams,
        work: &Path,
        first: &Placement,
    ) -> Result<FlightGear, FlightGearError> {
        let fgfs = require("fgfs", "flightgear")?;
        require("Xvfb", "xvfb")?;
        require("dbus-run-session", "dbus")?;
        let unshare = require("unshare", "util-linux")?;
        std::fs::create_dir_all(work.join("home")).map_err(io(format!("{}", work.display())))?;
        let (pose_path, state_path) = (work.join("pose.fifo"), work.join("state.fifo"));
        for f in [&pose_path, &state_path] {
            let _ = std::fs::remove_file(f);
            nix::unistd::mkfifo(f, nix::sys::stat::Mode::S_IRWXU).map_err(|e| {
                FlightGearError::Io {
                    what: format!("mkfifo {}", f.display()),
                    source: e.into(),
                }
            })?;
        }
        let _ = std::fs::remove_file(work.join("display"));
        let square = Square::of(p);
        let log = work.join("fgfs.log");
        let files = Files {
            dir: work,
            log: &log,
            state: &state_path,
            pose: &pose_path,
        };
        let child = launch(p, &square, first, &files, &fgfs, &unshare)?;
        // read-write: opening a pipe's write end alone would wait for FlightGear to open it
        let poses = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&pose_path)
            .map_err(io(format!("{}", pose_path.display())))?;
        let echoes = echoes_of(state_path.clone());
        let mut fg = FlightGear {
            child,
            poses,
            echoes,
            framebuffer: work.join("Xvfb_screen0"),
            log,
            tag: 0,
            timeout: Duration::from_secs_f64(p.frame_timeout_s.max(1.0)),
            size: (p.width, p.height),
            square,
            warmup_frames: p.warmup_frames,
        };
        fg.settle(first)?;
        Ok(fg)
    }

    /// Holds `at` until FlightGear's frame has something drawn and has stopped changing (less
    /// than 0.5% of its pixels from one frame to the next, for the warm-up's number of frames a
    /// tenth of a second apart; the approach lights flash): its scenery pages in on threads of
    /// its own behind the frames after a start or a jump to another place, and a frame of one
    /// colour is the sky before any of it has come.
    ///
    /// # Errors
    /// [`FlightGearError`] as [`FlightGear::shoot`], or when the frame never settles within
    /// the frame timeout.
    pub fn settle(&mut self, at: &Placement) -> Result<(), FlightGearError> {
        const PAUSE: Duration = Duration::from_millis(100);
        let mut last: Option<RgbImage> = None;
        let mut same = 0;
        let tries = (self.timeout.as_secs_f64() / PAUSE.as_secs_f64()).ceil() as u32;
        for _ in 0..tries.max(1) {
            let img = self.shoot(at)?;
            let q = *img.get_pixel(0, 0);
            let drawn = img
                .pixels()
                .any(|p| p.0.iter().zip(q.0).any(|(a, b)| a.abs_diff(b) > 8));
            let steady = last.as_ref().is_some_and(|l| {
                let changed = l.pixels().zip(img.pixels()).filter(|(a, b)| a != b).count();
                changed * 200 < img.pixels().len()
            });
            same = if drawn && steady { same + 1 } else { 0 };
            last = Some(img);
            if same >= self.warmup_frames {
                return Ok(());
            }
            std::thread::sleep(PAUSE);
        }
        Err(self.stopped("did not settle on a drawn frame"))
    }

    fn stopped(&mut self, what: &str) -> FlightGearError {
        let status = match self.child.try_wait() {
            Ok(Some(s)) => format!(", exited: {s}"),
            _ => String::new(),
        };
        FlightGearError::Stopped {
            what: format!("{what}{status}"),
            log: self.log.display().to_string(),
        }
    }

    /// The frame FlightGear renders at `at` (its `tag` is replaced by this session's counter).
    ///
    /// # Errors
    /// [`FlightGearError`] when FlightGear stops, says nothing for the frame timeout, or the
    /// framebuffer cannot be read.
    pub fn shoot(&mut self, at: &Placement) -> Result<RgbImage, FlightGearError> {
        // FlightGear draws the view unrolled (see `Square`); the roll turns it in the image
        let level = Placement { phi: 0.0, ..*at };
        // two iterations at `at`: whichever order FlightGear's loop reads its input and writes
        // its output in, the second packet's echo comes after the first one's frame was drawn
        self.step(&level)?;
        self.step(&level)?;
        let square = self.read_frame()?;
        Ok(self.square.roll_into(&square, at.phi, self.size))
    }

    /// Writes `at` with a fresh tag and waits for FlightGear's echo of that tag.
    fn step(&mut self, at: &Placement) -> Result<(), FlightGearError> {
        self.send(at)?;
        loop {
            let packet = match self.echoes.recv_timeout(self.timeout) {
                Ok(Ok(b)) => b,
                Ok(Err(_)) | Err(RecvTimeoutError::Disconnected) => {
                    return Err(self.stopped("closed its output"))
                }
                Err(RecvTimeoutError::Timeout) => {
                    let s = format!("rendered nothing for {:.0} s", self.timeout.as_secs_f64());
                    return Err(self.stopped(&s));
                }
            };
            let Some(echo) = native_fdm::decode(&packet) else {
                return Err(self.stopped("wrote a packet that is not native FDM version 24"));
            };
            if echo.tag == self.tag {
                return Ok(());
            }
        }
    }

    fn send(&mut self, at: &Placement) -> Result<(), FlightGearError> {
        self.tag = self.tag % ((1 << 24) - 1) + 1;
        let placement = Placement {
            tag: self.tag,
            ..*at
        };
        self.poses
            .write_all(&native_fdm::encode(&placement))
            .map_err(io("writing a placement to FlightGear"))
    }

    fn read_frame(&mut self) -> Result<RgbImage, FlightGearError> {
        let path = self.framebuffer.display().to_string();
        let b = std::fs::read(&self.framebuffer).map_err(io(path.clone()))?;
        let img = xwd::decode(&b).map_err(|source| FlightGearError::Frame {
            path: path.clone(),
            source,
        })?;
        let side = self.square.drawn();
        if img.dimensions() != (side, side) {
            return Err(FlightGearError::Frame {
                path,
                source: xwd::XwdError::Unsupported {
                    what: format!("a {:?} screen for a {side} x {side} view", img.dimensions()),
                },
            });
        }
        Ok(box_down(img, self.square.supersample))
    }
}

impl Drop for FlightGear {
    fn drop(&mut self) {
        let group = nix::unistd::Pid::from_raw(self.child.id() as i32);
        let _ = nix::sys::signal::killpg(group, nix::sys::signal::Signal::SIGKILL);
        let _ = self.child.wait();
    }
}

/// FlightGear's command line: the view only (panel, HUD, menu, sound, clouds, traffic, trees
/// and random objects off, shaders off: llvmpipe's shader compiler crashes on FlightGear's
/// default ones), the camera at the aircraft's reference point looking along its x axis, the
/// output channel before the input (see the module's doc).
fn fg_args(
    p: &ViewParams,
    square: &Square,
    first: &Placement,
    state: &Path,
    pose: &Path,
) -> Vec<String> {
    let mut a: Vec<String> = [
        "--fdm=null",
        "--aircraft=ufo",
        "--disable-splash-screen",
        "--disable-sound",
        "--disable-hud",
        "--disable-hud-3d",
        "--disable-panel",
        "--disable-clouds",
        "--disable-clouds3d",
        "--disable-ai-traffic",
        "--disable-ai-models",
        "--disable-random-objects",
        "--disable-random-vegetation",
        "--disable-random-buildings",
        "--disable-real-weather-fetch",
        "--disable-terrasync",
        "--disable-fullscreen",
        "--prop:/sim/menubar/visibility=false",
        "--prop:/sim/rendering/draw-mask/aircraft=false",
        "--prop:/sim/rendering/shaders/custom-settings=true",
        // no anisotropic filtering: at any degree of it llvmpipe takes minutes over some views
        // of the ground at a grazing angle, a fraction of a second without (docs/results.md)
        "--prop:/sim/rendering/filtering=1",
        "--prop:/sim/view[0]/config/x-offset-m=0",
        "--prop:/sim/view[0]/config/y-offset-m=0",
        "--prop:/sim/view[0]/config/z-offset-m=0",
        "--prop:/sim/view[0]/config/pitch-offset-deg=0",
        "--prop:/sim/view[0]/config/heading-offset-deg=0",
        "--prop:/sim/view[0]/config/roll-offset-deg=0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for k in [
        "generic",
        "landmass",
        "model",
        "transition",
        "urban",
        "water",
        "lights",
        "crop",
        "contrails",
        "quality-level-internal",
    ] {
        a.push(format!("--prop:/sim/rendering/shaders/{k}=0"));
    }
    a.extend([
        format!("--fg-root={}", p.fg_root.display()),
        format!("--geometry={0}x{0}", square.drawn()),
        format!("--fov={}", square.hfov_deg),
        // calm and clear: nothing in the sky moves between frames
        "--metar=XXXX 012345Z 00000KT 9999 SKC 20/10 Q1013".to_string(),
        format!("--visibility={}", p.visibility_m),
        format!("--start-date-gmt={}", p.date_gmt),
        format!("--lat={}", first.lat.to_degrees()),
        format!("--lon={}", first.lon.to_degrees()),
        format!("--altitude={}", first.altitude_m / 0.3048),
        format!("--heading={}", first.psi.to_degrees()),
        // FlightGear started without an initial pitch and roll stops reading its input once
        // the scenery is in
        format!("--pitch={}", first.theta.to_degrees()),
        "--roll=0".to_string(),
        format!("--native-fdm=file,out,1000,{}", state.display()),
        format!("--native-fdm=file,in,1000,{}", pose.display()),
    ]);
    a.extend(p.options.iter().cloned());
    a
}

/// The view FlightGear draws: a square through the same lens (focal length) as the frame asked
/// for, wide enough to hold that frame turned by any roll, drawn with the roll at zero. Under
/// software OpenGL FlightGear draws a view with any roll at all about a hundred times slower
/// (in llvmpipe's generated code; figures in docs/results.md), and a
/// roll is a turn of the image about the principal point (the body's x axis is the camera's
/// optical axis, and roll the first of the Z-Y-X turns), so the frame is the level square
/// turned and cropped, sampled bilinearly.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Square {
    /// Side, pixels.
    side: u32,
    /// Its horizontal field of view, degrees.
    hfov_deg: f64,
    /// The focal length, pixels.
    f: f64,
    /// Drawn this many times larger each way ([`ViewParams::supersample`]).
    supersample: u32,
}

impl Square {
    fn of(p: &ViewParams) -> Square {
        let f = (p.width as f64 / 2.0) / (p.hfov_deg.to_radians() / 2.0).tan();
        // the frame's diagonal, and a pixel each side for the bilinear sampling
        let side = ((p.width as f64).hypot(p.height as f64).ceil() as u32 + 2).next_multiple_of(2);
        let hfov_deg = (2.0 * ((side as f64 / 2.0) / f).atan()).to_degrees();
        Square {
            side,
            hfov_deg,
            f,
            supersample: p.supersample.max(1),
        }
    }

    /// The side FlightGear draws, pixels.
    fn drawn(&self) -> u32 {
        self.side * self.supersample
    }

    /// The frame of `size` rolled by `phi` (radians, right wing down) out of the level square.
    fn roll_into(&self, square: &RgbImage, phi: f64, size: (u32, u32)) -> RgbImage {
        let (s, c) = (phi as f32).sin_cos();
        let (cx, cy) = ((size.0 as f32 - 1.0) / 2.0, (size.1 as f32 - 1.0) / 2.0);
        let cs = (self.side as f32 - 1.0) / 2.0;
        let mut out = RgbImage::new(size.0, size.1);
        // a ray (x, y, 1) of the rolled camera is (x c - y s, x s + y c, 1) in the level one
        imageproc::geometric_transformations::warp_into_with(
            square,
            move |u, v| {
                let (x, y) = (u - cx, v - cy);
                (cs + x * c - y * s, cs + x * s + y * c)
            },
            imageproc::geometric_transformations::Interpolation::Bilinear,
            image::Rgb([0, 0, 0]),
            &mut out,
        );
        out
    }
}

/// `img` made `k` times smaller each way, each pixel the mean of its `k` x `k` block: the
/// blocks' centres fall on the small image's pixel centres, so the view's lens is kept.
fn box_down(img: RgbImage, k: u32) -> RgbImage {
    if k <= 1 {
        return img;
    }
    let (w, h) = (img.width() / k, img.height() / k);
    let n = k * k;
    RgbImage::from_fn(w, h, |u, v| {
        let mut sum = [0u32; 3];
        for y in v * k..(v + 1) * k {
            for x in u * k..(u + 1) * k {
                let p = img.get_pixel(x, y).0;
                for c in 0..3 {
                    sum[c] += p[c] as u32;
                }
            }
        }
        image::Rgb(sum.map(|s| ((s + n / 2) / n) as u8))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_supersampled_view_is_drawn_larger_through_the_same_field_and_averaged_back() {
        let mut p = ViewParams::new(PathBuf::from("/fg"), 640, 480, 50.0);
        let one = Square::of(&p);
        p.supersample = 2;
        let two = Square::of(&p);
        assert_eq!((two.side, two.drawn()), (802, 1604));
        assert_eq!(two.hfov_deg, one.hfov_deg);
        // a 2x2 block of 0, 10, 20, 31 averages to 15 (rounded), a uniform block keeps its value
        let mut big = RgbImage::from_pixel(4, 2, image::Rgb([200, 7, 0]));
        for (i, (x, y)) in [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().enumerate() {
            big.put_pixel(x, y, image::Rgb([[0, 10, 20, 31][i], 0, 255]));
        }
        let small = box_down(big, 2);
        assert_eq!(small.dimensions(), (2, 1));
        assert_eq!(small.get_pixel(0, 0).0, [15, 0, 255]);
        assert_eq!(small.get_pixel(1, 0).0, [200, 7, 0]);
    }

    #[test]
    fn the_square_holds_the_frame_at_any_roll_through_the_same_lens() {
        let p = ViewParams::new(PathBuf::from("/fg"), 640, 480, 50.0);
        let sq = Square::of(&p);
        assert_eq!(sq.side, 802);
        let f = 320.0 / 25f64.to_radians().tan();
        assert!((sq.f - f).abs() < 1e-9);
        assert!(((sq.hfov_deg / 2.0).to_radians().tan() * f - 401.0).abs() < 1e-9);
    }

    #[test]
    fn a_rolled_frame_is_the_level_square_turned_about_the_principal_point() {
        // a level square with one bright pixel right of its centre: rolled right wing down by
        // 90 deg the camera sees it above the centre (the scene turns the other way, as the
        // horizon rises on the right in a right bank)
        let p = ViewParams::new(PathBuf::from("/fg"), 64, 48, 50.0);
        let sq = Square::of(&p);
        let mut level = RgbImage::new(sq.side, sq.side);
        let cs = (sq.side - 1) / 2;
        level.put_pixel(cs + 10, cs, image::Rgb([255, 255, 255]));
        let frame = sq.roll_into(&level, 90f64.to_radians(), (64, 48));
        let at = frame
            .enumerate_pixels()
            .max_by_key(|(_, _, p)| p.0[0])
            .unwrap();
        // the level square's centre is half a pixel off the frame's (802 even, 64 even)
        assert!(
            (at.0 as f64 - 31.5).abs() <= 1.0 && (at.1 as f64 - 23.5 + 10.0).abs() <= 1.0,
            "{at:?}"
        );
        let same = sq.roll_into(&level, 0.0, (64, 48));
        assert!(same.get_pixel(31 + 10, 23).0[0] > 0 || same.get_pixel(32 + 10, 24).0[0] > 0);
    }
}
