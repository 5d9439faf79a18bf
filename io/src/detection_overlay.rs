//! `<image>.png` of `orient detect --overlay`: the image in grey with each detected point
//! marked — a cross at its centre (red when identified, blue when not) and its id in a 3 × 5
//! pixel font (scaled with the image: 1 px per 500 px of the longer side) — written as PNG.

use std::path::Path;

use image::{ImageBuffer, Rgb, RgbImage};
use orient_calib::targets::{DetectedImage, GreyImage};

use crate::{write_atomically, IoError};

/// The 3 × 5 digits, row by row (bit 2 = left column).
const DIGITS: [[u8; 5]; 10] = [
    [7, 5, 5, 5, 7],
    [2, 6, 2, 2, 7],
    [7, 1, 7, 4, 7],
    [7, 1, 7, 1, 7],
    [5, 5, 7, 1, 1],
    [7, 4, 7, 1, 7],
    [7, 4, 7, 5, 7],
    [7, 1, 1, 1, 1],
    [7, 5, 7, 5, 7],
    [7, 5, 7, 1, 7],
];

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// The overlay image (module doc).
pub fn overlay(image: &GreyImage, d: &DetectedImage) -> RgbImage {
    let (w, h) = (image.width() as u32, image.height() as u32);
    let scale = (w.max(h) / 500).max(1) as i64;
    let mut img: RgbImage = ImageBuffer::from_fn(w, h, |x, y| {
        let v = image.get(x as usize, y as usize).unwrap_or(0.0) / image.max_value() * 255.0;
        let v = v.round().clamp(0.0, 255.0) as u8;
        Rgb([v, v, v])
    });
    for p in &d.points {
        let colour = if p.id.is_some() {
            Rgb([255, 0, 0])
        } else {
            Rgb([0, 80, 255])
        };
        let (cx, cy) = (p.px[0].round() as i64, p.px[1].round() as i64);
        let arm = 4 * scale;
        for k in -arm..=arm {
            put(&mut img, cx + k, cy, colour);
            put(&mut img, cx, cy + k, colour);
        }
        if let Some(id) = p.id {
            let (mut x0, y0) = (cx + arm + scale, cy + scale);
            for ch in id.to_string().bytes() {
                let glyph = DIGITS[(ch - b'0') as usize];
                for (row, bits) in glyph.iter().enumerate() {
                    for col in 0..3 {
                        if bits & (4 >> col) != 0 {
                            for dy in 0..scale {
                                for dx in 0..scale {
                                    put(
                                        &mut img,
                                        x0 + col * scale + dx,
                                        y0 + row as i64 * scale + dy,
                                        colour,
                                    );
                                }
                            }
                        }
                    }
                }
                x0 += 4 * scale;
            }
        }
    }
    img
}

/// Writes the overlay of `d` on `image` to `path` as PNG.
pub fn write_overlay(path: &Path, image: &GreyImage, d: &DetectedImage) -> Result<(), IoError> {
    let img = overlay(image, d);
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| IoError::Invalid {
        file: path.display().to_string(),
        field: "(image)".to_string(),
        message: e.to_string(),
    })?;
    write_atomically(path, &bytes)
}
