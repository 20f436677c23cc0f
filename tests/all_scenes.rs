//! Every shipped scene with every method against the point-ray reference.
//!
//! The other integration tests check each method where it is hardest, mostly on purpose-built
//! scenes; this one renders every scene in `scenes/` (small images) with point rays as the
//! reference and with each other method and shadow mode, and checks that they agree to
//! within the reference's own noise. A method that is biased anywhere on a shipped scene (a
//! wrong shadow, a missing light kind, a lost polygon) fails it.
//!
//! Each render is repeated with `SEEDS` seeds (the method's seeds differ from the
//! reference's, so the two are independent), which calibrates two statistics by the renders'
//! own noise, so no error level is assumed:
//! - **Squared differences.** Per pixel and channel, the seed means `m` and `r` of method and
//!   reference, with noise variances `vm / K` and `vr / K` (K = `SEEDS`) and a bias `b`, have
//!   E (m - r)^2 = (vm + vr) / K + b^2, and the seeds' sample variances estimate vm and vr
//!   without bias. Averaged over the image (hundreds of pixels, three channels), the squared
//!   difference must stay within `NOISE_RATIO` of the noise term, so an aggregate bias of
//!   more than about 2.2 times the noise fails. The ratio is far from normal (a few noisy
//!   pixels dominate both sums and 4 seeds estimate their variance roughly), so its limit is
//!   set from a calibration rather than a formula (below).
//! - **Image means**, per channel: within `MEAN_SIGMAS` standard errors, the standard error
//!   of each render's mean estimated from its seeds.
//!
//! This asserts agreement at the noise level of the reference (4 x 16 spp, 8 light samples),
//! not exactness: beams and cones shade by deterministic quadrature, whose error shows once
//! the reference is good enough (with 16 seeds the ratio reaches 1.9 for beams on
//! `cornell-point.toml`, the ceiling's hot spot above the point light, as documented in
//! README). Calibration (2026-12-12): the seeds used here give ratios 0.57-1.80 over the 40
//! comparisons and mean z-scores at most 2.2; an independent review re-ran the statistic
//! with 60 disjoint seed sets (2400 comparisons): ratios up to 4.29 (cornell-point beams,
//! which carry the quadrature bias; 3.93 for unbiased against unbiased), z at most 3.46. A
//! limit of 2.5 would have failed 10 of the 60 sets, so any change that draws random numbers
//! differently could have failed it; `NOISE_RATIO` = 6 and `MEAN_SIGMAS` = 5 failed none.
//! The method's image scaled by 1.03 made most mean tests fail (z 3.9 and up) and by 1.1
//! every one (z 12.6 and up).
//!
//! Pixels that see an emitter are tens of times brighter than the rest and, where an
//! emitter's edge crosses them, far noisier (the reference samples the coverage), so a
//! handful of them would decide both statistics. They are left out: a pixel counts when the
//! exact flat-shaded beam render of the scene with every albedo set to 0 (emitters only) is
//! black there. That mask is deterministic and independent of the renders compared, so the
//! decomposition above holds on the remaining pixels; what emitters look like is checked by
//! the flat-shaded test.
//!
//! The flat-shaded beam is exact and deterministic; against point rays it is checked per
//! pixel by Hoeffding's bound as well.

mod common;

use svazek::raytrace::Rendered;
use svazek::scene::Scene;
use svazek::shading::{Filter, Method, RenderContext, RenderOptions, Shading, Shadows};

fn no_progress(_: u64) {}

/// Side of the renders.
const SIDE: u32 = 24;
/// Seeds per render.
const SEEDS: usize = 4;
/// Allowed ratio of E (m - r)^2 to the noise term (1 without bias).
const NOISE_RATIO: f64 = 6.0;
/// Standard errors allowed between image means.
const MEAN_SIGMAS: f64 = 5.0;

fn scenes() -> Vec<(String, Scene)> {
    common::shipped_scenes(SIDE)
}

/// Renders with any method (radiance and shadow layer).
fn render(s: &Scene, opts: RenderOptions) -> Rendered {
    let r = svazek::render(&RenderContext::new(s, opts).unwrap(), &no_progress);
    for (k, p) in r.rgb.iter().enumerate() {
        assert!(
            p.iter().all(|c| c.is_finite() && *c >= 0.0),
            "pixel {k}: {p:?}"
        );
    }
    assert!(r.shadow.iter().all(|v| v.is_finite()));
    r
}

fn channels(r: &Rendered) -> impl Iterator<Item = f64> + '_ {
    r.rgb.iter().flatten().map(|&c| f64::from(c))
}

/// The pixel weights (module doc): 0 where an emitter is seen, else 1.
fn weights(s: &Scene) -> Vec<f64> {
    let mut dark = s.clone();
    for m in &mut dark.materials {
        m.albedo = glam::DVec3::ZERO;
    }
    let flat = RenderOptions {
        shading: Shading::Flat,
        ..opts(Method::Beam, Shadows::Sampled, 1, 1, 0)
    };
    let w: Vec<f64> = render(&dark, flat)
        .rgb
        .iter()
        .map(|p| {
            if p.iter().all(|&c| c == 0.0) {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    let used = w.iter().sum::<f64>();
    assert!(
        used >= 0.5 * w.len() as f64,
        "{used} pixels without emitters"
    );
    w
}

/// Per pixel and channel, the mean over renders and the variance of that mean (the sample
/// variance over `K` renders, over K).
fn seed_stats(rs: &[Rendered]) -> (Vec<f64>, Vec<f64>) {
    let k = rs.len() as f64;
    let n = rs[0].rgb.len() * 3;
    let value = |r: &Rendered, i: usize| f64::from(r.rgb[i / 3][i % 3]);
    let mean: Vec<f64> = (0..n)
        .map(|i| rs.iter().map(|r| value(r, i)).sum::<f64>() / k)
        .collect();
    let var = (0..n)
        .map(|i| {
            let ss: f64 = rs.iter().map(|r| (value(r, i) - mean[i]).powi(2)).sum();
            ss / (k - 1.0) / k
        })
        .collect();
    (mean, var)
}

/// Checks method renders `m` against reference renders `r` (independent seeds) by both
/// statistics over the pixels of weight 1.
fn agree(what: &str, m: &[Rendered], r: &[Rendered], w: &[f64]) {
    let ((mm, mv), (rm, rv)) = (seed_stats(m), seed_stats(r));
    let used = |i: usize| w[i / 3] > 0.0;
    let n = (0..mm.len()).filter(|&i| used(i)).count() as f64;
    let avg = |f: &dyn Fn(usize) -> f64| (0..mm.len()).filter(|&i| used(i)).map(f).sum::<f64>() / n;
    let diff = avg(&|i| (mm[i] - rm[i]).powi(2));
    let noise = avg(&|i| mv[i] + rv[i]);
    eprintln!(
        "{what}: E(m-r)^2 {diff:.3e}, noise {noise:.3e}, ratio {:.3}",
        diff / noise
    );
    assert!(
        rv.iter().any(|&v| v > 0.0),
        "{what}: the reference has no noise"
    );
    assert!(
        diff <= NOISE_RATIO * noise,
        "{what}: mean squared difference {diff:.3e} against noise {noise:.3e}"
    );
    for c in 0..3 {
        // Pixels are independent, so the variance of a channel's image mean is the mean of
        // the pixel variances over the pixel count.
        let of = |v: &[f64]| {
            (0..v.len())
                .filter(|&i| i % 3 == c && used(i))
                .map(|i| v[i])
                .sum::<f64>()
                / (n / 3.0)
        };
        let d = (of(&mm) - of(&rm)).abs();
        let se = ((of(&mv) + of(&rv)) / (n / 3.0)).sqrt();
        assert!(
            d <= MEAN_SIGMAS * se,
            "{what}: channel {c} means differ by {d:.3e} (se {se:.3e})"
        );
    }
}

fn opts(
    method: Method,
    shadows: Shadows,
    spp: u32,
    light_samples: u32,
    seed: u64,
) -> RenderOptions {
    RenderOptions {
        method,
        spp,
        light_samples,
        shadows,
        seed,
        ..RenderOptions::default()
    }
}

#[test]
fn every_scene_every_method_agrees_with_point_rays() {
    // Seeds 1..=SEEDS for references, SEEDS + 1.. for the methods compared.
    let seeds = |first: usize| (first..first + SEEDS).map(|k| k as u64);
    for (name, s) in scenes() {
        let w = weights(&s);
        let runs = |first, o: &dyn Fn(u64) -> RenderOptions| -> Vec<Rendered> {
            seeds(first).map(|seed| render(&s, o(seed))).collect()
        };
        // The reference: point rays, box filter, sampled shadows.
        let r = runs(1, &|seed| opts(Method::Ray, Shadows::Sampled, 16, 8, seed));
        for (label, method, shadows) in [
            ("ray, exact shadows", Method::Ray, Shadows::Exact),
            ("beam, sampled shadows", Method::Beam, Shadows::Sampled),
            ("beam, exact shadows", Method::Beam, Shadows::Exact),
        ] {
            let m = runs(SEEDS + 1, &|seed| opts(method, shadows, 16, 8, seed));
            agree(&format!("{name}, {label}"), &m, &r, &w);
        }
        // Cones filter by the disk: against point rays with the same disk.
        let disk = |method, shadows, seed| RenderOptions {
            filter: Filter::Disk { radius: 0.5 },
            ..opts(method, shadows, 16, 8, seed)
        };
        let rd = runs(1, &|seed| disk(Method::Ray, Shadows::Sampled, seed));
        for (label, shadows) in [
            ("cone, sampled shadows", Shadows::Sampled),
            ("cone, exact shadows", Shadows::Exact),
        ] {
            let m = runs(SEEDS + 1, &|seed| disk(Method::Cone, shadows, seed));
            agree(&format!("{name}, {label}"), &m, &rd, &w);
        }
    }
}

#[test]
fn every_scene_flat_beam_is_within_hoeffdings_bound_of_point_rays() {
    const SPP: u32 = 256;
    // Per pixel, SPP independent samples (one per stratum) of a colour channel in [0, a]:
    // P(|mean - exact| > a t) <= 2 exp(-2 SPP t^2) (Hoeffding). With t below, 1e-9 per pixel.
    let t = ((2.0f64 / 1e-9).ln() / (2.0 * f64::from(SPP))).sqrt();
    for (name, s) in scenes() {
        let flat = |method, seed| RenderOptions {
            shading: Shading::Flat,
            ..opts(method, Shadows::Sampled, SPP, 1, seed)
        };
        let beam = render(&s, flat(Method::Beam, 0));
        let again = render(&s, flat(Method::Beam, 7));
        assert_eq!(beam.rgb, again.rgb, "{name}: flat beams depend on the seed");
        let ray = render(&s, flat(Method::Ray, 1));
        // a: the largest value a flat sample can take, the scene's largest albedo or emitted
        // radiance (a pixel's average can be smaller than a sample).
        let a = s
            .materials
            .iter()
            .map(|m| m.albedo.max_element().max(m.emission.max_element()))
            .fold(0.0, f64::max);
        assert!(a > 0.0, "{name}: black flat image");
        let worst = channels(&beam)
            .zip(channels(&ray))
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{name}: flat beam vs rays, worst {worst:.3e}, bound {:.3e}",
            a * t
        );
        assert!(worst <= a * t, "{name}: worst pixel {worst} > {}", a * t);
        // And on average far closer: the mean absolute difference of an unbiased estimate is
        // at most its standard deviation, a / (2 sqrt SPP) per channel.
        let mad = channels(&beam)
            .zip(channels(&ray))
            .map(|(p, q)| (p - q).abs())
            .sum::<f64>()
            / (beam.rgb.len() * 3) as f64;
        assert!(
            mad <= a / (2.0 * f64::from(SPP).sqrt()),
            "{name}: mean absolute difference {mad}"
        );
    }
}
