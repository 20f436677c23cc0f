//! Error metrics of an image A against a reference B, over every R, G, B value (or, with
//! [`compare_layer`], over one named EXR layer such as `shadow` or `Z`).
//!
//! - RMSE = sqrt(mean (a - b)^2)
//! - relative MSE = mean (a - b)^2 / (b^2 + `REL_MSE_EPS`)
//! - PSNR = 10 log10(PEAK^2 / MSE) with `PSNR_PEAK` = 1.0 (display white of linear
//!   radiance); infinite when the images are equal
//! - max abs error = max |a - b|

use crate::error::{Error, Result};
use crate::output::Image;
use beams::tol::REL_MSE_EPS;

/// Peak signal of PSNR: 1.0, the linear value PNG output maps to white.
pub const PSNR_PEAK: f64 = 1.0;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    pub rmse: f64,
    pub rel_mse: f64,
    /// Decibels; `f64::INFINITY` when A equals B.
    pub psnr: f64,
    pub max_abs: f64,
    /// Pixel (i, j) where the max abs error is (the first such pixel in row-major order).
    pub max_at: (u32, u32),
}

/// Metrics of `a` against reference `b` over every R, G, B value. Sizes must match;
/// non-finite values are an error.
pub fn compare(a: &Image, b: &Image) -> Result<Metrics> {
    same_size(a, b)?;
    if a.rgb.is_empty() || a.rgb.len() != b.rgb.len() {
        return Err(Error::Usage("images are empty or inconsistent".into()));
    }
    metrics(a.rgb.as_flattened(), b.rgb.as_flattened(), 3, a.width)
}

/// Metrics of layer `name` of `a` (`Z`, `shadow`, `fallback`, `regions`, ...) against the
/// same layer of reference `b`, one value per pixel. An error names the image without it.
pub fn compare_layer(a: &Image, b: &Image, name: &str) -> Result<Metrics> {
    same_size(a, b)?;
    let (la, lb) = (layer(a, name, "image A")?, layer(b, name, "reference B")?);
    let n = (a.width as usize) * (a.height as usize);
    if n == 0 || la.len() != n || lb.len() != n {
        return Err(Error::Usage(format!(
            "layer `{name}` is empty or inconsistent"
        )));
    }
    metrics(la, lb, 1, a.width)
}

/// Layer `name` of `img`; the error names the image as `which` ("image A" or "reference B")
/// and lists the layers it has.
fn layer<'a>(img: &'a Image, name: &str, which: &str) -> Result<&'a [f32]> {
    img.layers
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_slice())
        .ok_or_else(|| {
            let have: Vec<&str> = img.layers.iter().map(|(n, _)| n.as_str()).collect();
            let have = if have.is_empty() {
                "none".to_string()
            } else {
                have.join(", ")
            };
            Error::Usage(format!(
                "{which} has no layer `{name}` (its layers: {have})"
            ))
        })
}

fn same_size(a: &Image, b: &Image) -> Result<()> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::Usage(format!(
            "image sizes differ: {}x{} against {}x{}",
            a.width, a.height, b.width, b.height
        )));
    }
    Ok(())
}

/// The metrics over `a` against `b`, `channels` values per pixel, rows of `width` pixels.
fn metrics(a: &[f32], b: &[f32], channels: usize, width: u32) -> Result<Metrics> {
    debug_assert!(a.len() == b.len() && !a.is_empty() && width > 0);
    let (mut se, mut rel, mut max_abs) = (0.0f64, 0.0f64, 0.0f64);
    let mut max_idx = 0usize;
    for (idx, (&x, &y)) in a.iter().zip(b).enumerate() {
        let (x, y) = (f64::from(x), f64::from(y));
        if !(x.is_finite() && y.is_finite()) {
            let which = if x.is_finite() {
                "reference B"
            } else {
                "image A"
            };
            let p = (idx / channels) as u64;
            let (px, py) = (p % u64::from(width), p / u64::from(width));
            return Err(Error::Usage(format!(
                "{which} contains NaN or infinite values (first at pixel ({px}, {py}))"
            )));
        }
        let d = x - y;
        se += d * d;
        rel += d * d / (y * y + REL_MSE_EPS);
        if d.abs() > max_abs {
            max_abs = d.abs();
            max_idx = idx / channels;
        }
    }
    let count = a.len() as f64;
    let mse = se / count;
    let psnr = if mse > 0.0 {
        10.0 * (PSNR_PEAK * PSNR_PEAK / mse).log10()
    } else {
        f64::INFINITY
    };
    Ok(Metrics {
        rmse: mse.sqrt(),
        rel_mse: rel / count,
        psnr,
        max_abs,
        max_at: (
            (max_idx % width as usize) as u32,
            (max_idx / width as usize) as u32,
        ),
    })
}

impl std::fmt::Display for Metrics {
    /// Four lines `name: value`; PSNR in dB or `inf`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "rmse: {:.6e}", self.rmse)?;
        writeln!(f, "rel_mse: {:.6e}", self.rel_mse)?;
        if self.psnr.is_finite() {
            writeln!(f, "psnr: {:.3} dB", self.psnr)?;
        } else {
            writeln!(f, "psnr: inf dB")?;
        }
        write!(
            f,
            "max_abs: {:.6e} at pixel ({}, {})",
            self.max_abs, self.max_at.0, self.max_at.1
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(v: &[[f32; 3]], w: u32) -> Image {
        Image {
            width: w,
            height: v.len() as u32 / w,
            rgb: v.to_vec(),
            layers: Vec::new(),
        }
    }

    #[test]
    fn metrics_by_hand() {
        let a = img(&[[1.0, 0.0, 0.5], [0.0, 0.0, 0.0]], 2);
        let b = img(&[[0.0, 0.0, 0.5], [0.0, 0.0, 0.5]], 2);
        let m = compare(&a, &b).unwrap();
        // Squared errors 1 and 0.25 over 6 values.
        let mse: f64 = 1.25 / 6.0;
        assert!((m.rmse - mse.sqrt()).abs() < 1e-15);
        let rel = (1.0 / 0.01 + 0.25 / 0.26) / 6.0;
        assert!((m.rel_mse - rel).abs() < 1e-12);
        assert!((m.psnr - 10.0 * (1.0 / mse).log10()).abs() < 1e-12);
        assert_eq!(m.max_abs, 1.0);
        let same = compare(&a, &a).unwrap();
        assert_eq!((same.rmse, same.max_abs), (0.0, 0.0));
        assert!(same.psnr.is_infinite());
        assert!(same.to_string().contains("psnr: inf"));
    }

    #[test]
    fn layer_metrics_by_hand() {
        let mut a = img(&[[9.0; 3]; 4], 2);
        let mut b = img(&[[0.0; 3]; 4], 2);
        a.layers.push(("shadow".into(), vec![1.0, 0.5, 0.0, 0.25]));
        b.layers.push(("Z".into(), vec![7.0; 4]));
        b.layers.push(("shadow".into(), vec![1.0, 0.0, 0.0, 0.25]));
        let m = compare_layer(&a, &b, "shadow").unwrap();
        // One squared error 0.25 over 4 values, at pixel 1 = (1, 0); RGB plays no part.
        assert!((m.rmse - (0.25f64 / 4.0).sqrt()).abs() < 1e-15);
        assert!((m.rel_mse - 0.25 / (0.0 + REL_MSE_EPS) / 4.0).abs() < 1e-9);
        assert_eq!((m.max_abs, m.max_at), (0.5, (1, 0)));
        // A layer only B has: the error names A and lists A's layers.
        let e = compare_layer(&a, &b, "Z").unwrap_err().to_string();
        assert!(e.contains("image A") && e.contains("shadow"), "{e}");
        let e = compare_layer(&b, &a, "Z").unwrap_err().to_string();
        assert!(e.contains("reference B"), "{e}");
        // Where the max is, over RGB: the pixel, not the value index.
        let c = img(&[[0.0; 3], [0.0; 3], [0.0, 0.0, 2.0], [0.0; 3]], 2);
        assert_eq!(compare(&c, &b).unwrap().max_at, (0, 1));
    }

    #[test]
    fn size_mismatch_and_nan_are_errors() {
        let a = img(&[[0.0; 3]; 4], 2);
        let b = img(&[[0.0; 3]; 4], 4);
        assert!(compare(&a, &b).is_err());
        let c = img(&[[f32::NAN, 0.0, 0.0], [0.0; 3], [0.0; 3], [0.0; 3]], 2);
        assert!(compare(&c, &a).is_err());
        // The message says which image and where (it once said only "an image").
        let d = img(
            &[[0.0; 3], [0.0; 3], [0.0, f32::INFINITY, 0.0], [0.0; 3]],
            2,
        );
        let e = compare(&d, &a).unwrap_err().to_string();
        assert!(e.contains("image A") && e.contains("(0, 1)"), "{e}");
        let e = compare(&a, &d).unwrap_err().to_string();
        assert!(e.contains("reference B") && e.contains("(0, 1)"), "{e}");
    }
}
