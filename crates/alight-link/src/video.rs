//! Video sources for the fly runtime: a Y4M stream on standard input, or anything ffmpeg reads (a
//! file, `/dev/videoN`, an `rtsp://` URL) through an `ffmpeg` child that writes 8-bit gray Y4M.
//!
//! A file is played at its own frame rate (`ffmpeg -re`), as a camera delivers it, so that frame
//! arrival times mean what they mean live. Frames pass as they come (`-fps_mode passthrough`:
//! ffmpeg would otherwise repeat frames to a constant rate, and a camera that skips a frame
//! would be seen standing still), and each frame's presentation time is read from ffmpeg's
//! `showinfo` filter on its log ([`VideoSource::stamp_us`]; [`crate::stream_clock`] puts it on
//! our clock); its errors and warnings are passed on to ours. The child is killed when the source
//! is dropped. ffmpeg 5.1 or later (Debian 12).

use alight_image::y4m::Y4mReader;
use alight_image::GrayImage;
use std::io::{BufRead, BufReader};
use std::process::{Child, ChildStderr, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// How long the first frame's stamp is waited for on ffmpeg's log; one that has none by then
/// means the stream gives none, and no frame waits again.
const FIRST_STAMP_WAIT: Duration = Duration::from_secs(1);

/// How long a later frame's stamp is waited for: `showinfo` logs a frame before it is written,
/// so the line is there unless the log thread is behind.
const STAMP_WAIT: Duration = Duration::from_millis(50);

/// Why a source could not be opened or read.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// `ffmpeg` is not on PATH (or cannot run).
    #[error("{source_name}: cannot run ffmpeg ({reason}); install it (Debian: apt-get install ffmpeg) or pipe Y4M into `--video -`")]
    NoFfmpeg {
        /// The source asked for.
        source_name: String,
        /// The operating system's word.
        reason: String,
    },
    /// The stream is not Y4M, or is cut off, or the source ended before its first frame.
    #[error("{source_name}: {reason}")]
    Stream {
        /// The source.
        source_name: String,
        /// What is wrong.
        reason: String,
    },
}

/// Where frames come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SourceKind {
    /// Y4M on standard input.
    Stdin,
    /// A V4L2 device, `/dev/videoN`.
    Device(String),
    /// A network stream (`rtsp://`, `udp://`, `http://` ...).
    Network(String),
    /// A video file.
    File(String),
}

impl SourceKind {
    /// What `--video SRC` names.
    pub fn parse(src: &str) -> SourceKind {
        if src == "-" {
            SourceKind::Stdin
        } else if src.starts_with("/dev/video") {
            SourceKind::Device(src.to_string())
        } else if src.contains("://") {
            SourceKind::Network(src.to_string())
        } else {
            SourceKind::File(src.to_string())
        }
    }

    /// ffmpeg's arguments for this source (`None` for standard input).
    pub fn ffmpeg_args(&self) -> Option<Vec<String>> {
        let input: Vec<&str> = match self {
            SourceKind::Stdin => return None,
            SourceKind::Device(d) => vec!["-f", "v4l2", "-i", d],
            SourceKind::Network(u) if u.starts_with("rtsp://") => {
                vec!["-rtsp_transport", "tcp", "-i", u]
            }
            SourceKind::Network(u) => vec!["-i", u],
            SourceKind::File(f) => vec!["-re", "-i", f],
        };
        // `level` tags each log line, so that showinfo's lines (info) are told from the errors
        // (and no progress lines, no per-frame checksums: CPU a companion computer needs)
        let mut args = vec![
            "-nostdin",
            "-hide_banner",
            "-nostats",
            "-loglevel",
            "level+info",
        ];
        args.extend(input);
        args.extend([
            "-an",
            "-vf",
            "showinfo=checksum=0",
            "-fps_mode",
            "passthrough",
        ]);
        args.extend(["-f", "yuv4mpegpipe", "-pix_fmt", "gray", "-"]);
        Some(args.into_iter().map(str::to_string).collect())
    }
}

/// An open source: frames in order.
pub struct VideoSource {
    name: String,
    reader: Y4mReader<Box<dyn BufRead + Send>>,
    child: Option<Child>,
    /// Frame numbers and presentation times (microseconds of the stream's clock) from ffmpeg's
    /// log, in order; `None` for standard input or once a stream has shown it gives none.
    stamps: Option<mpsc::Receiver<(usize, i64)>>,
    /// The frame read last, counting from 0.
    frame: Option<usize>,
    /// A stamp taken from the log for a frame not read yet.
    ahead: Option<(usize, i64)>,
}

/// One `showinfo` line's frame number and presentation time, microseconds: `n:   3 pts: 3072
/// pts_time:0.3 ...`; `None` for any other line.
pub fn showinfo_stamp(line: &str) -> Option<(usize, i64)> {
    if !line.contains("Parsed_showinfo") {
        return None;
    }
    let field = |key: &str| {
        let at = line.find(key)? + key.len();
        line[at..].split_whitespace().next()
    };
    let n = field(" n:")?.parse().ok()?;
    let t: f64 = field(" pts_time:")?.parse().ok()?;
    t.is_finite().then(|| (n, (t * 1e6).round() as i64))
}

/// Reads ffmpeg's log on a thread of its own: each frame's stamp to the channel, errors and
/// warnings to our standard error (named by the source), the rest dropped.
fn read_ffmpeg_log(src: &str, log: ChildStderr) -> mpsc::Receiver<(usize, i64)> {
    // bounded: a reader that asks for no stamps costs no memory (the lines past it are dropped)
    let (tx, rx) = mpsc::sync_channel(256);
    let name = src.to_string();
    std::thread::spawn(move || {
        let mut log = BufReader::new(log);
        let mut line = Vec::new();
        // lines as bytes: a stream's metadata need not be UTF-8
        while matches!(log.read_until(b'\n', &mut line), Ok(n) if n > 0) {
            let text = String::from_utf8_lossy(&line);
            if let Some(stamp) = showinfo_stamp(&text) {
                // full or gone (the source dropped): the log is read to its end all the same,
                // so that ffmpeg never blocks on it
                let _ = tx.try_send(stamp);
            } else if ["[error]", "[fatal]", "[panic]", "[warning]"]
                .iter()
                .any(|l| text.contains(l))
            {
                eprintln!("{name}: ffmpeg: {}", text.trim_end());
            }
            line.clear();
        }
    });
    rx
}

impl VideoSource {
    /// Opens `src` (`-`, a file, `/dev/videoN` or a URL).
    ///
    /// # Errors
    /// [`VideoError::NoFfmpeg`] when ffmpeg is needed and cannot run; [`VideoError::Stream`] when
    /// what comes out is not a Y4M stream.
    pub fn open(src: &str) -> Result<VideoSource, VideoError> {
        let kind = SourceKind::parse(src);
        type Opened = (Box<dyn BufRead + Send>, Option<Child>);
        let (input, mut child): Opened = match kind.ffmpeg_args() {
            None => (Box::new(BufReader::new(std::io::stdin())), None),
            Some(args) => {
                let mut child = Command::new("ffmpeg")
                    .args(&args)
                    .stdin(Stdio::null())
                    .stdout(Stdio::piped())
                    .stderr(Stdio::piped())
                    .spawn()
                    .map_err(|e| VideoError::NoFfmpeg {
                        source_name: src.to_string(),
                        reason: e.to_string(),
                    })?;
                let out = child.stdout.take().ok_or_else(|| VideoError::Stream {
                    source_name: src.to_string(),
                    reason: "ffmpeg gave no output pipe".to_string(),
                })?;
                (
                    Box::new(BufReader::with_capacity(1 << 20, out)),
                    Some(child),
                )
            }
        };
        let stamps = child
            .as_mut()
            .and_then(|c| c.stderr.take())
            .map(|log| read_ffmpeg_log(src, log));
        let reader = Y4mReader::new(input, src).map_err(|e| VideoError::Stream {
            source_name: src.to_string(),
            reason: format!("not a video ffmpeg could read, or not Y4M: {e}"),
        })?;
        Ok(VideoSource {
            name: src.to_string(),
            reader,
            child,
            stamps,
            frame: None,
            ahead: None,
        })
    }

    /// Frame size, pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.reader.width(), self.reader.height())
    }

    /// Frame rate as the stream states it, frames a second.
    pub fn fps(&self) -> f64 {
        let (n, d) = self.reader.fps();
        n as f64 / d.max(1) as f64
    }

    /// The capture time the stream gave the last frame read, monotonic microseconds (a Y4M
    /// frame's `XCAPTURE_US`); `None` when it gave none.
    pub fn capture_us(&self) -> Option<i64> {
        self.reader.capture_us()
    }

    /// The presentation time the stream gave the last frame read, microseconds of the stream's
    /// own clock (see [`crate::stream_clock`]); `None` for standard input, or when the stream
    /// gave none. Waits for ffmpeg's log line if it is not in yet: read the frame's arrival time
    /// first.
    pub fn stamp_us(&mut self) -> Option<i64> {
        let frame = self.frame?;
        let wait = if frame == 0 {
            FIRST_STAMP_WAIT
        } else {
            STAMP_WAIT
        };
        loop {
            let next = match self.ahead.take() {
                Some(a) => Ok(a),
                None => self.stamps.as_ref()?.recv_timeout(wait),
            };
            match next {
                Ok((n, t)) if n == frame => return Some(t),
                // an earlier frame's line (that frame's stamp was not asked for)
                Ok((n, _)) if n < frame => continue,
                // a later frame's (this one's line was lost): kept for its frame
                Ok(later) => {
                    self.ahead = Some(later);
                    return None;
                }
                Err(mpsc::RecvTimeoutError::Timeout) if frame > 0 => return None,
                Err(_) => {
                    self.stamps = None;
                    return None;
                }
            }
        }
    }

    /// The next frame into `dst`, which must be [`Self::size`]; `false` at the stream's end.
    ///
    /// # Errors
    /// [`VideoError::Stream`] when the stream is cut off mid-frame or malformed.
    pub fn next_frame(&mut self, dst: &mut GrayImage) -> Result<bool, VideoError> {
        let more = self
            .reader
            .read_frame(dst)
            .map_err(|e| VideoError::Stream {
                source_name: self.name.clone(),
                reason: e.to_string(),
            })?;
        if more {
            self.frame = Some(self.frame.map_or(0, |f| f + 1));
        }
        Ok(more)
    }
}

impl Drop for VideoSource {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_are_told_apart_and_files_play_at_their_own_rate() {
        assert_eq!(SourceKind::parse("-"), SourceKind::Stdin);
        assert!(SourceKind::parse("-").ffmpeg_args().is_none());
        let dev = SourceKind::parse("/dev/video2").ffmpeg_args().unwrap();
        assert!(dev.windows(2).any(|w| w == ["-f", "v4l2"]));
        let rtsp = SourceKind::parse("rtsp://127.0.0.1:8554/cam")
            .ffmpeg_args()
            .unwrap();
        assert!(rtsp.windows(2).any(|w| w == ["-rtsp_transport", "tcp"]));
        let file = SourceKind::parse("descent.mp4").ffmpeg_args().unwrap();
        assert!(file.iter().any(|a| a == "-re"));
        // every ffmpeg source passes frames as they come, stamped on the log, and ends in gray
        // Y4M on standard output
        for args in [dev, rtsp, file] {
            assert!(args.windows(2).any(|w| w == ["-fps_mode", "passthrough"]));
            assert!(args.windows(2).any(|w| w == ["-vf", "showinfo=checksum=0"]));
            assert_eq!(
                args[args.len() - 5..],
                ["-f", "yuv4mpegpipe", "-pix_fmt", "gray", "-"]
            );
        }
    }

    #[test]
    fn showinfo_lines_give_each_frames_number_and_time() {
        let line = "[Parsed_showinfo_0 @ 0x5582ddc96a80] [info] n:  12 pts:  12288 pts_time:1.2     pos: 48 fmt:yuv444p";
        assert_eq!(showinfo_stamp(line), Some((12, 1_200_000)));
        let config = "[Parsed_showinfo_0 @ 0x5582ddc96a80] [info] config in time_base: 1/10240, frame_rate: 10/1";
        assert_eq!(showinfo_stamp(config), None);
        assert_eq!(
            showinfo_stamp("[info] n: 3 pts_time:0.3 (not showinfo)"),
            None
        );
        let nopts = "[Parsed_showinfo_0 @ 0x1] [info] n:   4 pts:NOPTS pts_time:NOPTS";
        assert_eq!(showinfo_stamp(nopts), None);
    }
}
