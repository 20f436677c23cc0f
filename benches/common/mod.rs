//! Helpers shared by the render benchmarks (`mod common;` in each bench file).
#![allow(dead_code)]

use svazek::shading::{RenderOptions, Shading};

/// Criterion's test mode: `--test`, or no `--bench` (what `cargo test` passes).
pub fn test_mode() -> bool {
    let args: Vec<String> = std::env::args().collect();
    args.iter().any(|a| a == "--test") || !args.iter().any(|a| a == "--bench")
}

/// Options with `spp` camera samples and one light sample.
pub fn opts(shading: Shading, spp: u32, seed: u64) -> RenderOptions {
    RenderOptions {
        spp,
        light_samples: 1,
        shading,
        seed,
        ..RenderOptions::default()
    }
}

/// Root mean square difference over pixels and channels.
pub fn rmse(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let s: f64 = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(p, q)| (f64::from(*p) - f64::from(*q)).powi(2))
        .sum();
    (s / (3 * a.len()) as f64).sqrt()
}
