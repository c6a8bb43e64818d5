//! The X Window Dump image format, as `Xvfb -fbdir` keeps a screen's framebuffer in a file: a
//! header of 25 big-endian 32-bit fields, the window's name, the colour map, then the pixels.
//! Only what Xvfb writes at depth 24 is read: Z-pixmap, 32 bits a pixel, true colour.

use image::RgbImage;

/// Why a dump could not be read.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum XwdError {
    /// Too short for its header or its pixels.
    #[error("the dump is truncated ({len} bytes, {need} needed)")]
    Truncated {
        /// Bytes there are.
        len: usize,
        /// Bytes the header promises.
        need: usize,
    },
    /// A layout other than 32-bit true-colour Z-pixmap.
    #[error("unsupported dump layout: {what}")]
    Unsupported {
        /// Which field.
        what: String,
    },
}

const HEADER_FIELDS: usize = 25;

/// The screen in a dump as an RGB image.
///
/// # Errors
/// [`XwdError`] on a truncated dump or one of another layout.
pub fn decode(b: &[u8]) -> Result<RgbImage, XwdError> {
    let field = |i: usize| -> Result<u32, XwdError> {
        let at = 4 * i;
        b.get(at..at + 4)
            .map(|w| u32::from_be_bytes([w[0], w[1], w[2], w[3]]))
            .ok_or(XwdError::Truncated {
                len: b.len(),
                need: 4 * HEADER_FIELDS,
            })
    };
    let header_size = field(0)? as usize;
    let (format, width, height) = (field(2)?, field(4)?, field(5)?);
    let (byte_order, bits_per_pixel, bytes_per_line) = (field(7)?, field(11)?, field(12)? as usize);
    let (red_mask, green_mask, blue_mask) = (field(14)?, field(15)?, field(16)?);
    let ncolors = field(19)? as usize;
    let unsupported = |what: &str| XwdError::Unsupported {
        what: what.to_string(),
    };
    if format != 2 {
        return Err(unsupported(&format!(
            "pixmap format {format} (2, Z-pixmap, read)"
        )));
    }
    if bits_per_pixel != 32 {
        return Err(unsupported(&format!(
            "{bits_per_pixel} bits a pixel (32 read)"
        )));
    }
    if bytes_per_line < 4 * width as usize {
        return Err(unsupported(&format!(
            "{bytes_per_line} bytes a line for {width} pixels"
        )));
    }
    let shift = |mask: u32, name: &str| -> Result<u32, XwdError> {
        if mask.count_ones() == 8 && (mask >> mask.trailing_zeros()) == 0xff {
            Ok(mask.trailing_zeros())
        } else {
            Err(unsupported(&format!("{name} mask {mask:#x}")))
        }
    };
    let (rs, gs, bs) = (
        shift(red_mask, "red")?,
        shift(green_mask, "green")?,
        shift(blue_mask, "blue")?,
    );
    let start = header_size + 12 * ncolors;
    let need = start + bytes_per_line * height as usize;
    if b.len() < need {
        return Err(XwdError::Truncated { len: b.len(), need });
    }
    let mut img = RgbImage::new(width, height);
    for (y, row) in img.rows_mut().enumerate() {
        let line = &b[start + y * bytes_per_line..][..4 * width as usize];
        for (px, w) in row.zip(line.chunks_exact(4)) {
            let v = if byte_order == 0 {
                u32::from_le_bytes([w[0], w[1], w[2], w[3]])
            } else {
                u32::from_be_bytes([w[0], w[1], w[2], w[3]])
            };
            px.0 = [(v >> rs) as u8, (v >> gs) as u8, (v >> bs) as u8];
        }
    }
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dump as Xvfb lays one out: LSB-first 32-bit pixels, masks 0xff0000/0xff00/0xff, a
    /// window name and an empty-ish colour map before the pixels.
    fn dump(width: u32, height: u32, pixel: impl Fn(u32, u32) -> [u8; 3]) -> Vec<u8> {
        let name = b"Xvfb main window\0";
        let header_size = (4 * HEADER_FIELDS + name.len()) as u32;
        let ncolors = 2u32;
        let mut f = [0u32; HEADER_FIELDS];
        f[0] = header_size;
        f[1] = 7;
        f[2] = 2;
        f[3] = 24;
        f[4] = width;
        f[5] = height;
        f[7] = 0;
        f[11] = 32;
        f[12] = 4 * width + 8; // padded lines
        f[14] = 0xff_0000;
        f[15] = 0xff00;
        f[16] = 0xff;
        f[19] = ncolors;
        let mut b: Vec<u8> = f.iter().flat_map(|v| v.to_be_bytes()).collect();
        b.extend_from_slice(name);
        b.extend(std::iter::repeat_n(0u8, 12 * ncolors as usize));
        for y in 0..height {
            for x in 0..width {
                let [r, g, bl] = pixel(x, y);
                b.extend_from_slice(&[bl, g, r, 0]);
            }
            b.extend_from_slice(&[0; 8]);
        }
        b
    }

    #[test]
    fn pixels_come_out_where_they_were_put() {
        let px = |x: u32, y: u32| [x as u8, y as u8, (x * 7 + y) as u8];
        let img = decode(&dump(5, 3, px)).unwrap();
        assert_eq!(img.dimensions(), (5, 3));
        for (x, y, p) in img.enumerate_pixels() {
            assert_eq!(p.0, px(x, y));
        }
    }

    #[test]
    fn a_truncated_or_foreign_dump_is_an_error() {
        let b = dump(4, 4, |_, _| [1, 2, 3]);
        assert!(matches!(
            decode(&b[..b.len() - 1]),
            Err(XwdError::Truncated { .. })
        ));
        assert!(matches!(decode(&b[..10]), Err(XwdError::Truncated { .. })));
        let mut c = b.clone();
        c[44..48].copy_from_slice(&16u32.to_be_bytes());
        assert!(matches!(decode(&c), Err(XwdError::Unsupported { .. })));
    }
}
