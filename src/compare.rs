//! Error metrics of an image A against a reference B, over every R, G, B value.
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

/// Metrics of `a` against reference `b`. Sizes must match; non-finite values are an error.
pub fn compare(a: &Image, b: &Image) -> Result<Metrics> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::Usage(format!(
            "image sizes differ: {}x{} against {}x{}",
            a.width, a.height, b.width, b.height
        )));
    }
    let n = a.rgb.len();
    if n == 0 || n != b.rgb.len() {
        return Err(Error::Usage("images are empty or inconsistent".into()));
    }
    let (mut se, mut rel, mut max_abs) = (0.0f64, 0.0f64, 0.0f64);
    let mut max_idx = 0usize;
    for (idx, (pa, pb)) in a.rgb.iter().zip(&b.rgb).enumerate() {
        for k in 0..3 {
            let (x, y) = (f64::from(pa[k]), f64::from(pb[k]));
            if !(x.is_finite() && y.is_finite()) {
                return Err(Error::Usage(
                    "an image contains NaN or infinite values".into(),
                ));
            }
            let d = x - y;
            se += d * d;
            rel += d * d / (y * y + REL_MSE_EPS);
            if d.abs() > max_abs {
                max_abs = d.abs();
                max_idx = idx;
            }
        }
    }
    let count = (3 * n) as f64;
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
            (max_idx % a.width as usize) as u32,
            (max_idx / a.width as usize) as u32,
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
    fn size_mismatch_and_nan_are_errors() {
        let a = img(&[[0.0; 3]; 4], 2);
        let b = img(&[[0.0; 3]; 4], 4);
        assert!(compare(&a, &b).is_err());
        let c = img(&[[f32::NAN, 0.0, 0.0], [0.0; 3], [0.0; 3], [0.0; 3]], 2);
        assert!(compare(&c, &a).is_err());
    }
}
