//! Video sources for the fly runtime: a Y4M stream on standard input, or anything ffmpeg reads (a
//! file, `/dev/videoN`, an `rtsp://` URL) through an `ffmpeg` child that writes 8-bit gray Y4M.
//!
//! A file is played at its own frame rate (`ffmpeg -re`), as a camera delivers it, so that frame
//! arrival times mean what they mean live. The child is killed when the source is dropped.

use alight_image::y4m::Y4mReader;
use alight_image::GrayImage;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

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
        let mut args = vec!["-nostdin", "-loglevel", "error"];
        args.extend(input);
        args.extend(["-an", "-f", "yuv4mpegpipe", "-pix_fmt", "gray", "-"]);
        Some(args.into_iter().map(str::to_string).collect())
    }
}

/// An open source: frames in order.
pub struct VideoSource {
    name: String,
    reader: Y4mReader<Box<dyn BufRead + Send>>,
    child: Option<Child>,
}

impl VideoSource {
    /// Opens `src` (`-`, a file, `/dev/videoN` or a URL).
    ///
    /// # Errors
    /// [`VideoError::NoFfmpeg`] when ffmpeg is needed and cannot run; [`VideoError::Stream`] when
    /// what comes out is not a Y4M stream.
    pub fn open(src: &str) -> Result<VideoSource, VideoError> {
        let kind = SourceKind::parse(src);
        let (input, child): (Box<dyn BufRead + Send>, Option<Child>) = match kind.ffmpeg_args() {
            None => (Box::new(BufReader::new(std::io::stdin())), None),
            Some(args) => {
                let mut child = Command::new("ffmpeg")
                    .args(&args)
                    .stdin(Stdio::null())
                    .stdout(Stdio::piped())
                    .stderr(Stdio::inherit())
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
        let reader = Y4mReader::new(input, src).map_err(|e| VideoError::Stream {
            source_name: src.to_string(),
            reason: format!("not a video ffmpeg could read, or not Y4M: {e}"),
        })?;
        Ok(VideoSource {
            name: src.to_string(),
            reader,
            child,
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

    /// The next frame into `dst`, which must be [`Self::size`]; `false` at the stream's end.
    ///
    /// # Errors
    /// [`VideoError::Stream`] when the stream is cut off mid-frame or malformed.
    pub fn next_frame(&mut self, dst: &mut GrayImage) -> Result<bool, VideoError> {
        self.reader.read_frame(dst).map_err(|e| VideoError::Stream {
            source_name: self.name.clone(),
            reason: e.to_string(),
        })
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
        // every ffmpeg source ends in gray Y4M on standard output
        for args in [dev, rtsp, file] {
            assert_eq!(
                args[args.len() - 5..],
                ["-f", "yuv4mpegpipe", "-pix_fmt", "gray", "-"]
            );
        }
    }
}
