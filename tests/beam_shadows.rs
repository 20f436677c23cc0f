//! The beam renderer's `shadow` EXR layer (src/beamtrace.rs) against the point-ray renderer's
//! (src/raytrace.rs), which is its independent reference: both are the box-filtered
//! unoccluded fraction of the area lights, the beam renderer integrating it over each
//! pixel's exact visible regions with midpoint quadrature, the point renderer averaging it
//! over stratified jittered film samples. With `--shadows exact` the per-point fraction is
//! exact in both, so their difference is film-integration error only and must shrink as the
//! point renderer's `spp` grows.

use svazek::beamtrace::{BeamParams, render_with, render_with_threads};
use svazek::load::default_scene;
use svazek::raytrace::{Rendered, render as ray_render};
use svazek::scene::Scene;
use svazek::shading::{RenderContext, RenderOptions, Shading, Shadows};

fn no_progress(_: u64) {}

/// Image side of the small Cornell box renders (seconds, not minutes).
const SIDE: u32 = 16;

fn cornell() -> Scene {
    let mut s = default_scene().unwrap();
    s.width = SIDE;
    s.height = SIDE;
    s
}

fn opts(spp: u32, shadows: Shadows) -> RenderOptions {
    RenderOptions {
        spp,
        shadows,
        light_samples: 16,
        seed: 7,
        ..RenderOptions::default()
    }
}

fn beam_image(scene: &Scene, o: RenderOptions) -> Rendered {
    let ctx = RenderContext::new(scene, o).unwrap();
    render_with(&ctx, &BeamParams::default(), &no_progress).image
}

fn ray_image(scene: &Scene, o: RenderOptions) -> Rendered {
    let ctx = RenderContext::new(scene, o).unwrap();
    ray_render(&ctx, &no_progress)
}

/// Root mean square difference of two shadow layers.
fn layer_rmse(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(&p, &q)| (f64::from(p) - f64::from(q)).powi(2))
        .sum();
    (s / a.len() as f64).sqrt()
}

fn mean(a: &[f32]) -> f64 {
    a.iter().map(|&v| f64::from(v)).sum::<f64>() / a.len() as f64
}

#[test]
fn beam_shadow_layer_is_filled_finite_and_in_range() {
    let img = beam_image(&cornell(), opts(4, Shadows::Exact));
    let n = (SIDE * SIDE) as usize;
    assert_eq!(img.shadow.len(), n);
    assert!(
        img.shadow
            .iter()
            .all(|v| v.is_finite() && (0.0..=1.0).contains(v))
    );
    // The Cornell box's floor and walls are mostly lit: the layer is not all zeros, and the
    // boxes' shadows make it not all ones either.
    let lit = img.shadow.iter().filter(|&&v| v > 0.9).count();
    let dark = img.shadow.iter().filter(|&&v| v < 0.5).count();
    assert!(lit > n / 4, "{lit} lit of {n}");
    assert!(dark > 0, "no shadowed pixel");
}

#[test]
fn beam_shadow_layer_converges_to_point_ray_layer() {
    let scene = cornell();
    let beam = beam_image(&scene, opts(64, Shadows::Exact));
    let coarse = ray_image(&scene, opts(4, Shadows::Exact));
    let fine = ray_image(&scene, opts(256, Shadows::Exact));
    let (e4, e256) = (
        layer_rmse(&beam.shadow, &coarse.shadow),
        layer_rmse(&beam.shadow, &fine.shadow),
    );
    // Stratified film sampling of a piecewise smooth function with edges: the error falls
    // roughly like spp^-3/4; from 4 to 256 spp at least by a factor 3 (measured ~6), and
    // at 256 spp within 0.02 RMS (a pixel crossed by one edge errs at most 1/16 there; the
    // beam's own midpoint quadrature of the penumbrae adds less).
    let dm = (mean(&beam.shadow) - mean(&fine.shadow)).abs();
    eprintln!("shadow layer rmse: 4 spp {e4:.5}, 256 spp {e256:.5}; mean diff {dm:.6}");
    assert!(e256 < e4 / 3.0, "rmse 4 spp {e4}, 256 spp {e256}");
    assert!(e256 < 0.02, "rmse 256 spp {e256}");
    // The image means agree more closely still (errors of opposite sign cancel).
    assert!(dm < 0.002, "mean difference {dm}");
}

#[test]
fn beam_shadow_layer_sampled_shadows_is_close_too() {
    // Sampled area-light shadows: per point a Monte Carlo estimate of the same fraction.
    let scene = cornell();
    let beam = beam_image(&scene, opts(16, Shadows::Sampled));
    let rays = ray_image(&scene, opts(256, Shadows::Exact));
    let e = layer_rmse(&beam.shadow, &rays.shadow);
    eprintln!("sampled-shadow beam layer rmse {e:.5}");
    // 16 stratified light samples per point, 16 points per pixel: measured 0.005.
    assert!(e < 0.02, "rmse {e}");
}

#[test]
fn beam_shadow_layer_is_zero_in_flat_shading() {
    let o = RenderOptions {
        shading: Shading::Flat,
        ..opts(4, Shadows::Exact)
    };
    let img = beam_image(&cornell(), o);
    assert_eq!(img.shadow.len(), (SIDE * SIDE) as usize);
    assert!(img.shadow.iter().all(|&v| v == 0.0));
}

#[test]
fn beam_shadow_layer_does_not_depend_on_thread_count() {
    let scene = cornell();
    let ctx = RenderContext::new(&scene, opts(4, Shadows::Exact)).unwrap();
    let a = render_with_threads(&ctx, 1, &no_progress).unwrap();
    let b = render_with_threads(&ctx, 2, &no_progress).unwrap();
    assert_eq!(a.image.shadow, b.image.shadow);
    assert_eq!(a.image.rgb, b.image.rgb);
}

/// The summary's counts too, over many tiles: exact shadows cache their candidate lists per
/// tile, so how many KD gathers they make does not depend on which worker rendered which
/// tiles.
#[test]
fn beam_counts_do_not_depend_on_thread_count() {
    let mut scene = default_scene().unwrap();
    scene.width = 96;
    scene.height = 64;
    let o = RenderOptions {
        light_samples: 1,
        ..opts(1, Shadows::Exact)
    };
    let ctx = RenderContext::new(&scene, o).unwrap();
    let a = render_with_threads(&ctx, 1, &no_progress).unwrap();
    let b = render_with_threads(&ctx, 2, &no_progress).unwrap();
    assert!(a.image.counts.shadow_gathers > 0 && a.stats.tile_beams >= 24);
    assert_eq!(a.image.counts, b.image.counts);
    assert_eq!(a.stats, b.stats);
    assert_eq!(a.image.rgb, b.image.rgb);
}

/// A quad (two triangles of one polygon) filling the whole view in flat shading: every
/// pixel sees its albedo exactly, and since the triangles of one polygon together cover
/// every square their diagonal crosses, no pixel needs a partition (before coplanar groups
/// counted, the pixels along the diagonal were each partitioned).
#[test]
fn a_quad_filling_the_view_needs_no_partition() {
    use glam::DVec3;
    use svazek::scene::{Camera, Material};
    let cam = Camera {
        eye: DVec3::ZERO,
        target: DVec3::Z,
        up: DVec3::Y,
        fov_y_deg: 40.0,
    };
    let mut s = Scene::new(cam, 40, 24);
    let m = s.add_material(Material {
        name: "q".into(),
        albedo: DVec3::new(0.25, 0.5, 0.75),
        emission: DVec3::ZERO,
    });
    // A tilted quad at depth ~5, far larger than the view there.
    s.add_polygon(
        &[
            DVec3::new(-20.0, -20.0, 4.0),
            DVec3::new(20.0, -20.0, 5.0),
            DVec3::new(20.0, 20.0, 6.0),
            DVec3::new(-20.0, 20.0, 5.0),
        ],
        m,
    )
    .unwrap();
    let o = RenderOptions {
        shading: Shading::Flat,
        spp: 4,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, o).unwrap();
    let out = render_with(&ctx, &BeamParams::default(), &no_progress);
    assert_eq!(out.stats.partitions, 0, "{:?}", out.stats);
    assert_eq!(out.stats.fallbacks, 0, "{:?}", out.stats);
    for p in &out.image.rgb {
        assert_eq!(*p, [0.25, 0.5, 0.75]);
    }
}

/// The layer reaches the EXR file: written and read back with the other layers.
#[test]
fn beam_exr_carries_the_shadow_layer() {
    use svazek::output::Image;
    let img = beam_image(&cornell(), opts(4, Shadows::Exact));
    let dir = std::env::temp_dir().join(format!("svazek-beam-shadows-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("beam.exr");
    img.to_image().write(&path).unwrap();
    let back = Image::read(&path).unwrap();
    let layer = &back.layers.iter().find(|(n, _)| n == "shadow").unwrap().1;
    assert_eq!(layer, &img.shadow);
    std::fs::remove_dir_all(&dir).ok();
}
