//! YUV4MPEG2 (Y4M) streams: read frame by frame into a caller buffer, write gray frames.
//!
//! Only the luma plane is kept: Y4M's Y is already the BT.601 luma the pipeline works on. Chroma
//! planes (`C420*`, `C422`, `C444`, `Cmono`) are skipped without being stored, so memory stays one
//! frame whatever the stream's length. The writer emits `Cmono` (8-bit gray, read by ffmpeg as `gray`).
//!
//! A frame may carry its exposure time as the application parameter `XCAPTURE_US=<integer>` on
//! its `FRAME` line ([`CAPTURE_PARAM`]): microseconds of the machine's monotonic clock
//! (CLOCK_MONOTONIC, the clock V4L2 stamps its buffers with). Other frame parameters are ignored,
//! as the format asks of parameters a reader does not know.

use crate::{GrayImage, ImageError};
use std::io::{BufRead, Read, Write};

/// Y4M chroma layout, from the header's `C` parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Chroma {
    /// 4:2:0 (all the `C420*` variants; the default when `C` is absent).
    C420,
    /// 4:2:2.
    C422,
    /// 4:4:4.
    C444,
    /// Luma only.
    Mono,
}

impl Chroma {
    fn parse(s: &str) -> Option<Chroma> {
        if matches!(s, "420" | "420jpeg" | "420paldv" | "420mpeg2") {
            Some(Chroma::C420)
        } else if s == "422" {
            Some(Chroma::C422)
        } else if s == "444" {
            Some(Chroma::C444)
        } else if s == "mono" {
            Some(Chroma::Mono)
        } else {
            None
        }
    }

    /// Bytes of chroma after the luma plane of a `width` x `height` frame.
    pub fn chroma_bytes(self, width: usize, height: usize) -> usize {
        let (cw, ch) = (width.div_ceil(2), height.div_ceil(2));
        match self {
            Chroma::C420 => 2 * cw * ch,
            Chroma::C422 => 2 * cw * height,
            Chroma::C444 => 2 * width * height,
            Chroma::Mono => 0,
        }
    }
}

/// The `FRAME` line's parameter that carries the frame's capture time, monotonic microseconds.
pub const CAPTURE_PARAM: &str = "XCAPTURE_US=";

/// A Y4M stream reader; [`Y4mReader::read_frame`] fills one gray frame at a time.
pub struct Y4mReader<R: BufRead> {
    input: R,
    name: String,
    width: u32,
    height: u32,
    chroma: Chroma,
    /// Frame rate as numerator/denominator, frames per second.
    fps: (u32, u32),
    next_index: usize,
    skip: Vec<u8>,
    capture_us: Option<i64>,
}

fn read_line<R: BufRead>(input: &mut R, limit: usize) -> std::io::Result<Option<String>> {
    let mut buf = Vec::new();
    let n = input
        .by_ref()
        .take(limit as u64)
        .read_until(b'\n', &mut buf)?;
    if n == 0 {
        return Ok(None);
    }
    Ok(Some(String::from_utf8_lossy(&buf).into_owned()))
}

impl<R: BufRead> Y4mReader<R> {
    /// Reads and checks the stream header. `name` names the stream in errors (`-` for stdin).
    ///
    /// # Errors
    /// [`ImageError::Stream`] (frame 0) for a missing or malformed header, a size of zero or above
    /// 16384 pixels a side, or an unsupported chroma or bit depth.
    pub fn new(mut input: R, name: &str) -> Result<Self, ImageError> {
        let err = |reason: String| ImageError::Stream {
            source_name: name.to_string(),
            frame: 0,
            reason,
        };
        let line = read_line(&mut input, 1024)
            .map_err(|e| err(e.to_string()))?
            .ok_or_else(|| err("empty stream: no Y4M header".to_string()))?;
        if !line.ends_with('\n') {
            return Err(err("Y4M header is truncated or too long".to_string()));
        }
        let mut words = line.trim_end().split(' ');
        if words.next() != Some("YUV4MPEG2") {
            return Err(err("not a Y4M stream (no YUV4MPEG2 signature)".to_string()));
        }
        let (mut width, mut height, mut chroma, mut fps) = (0u32, 0u32, Chroma::C420, (30, 1));
        for w in words {
            let (key, val) = w.split_at(w.len().min(1));
            match key {
                "W" => width = val.parse().map_err(|_| err(format!("bad width {val:?}")))?,
                "H" => {
                    height = val
                        .parse()
                        .map_err(|_| err(format!("bad height {val:?}")))?
                }
                "C" => {
                    chroma = Chroma::parse(val).ok_or_else(|| {
                        err(format!(
                            "unsupported chroma C{val} (8-bit 420/422/444/mono only)"
                        ))
                    })?
                }
                "F" => {
                    if let Some((n, d)) = val.split_once(':') {
                        if let (Ok(n), Ok(d)) = (n.parse(), d.parse()) {
                            fps = (n, d);
                        }
                    }
                }
                _ => {}
            }
        }
        if width == 0 || height == 0 || width > 16384 || height > 16384 {
            return Err(err(format!("frame size {width}x{height} is not usable")));
        }
        Ok(Y4mReader {
            input,
            name: name.to_string(),
            width,
            height,
            chroma,
            fps,
            next_index: 0,
            skip: vec![0; chroma.chroma_bytes(width as usize, height as usize)],
            capture_us: None,
        })
    }

    /// Frame width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Frame height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Frame rate (numerator, denominator), frames per second.
    pub fn fps(&self) -> (u32, u32) {
        self.fps
    }
    /// Chroma layout of the stream (its chroma planes are skipped).
    pub fn chroma(&self) -> Chroma {
        self.chroma
    }
    /// Index of the frame the next call reads.
    pub fn next_index(&self) -> usize {
        self.next_index
    }

    /// The capture time the last frame read carried ([`CAPTURE_PARAM`]), monotonic
    /// microseconds; `None` when it carried none.
    pub fn capture_us(&self) -> Option<i64> {
        self.capture_us
    }

    /// Reads the next frame's luma into `dst`. Returns `Ok(false)` at a clean end of stream.
    ///
    /// # Errors
    /// [`ImageError::SizeMismatch`] if `dst` is not the stream's size; [`ImageError::Stream`]
    /// naming the stream and frame index for a bad frame marker or a truncated frame.
    pub fn read_frame(&mut self, dst: &mut GrayImage) -> Result<bool, ImageError> {
        if dst.dimensions() != (self.width, self.height) {
            return Err(ImageError::SizeMismatch {
                what: "Y4M frame buffer",
                expected_width: self.width,
                expected_height: self.height,
                width: dst.width(),
                height: dst.height(),
            });
        }
        let frame = self.next_index;
        let err = |reason: String| ImageError::Stream {
            source_name: self.name.clone(),
            frame,
            reason,
        };
        let line = match read_line(&mut self.input, 1024).map_err(|e| err(e.to_string()))? {
            None => return Ok(false),
            Some(l) => l,
        };
        if !line.starts_with("FRAME") || !line.ends_with('\n') {
            return Err(err(
                "missing FRAME marker (corrupt or truncated stream)".to_string()
            ));
        }
        self.capture_us = match line
            .split_ascii_whitespace()
            .find_map(|w| w.strip_prefix(CAPTURE_PARAM))
        {
            None => None,
            Some(v) => Some(
                v.parse()
                    .map_err(|_| err(format!("bad {CAPTURE_PARAM} value {v:?}")))?,
            ),
        };
        self.input
            .read_exact(dst.as_mut())
            .map_err(|_| err("truncated frame (luma plane incomplete)".to_string()))?;
        self.input
            .read_exact(&mut self.skip)
            .map_err(|_| err("truncated frame (chroma planes incomplete)".to_string()))?;
        self.next_index += 1;
        Ok(true)
    }
}

/// Writes gray frames as a `Cmono` Y4M stream.
pub struct Y4mWriter<W: Write> {
    out: W,
    width: u32,
    height: u32,
}

impl<W: Write> Y4mWriter<W> {
    /// Writes the header. `fps` is (numerator, denominator) frames per second.
    ///
    /// # Errors
    /// [`ImageError::Write`] if the header cannot be written.
    pub fn new(mut out: W, width: u32, height: u32, fps: (u32, u32)) -> Result<Self, ImageError> {
        writeln!(
            out,
            "YUV4MPEG2 W{width} H{height} F{}:{} Ip A1:1 Cmono",
            fps.0, fps.1
        )
        .map_err(|e| ImageError::Write {
            path: "Y4M stream".to_string(),
            reason: e.to_string(),
        })?;
        Ok(Y4mWriter { out, width, height })
    }

    /// Appends one frame.
    ///
    /// # Errors
    /// [`ImageError::SizeMismatch`] for a frame of another size, [`ImageError::Write`] on I/O failure.
    pub fn write_frame(&mut self, frame: &GrayImage) -> Result<(), ImageError> {
        self.write_frame_captured(frame, None)
    }

    /// Appends one frame with its capture time, monotonic microseconds ([`CAPTURE_PARAM`]).
    ///
    /// # Errors
    /// As [`Self::write_frame`].
    pub fn write_frame_captured(
        &mut self,
        frame: &GrayImage,
        capture_us: Option<i64>,
    ) -> Result<(), ImageError> {
        if frame.dimensions() != (self.width, self.height) {
            return Err(ImageError::SizeMismatch {
                what: "Y4M frame",
                expected_width: self.width,
                expected_height: self.height,
                width: frame.width(),
                height: frame.height(),
            });
        }
        let werr = |e: std::io::Error| ImageError::Write {
            path: "Y4M stream".to_string(),
            reason: e.to_string(),
        };
        match capture_us {
            None => self.out.write_all(b"FRAME\n").map_err(werr)?,
            Some(t) => writeln!(self.out, "FRAME {CAPTURE_PARAM}{t}").map_err(werr)?,
        }
        self.out.write_all(frame.as_raw()).map_err(werr)
    }

    /// Flushes and returns the inner writer.
    ///
    /// # Errors
    /// [`ImageError::Write`] if the flush fails.
    pub fn finish(mut self) -> Result<W, ImageError> {
        self.out.flush().map_err(|e| ImageError::Write {
            path: "Y4M stream".to_string(),
            reason: e.to_string(),
        })?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn frame(i: u8) -> GrayImage {
        GrayImage::from_fn(7, 5, |x, y| {
            image::Luma([i.wrapping_mul(31).wrapping_add((x + 7 * y) as u8)])
        })
    }

    #[test]
    fn round_trip_mono() {
        let mut w = Y4mWriter::new(Vec::new(), 7, 5, (25, 1)).unwrap();
        for i in 0..3 {
            w.write_frame(&frame(i)).unwrap();
        }
        let bytes = w.finish().unwrap();
        let mut r = Y4mReader::new(Cursor::new(bytes), "-").unwrap();
        assert_eq!((r.width(), r.height(), r.fps()), (7, 5, (25, 1)));
        let mut buf = GrayImage::new(7, 5);
        for i in 0..3 {
            assert!(r.read_frame(&mut buf).unwrap());
            assert_eq!(buf, frame(i));
        }
        assert!(!r.read_frame(&mut buf).unwrap());
    }

    #[test]
    fn capture_times_ride_on_the_frame_line_and_other_parameters_are_ignored() {
        let mut w = Y4mWriter::new(Vec::new(), 7, 5, (25, 1)).unwrap();
        w.write_frame_captured(&frame(0), Some(-42)).unwrap();
        w.write_frame(&frame(1)).unwrap();
        w.write_frame_captured(&frame(2), Some(1_234_567_890_123))
            .unwrap();
        let mut bytes = w.finish().unwrap();
        // a foreign parameter before ours, as another writer may put it
        let extra = format!("FRAME Ixyz {CAPTURE_PARAM}77\n");
        bytes.extend_from_slice(extra.as_bytes());
        bytes.extend_from_slice(frame(3).as_raw());
        let mut r = Y4mReader::new(Cursor::new(bytes), "-").unwrap();
        let mut buf = GrayImage::new(7, 5);
        for (i, want) in [Some(-42), None, Some(1_234_567_890_123), Some(77)]
            .into_iter()
            .enumerate()
        {
            assert!(r.read_frame(&mut buf).unwrap());
            assert_eq!(buf, frame(i as u8));
            assert_eq!(r.capture_us(), want, "frame {i}");
        }
        let bad = format!("YUV4MPEG2 W2 H2 Cmono\nFRAME {CAPTURE_PARAM}soon\n1234");
        let mut r = Y4mReader::new(Cursor::new(bad.into_bytes()), "cam").unwrap();
        let e = r
            .read_frame(&mut GrayImage::new(2, 2))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cam: frame 0") && e.contains("soon"), "{e}");
    }

    #[test]
    fn reads_420_and_skips_chroma() {
        let mut bytes = b"YUV4MPEG2 W7 H5 F30000:1001 It A0:0 C420jpeg XYSCSS=420JPEG\n".to_vec();
        for i in 0..2 {
            bytes.extend_from_slice(b"FRAME\n");
            bytes.extend_from_slice(frame(i).as_raw());
            bytes.extend(std::iter::repeat_n(128u8, 2 * 4 * 3));
        }
        let mut r = Y4mReader::new(Cursor::new(bytes), "clip.y4m").unwrap();
        let mut buf = GrayImage::new(7, 5);
        assert!(r.read_frame(&mut buf).unwrap());
        assert_eq!(buf, frame(0));
        assert!(r.read_frame(&mut buf).unwrap());
        assert_eq!(buf, frame(1));
        assert!(!r.read_frame(&mut buf).unwrap());
    }

    #[test]
    fn truncated_stream_names_stream_and_frame() {
        let mut w = Y4mWriter::new(Vec::new(), 7, 5, (25, 1)).unwrap();
        w.write_frame(&frame(0)).unwrap();
        w.write_frame(&frame(1)).unwrap();
        let mut bytes = w.finish().unwrap();
        bytes.truncate(bytes.len() - 10);
        let mut r = Y4mReader::new(Cursor::new(bytes), "-").unwrap();
        let mut buf = GrayImage::new(7, 5);
        assert!(r.read_frame(&mut buf).unwrap());
        let e = r.read_frame(&mut buf).unwrap_err().to_string();
        assert!(e.contains("-: frame 1"), "{e}");
    }

    #[test]
    fn bad_headers_are_errors() {
        for h in [
            &b""[..],
            b"GIF89a",
            b"YUV4MPEG2 W0 H5\n",
            b"YUV4MPEG2 W8 H8 C420p10\n",
            b"YUV4MPEG2 W8",
        ] {
            assert!(
                Y4mReader::new(Cursor::new(h.to_vec()), "-").is_err(),
                "{h:?}"
            );
        }
        let mut r = Y4mReader::new(
            Cursor::new(b"YUV4MPEG2 W2 H2 Cmono\nFRAMX\n1234".to_vec()),
            "-",
        )
        .unwrap();
        assert!(r.read_frame(&mut GrayImage::new(2, 2)).is_err());
        assert!(r.read_frame(&mut GrayImage::new(3, 2)).is_err());
    }
}
