//! Whole-render tests of the beam renderer (`--method beam`, src/beamtrace.rs) against
//! independent references: exact convex clipping (no `beams::partition`), dense point rays
//! with a stated bound, closed-mesh coverage, tile-size and thread-count invariance.
//!
//! Dense point-ray bound used by the stability cases (flat shading, values in [0, 1]): with
//! `N = n x n` stratified jittered samples per pixel the ray estimate's error is a sum of
//! independent terms, one per stratum crossed by an edge or depth-flip line of the scene,
//! each of range at most 1 / N. A straight line crosses at most 2n - 1 strata of the grid, so
//! with at most `K` lines in the scene at most `2 n K` terms are non-zero, and Hoeffding's
//! inequality gives `P(|err| > t) <= 2 exp(-2 t^2 N^2 / (2 n K))`. We allow a failure
//! probability `DELTA` per pixel value: `t = sqrt(n K ln(2 / DELTA)) / N`.

use glam::{DVec2, DVec3};
use svazek::beamtrace::{BeamParams, BeamRendered, render_with, render_with_threads};
use svazek::camera::CameraFrame;
use svazek::load::{default_scene, load_scene};
use svazek::raytrace::{Rendered, render as ray_render};
use svazek::sampling::Rng;
use svazek::scene::{Camera, Material, Scene};
use svazek::shading::{Method, RenderContext, RenderOptions, Shading};

fn no_progress(_: u64) {}

/// Failure probability allowed per pixel channel in the Hoeffding bound (module doc).
const DELTA: f64 = 1e-7;

fn flat(spp: u32, seed: u64) -> RenderOptions {
    RenderOptions {
        spp,
        shading: Shading::Flat,
        seed,
        ..RenderOptions::default()
    }
}

fn beam(scene: &Scene, opts: RenderOptions, tile: u32) -> BeamRendered {
    let ctx = RenderContext::new(scene, opts).unwrap();
    let params = BeamParams {
        tile,
        ..BeamParams::default()
    };
    let out = render_with(&ctx, &params, &no_progress);
    assert_finite(&out.image);
    out
}

fn rays(scene: &Scene, opts: RenderOptions) -> Rendered {
    let ctx = RenderContext::new(scene, opts).unwrap();
    ray_render(&ctx, &no_progress)
}

fn assert_finite(r: &Rendered) {
    assert!(r.rgb.iter().flatten().all(|v| v.is_finite()));
    assert!(r.depth.iter().all(|v| v.is_finite()));
}

/// Root mean square difference over all pixels and channels.
fn rmse(a: &Rendered, b: &Rendered) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut s = 0.0;
    for (p, q) in a.rgb.iter().zip(&b.rgb) {
        for k in 0..3 {
            let d = f64::from(p[k]) - f64::from(q[k]);
            s += d * d;
        }
    }
    (s / (3 * a.rgb.len()) as f64).sqrt()
}

/// Largest absolute difference and the pixel where it is.
fn max_abs(a: &Rendered, b: &Rendered) -> (f64, (u32, u32)) {
    let mut best = (0.0, (0, 0));
    for (n, (p, q)) in a.rgb.iter().zip(&b.rgb).enumerate() {
        for k in 0..3 {
            let d = (f64::from(p[k]) - f64::from(q[k])).abs();
            if d > best.0 {
                best = (d, (n as u32 % a.width, n as u32 / a.width));
            }
        }
    }
    best
}

/// The Hoeffding bound of the module doc for `spp` = n^2 samples and `k` lines.
fn ray_bound(spp: u32, k: usize) -> f64 {
    let n = f64::from(spp).sqrt();
    debug_assert_eq!(n * n, f64::from(spp));
    (n * k as f64 * (2.0 / DELTA).ln()).sqrt() / f64::from(spp)
}

fn material(s: &mut Scene, albedo: DVec3) -> u32 {
    s.add_material(Material {
        name: format!("m{}", s.materials.len()),
        albedo,
        emission: DVec3::ZERO,
    })
}

fn random_albedo(rng: &mut Rng) -> DVec3 {
    DVec3::new(
        0.05 + 0.9 * rng.next_f64(),
        0.05 + 0.9 * rng.next_f64(),
        0.05 + 0.9 * rng.next_f64(),
    )
}

/// A camera at the origin looking down +z.
fn camera() -> Camera {
    Camera {
        eye: DVec3::ZERO,
        target: DVec3::Z,
        up: DVec3::Y,
        fov_y_deg: 40.0,
    }
}

/// The world point seen through film point `f` (pixel units) at depth `d` along forward.
fn at_depth(frame: &CameraFrame, f: DVec2, d: f64) -> DVec3 {
    frame.eye + (frame.film_point(f.x, f.y) - frame.eye) * d
}

// ---------------------------------------------------------------------------------------
// Exact reference: plain convex clipping, front to back.
// ---------------------------------------------------------------------------------------

/// The part of convex polygon `p` on the left of the directed line a -> b (`left`) or on its
/// right (Sutherland-Hodgman against one half-plane).
fn clip_half(p: &[DVec2], a: DVec2, b: DVec2, left: bool) -> Vec<DVec2> {
    let side = |x: DVec2| {
        let s = (b - a).perp_dot(x - a);
        if left { s } else { -s }
    };
    let mut out = Vec::with_capacity(p.len() + 1);
    for k in 0..p.len() {
        let (c, d) = (p[k], p[(k + 1) % p.len()]);
        let (sc, sd) = (side(c), side(d));
        if sc >= 0.0 {
            out.push(c);
        }
        if (sc > 0.0 && sd < 0.0) || (sc < 0.0 && sd > 0.0) {
            out.push(c + (d - c) * (sc / (sc - sd)));
        }
    }
    out
}

fn area(p: &[DVec2]) -> f64 {
    let mut s = 0.0;
    for k in 0..p.len() {
        s += p[k].perp_dot(p[(k + 1) % p.len()]);
    }
    0.5 * s.abs()
}

/// Box-filtered flat colour of pixel (i, j) seen through the film triangles `tris` (in
/// front-to-back order, each with its albedo): the uncovered part of the pixel is a list of
/// convex pieces; each triangle takes the part of every piece inside it (its area times the
/// albedo) and leaves the parts outside its edge half-planes.
fn reference_pixel(tris: &[([DVec2; 3], DVec3)], i: u32, j: u32) -> DVec3 {
    let (x, y) = (f64::from(i), f64::from(j));
    let mut pieces = vec![vec![
        DVec2::new(x, y),
        DVec2::new(x + 1.0, y),
        DVec2::new(x + 1.0, y + 1.0),
        DVec2::new(x, y + 1.0),
    ]];
    let mut sum = DVec3::ZERO;
    for (t, albedo) in tris {
        // Counter-clockwise, so the inside is on the left of every edge.
        let mut t = *t;
        if (t[1] - t[0]).perp_dot(t[2] - t[0]) < 0.0 {
            t.swap(1, 2);
        }
        let mut next = Vec::new();
        for piece in &pieces {
            let mut inside = piece.clone();
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let out = clip_half(&inside, a, b, false);
                if out.len() >= 3 && area(&out) > 0.0 {
                    next.push(out);
                }
                inside = clip_half(&inside, a, b, true);
                if inside.len() < 3 {
                    break;
                }
            }
            if inside.len() >= 3 {
                sum += *albedo * area(&inside);
            }
        }
        pieces = next;
    }
    sum
}

/// The largest channel error of a beam image against `reference_pixel`, and its pixel.
fn worst_pixel(b: &BeamRendered, tris: &[([DVec2; 3], DVec3)]) -> (f64, (u32, u32)) {
    let (w, h) = (b.image.width, b.image.height);
    let mut worst = (0.0, (0, 0));
    for j in 0..h {
        for i in 0..w {
            let want = reference_pixel(tris, i, j);
            let got = b.image.rgb[(j * w + i) as usize];
            for k in 0..3 {
                let d = (f64::from(got[k]) - want[k]).abs();
                if d > worst.0 {
                    worst = (d, (i, j));
                }
            }
        }
    }
    worst
}

/// Screen-parallel triangles at distinct depths: returns the scene and, front to back, the
/// film triangles with their albedos. A third of the triangles are right triangles with
/// integer corners (edges on pixel borders, vertices on pixel corners), a third have
/// vertices snapped to pixel corners, the rest are arbitrary.
fn parallel_scene(seed: u64, w: u32, h: u32, count: usize) -> (Scene, Vec<([DVec2; 3], DVec3)>) {
    let mut s = Scene::new(camera(), w, h);
    let frame = CameraFrame::new(&s.camera, w, h).unwrap();
    let mut rng = Rng::new(seed, 17);
    let mut tris = Vec::new();
    for k in 0..count {
        let depth = 2.0 + 0.25 * k as f64 + 0.1 * rng.next_f64();
        let (fw, fh) = (f64::from(w), f64::from(h));
        let mut r = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        let t = match k % 3 {
            0 => {
                let (x0, y0) = (r(-2.0, fw).round(), r(-2.0, fh).round());
                let (a, b) = (r(-8.0, 8.0).round(), r(-8.0, 8.0).round());
                [
                    DVec2::new(x0, y0),
                    DVec2::new(x0 + a, y0),
                    DVec2::new(x0, y0 + b),
                ]
            }
            1 => {
                let c = DVec2::new(r(0.0, fw), r(0.0, fh));
                let mut v = || (c + DVec2::new(r(-7.0, 7.0), r(-7.0, 7.0))).round();
                [v(), v(), v()]
            }
            _ => {
                let c = DVec2::new(r(0.0, fw), r(0.0, fh));
                let mut v = || c + DVec2::new(r(-7.0, 7.0), r(-7.0, 7.0));
                [v(), v(), v()]
            }
        };
        let albedo = random_albedo(&mut rng);
        let m = material(&mut s, albedo);
        let world: Vec<DVec3> = t.iter().map(|&f| at_depth(&frame, f, depth)).collect();
        if s.add_polygon(&world, m).is_some() {
            tris.push((t, albedo));
        }
    }
    (s, tris)
}

#[test]
fn flat_parallel_triangles_match_exact_clipping() {
    let (w, h) = (16, 16);
    for seed in 0..6 {
        let (scene, tris) = parallel_scene(seed, w, h, 14);
        assert!(
            tris.len() >= 10,
            "seed {seed}: too many degenerate triangles"
        );
        let b = beam(&scene, flat(1, 0), 16);
        let worst = worst_pixel(&b, &tris);
        assert!(
            worst.0 <= 1e-6,
            "seed {seed}: max abs error {} at pixel {:?}",
            worst.0,
            worst.1
        );
        assert!(
            b.stats.partitions > 0,
            "seed {seed}: nothing was partitioned"
        );
    }
}

/// Self-crossing faces are seen as their region by the nonzero winding rule: screen-parallel
/// pentagrams (the filled star, every vertex order start and both windings) in front of a bow
/// tie of unequal lobes (two triangles meeting at its crossing), flat shading, against the
/// clipping reference of the same regions written out by hand (the star as ten triangles
/// from its centre, the bow tie's two lobes), 1e-6 per pixel as for triangles. Before, ear
/// clipping's triangles of the pentagram covered part of it twice and part of the outside.
#[test]
fn flat_self_crossing_faces_cover_their_nonzero_region() {
    use std::f64::consts::{PI, TAU};
    let (w, h) = (24, 24);
    for (case, start, reverse) in [
        (0, 0usize, false),
        (1, 2, false),
        (2, 4, true),
        (3, 1, true),
    ] {
        let mut s = Scene::new(camera(), w, h);
        let frame = CameraFrame::new(&s.camera, w, h).unwrap();
        let mut rng = Rng::new(case, 23);
        let mut tris: Vec<([DVec2; 3], DVec3)> = Vec::new();
        // The pentagram at depth 3: centre, radius and turn at random.
        let c = DVec2::new(8.0 + 8.0 * rng.next_f64(), 8.0 + 8.0 * rng.next_f64());
        let (big_r, turn) = (5.0 + 3.0 * rng.next_f64(), TAU * rng.next_f64());
        let r = big_r * (0.4 * PI).cos() / (0.2 * PI).cos();
        let at = |rr: f64, a: f64| c + rr * DVec2::new((a + turn).cos(), (a + turn).sin());
        let mut loop5: Vec<DVec2> = (0..5)
            .map(|k| at(big_r, TAU * (2 * ((k + start) % 5)) as f64 / 5.0))
            .collect();
        if reverse {
            loop5.reverse();
        }
        let albedo = random_albedo(&mut rng);
        let m = material(&mut s, albedo);
        let world: Vec<DVec3> = loop5.iter().map(|&f| at_depth(&frame, f, 3.0)).collect();
        s.add_polygon(&world, m).expect("a pentagram");
        for k in 0..10 {
            let (a0, a1) = (TAU * k as f64 / 10.0, TAU * (k + 1) as f64 / 10.0);
            let rr = |k: usize| if k.is_multiple_of(2) { big_r } else { r };
            tris.push(([c, at(rr(k), a0), at(rr(k + 1), a1)], albedo));
        }
        // The bow tie at depth 5: (0, 0) -> (2, 1) -> (2, 0) -> (0, 2), scaled by 10 and moved;
        // its diagonals cross at (4/3, 2/3).
        let o = DVec2::new(2.0 * rng.next_f64(), 2.0 * rng.next_f64());
        let p = |x: f64, y: f64| o + 10.0 * DVec2::new(x, y);
        let bow = [p(0.0, 0.0), p(2.0, 1.0), p(2.0, 0.0), p(0.0, 2.0)];
        let albedo = random_albedo(&mut rng);
        let m = material(&mut s, albedo);
        let world: Vec<DVec3> = bow.iter().map(|&f| at_depth(&frame, f, 5.0)).collect();
        s.add_polygon(&world, m).expect("a bow tie");
        let x = p(4.0 / 3.0, 2.0 / 3.0);
        tris.push(([bow[0], x, bow[3]], albedo));
        tris.push(([x, bow[1], bow[2]], albedo));
        assert_eq!(s.stats.non_simple_faces, 2, "case {case}");
        assert_eq!(s.stats.unpartitioned_faces, 0, "case {case}");
        let b = beam(&s, flat(1, 0), 8);
        let worst = worst_pixel(&b, &tris);
        assert!(
            worst.0 <= 1e-6,
            "case {case}: max abs error {} at pixel {:?}",
            worst.0,
            worst.1
        );
    }
}

/// Slivers: screen-parallel triangles 6-14 pixels long and 1e-3, 1e-7 or 1e-12 pixels wide
/// (at their widest), at all angles, in front of a wall; against the clipping reference, and
/// no pixel falls back.
#[test]
fn flat_slivers_match_exact_clipping() {
    let (w, h) = (16, 16);
    let mut s = Scene::new(camera(), w, h);
    let frame = CameraFrame::new(&s.camera, w, h).unwrap();
    let mut rng = Rng::new(5, 23);
    let mut tris = Vec::new();
    for k in 0..30 {
        let width = [1e-3, 1e-7, 1e-12][k % 3];
        let mut r = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        let a = DVec2::new(r(0.0, 16.0), r(0.0, 16.0));
        let ang = r(0.0, std::f64::consts::PI);
        let dir = DVec2::new(ang.cos(), ang.sin());
        let b = a + dir * r(6.0, 14.0);
        let c = 0.5 * (a + b) + dir.perp() * width;
        let albedo = DVec3::new(r(0.1, 0.9), r(0.1, 0.9), r(0.1, 0.9));
        let m = material(&mut s, albedo);
        let world: Vec<DVec3> = [a, b, c]
            .iter()
            .map(|&f| at_depth(&frame, f, 2.0 + 0.1 * k as f64))
            .collect();
        if s.add_polygon(&world, m).is_some() {
            tris.push(([a, b, c], albedo));
        }
    }
    assert!(tris.len() >= 25, "only {} slivers kept", tris.len());
    // The wall behind, two triangles over the whole film.
    let wall = material(&mut s, DVec3::splat(0.3));
    let corner = |x: f64, y: f64| DVec2::new(x, y);
    for t in [
        [corner(-1.0, -1.0), corner(17.0, -1.0), corner(17.0, 17.0)],
        [corner(-1.0, -1.0), corner(17.0, 17.0), corner(-1.0, 17.0)],
    ] {
        let world: Vec<DVec3> = t.iter().map(|&f| at_depth(&frame, f, 9.0)).collect();
        s.add_polygon(&world, wall).unwrap();
        tris.push((t, DVec3::splat(0.3)));
    }
    let b = beam(&s, flat(1, 0), 16);
    assert_eq!(b.stats.fallbacks, 0, "{:?}", b.stats);
    let worst = worst_pixel(&b, &tris);
    assert!(
        worst.0 <= 1e-6,
        "max abs error {} at pixel {:?}",
        worst.0,
        worst.1
    );
}

/// A non-square image whose sides are not multiples of the tile.
#[test]
fn flat_parallel_triangles_odd_image_and_tiles() {
    let (w, h) = (19, 13);
    let (scene, tris) = parallel_scene(42, w, h, 12);
    for tile in [3, 7, 16] {
        let b = beam(&scene, flat(1, 0), tile);
        for j in 0..h {
            for i in 0..w {
                let want = reference_pixel(&tris, i, j);
                let got = b.image.rgb[(j * w + i) as usize];
                for k in 0..3 {
                    let d = (f64::from(got[k]) - want[k]).abs();
                    assert!(
                        d <= 1e-6,
                        "tile {tile}: pixel ({i}, {j}): {got:?} vs {want}"
                    );
                }
            }
        }
    }
}

/// Bad or extreme input: an empty scene is black; huge and tiny coordinates give finite
/// values and no panic.
#[test]
fn extreme_inputs_do_not_panic() {
    let s = Scene::new(camera(), 8, 8);
    let b = beam(&s, flat(1, 0), 16);
    assert!(b.image.rgb.iter().flatten().all(|&c| c == 0.0));
    let mut s = Scene::new(camera(), 8, 8);
    let m = material(&mut s, DVec3::splat(0.5));
    let p = DVec3::new;
    // Degeneracy is scale-free: sides of 1e+-150 load (areas 1e+-300 are doubles); beyond
    // the range of f64 areas a polygon is dropped, counted as out of range (not as
    // degenerate). tests/scale.rs covers the renders at 1e-60..1e60.
    let tri = |z: f64, r: f64| [p(-r, -r, z), p(r, -r, z), p(0.0, r, z)];
    let huge = s.add_polygon(&tri(1e150, 1e150), m);
    let tiny = s.add_polygon(&tri(1e-150, 1e-150), m);
    assert!(huge.is_some() && tiny.is_some());
    let beyond = s.add_polygon(&tri(1e200, 1e200), m);
    let below = s.add_polygon(&tri(1e-170, 1e-170), m);
    assert!(beyond.is_none() && below.is_none());
    assert_eq!(
        (s.stats.out_of_range_faces, s.stats.degenerate_faces),
        (2, 0)
    );
    // A triangle of 1e-12 x 1e-12 at depth 3 (far below a pixel) is kept.
    let speck = s.add_polygon(
        &[p(0.0, 0.0, 3.0), p(1e-12, 0.0, 3.0), p(0.0, 1e-12, 3.0)],
        m,
    );
    assert!(speck.is_some());
    for shading in [Shading::Flat, Shading::Full] {
        let o = RenderOptions {
            shading,
            ..flat(4, 0)
        };
        let b = beam(&s, o, 16);
        assert!(
            b.image
                .rgb
                .iter()
                .flatten()
                .all(|c| (0.0..=1.0).contains(c))
        );
    }
}

/// The reference itself: a pixel-aligned square split into two triangles covers exactly
/// the pixels inside it, and a triangle behind another is hidden.
#[test]
fn reference_clipping_sanity() {
    let a = DVec3::splat(0.5);
    let b = DVec3::splat(0.25);
    let sq = |x0: f64, y0: f64, x1: f64, y1: f64, c: DVec3| {
        [
            (
                [DVec2::new(x0, y0), DVec2::new(x1, y0), DVec2::new(x1, y1)],
                c,
            ),
            (
                [DVec2::new(x0, y0), DVec2::new(x1, y1), DVec2::new(x0, y1)],
                c,
            ),
        ]
    };
    let mut tris = sq(0.5, 0.0, 1.0, 1.0, a).to_vec();
    tris.extend(sq(0.0, 0.0, 1.0, 1.0, b));
    let v = reference_pixel(&tris, 0, 0);
    assert!((v.x - (0.5 * 0.5 + 0.5 * 0.25)).abs() < 1e-15);
    assert_eq!(reference_pixel(&tris, 1, 0), DVec3::ZERO);
}

// ---------------------------------------------------------------------------------------
// Convergence of point rays to the beam image; no noise in the beam image.
// ---------------------------------------------------------------------------------------

fn cornell(size: u32) -> Scene {
    let mut s = default_scene().unwrap();
    s.width = size;
    s.height = size;
    s
}

/// Random triangles (interpenetrating, any orientation) in front of the camera.
fn soup(seed: u64, size: u32, count: usize) -> Scene {
    let mut s = Scene::new(camera(), size, size);
    let mut rng = Rng::new(seed, 5);
    for _ in 0..count {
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
        let albedo = random_albedo(&mut rng);
        let m = material(&mut s, albedo);
        s.add_polygon(&t, m);
    }
    s
}

fn assert_noise_free(scene: &Scene, name: &str) -> BeamRendered {
    let base = beam(scene, flat(1, 0), 16);
    let again = beam(scene, flat(1, 0), 16);
    assert_eq!(base, again, "{name}: two renders differ");
    for tile in [1, 5, 64] {
        let other = beam(scene, flat(1, 0), tile);
        let (d, at) = max_abs(&base.image, &other.image);
        assert!(d <= 1e-9, "{name}: tile {tile} differs by {d} at {at:?}");
    }
    base
}

fn assert_rays_converge(scene: &Scene, b: &BeamRendered, name: &str) {
    let e: Vec<f64> = [4, 64, 1024]
        .iter()
        .map(|&spp| rmse(&rays(scene, flat(spp, 3)), &b.image))
        .collect();
    assert!(
        e[2] < e[1] && e[1] < e[0],
        "{name}: RMSE at 4, 64, 1024 spp: {e:?}"
    );
    // Stratified sampling of edges: the error falls about as spp^-3/4; from 4 to 1024 spp
    // it must fall at least by 16 (spp^-1/2 would be the unstratified rate).
    assert!(e[2] < e[0] / 16.0, "{name}: RMSE at 4, 64, 1024 spp: {e:?}");
}

#[test]
fn flat_cornell_rays_converge_to_beam() {
    let scene = cornell(48);
    let b = assert_noise_free(&scene, "cornell");
    assert_eq!(b.stats.fallbacks, 0, "cornell flat: {:?}", b.stats);
    assert_rays_converge(&scene, &b, "cornell");
}

#[test]
fn flat_soup_rays_converge_to_beam() {
    let scene = soup(11, 32, 60);
    let b = assert_noise_free(&scene, "soup");
    assert!(b.stats.partitions > 50, "soup: {:?}", b.stats);
    assert_rays_converge(&scene, &b, "soup");
}

// ---------------------------------------------------------------------------------------
// Closed mesh: coverage exactly 1 inside the silhouette.
// ---------------------------------------------------------------------------------------

#[test]
fn closed_icosphere_interior_has_coverage_one() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/icosphere.toml");
    let mut scene = load_scene(&path).unwrap();
    scene.width = 48;
    scene.height = 48;
    // The sphere white, everything else black, nothing emits.
    for m in &mut scene.materials {
        m.albedo = if m.name == "sphere" {
            DVec3::ONE
        } else {
            DVec3::ZERO
        };
        m.emission = DVec3::ZERO;
    }
    let sphere: Vec<u32> = (0..scene.polygons.len() as u32)
        .filter(|&p| scene.materials[scene.polygons[p as usize].material as usize].name == "sphere")
        .collect();
    assert_eq!(sphere.len(), 320);
    // Centre and inscribed radius (nearest face plane) of the mesh.
    let mut centre = DVec3::ZERO;
    let mut n = 0.0;
    for &p in &sphere {
        for v in scene.polygon_positions(p) {
            centre += v;
            n += 1.0;
        }
    }
    centre /= n;
    let inscribed = sphere
        .iter()
        .map(|&p| {
            let pg = &scene.polygons[p as usize];
            let v = scene.polygon_positions(p).next().unwrap();
            (v - centre).dot(pg.normal.normalize()).abs()
        })
        .fold(f64::INFINITY, f64::min);
    assert!(inscribed > 0.9 && inscribed < 1.0, "{inscribed}");
    let b = beam(&scene, flat(1, 0), 16);
    let frame = CameraFrame::new(&scene.camera, scene.width, scene.height).unwrap();
    // A pixel is wholly inside the silhouette when its four corner rays meet the sphere of
    // radius 0.99 * inscribed (the pixel's pyramid and the ball are convex).
    let r = 0.99 * inscribed;
    let hits_ball = |x: f64, y: f64| {
        let ray = frame.primary_ray(x, y);
        let d = ray.dir.normalize();
        let oc = ray.origin - centre;
        let b = oc.dot(d);
        b * b - (oc.length_squared() - r * r) > 0.0 && b < 0.0
    };
    let mut inside = 0;
    for j in 0..scene.height {
        for i in 0..scene.width {
            let px = b.image.rgb[(j * scene.width + i) as usize];
            for c in px {
                assert!(
                    f64::from(c) <= 1.0 + 1e-9,
                    "pixel ({i}, {j}) = {c}: double coverage"
                );
            }
            let (x, y) = (f64::from(i), f64::from(j));
            if [(x, y), (x + 1.0, y), (x, y + 1.0), (x + 1.0, y + 1.0)]
                .iter()
                .all(|&(x, y)| hits_ball(x, y))
            {
                inside += 1;
                for c in px {
                    assert!(
                        (f64::from(c) - 1.0).abs() <= 1e-9,
                        "pixel ({i}, {j}) = {c}: coverage is not 1 inside the silhouette"
                    );
                }
            }
        }
    }
    assert!(inside > 100, "only {inside} interior pixels tested");
    assert!(b.stats.partitions > 50, "{:?}", b.stats);
}

// ---------------------------------------------------------------------------------------
// Stability cases against dense point rays.
// ---------------------------------------------------------------------------------------

const DENSE_SPP: u32 = 4096;

/// Beam against dense rays, pixel by pixel, with the Hoeffding bound for `lines` lines.
fn check_against_dense(scene: &Scene, lines: usize, name: &str) -> BeamRendered {
    let b = beam(scene, flat(1, 0), 16);
    let r = rays(scene, flat(DENSE_SPP, 1));
    let bound = ray_bound(DENSE_SPP, lines);
    let (d, at) = max_abs(&b.image, &r);
    assert!(
        d <= bound,
        "{name}: beam vs {DENSE_SPP}-spp rays: max abs {d} at {at:?} > bound {bound}"
    );
    assert_eq!(b.stats.fallbacks, 0, "{name}: {:?}", b.stats);
    b
}

fn stability_scene() -> (Scene, CameraFrame) {
    let s = Scene::new(camera(), 24, 24);
    let frame = CameraFrame::new(&s.camera, 24, 24).unwrap();
    (s, frame)
}

#[test]
fn stability_interpenetrating_triangles() {
    let (mut s, _) = stability_scene();
    let (a, b) = (
        material(&mut s, DVec3::new(0.9, 0.2, 0.1)),
        material(&mut s, DVec3::new(0.1, 0.3, 0.8)),
    );
    let p = DVec3::new;
    // Two triangles tilted opposite ways, crossing along a line near z = 5.
    s.add_polygon(
        &[p(-2.0, -1.5, 3.0), p(2.0, -1.5, 7.0), p(0.0, 2.0, 5.0)],
        a,
    );
    s.add_polygon(&[p(-2.0, 1.5, 7.0), p(2.0, 1.5, 3.0), p(0.2, -2.0, 5.0)], b);
    // 6 edges and 1 intersection line.
    check_against_dense(&s, 7, "interpenetrating");
}

#[test]
fn stability_edges_on_borders_and_vertices_on_corners() {
    let (mut s, frame) = stability_scene();
    let (a, b, c) = (
        material(&mut s, DVec3::splat(0.8)),
        material(&mut s, DVec3::new(0.2, 0.6, 0.4)),
        material(&mut s, DVec3::new(0.5, 0.1, 0.9)),
    );
    // Tilted triangles (each vertex at its own depth) whose projections have integer
    // corners and pixel-border edges; a quad behind them covering the image.
    let f = |x: f64, y: f64, d: f64| at_depth(&frame, DVec2::new(x, y), d);
    s.add_polygon(&[f(3.0, 3.0, 3.0), f(15.0, 3.0, 4.0), f(3.0, 17.0, 5.0)], a);
    s.add_polygon(
        &[f(15.0, 3.0, 3.5), f(21.0, 9.0, 3.0), f(15.0, 20.0, 4.5)],
        b,
    );
    s.add_polygon(
        &[
            f(-1.0, -1.0, 8.0),
            f(25.0, -1.0, 8.0),
            f(25.0, 12.0, 8.0),
            f(-1.0, 12.0, 8.0),
        ],
        c,
    );
    check_against_dense(&s, 10, "pixel borders");
}

#[test]
fn stability_triangle_crossing_camera_plane() {
    let (mut s, _) = stability_scene();
    let (a, b) = (
        material(&mut s, DVec3::new(0.9, 0.5, 0.1)),
        material(&mut s, DVec3::splat(0.3)),
    );
    let p = DVec3::new;
    // One vertex behind the eye (z < 0), two in front.
    s.add_polygon(
        &[p(-1.0, -1.0, -2.0), p(1.5, -0.5, 4.0), p(0.0, 1.5, 4.0)],
        a,
    );
    s.add_polygon(
        &[
            p(-4.0, -4.0, 6.0),
            p(4.0, -4.0, 6.0),
            p(4.0, 4.0, 6.0),
            p(-4.0, 4.0, 6.0),
        ],
        b,
    );
    // Another one with two vertices behind the eye.
    s.add_polygon(
        &[p(0.5, 0.5, -1.0), p(1.0, -0.2, -3.0), p(0.8, 0.9, 3.0)],
        a,
    );
    check_against_dense(&s, 10, "camera plane");
}

#[test]
fn stability_camera_inside_closed_box() {
    let mut s = Scene::new(
        Camera {
            eye: DVec3::new(0.3, 0.2, -0.4),
            target: DVec3::new(1.0, 0.5, 1.0),
            up: DVec3::Y,
            fov_y_deg: 100.0,
        },
        24,
        24,
    );
    let first = s.polygons.len();
    let m0 = material(&mut s, DVec3::splat(0.5));
    svazek::raytrace::test_scenes::add_box(
        &mut s,
        DVec3::splat(-1.0),
        DVec3::splat(1.5),
        m0,
        false,
    );
    assert_eq!(s.polygons.len() - first, 6);
    let mut rng = Rng::new(3, 3);
    for k in first..s.polygons.len() {
        let albedo = DVec3::splat(0.2 + 0.1 * (k - first) as f64) + 0.05 * rng.next_f64();
        let m = material(&mut s, albedo);
        s.polygons[k].material = m;
    }
    let b = check_against_dense(&s, 12 + 6, "inside box");
    // Closed around the eye: no background anywhere (every pixel at least the darkest wall).
    for (n, px) in b.image.rgb.iter().enumerate() {
        for c in px {
            assert!(
                f64::from(*c) >= 0.2 - 1e-9,
                "pixel {n}: {c} (background seen)"
            );
        }
    }
}

/// Random interpenetrating triangles around the eye: many cross the camera plane.
#[test]
fn stability_random_triangles_around_eye() {
    for seed in 0..3 {
        let (mut s, _) = stability_scene();
        let mut rng = Rng::new(seed, 5);
        let count = 12;
        for _ in 0..count {
            let c = DVec3::new(
                2.0 * rng.next_f64() - 1.0,
                2.0 * rng.next_f64() - 1.0,
                3.0 * rng.next_f64() - 1.0,
            );
            let mut v = || {
                c + DVec3::new(
                    3.0 * rng.next_f64() - 1.5,
                    3.0 * rng.next_f64() - 1.5,
                    3.0 * rng.next_f64() - 1.5,
                )
            };
            let t = [v(), v(), v()];
            let albedo = random_albedo(&mut rng);
            let m = material(&mut s, albedo);
            s.add_polygon(&t, m);
        }
        // 3 edges per triangle and at most one intersection line per pair.
        check_against_dense(&s, 3 * count + count * (count - 1) / 2, "around the eye");
    }
}

/// Triangles whose planes pass through the eye (seen edge-on: no area) in front of a wall.
#[test]
fn stability_edge_on_triangles() {
    let (mut s, frame) = stability_scene();
    let (a, b) = (
        material(&mut s, DVec3::splat(0.9)),
        material(&mut s, DVec3::splat(0.3)),
    );
    let f = |x: f64, y: f64, d: f64| at_depth(&frame, DVec2::new(x, y), d);
    // Each vertex on the film line x = 7.5 (a plane through the eye) or y = 12, at
    // different depths; one more on a pixel border line x = 16.
    s.add_polygon(&[f(7.5, 2.0, 2.0), f(7.5, 20.0, 3.0), f(7.5, 9.0, 5.0)], a);
    s.add_polygon(
        &[f(2.0, 12.0, 2.5), f(21.0, 12.0, 2.0), f(9.0, 12.0, 6.0)],
        a,
    );
    s.add_polygon(
        &[f(16.0, 1.0, 2.5), f(16.0, 22.0, 2.0), f(16.0, 5.0, 6.0)],
        a,
    );
    s.add_polygon(
        &[
            f(-1.0, -1.0, 7.0),
            f(25.0, -1.0, 7.0),
            f(25.0, 25.0, 7.0),
            f(-1.0, 25.0, 7.0),
        ],
        b,
    );
    let out = check_against_dense(&s, 4, "edge-on");
    // Edge-on triangles cover nothing: the wall everywhere.
    for px in &out.image.rgb {
        for c in px {
            assert!((f64::from(*c) - 0.3).abs() <= 1e-6, "{px:?}");
        }
    }
}

/// Two coplanar overlapping polygons: where both are seen, the lower polygon index wins
/// (the beam's tie rule; the point-ray renderer's choice between exactly tied hits depends
/// on rounding of each triangle's t, so the rule is tested directly against the exact
/// clipping reference with the lower index in front).
#[test]
fn coplanar_overlap_lower_index_wins() {
    for flip in [false, true] {
        let (mut s, frame) = stability_scene();
        let (ca, cb) = (DVec3::new(0.9, 0.4, 0.1), DVec3::new(0.1, 0.5, 0.9));
        let (a, b) = (material(&mut s, ca), material(&mut s, cb));
        let ta = [
            DVec2::new(2.0, 3.0),
            DVec2::new(17.3, 4.1),
            DVec2::new(6.5, 19.7),
        ];
        let tb = [
            DVec2::new(8.0, 2.0),
            DVec2::new(22.0, 12.0),
            DVec2::new(5.0, 15.0),
        ];
        let (first, second) = if flip {
            ((tb, cb, b), (ta, ca, a))
        } else {
            ((ta, ca, a), (tb, cb, b))
        };
        for (t, _, m) in [first, second] {
            let w: Vec<DVec3> = t.iter().map(|&f| at_depth(&frame, f, 4.0)).collect();
            s.add_polygon(&w, m).unwrap();
        }
        let tris = [(first.0, first.1), (second.0, second.1)];
        let out = beam(&s, flat(1, 0), 16);
        for j in 0..24 {
            for i in 0..24 {
                let want = reference_pixel(&tris, i, j);
                let got = out.image.rgb[(j * 24 + i) as usize];
                for k in 0..3 {
                    let d = (f64::from(got[k]) - want[k]).abs();
                    assert!(
                        d <= 1e-6,
                        "flip {flip}: pixel ({i}, {j}): {got:?} vs {want}"
                    );
                }
            }
        }
    }
}

/// Thousands of sub-pixel triangles: the fallback takes over there, and the image still
/// converges to dense point rays as the fallback's spp grows.
#[test]
fn subpixel_triangles_fall_back_and_converge() {
    let (mut s, frame) = stability_scene();
    let mut rng = Rng::new(9, 9);
    let back = material(&mut s, DVec3::splat(0.4));
    let mats: Vec<u32> = (0..8)
        .map(|_| {
            let a = random_albedo(&mut rng);
            material(&mut s, a)
        })
        .collect();
    // 70 x 70 cells of 0.1 pixel over film [8, 15]^2, one small triangle per cell
    // (reaching a little into the neighbour cells), at random depths.
    let cells = 70;
    for cy in 0..cells {
        for cx in 0..cells {
            let o = DVec2::new(8.0 + 0.1 * f64::from(cx), 8.0 + 0.1 * f64::from(cy));
            let mut v = || o + DVec2::new(0.14 * rng.next_f64(), 0.14 * rng.next_f64());
            let t = [v(), v(), v()];
            let d = 3.0 + rng.next_f64();
            let m = mats[(rng.next_u32() % 8) as usize];
            let w: Vec<DVec3> = t.iter().map(|&f| at_depth(&frame, f, d)).collect();
            s.add_polygon(&w, m);
        }
    }
    assert!(s.triangles.len() > 4000, "{}", s.triangles.len());
    let f = |x: f64, y: f64| at_depth(&frame, DVec2::new(x, y), 6.0);
    s.add_polygon(
        &[f(-1.0, -1.0), f(25.0, -1.0), f(25.0, 25.0), f(-1.0, 25.0)],
        back,
    );
    let reference = rays(&s, flat(DENSE_SPP, 1));
    let mut errors = Vec::new();
    for spp in [4, 64, 1024] {
        let b = beam(&s, flat(spp, 0), 16);
        // Every pixel wholly inside the dense block falls back; pixels far from it do not.
        for j in 9..14 {
            for i in 9..14 {
                assert_eq!(b.fallback[(j * 24 + i) as usize], 1.0, "pixel ({i}, {j})");
            }
        }
        for j in 0..24 {
            for i in 0..24 {
                if !(6..=16).contains(&i) || !(6..=16).contains(&j) {
                    assert_eq!(b.fallback[(j * 24 + i) as usize], 0.0, "pixel ({i}, {j})");
                }
            }
        }
        assert!(b.stats.fallbacks >= 25, "{:?}", b.stats);
        errors.push(rmse(&b.image, &reference));
    }
    assert!(
        errors[2] < errors[1] && errors[1] < errors[0],
        "RMSE at fallback spp 4, 64, 1024: {errors:?}"
    );
}

// ---------------------------------------------------------------------------------------
// Full shading and determinism.
// ---------------------------------------------------------------------------------------

fn full(spp: u32, seed: u64) -> RenderOptions {
    RenderOptions {
        spp,
        light_samples: 1,
        shading: Shading::Full,
        seed,
        ..RenderOptions::default()
    }
}

/// The beam's full-shading error is quadrature plus light sampling only (coverage is
/// exact): at equal samples per pixel it is at most the point-ray error, whose variance has
/// the same shading part plus the coverage part; and it falls as the samples grow.
#[test]
fn full_shading_cornell_within_point_ray_error() {
    let scene = cornell(24);
    let reference = rays(&scene, full(4096, 77));
    let mut beam_err = Vec::new();
    for spp in [4, 16, 64] {
        let b = beam(&scene, full(spp, 0), 16);
        assert_eq!(b.stats.fallbacks, 0, "{:?}", b.stats);
        let eb = rmse(&b.image, &reference);
        let er = rmse(&rays(&scene, full(spp, 0)), &reference);
        eprintln!("full shading spp {spp}: beam RMSE {eb:.5}, ray RMSE {er:.5}");
        assert!(eb <= er, "spp {spp}: beam RMSE {eb} > ray RMSE {er}");
        beam_err.push(eb);
    }
    // Light sampling is Monte Carlo over the quadrature points: the error falls about as
    // spp^-1/2 (a factor 2 per 4x samples; at least 1.5 asked). A coverage error would not
    // fall with spp and would stop this.
    assert!(
        beam_err[1] < beam_err[0] / 1.5 && beam_err[2] < beam_err[1] / 1.5,
        "beam RMSE at 4, 16, 64 spp: {beam_err:?}"
    );
}

/// Full shading under a point light has no sampling noise (shadow rays only), so the beam's
/// error is its quadrature error alone: a covered pixel uses the midpoint rule on the spp
/// cells (exactly spp shaded points), second order in the cell size h, so going from 2 x 2
/// to 8 x 8 cells divides the error by about 16 (at least 8 asked). Reference: the closed
/// form albedo / pi * I cos / r^2 integrated on 64 x 64 midpoint cells per pixel.
#[test]
fn full_shading_point_light_quadrature_converges() {
    let (mut s, frame) = stability_scene();
    let albedo = 0.6;
    let m = material(&mut s, DVec3::splat(albedo));
    let depth = 3.0;
    let f = |x: f64, y: f64| at_depth(&frame, DVec2::new(x, y), depth);
    // One triangle over the whole image (a quad's diagonal would be partitioned: a covered
    // square needs one facet containing it).
    s.add_polygon(&[f(-2.0, -2.0), f(60.0, -2.0), f(-2.0, 60.0)], m)
        .unwrap();
    let (light, intensity) = (DVec3::new(0.4, 0.3, 1.0), 2.0);
    s.add_point_light(light, DVec3::splat(intensity));
    let radiance = |fx: f64, fy: f64| {
        let x = at_depth(&frame, DVec2::new(fx, fy), depth);
        let d = light - x;
        let r2 = d.length_squared();
        let cos = d.z.abs() / r2.sqrt();
        albedo / std::f64::consts::PI * intensity * cos / r2
    };
    let cells = 64;
    let mut want = Vec::new();
    for j in 0..24 {
        for i in 0..24 {
            let mut sum = 0.0;
            for cy in 0..cells {
                for cx in 0..cells {
                    let h = 1.0 / f64::from(cells);
                    sum += radiance(
                        f64::from(i) + (f64::from(cx) + 0.5) * h,
                        f64::from(j) + (f64::from(cy) + 0.5) * h,
                    );
                }
            }
            want.push(sum / f64::from(cells * cells));
        }
    }
    let mut errs = Vec::new();
    for spp in [4, 64] {
        let b = beam(&s, full(spp, 0), 16);
        assert_eq!(b.stats.partitions, 0, "{:?}", b.stats);
        assert_eq!(
            b.stats.quad_points,
            u64::from(spp) * 24 * 24,
            "{:?}",
            b.stats
        );
        let mut worst: f64 = 0.0;
        for (px, w) in b.image.rgb.iter().zip(&want) {
            for c in px {
                worst = worst.max((f64::from(*c) - w).abs() / w);
            }
        }
        errs.push(worst);
    }
    eprintln!("point light quadrature: max relative error at 4, 64 spp: {errs:?}");
    assert!(errs[0] < 1e-2, "{errs:?}");
    // f32 output limits the second figure to ~1e-7 relative.
    assert!(errs[1] < (errs[0] / 8.0).max(1e-6), "{errs:?}");
}

fn assert_same_bits(a: &BeamRendered, b: &BeamRendered, name: &str) {
    let bits = |r: &BeamRendered| -> Vec<u32> {
        r.image
            .rgb
            .iter()
            .flatten()
            .chain(&r.image.depth)
            .chain(&r.fallback)
            .chain(&r.regions)
            .map(|v| v.to_bits())
            .collect()
    };
    assert!(bits(a) == bits(b), "{name}: 1 and 2 threads differ");
    assert_eq!(a.stats, b.stats, "{name}");
    assert_eq!(a.image.counts, b.image.counts, "{name}");
}

#[test]
fn one_and_two_threads_give_the_same_bits() {
    let scene = cornell(24);
    let ctx = RenderContext::new(&scene, full(4, 0)).unwrap();
    let one = render_with_threads(&ctx, 1, &no_progress).unwrap();
    let two = render_with_threads(&ctx, 2, &no_progress).unwrap();
    assert_same_bits(&one, &two, "cornell full");
    let scene = soup(4, 32, 80);
    let ctx = RenderContext::new(&scene, flat(4, 0)).unwrap();
    let one = render_with_threads(&ctx, 1, &no_progress).unwrap();
    let two = render_with_threads(&ctx, 2, &no_progress).unwrap();
    assert_same_bits(&one, &two, "soup flat");
}

/// A camera far from the scene compared with its depth differences: three nested squares
/// facing it 0.5 apart in depth (indices 0, 1, 2 from the back, so that a false "coplanar"
/// tie would show the back ones), their edges on pixel borders.
/// The eye 1e8 .. 1e14 away (relative depth differences down to 5e-15, some 20 ulps): beam,
/// cone and point-ray images show the front-most square. Before, the partition took inverse
/// depths within 1e-9 (relative) of each other for a coplanar tie and the lower index won:
/// from 1e9 on the beam and cone images showed the back squares (an independent review).
#[test]
fn far_camera_depth_differences_are_not_coplanar_ties() {
    let band = |x: f64| -> f64 {
        let x = x.abs();
        if x < 0.75 {
            0.9
        } else if x < 1.5 {
            0.5
        } else if x < 2.25 {
            0.2
        } else {
            0.0
        }
    };
    for e in 8..=14 {
        let d = 10f64.powi(e);
        // 24 pixels over 6 units: a pixel is 0.25 wide, pixel k spans -3 + [k, k + 1] / 4.
        let cam = Camera {
            eye: DVec3::new(0.0, d, 0.0),
            target: DVec3::ZERO,
            up: DVec3::Z,
            fov_y_deg: 2.0 * (3.0 / d).atan().to_degrees(),
        };
        let mut s = Scene::new(cam, 24, 24);
        for (r, y, a) in [(2.25, 0.0, 0.2), (1.5, 0.5, 0.5), (0.75, 1.0, 0.9)] {
            let m = material(&mut s, DVec3::splat(a));
            let sq = [
                DVec3::new(-r, y, -r),
                DVec3::new(r, y, -r),
                DVec3::new(r, y, r),
                DVec3::new(-r, y, r),
            ];
            s.add_polygon(&sq, m).unwrap();
        }
        for method in [Method::Beam, Method::Cone, Method::Ray] {
            let opts = RenderOptions {
                method,
                ..flat(1, 0)
            };
            let img = svazek::render(&RenderContext::new(&s, opts).unwrap(), &no_progress);
            assert_finite(&img);
            for j in 0..24u32 {
                for i in 0..24u32 {
                    let c = |k: u32| -3.0 + (f64::from(k) + 0.5) / 4.0;
                    let (x, z) = (c(i), c(j));
                    // the nested squares' value: the innermost square containing the centre
                    let want = band(x).min(band(z));
                    // only pixels whose centre is at least 1.5 pixels from every edge: the
                    // cone's disk filter reaches into the neighbouring pixels, and the edges'
                    // projections round by some ulps of the eye's distance (1e-5 pixels at
                    // 1e11), slivers along the pixel borders that are not the point here
                    let near_edge = [x, z].iter().any(|v| {
                        [0.75, 1.5, 2.25]
                            .iter()
                            .any(|e| (v.abs() - e).abs() < 0.375)
                    });
                    if near_edge {
                        continue;
                    }
                    let got = f64::from(img.rgb[(j * 24 + i) as usize][0]);
                    assert!(
                        (got - want).abs() <= 1e-6,
                        "{method:?}, eye 1e{e} away: pixel ({i}, {j}) {got}, want {want}"
                    );
                }
            }
        }
    }
}

/// A camera at the origin looking along +z (fov 30 degrees), for the slanted-plane tests.
fn facing_z() -> Camera {
    Camera {
        eye: DVec3::ZERO,
        target: DVec3::Z,
        up: DVec3::Y,
        fov_y_deg: 30.0,
    }
}

/// The two triangles of a slanted quad are one coplanar group: each triangle's plane comes
/// from its own Newell normal and differs from the other's in the last bits, so they did not
/// group, and the quadtree split down to the pixels along their diagonal and partitioned them
/// (right values, wasted work). Their planes agree within their rounding bounds and now take
/// one plane (`beamtrace::one_plane_per_polygon`): a slanted quad filling the view is filled
/// without a single pixel partition, and the image is its albedo everywhere. (On the Cornell
/// box at 256 x 256, whose blocks' faces are slanted, partitions fell from 4479 to 3003, and
/// the flat image stayed bit-identical.)
#[test]
fn a_slanted_quads_triangles_fill_squares_their_diagonal_crosses() {
    let mut s = Scene::new(facing_z(), 32, 32);
    let m = material(&mut s, DVec3::splat(0.6));
    let z = |x: f64, y: f64| 3.0 + 0.37 * x - 0.23 * y;
    let quad: Vec<DVec3> = [(-3.0, -3.0), (3.1, -2.9), (2.9, 3.2), (-3.05, 3.0)]
        .iter()
        .map(|&(x, y)| DVec3::new(x, y, z(x, y)))
        .collect();
    s.add_polygon(&quad, m).unwrap();
    assert_eq!(s.triangles.len(), 2);
    let planes: Vec<DVec3> = (0..2)
        .map(|t| {
            let [a, b, c] = s.triangle_positions(t);
            (b - a).cross(c - a).normalize()
        })
        .collect();
    assert!(
        planes[0] != planes[1],
        "the test needs triangles whose planes round apart"
    );
    let ctx = RenderContext::new(&s, flat(4, 0)).unwrap();
    let b = render_with(&ctx, &BeamParams::default(), &no_progress);
    assert_eq!(b.stats.partitions, 0, "{:?}", b.stats);
    for (k, px) in b.image.rgb.iter().enumerate() {
        assert!((px[0] - 0.6).abs() <= 1e-6, "pixel {k}: {px:?}");
    }
}

/// A polygon's reference plane is its best-determined facet, not its first: a pentagon with
/// two vertices 1e-7 apart (a sliver triangle whose Newell normal, and so its plane, is
/// poorly determined) 1e-9 in front of a larger slanted quad. When the sliver, the first
/// facet of the polygon in its tile, lent its plane to the others (an independent review of
/// `one_plane_per_polygon`), their rounding bounds grew to its error, the quad behind tied
/// with the pentagon and, with the lower id, showed through a band of tiles (flat image RMSE
/// 0.35 against point rays; 0.004 before). Flat shading, beam against 64-spp point rays.
#[test]
fn a_slivers_plane_does_not_widen_its_polygons_depth_ties() {
    let mut s = Scene::new(facing_z(), 32, 32);
    let red = material(&mut s, DVec3::new(1.0, 0.0, 0.0));
    let blue = material(&mut s, DVec3::new(0.0, 0.0, 1.0));
    let z = |x: f64, y: f64| 3.0 + 0.37 * x - 0.23 * y;
    let at = |x: f64, y: f64, dz: f64| DVec3::new(x, y, z(x, y) + dz);
    let back = [(-2.0, -2.0), (2.0, -2.0), (2.0, 2.0), (-2.0, 2.0)].map(|(x, y)| at(x, y, 1e-9));
    s.add_polygon(&back, red).unwrap();
    let front = [
        (0.6 - 1e-7, 0.6 + 1e-7),
        (-0.6, 0.6),
        (-0.6, -0.6),
        (0.6, -0.6),
        (0.6, 0.6),
    ]
    .map(|(x, y)| at(x, y, 0.0));
    s.add_polygon(&front, blue).unwrap();
    let beam = render_with(
        &RenderContext::new(&s, flat(4, 0)).unwrap(),
        &BeamParams::default(),
        &no_progress,
    );
    let rays = ray_render(&RenderContext::new(&s, flat(64, 0)).unwrap(), &no_progress);
    let e = rmse(&beam.image, &rays);
    assert!(e < 0.02, "beam against rays: RMSE {e}");
}
