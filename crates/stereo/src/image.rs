//! Images of a rectified pair: grey levels for matching (kept at 16 bits so 16-bit PNGs lose nothing) and the
//! left image's colours for the point cloud.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use crate::error::{Result, StereoError};

/// The largest decoded PNG accepted: 16-bit RGBA of 64 Mpixel.
pub const MAX_PNG_BYTES: usize = 512 << 20;

/// One camera image: grey levels on a 16-bit scale (8-bit inputs are scaled by 257) and 8-bit colours.
#[derive(Clone, Debug)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// Grey level per pixel, row-major, 0..=65535.
    pub gray: Vec<u16>,
    /// Colour per pixel, row-major.
    pub rgb: Vec<[u8; 3]>,
}

impl Image {
    /// An image from 8-bit colours (the grey level is their luminance).
    pub fn from_rgb8(width: usize, height: usize, rgb: Vec<[u8; 3]>) -> Image {
        assert_eq!(rgb.len(), width * height, "rgb must hold width * height pixels");
        let gray = rgb
            .iter()
            .map(|&[r, g, b]| luminance(r as u32 * 257, g as u32 * 257, b as u32 * 257))
            .collect();
        Image {
            width,
            height,
            gray,
            rgb,
        }
    }

    /// Reads an 8- or 16-bit PNG (grey, grey+alpha, RGB, RGBA or palette).
    pub fn read_png(path: &Path) -> Result<Image> {
        let file = File::open(path).map_err(|e| StereoError::io(path, e))?;
        // A header may claim any size: the decoder refuses images of more than MAX_PNG_BYTES.
        let mut decoder = png::Decoder::new_with_limits(BufReader::new(file), png::Limits { bytes: MAX_PNG_BYTES });
        // Palette and low-bit images are expanded to 8 bits; 16-bit samples stay 16 bits.
        decoder.set_transformations(png::Transformations::EXPAND);
        let bad = |e: png::DecodingError| StereoError::file(path, format!("not a readable PNG: {e}"));
        let mut reader = decoder.read_info().map_err(bad)?;
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).map_err(bad)?;
        let (width, height) = (info.width as usize, info.height as usize);
        if width == 0 || height == 0 {
            return Err(StereoError::file(path, "the image is empty"));
        }
        let channels = match info.color_type {
            png::ColorType::Grayscale => 1,
            png::ColorType::GrayscaleAlpha => 2,
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            png::ColorType::Indexed => {
                return Err(StereoError::file(path, "palette image was not expanded"));
            }
        };
        let sixteen = info.bit_depth == png::BitDepth::Sixteen;
        let bytes_per_sample = if sixteen { 2 } else { 1 };
        let sample = |row: &[u8], i: usize| -> u16 {
            if sixteen {
                u16::from_be_bytes([row[2 * i], row[2 * i + 1]])
            } else {
                row[i] as u16 * 257
            }
        };
        let mut gray = Vec::with_capacity(width * height);
        let mut rgb = Vec::with_capacity(width * height);
        for y in 0..height {
            let row = &buf[y * info.line_size..][..width * channels * bytes_per_sample];
            for x in 0..width {
                let base = x * channels;
                let (r, g, b) = if channels < 3 {
                    let v = sample(row, base);
                    (v, v, v)
                } else {
                    (sample(row, base), sample(row, base + 1), sample(row, base + 2))
                };
                gray.push(luminance(r as u32, g as u32, b as u32));
                rgb.push([(r >> 8) as u8, (g >> 8) as u8, (b >> 8) as u8]);
            }
        }
        Ok(Image {
            width,
            height,
            gray,
            rgb,
        })
    }

    /// Writes the colours as an 8-bit RGB PNG.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        let bytes: Vec<u8> = self.rgb.iter().flatten().copied().collect();
        write_rgb_png(path, self.width, self.height, &bytes)
    }
}

/// Rec. 601 luma on the 16-bit scale.
fn luminance(r: u32, g: u32, b: u32) -> u16 {
    ((299 * r + 587 * g + 114 * b + 500) / 1000) as u16
}

/// Writes 8-bit RGB bytes (row-major) as a PNG.
pub(crate) fn write_rgb_png(path: &Path, width: usize, height: usize, rgb: &[u8]) -> Result<()> {
    let file = File::create(path).map_err(|e| StereoError::io(path, e))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let failed = |e: png::EncodingError| StereoError::file(path, format!("cannot write PNG: {e}"));
    let mut writer = encoder.write_header().map_err(failed)?;
    writer.write_image_data(rgb).map_err(failed)?;
    writer.finish().map_err(failed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_16_bit_grey_at_full_precision() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g16.png");
        let values: [u16; 6] = [0, 1, 257, 1000, 40000, 65535];
        let mut encoder = png::Encoder::new(File::create(&path).unwrap(), 3, 2);
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(png::BitDepth::Sixteen);
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
        encoder.write_header().unwrap().write_image_data(&bytes).unwrap();
        let image = Image::read_png(&path).unwrap();
        assert_eq!((image.width, image.height), (3, 2));
        assert_eq!(image.gray, values.to_vec());
        assert_eq!(image.rgb[4], [156, 156, 156]);
    }

    #[test]
    fn eight_bit_colour_round_trip_and_garbage_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c8.png");
        let image = Image::from_rgb8(2, 1, vec![[255, 0, 0], [10, 20, 30]]);
        image.write_png(&path).unwrap();
        let back = Image::read_png(&path).unwrap();
        assert_eq!(back.rgb, image.rgb);
        assert_eq!(back.gray[0], 19_595); // 0.299 * 65535, rounded
        std::fs::write(&path, b"not a png").unwrap();
        let e = Image::read_png(&path).unwrap_err().to_string();
        assert!(e.contains("c8.png: not a readable PNG"), "{e}");
    }
}
