//! Images in memory and on disk: OpenEXR (linear f32) and PNG (8-bit sRGB), by extension.
//!
//! EXR files hold channels R, G, B and every extra layer (e.g. Z) as f32 channels of one
//! layer; PNG files hold the RGB clamped to [0, 1] and sRGB-encoded (our own transfer curve,
//! image's `to_rgb8` does not apply it). Reading back gives linear RGB for both.

use crate::error::{Error, Result};
use std::path::Path;

/// A linear-radiance image, row-major with row 0 at the top. `layers` are extra f32 channels
/// (name, one value per pixel), written to EXR only.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[f32; 3]>,
    pub layers: Vec<(String, Vec<f32>)>,
}

/// Image file formats, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Exr,
    Png,
}

/// The format of `path` by its extension (case-insensitive `.exr` or `.png`), else an error.
pub fn format_of(path: &Path) -> Result<Format> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("exr") => Ok(Format::Exr),
        Some("png") => Ok(Format::Png),
        _ => Err(Error::Image {
            path: path.into(),
            msg: "unknown image format: the file name must end in .exr or .png".into(),
        }),
    }
}

/// Checks before a render that `path` can be written to: its folder exists and is a folder,
/// and `path` is not itself a folder. (Permissions are only known when writing.)
pub fn check_writable(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        let why = if dir.exists() {
            "is not a folder"
        } else {
            "does not exist"
        };
        return Err(img_err(
            path,
            format!("cannot write here: {} {why}", dir.display()),
        ));
    }
    if path.is_dir() {
        return Err(img_err(path, "cannot write here: it is a folder"));
    }
    Ok(())
}

fn img_err(path: &Path, msg: impl std::fmt::Display) -> Error {
    Error::Image {
        path: path.into(),
        msg: msg.to_string(),
    }
}

impl Image {
    /// Pixel count, or an error when a buffer's length does not match it (the exr crate
    /// panics on a wrong sample count, so this runs before every write).
    fn check(&self, path: &Path) -> Result<usize> {
        let n = (self.width as usize)
            .checked_mul(self.height as usize)
            .filter(|&n| n > 0)
            .ok_or_else(|| {
                img_err(
                    path,
                    format!("bad image size {}x{}", self.width, self.height),
                )
            })?;
        if self.rgb.len() != n {
            return Err(img_err(
                path,
                format!("RGB has {} pixels, not {n}", self.rgb.len()),
            ));
        }
        for (name, v) in &self.layers {
            if v.len() != n {
                return Err(img_err(
                    path,
                    format!("layer {name} has {} values, not {n}", v.len()),
                ));
            }
            if name.is_empty() || ["R", "G", "B"].contains(&name.as_str()) {
                return Err(img_err(path, format!("bad layer name {name:?}")));
            }
        }
        Ok(n)
    }

    /// Writes the image in the format of `path`'s extension.
    pub fn write(&self, path: &Path) -> Result<()> {
        match format_of(path)? {
            Format::Exr => self.write_exr(path),
            Format::Png => self.write_png(path),
        }
    }

    /// Linear f32 channels R, G, B and the extra layers, sorted by name, no compression loss.
    /// Blocks in increasing line order: the exr crate compresses them in parallel, and with an
    /// unspecified order it writes each as it is done, so the same image gave different bytes
    /// from run to run.
    pub fn write_exr(&self, path: &Path) -> Result<()> {
        use exr::prelude::{
            AnyChannel, AnyChannels, Encoding, FlatSamples, LayerAttributes, LineOrder,
        };
        self.check(path)?;
        let mut chans: Vec<AnyChannel<FlatSamples>> = Vec::new();
        for (k, name) in ["R", "G", "B"].into_iter().enumerate() {
            let v = self.rgb.iter().map(|p| p[k]).collect();
            chans.push(AnyChannel::new(name, FlatSamples::F32(v)));
        }
        for (name, v) in &self.layers {
            chans.push(AnyChannel::new(name.as_str(), FlatSamples::F32(v.clone())));
        }
        let size = (self.width as usize, self.height as usize);
        let layer = exr::prelude::Layer::new(
            size,
            LayerAttributes::default(),
            Encoding {
                line_order: LineOrder::Increasing,
                ..Encoding::FAST_LOSSLESS
            },
            AnyChannels::sort(chans.into()),
        );
        exr::prelude::WritableImage::write(&exr::prelude::Image::from_layer(layer))
            .to_file(path)
            .map_err(|e| img_err(path, e))
    }

    /// 8-bit sRGB of the RGB clamped to [0, 1].
    pub fn write_png(&self, path: &Path) -> Result<()> {
        self.check(path)?;
        let bytes: Vec<u8> = self.rgb.iter().flat_map(|p| p.map(encode_srgb8)).collect();
        image::save_buffer_with_format(
            path,
            &bytes,
            self.width,
            self.height,
            image::ExtendedColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(|e| img_err(path, e))
    }

    /// Reads an EXR (its R, G, B channels, first layer) or a PNG (decoded to linear).
    pub fn read(path: &Path) -> Result<Image> {
        match format_of(path)? {
            Format::Exr => read_exr(path),
            Format::Png => read_png(path),
        }
    }
}

fn read_exr(path: &Path) -> Result<Image> {
    let img = exr::prelude::read_first_flat_layer_from_file(path).map_err(|e| img_err(path, e))?;
    let layer = img.layer_data;
    let (w, h) = (layer.size.x(), layer.size.y());
    let (Ok(width), Ok(height)) = (u32::try_from(w), u32::try_from(h)) else {
        return Err(img_err(path, "image too large"));
    };
    let n = w * h;
    let chan = |name: &str| -> Result<Vec<f32>> {
        let c = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .ok_or_else(|| img_err(path, format!("no channel {name}")))?;
        let v: Vec<f32> = c.sample_data.values_as_f32().collect();
        if v.len() != n {
            return Err(img_err(
                path,
                format!("channel {name} has {} samples", v.len()),
            ));
        }
        Ok(v)
    };
    let (r, g, b) = (chan("R")?, chan("G")?, chan("B")?);
    let rgb = (0..n).map(|k| [r[k], g[k], b[k]]).collect();
    let mut layers = Vec::new();
    for c in &layer.channel_data.list {
        let name = c.name.to_string();
        if !["R", "G", "B"].contains(&name.as_str()) {
            layers.push((name.clone(), chan(&name)?));
        }
    }
    Ok(Image {
        width,
        height,
        rgb,
        layers,
    })
}

fn read_png(path: &Path) -> Result<Image> {
    let img = image::open(path).map_err(|e| img_err(path, e))?.to_rgb8();
    let (width, height) = img.dimensions();
    let rgb = img
        .pixels()
        .map(|p| p.0.map(|c| decode_srgb8(c) as f32))
        .collect();
    Ok(Image {
        width,
        height,
        rgb,
        layers: Vec::new(),
    })
}

/// sRGB transfer curve (IEC 61966-2-1) of a linear value in [0, 1].
pub fn srgb_encode(x: f64) -> f64 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Inverse sRGB transfer curve.
pub fn srgb_decode(y: f64) -> f64 {
    if y <= 0.040_45 {
        y / 12.92
    } else {
        ((y + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear value to an 8-bit sRGB code: clamped to [0, 1] (NaN to 0), rounded to nearest.
pub fn encode_srgb8(x: f32) -> u8 {
    let x = if x.is_nan() {
        0.0
    } else {
        f64::from(x).clamp(0.0, 1.0)
    };
    (srgb_encode(x) * 255.0).round() as u8
}

/// 8-bit sRGB code to a linear value.
pub fn decode_srgb8(c: u8) -> f64 {
    srgb_decode(f64::from(c) / 255.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("svazek-output-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    fn sample_image() -> Image {
        let (w, h) = (5u32, 3u32);
        let rgb = (0..w * h)
            .map(|k| [k as f32 * 0.07, 1.5 - k as f32 * 0.1, (k % 4) as f32 * 0.3])
            .collect();
        let z = (0..w * h).map(|k| k as f32 * 10.0).collect();
        Image {
            width: w,
            height: h,
            rgb,
            layers: vec![("Z".into(), z)],
        }
    }

    /// The same image gives the same file bytes every time (the exr crate compresses blocks
    /// in parallel; in unspecified line order it wrote them as they finished).
    #[test]
    fn exr_files_of_the_same_image_have_the_same_bytes() {
        let (w, h) = (256u32, 256u32);
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 40) as f32 / (1u64 << 24) as f32
        };
        let rgb = (0..w * h).map(|_| [next(), next(), next()]).collect();
        let z = (0..w * h).map(|_| next() * 100.0).collect();
        let img = Image {
            width: w,
            height: h,
            rgb,
            layers: vec![("Z".into(), z)],
        };
        let first = tmp("same0.exr");
        img.write(&first).unwrap();
        let want = std::fs::read(&first).unwrap();
        for k in 1..6 {
            let p = tmp(&format!("same{k}.exr"));
            img.write(&p).unwrap();
            assert!(std::fs::read(&p).unwrap() == want, "write {k} differs");
        }
    }

    #[test]
    fn exr_round_trip_is_exact() {
        let img = sample_image();
        let p = tmp("a.exr");
        img.write(&p).unwrap();
        let back = Image::read(&p).unwrap();
        assert_eq!(back, img);
    }

    #[test]
    fn png_round_trip_is_within_one_code() {
        let img = sample_image();
        let p = tmp("a.png");
        img.write(&p).unwrap();
        let back = Image::read(&p).unwrap();
        assert_eq!((back.width, back.height), (5, 3));
        for (a, b) in img.rgb.iter().zip(&back.rgb) {
            for k in 0..3 {
                let want = encode_srgb8(a[k]);
                // Decoding then re-encoding gives back the same 8-bit code.
                assert_eq!(encode_srgb8(b[k]), want);
            }
        }
    }

    #[test]
    fn srgb_curve_matches_known_values() {
        // Codes of 0, 1, 0.5 (188 in every sRGB table), 0.0031308 (the knee).
        assert_eq!(encode_srgb8(0.0), 0);
        assert_eq!(encode_srgb8(1.0), 255);
        assert_eq!(encode_srgb8(7.0), 255);
        assert_eq!(encode_srgb8(-1.0), 0);
        assert_eq!(encode_srgb8(f32::NAN), 0);
        assert_eq!(encode_srgb8(0.5), 188);
        assert!((srgb_encode(0.003_130_8) - 0.040_45).abs() < 1e-6);
        for c in 0..=255u8 {
            assert_eq!(encode_srgb8(decode_srgb8(c) as f32), c);
        }
    }

    #[test]
    fn bad_lengths_and_extensions_are_errors() {
        let mut img = sample_image();
        img.layers[0].1.pop();
        assert!(img.write(&tmp("b.exr")).is_err());
        let mut img = sample_image();
        img.rgb.pop();
        assert!(img.write(&tmp("b.png")).is_err());
        assert!(sample_image().write(&tmp("b.jpg")).is_err());
        assert!(sample_image().write(&tmp("noext")).is_err());
        assert!(Image::read(&tmp("missing.exr")).is_err());
    }
}
