//! Exact hard shadows of point lights in the beam renderer (src/pointshadow.rs): a shadow
//! edge inside a pixel gets exact coverage.
//!
//! Reference: a floor seen straight down (film and floor are related by a similarity), a
//! point light and a tilted square occluder outside the view. The shadow is the occluder's
//! central projection from the light, a convex quadrilateral `S` known in closed form; each
//! pixel's value is `albedo / pi` times the integral of the point light's irradiance
//! `I z_L / r^3` over the pixel minus `S` (film area, pixel units), computed here by exact
//! convex clipping (no `beams::partition`) and a dense midpoint rule on the pieces.

use glam::{DVec2, DVec3};
use std::f64::consts::PI;
use svazek::beamtrace::{BeamParams, BeamRendered, render_with, render_with_threads};
use svazek::camera::CameraFrame;
use svazek::load::load_scene;
use svazek::raytrace::{Rendered, render as ray_render};
use svazek::scene::{Camera, Material, Scene};
use svazek::shading::{RenderContext, RenderOptions, Shading};

fn no_progress(_: u64) {}

const SIZE: u32 = 48;
const ALBEDO: f64 = 0.7;
const INTENSITY: f64 = 3.0;
const LIGHT: DVec3 = DVec3::new(4.0, 0.2, 2.0);

fn full(spp: u32) -> RenderOptions {
    RenderOptions {
        spp,
        light_samples: 1,
        shading: Shading::Full,
        seed: 3,
        ..RenderOptions::default()
    }
}

/// The occluder: a square of half side 0.45 at height 1, turned by 20 degrees.
fn occluder() -> Vec<DVec3> {
    let (c, h, a) = (DVec3::new(2.55, 0.1, 1.0), 0.45, 20f64.to_radians());
    (0..4)
        .map(|k| {
            let t = a + f64::from(k) * PI / 2.0;
            c + DVec3::new(t.cos(), t.sin(), 0.0) * h * 2f64.sqrt()
        })
        .collect()
}

fn scene() -> Scene {
    let camera = Camera {
        eye: DVec3::new(0.0, 0.0, 5.0),
        target: DVec3::ZERO,
        up: DVec3::Y,
        fov_y_deg: 2.0 * (1.5f64 / 5.0).atan().to_degrees(),
    };
    let mut s = Scene::new(camera, SIZE, SIZE);
    let m = s.add_material(Material {
        albedo: DVec3::splat(ALBEDO),
        ..Material::default_grey()
    });
    let floor = [
        DVec3::new(-10.0, -10.0, 0.0),
        DVec3::new(10.0, -10.0, 0.0),
        DVec3::new(10.0, 10.0, 0.0),
        DVec3::new(-10.0, 10.0, 0.0),
    ];
    s.add_polygon(&floor, m).unwrap();
    s.add_polygon(&occluder(), m).unwrap();
    s.add_point_light(LIGHT, DVec3::splat(INTENSITY));
    s
}

/// Sutherland-Hodgman clip of `p` to the left of the directed line a -> b.
fn clip_left(p: &[DVec2], a: DVec2, b: DVec2) -> Vec<DVec2> {
    let side = |x: DVec2| (b - a).perp_dot(x - a);
    let mut out = Vec::new();
    for k in 0..p.len() {
        let (x, y) = (p[k], p[(k + 1) % p.len()]);
        let (sx, sy) = (side(x), side(y));
        if sx >= 0.0 {
            out.push(x);
        }
        if (sx >= 0.0) != (sy >= 0.0) {
            out.push(x + (y - x) * (sx / (sx - sy)));
        }
    }
    out
}

/// Integral of `f` over a convex polygon: a fan of triangles, each cut into 4^5 congruent
/// pieces evaluated at their centroids.
fn integrate(p: &[DVec2], f: &impl Fn(DVec2) -> f64) -> f64 {
    let mut sum = 0.0;
    for m in 1..p.len().saturating_sub(1) {
        let (a, b, c) = (p[0], p[m], p[m + 1]);
        let k = 32u32;
        let (e1, e2) = ((b - a) / f64::from(k), (c - a) / f64::from(k));
        let sub = 0.5 * e1.perp_dot(e2).abs();
        for i in 0..k {
            for j in 0..k - i {
                let (fi, fj) = (f64::from(i), f64::from(j));
                sum += sub * f(a + e1 * (fi + 1.0 / 3.0) + e2 * (fj + 1.0 / 3.0));
                if i + j + 1 < k {
                    sum += sub * f(a + e1 * (fi + 2.0 / 3.0) + e2 * (fj + 2.0 / 3.0));
                }
            }
        }
    }
    sum
}

/// The reference image (one channel; the scene is grey).
fn reference(s: &Scene) -> Vec<f64> {
    let frame = CameraFrame::new(&s.camera, SIZE, SIZE).unwrap();
    // The shadow on the floor (z = 0), in film coordinates, counter-clockwise.
    let mut shadow: Vec<DVec2> = occluder()
        .iter()
        .map(|&o| {
            let x = LIGHT + (o - LIGHT) * (LIGHT.z / (LIGHT.z - o.z));
            frame.project(x).unwrap()
        })
        .collect();
    let area: f64 = (0..4)
        .map(|k| shadow[k].perp_dot(shadow[(k + 1) % 4]))
        .sum();
    if area < 0.0 {
        shadow.reverse();
    }
    let radiance = |p: DVec2| {
        let ray = frame.primary_ray(p.x, p.y);
        let x = ray.origin + ray.dir * (-ray.origin.z / ray.dir.z);
        let r = (LIGHT - x).length();
        ALBEDO / PI * INTENSITY * LIGHT.z / (r * r * r)
    };
    let mut out = Vec::new();
    for j in 0..SIZE {
        for i in 0..SIZE {
            let (x, y) = (f64::from(i), f64::from(j));
            let pixel = vec![
                DVec2::new(x, y),
                DVec2::new(x + 1.0, y),
                DVec2::new(x + 1.0, y + 1.0),
                DVec2::new(x, y + 1.0),
            ];
            let mut dark = pixel.clone();
            for k in 0..4 {
                dark = clip_left(&dark, shadow[k], shadow[(k + 1) % 4]);
                if dark.len() < 3 {
                    break;
                }
            }
            let dark_part = if dark.len() >= 3 {
                integrate(&dark, &radiance)
            } else {
                0.0
            };
            out.push(integrate(&pixel, &radiance) - dark_part);
        }
    }
    out
}

fn beam(s: &Scene, spp: u32, exact: bool) -> BeamRendered {
    let ctx = RenderContext::new(s, full(spp)).unwrap();
    let params = BeamParams {
        exact_point_shadows: exact,
        ..BeamParams::default()
    };
    let out = render_with(&ctx, &params, &no_progress);
    assert!(out.image.rgb.iter().flatten().all(|v| v.is_finite()));
    out
}

/// Largest error relative to the brightest reference pixel, and the number of pixels that
/// the shadow's edges cross (reference strictly between 0.2 % and 99.8 % of the unshadowed
/// value is not tested; they are counted from the reference's lit fraction instead).
fn worst(img: &Rendered, want: &[f64]) -> f64 {
    let top = want.iter().copied().fold(0.0, f64::max);
    img.rgb
        .iter()
        .zip(want)
        .map(|(p, w)| (f64::from(p[0]) - w).abs() / top)
        .fold(0.0, f64::max)
}

#[test]
fn shadow_edges_inside_pixels_are_exact() {
    let s = scene();
    let want = reference(&s);
    let exact = beam(&s, 4, true);
    let st = exact.stats;
    eprintln!("{st:?}");
    assert_eq!(st.shadow_fallbacks, 0, "{st:?}");
    assert_eq!(st.fallbacks, 0, "{st:?}");
    assert!(st.shadow_splits >= u64::from(SIZE), "{st:?}");
    assert_eq!(exact.image.counts.shadow, 0, "no shadow rays: {st:?}");
    let e_exact = worst(&exact.image, &want);
    // Shadow rays at the 2 x 2 quadrature points: the edge is resolved to half a pixel.
    let rays = beam(&s, 4, false);
    let e_rays = worst(&rays.image, &want);
    eprintln!("max error / max value: exact {e_exact:.2e}, shadow rays {e_rays:.2e}");
    // The remaining error is the midpoint rule's on a smooth integrand (second order) and
    // the f32 output.
    assert!(e_exact < 1e-3, "exact: {e_exact}");
    assert!(
        e_rays > 1e-2,
        "the test would not see a coverage error: {e_rays}"
    );
    // More quadrature points shrink the smooth part further.
    let fine = beam(&s, 64, true);
    let e_fine = worst(&fine.image, &want);
    assert!(e_fine < e_exact.max(2e-6), "{e_fine} vs {e_exact}");
}

#[test]
fn exact_point_shadows_do_not_depend_on_threads_or_tiles() {
    let s = scene();
    let ctx = RenderContext::new(&s, full(4)).unwrap();
    let one = render_with_threads(&ctx, 1, &no_progress).unwrap();
    let two = render_with_threads(&ctx, 2, &no_progress).unwrap();
    assert!(one.image.rgb == two.image.rgb && one.stats == two.stats);
    // Other tile sizes change the quadtree's squares and so the light beams, not the values
    // beyond rounding.
    let want = reference(&s);
    for tile in [1, 5, 64] {
        let params = BeamParams {
            tile,
            ..BeamParams::default()
        };
        let other = render_with(&ctx, &params, &no_progress);
        let e = worst(&other.image, &want);
        assert!(e < 1e-3, "tile {tile}: {e}");
        let d = one
            .image
            .rgb
            .iter()
            .zip(&other.image.rgb)
            .map(|(a, b)| (a[0] - b[0]).abs())
            .fold(0.0f32, f32::max);
        assert!(d < 1e-5, "tile {tile}: differs by {d}");
    }
}

/// The Cornell box under a point light, 32 x 32, against a 1024-spp point-ray render: on the
/// pixels where exact shadow edges and shadow rays at the quadrature points disagree (the
/// shadow-edge pixels; elsewhere both share the same quadrature), the exact edges are the
/// closer by far. Per edge pixel the reference's coverage error is a sum over the ~32 of its
/// 1024 strata an edge crosses (standard deviation ~0.6 % of the edge's contrast), the 16-spp
/// quadrature's over ~4 of 16 (~12 %).
#[test]
fn cornell_point_light_shadow_edges_beat_shadow_rays() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell-point.toml");
    let mut s = load_scene(std::path::Path::new(dir)).unwrap();
    s.width = 32;
    s.height = 32;
    let ctx = RenderContext::new(&s, full(1024)).unwrap();
    let reference = ray_render(&ctx, &no_progress);
    let b = beam(&s, 16, true);
    let c = beam(&s, 16, false);
    assert!(b.stats.shadow_splits > 0, "{:?}", b.stats);
    let top = reference
        .rgb
        .iter()
        .flatten()
        .copied()
        .fold(0.0f32, f32::max);
    let (mut eb, mut ec, mut n) = (0.0, 0.0, 0);
    for ((x, y), r) in b.image.rgb.iter().zip(&c.image.rgb).zip(&reference.rgb) {
        if (x[0] - y[0]).abs() > 1e-4 * top {
            n += 1;
            eb += f64::from(x[0] - r[0]).powi(2);
            ec += f64::from(y[0] - r[0]).powi(2);
        }
    }
    let (eb, ec) = ((eb / f64::from(n)).sqrt(), (ec / f64::from(n)).sqrt());
    eprintln!(
        "cornell point, {n} edge pixels: RMSE exact {eb:.5}, shadow rays {ec:.5}; {:?}",
        b.stats
    );
    assert!(n >= 16, "{n} edge pixels");
    assert!(eb < 0.5 * ec, "exact {eb}, shadow rays {ec}");
}

/// Random interpenetrating triangles under two point lights (one inside the soup): many
/// overlapping shadow facets per pixel, lights close to surfaces. No NaN, no panic, and the
/// beam image (16 points per pixel) is closer to a 1024-spp point-ray render than a 16-spp
/// point-ray render is.
#[test]
fn random_soup_under_point_lights() {
    use svazek::sampling::Rng;
    let camera = Camera {
        eye: DVec3::ZERO,
        target: DVec3::Z,
        up: DVec3::Y,
        fov_y_deg: 50.0,
    };
    let mut s = Scene::new(camera, 24, 24);
    let mut rng = Rng::new(11, 5);
    for _ in 0..60 {
        let c = DVec3::new(
            4.0 * rng.next_f64() - 2.0,
            4.0 * rng.next_f64() - 2.0,
            4.0 + 4.0 * rng.next_f64(),
        );
        let mut v = || {
            c + DVec3::new(
                2.0 * rng.next_f64() - 1.0,
                2.0 * rng.next_f64() - 1.0,
                2.0 * rng.next_f64() - 1.0,
            )
        };
        let t = [v(), v(), v()];
        let m = s.add_material(Material {
            albedo: DVec3::new(0.3 + 0.6 * rng.next_f64(), 0.5, 0.7),
            ..Material::default_grey()
        });
        s.add_polygon(&t, m);
    }
    s.add_point_light(DVec3::new(0.5, 3.0, 1.0), DVec3::splat(20.0));
    s.add_point_light(DVec3::new(0.0, 0.2, 6.0), DVec3::splat(2.0));
    let b = beam(&s, 16, true);
    let rays = |spp| {
        let ctx = RenderContext::new(&s, full(spp)).unwrap();
        ray_render(&ctx, &no_progress)
    };
    let reference = rays(1024);
    let r16 = rays(16);
    let rmse = |a: &Rendered| {
        let n = a.rgb.len() * 3;
        let e: f64 = a
            .rgb
            .iter()
            .flatten()
            .zip(reference.rgb.iter().flatten())
            .map(|(x, y)| (f64::from(*x) - f64::from(*y)).powi(2))
            .sum();
        (e / n as f64).sqrt()
    };
    let (eb, er) = (rmse(&b.image), rmse(&r16));
    eprintln!("soup: beam {eb:.5}, rays 16 spp {er:.5}; {:?}", b.stats);
    assert!(b.stats.shadow_splits > 0, "{:?}", b.stats);
    assert!(eb < er, "beam {eb}, rays {er}");
}
