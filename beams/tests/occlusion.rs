//! Exact soft shadows (`beams::occlusion`) against closed forms: a square light at height H
//! over a receiver plane y = 0, a square occluder parallel to both and centred between them.
//!
//! Reference: from a receiver point p the occluder's central projection onto the light's plane
//! is again an axis-aligned square, so the visible light is the light rectangle minus one
//! rectangle (their intersection), and its cosine-weighted solid angle is the light's minus
//! that rectangle's, each from the point-to-rectangle closed forms written below (not from
//! Lambert's edge sum that the library uses).

use beams::occlusion::{Occlusion, OcclusionMethod, OcclusionPath, visible_light};
use glam::DVec3;
use proptest::prelude::*;
use std::f64::consts::PI;

/// Light height, light half side, occluder height and half side.
const H: f64 = 2.0;
const A: f64 = 0.5;
const HO: f64 = 1.0;
const B: f64 = 0.25;

/// A square in the plane y = `y`, centred on the y axis at (cx, cz), wound so that its normal
/// points down (-y): the light's emitting side faces the receiver.
fn square(cx: f64, cz: f64, y: f64, h: f64) -> Vec<DVec3> {
    vec![
        DVec3::new(cx - h, y, cz - h),
        DVec3::new(cx - h, y, cz + h),
        DVec3::new(cx + h, y, cz + h),
        DVec3::new(cx + h, y, cz - h),
    ]
}

/// An axis-aligned rectangle [x0, x1] x [z0, z1] in the light's plane (empty when x0 >= x1
/// or z0 >= z1).
#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: f64,
    x1: f64,
    z0: f64,
    z1: f64,
}

impl Rect {
    fn area(&self) -> f64 {
        (self.x1 - self.x0).max(0.0) * (self.z1 - self.z0).max(0.0)
    }
    fn intersect(&self, o: &Rect) -> Rect {
        Rect {
            x0: self.x0.max(o.x0),
            x1: self.x1.min(o.x1),
            z0: self.z0.max(o.z0),
            z1: self.z1.min(o.z1),
        }
    }
    fn empty(&self) -> bool {
        !(self.x0 < self.x1 && self.z0 < self.z1)
    }
    fn shifted(&self, dx: f64, dz: f64) -> Rect {
        Rect {
            x0: self.x0 + dx,
            x1: self.x1 + dx,
            z0: self.z0 + dz,
            z1: self.z1 + dz,
        }
    }
}

/// Catalogue form factor from a differential area to a parallel rectangle a x b at height c
/// with one corner straight above it.
fn corner_ff(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// Signed corner term: odd in x and in z, so rectangles anywhere decompose into four corners.
fn corner_signed(x: f64, z: f64, c: f64) -> f64 {
    if x == 0.0 || z == 0.0 {
        return 0.0;
    }
    x.signum() * z.signum() * corner_ff(x.abs(), z.abs(), c)
}

/// Integral over the rectangle (relative to the receiver, at height c) of c^2 / r^4: the
/// cos-weighted solid angle seen by a receiver facing +y.
fn int_parallel(r: &Rect, c: f64) -> f64 {
    if r.empty() {
        return 0.0;
    }
    PI * (corner_signed(r.x1, r.z1, c)
        - corner_signed(r.x0, r.z1, c)
        - corner_signed(r.x1, r.z0, c)
        + corner_signed(r.x0, r.z0, c))
}

/// Integral over the rectangle of c x / r^4 (the x part of the vector irradiance):
/// integrating x / (x^2 + k^2)^2 in x gives -1 / (2 (x^2 + k^2)), and then
/// the integral of 1 / (A^2 + z^2) in z is atan(z / A) / A.
fn int_x(r: &Rect, c: f64) -> f64 {
    if r.empty() {
        return 0.0;
    }
    let g = |x: f64| {
        let a = (x * x + c * c).sqrt();
        ((r.z1 / a).atan() - (r.z0 / a).atan()) / a
    };
    0.5 * c * (g(r.x0) - g(r.x1))
}

/// Cos-weighted solid angle of rectangle `r` (world x, z) at height H seen from (px, 0, pz)
/// with normal (nx, ny, 0); valid when the whole rectangle is above the receiver's horizon.
fn rect_integral(r: &Rect, px: f64, pz: f64, nx: f64, ny: f64) -> f64 {
    let rel = r.shifted(-px, -pz);
    ny * int_parallel(&rel, H) + nx * int_x(&rel, H)
}

/// The light, and the occluder's shadow on the light's plane as seen from (px, 0, pz).
fn light_rect() -> Rect {
    Rect {
        x0: -A,
        x1: A,
        z0: -A,
        z1: A,
    }
}

fn shadow_rect(px: f64, pz: f64, b: f64) -> Rect {
    // o -> p + (o - p) H / HO for occluder points o.
    let s = H / HO;
    let (cx, cz) = (px + (0.0 - px) * s, pz + (0.0 - pz) * s);
    Rect {
        x0: cx - b * s,
        x1: cx + b * s,
        z0: cz - b * s,
        z1: cz + b * s,
    }
}

/// (fraction, cos integral) from the closed forms; the receiver's horizon x >= xc (in the
/// light's plane) is applied to the light first.
fn reference(px: f64, pz: f64, nx: f64, ny: f64, b: f64) -> (f64, f64) {
    let mut lit = light_rect();
    if nx != 0.0 {
        // n . (x - px, H, z - pz) >= 0  <=>  x >= px - ny H / nx   (nx > 0 here)
        assert!(nx > 0.0);
        lit.x0 = lit.x0.max(px - ny * H / nx);
    }
    let hidden = lit.intersect(&shadow_rect(px, pz, b));
    let area = lit.area() - if hidden.empty() { 0.0 } else { hidden.area() };
    let cos = rect_integral(&lit, px, pz, nx, ny) - rect_integral(&hidden, px, pz, nx, ny);
    (area / light_rect().area(), cos)
}

fn exact(px: f64, pz: f64, n: DVec3, b: f64) -> (f64, f64, OcclusionPath) {
    let light = square(0.0, 0.0, H, A);
    let occ = square(0.0, 0.0, HO, b);
    let p = DVec3::new(px, 0.0, pz);
    let v = visible_light(p, n, &light, [&occ]).unwrap();
    // The partition path (the reference of the boundary path) gives the same answer.
    let w = Occlusion::with_method(OcclusionMethod::Partition)
        .visible_light(p, n, &light, [&occ])
        .unwrap()
        .clone();
    assert!(
        (v.fraction - w.fraction).abs() <= 1e-10
            && (v.cos_integral - w.cos_integral).abs() <= 1e-10,
        "boundary {v:?} vs partition {w:?}"
    );
    (v.fraction, v.cos_integral, v.path)
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) || (a - b).abs() < 1e-300
}

#[test]
fn closed_form_reference_is_self_consistent() {
    // The two closed forms agree with each other's limits: an unoccluded point right under
    // the light sees the light's parallel form factor; the x part vanishes by symmetry.
    let r = light_rect();
    assert!(int_x(&r, H).abs() < 1e-15);
    let f = 4.0 * corner_ff(A, A, H) * PI;
    assert!((int_parallel(&r, H) - f).abs() < 1e-15);
    // A midpoint-rule check of int_x on a shifted rectangle (independent of both formulas).
    let s = r.shifted(0.7, 0.2);
    let m = 400;
    let mut acc = 0.0;
    for i in 0..m {
        for j in 0..m {
            let x = s.x0 + (i as f64 + 0.5) / m as f64 * (s.x1 - s.x0);
            let z = s.z0 + (j as f64 + 0.5) / m as f64 * (s.z1 - s.z0);
            let r2 = x * x + z * z + H * H;
            acc += H * x / (r2 * r2);
        }
    }
    acc *= s.area() / (m * m) as f64;
    assert!((acc - int_x(&s, H)).abs() < 1e-6 * acc.abs(), "{acc}");
}

#[test]
fn parallel_receiver_matches_closed_form() {
    // Umbra, penumbra and lit points on a grid of the receiver plane.
    let mut kinds = [0usize; 3];
    for i in -12..=12 {
        for j in -12..=12 {
            let (px, pz) = (i as f64 * 0.137, j as f64 * 0.091);
            let (fr, cos, path) = exact(px, pz, DVec3::Y, B);
            let (fr_ref, cos_ref) = reference(px, pz, 0.0, 1.0, B);
            assert!(
                close(fr, fr_ref, 1e-9),
                "fraction at ({px}, {pz}): {fr} vs {fr_ref}"
            );
            assert!(
                close(cos, cos_ref, 1e-9),
                "irradiance at ({px}, {pz}): {cos} vs {cos_ref}"
            );
            kinds[if fr_ref == 0.0 {
                0
            } else if fr_ref < 1.0 {
                1
            } else {
                2
            }] += 1;
            if fr_ref == 1.0 {
                // Shadow wholly beside the light: the exact answer is the unoccluded one.
                assert!(path != OcclusionPath::NoLight);
            }
        }
    }
    assert!(
        kinds.iter().all(|&k| k > 0),
        "umbra/penumbra/lit: {kinds:?}"
    );
}

#[test]
fn umbra_is_exactly_zero() {
    // A bigger occluder: its shadow covers the light from every point near the axis.
    for &(px, pz) in &[(0.0, 0.0), (0.05, -0.03), (-0.1, 0.1)] {
        let (fr, cos, path) = exact(px, pz, DVec3::Y, 0.4);
        assert_eq!((fr, cos), (0.0, 0.0), "at ({px}, {pz})");
        assert_eq!(path, OcclusionPath::Boundary);
    }
    // The occluder of the closed-form test at p = 0 casts exactly the light's outline.
    let (fr, cos, _) = exact(0.0, 0.0, DVec3::Y, B);
    assert!(fr.abs() < 1e-12 && cos.abs() < 1e-12, "{fr} {cos}");
}

#[test]
fn no_occluder_is_the_whole_light() {
    let light = square(0.0, 0.0, H, A);
    let none: [Vec<DVec3>; 0] = [];
    for &(px, pz) in &[(0.0, 0.0), (0.3, 0.9), (-2.0, 1.0)] {
        let v = visible_light(DVec3::new(px, 0.0, pz), DVec3::Y, &light, none.clone()).unwrap();
        let (_, want) = reference(px, pz, 0.0, 1.0, 0.0);
        assert_eq!(v.fraction, 1.0);
        assert_eq!(v.path, OcclusionPath::Unoccluded);
        assert!(
            close(v.cos_integral, want, 1e-12),
            "{} vs {want}",
            v.cos_integral
        );
    }
    // An occluder beside the beam, or beyond the light, or behind the receiver, is no
    // occluder at all.
    let p = DVec3::new(0.1, 0.0, 0.0);
    let beside = square(3.0, 0.0, HO, B);
    let beyond = square(0.0, 0.0, H + 1.0, 2.0);
    let behind = square(0.0, 0.0, -1.0, 2.0);
    let v = visible_light(p, DVec3::Y, &light, [&beside, &beyond, &behind]).unwrap();
    assert_eq!(v.path, OcclusionPath::Unoccluded);
    assert_eq!(v.fraction, 1.0);
}

#[test]
fn tangent_plane_cutting_the_light() {
    // Normal tilted about z by 60 degrees from +y: the horizon cuts the light at
    // x = px - H cot(60) (inside the light for these points).
    let th = 60f64.to_radians();
    let (nx, ny) = (th.sin(), th.cos());
    let n = DVec3::new(nx, ny, 0.0);
    let mut cut = 0;
    for i in -6..=6 {
        for j in -4..=4 {
            let (px, pz) = (0.4 + i as f64 * 0.09, j as f64 * 0.11);
            let xc = px - ny * H / nx;
            if xc > -A && xc < A {
                cut += 1;
            }
            for b in [0.0, B] {
                let (fr, cos, _) = exact(px, pz, n, b);
                let (fr_ref, cos_ref) = reference(px, pz, nx, ny, b);
                assert!(
                    close(fr, fr_ref, 1e-9),
                    "({px}, {pz}) b {b}: {fr} vs {fr_ref}"
                );
                assert!(
                    close(cos, cos_ref, 1e-9),
                    "({px}, {pz}) b {b}: {cos} vs {cos_ref}"
                );
            }
        }
    }
    assert!(cut > 10, "the horizon cut the light at {cut} points");
}

#[test]
fn continuity_across_the_penumbra() {
    // Along z = 0.03, x from -1.6 to 1.6 (umbra at the centre, penumbrae, lit beyond): the
    // exact irradiance is continuous and piecewise smooth, so no step may exceed three times
    // the larger of its neighbouring steps (a jump would stand out against its neighbours),
    // plus the rounding floor.
    let mut occ = Occlusion::new();
    let light = square(0.0, 0.0, H, A);
    let blocker = square(0.0, 0.0, HO, 0.3);
    let m = 3201;
    let mut e = Vec::with_capacity(m);
    for k in 0..m {
        let x = -1.6 + 3.2 * k as f64 / (m - 1) as f64;
        let v = occ
            .visible_light(DVec3::new(x, 0.0, 0.03), DVec3::Y, &light, [&blocker])
            .unwrap();
        assert!(v.cos_integral.is_finite() && v.fraction.is_finite());
        e.push(v.cos_integral);
    }
    assert!(
        e[m / 2] < 1e-12 && e[0] > 0.0,
        "umbra at the centre, light at the ends"
    );
    let d: Vec<f64> = e.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    for k in 1..d.len() - 1 {
        let allowed = 3.0 * d[k - 1].max(d[k + 1]) + 1e-13;
        assert!(
            d[k] <= allowed,
            "jump at step {k}: {} vs neighbours {} {}",
            d[k],
            d[k - 1],
            d[k + 1]
        );
    }
}

#[test]
fn boundaries_corners_and_touching_occluders_give_finite_values() {
    let light = square(0.0, 0.0, H, A);
    // Points where the shadow's edges or corners fall exactly on the light's edges/corners.
    let special = [
        (1.0, 0.0),
        (-1.0, 0.0),
        (1.0, 1.0),
        (-1.0, 1.0),
        (0.0, 1.0),
        (0.5, 0.5),
        (0.5, 0.0),
        (1.0, -1.0),
    ];
    for &(px, pz) in &special {
        let (fr, cos, _) = exact(px, pz, DVec3::Y, B);
        let (fr_ref, cos_ref) = reference(px, pz, 0.0, 1.0, B);
        assert!(
            close(fr, fr_ref, 1e-9) && close(cos, cos_ref, 1e-9),
            "({px}, {pz})"
        );
    }
    // Occluders touching the receiver point: a wall through p (seen edge-on), a quad lying in
    // the receiver's plane, and a block standing on the receiver plane with p on the bottom
    // edge of its -x face.
    let p = DVec3::new(0.2, 0.0, 0.1);
    let wall = vec![
        DVec3::new(0.2, 0.0, -1.0),
        DVec3::new(0.2, 0.0, 1.0),
        DVec3::new(0.2, 1.5, 1.0),
        DVec3::new(0.2, 1.5, -1.0),
    ];
    let floor = square(0.2, 0.1, 0.0, 1.0);
    let (lo, hi) = (DVec3::new(0.2, 0.0, -0.3), DVec3::new(0.6, 1.2, 0.5));
    let c = |x: bool, y: bool, z: bool| {
        DVec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let (f, t) = (false, true);
    let block = [
        vec![c(t, f, f), c(t, t, f), c(t, t, t), c(t, f, t)],
        vec![c(f, f, f), c(f, f, t), c(f, t, t), c(f, t, f)],
        vec![c(f, t, f), c(f, t, t), c(t, t, t), c(t, t, f)],
        vec![c(f, f, t), c(t, f, t), c(t, t, t), c(f, t, t)],
        vec![c(f, f, f), c(f, t, f), c(t, t, f), c(t, f, f)],
    ];
    let (_, full) = reference(p.x, p.z, 0.0, 1.0, 0.0);
    for occ in [&wall, &floor] {
        let v = visible_light(p, DVec3::Y, &light, [occ]).unwrap();
        // Neither can block a ray leaving p upwards: the exact unoccluded answer.
        assert!(
            close(v.cos_integral, full, 1e-12),
            "{} {full}",
            v.cos_integral
        );
        assert_eq!(v.fraction, 1.0);
    }
    // Every ray from p towards x > 0.2 enters the block at once; rays towards x < 0.2 miss
    // it: the visible light is the rectangle x < 0.2.
    let v = visible_light(p, DVec3::Y, &light, block.iter()).unwrap();
    let lit = Rect {
        x1: 0.2,
        ..light_rect()
    };
    let want = rect_integral(&lit, p.x, p.z, 0.0, 1.0);
    assert!(
        close(v.cos_integral, want, 1e-9),
        "{} vs {want}",
        v.cos_integral
    );
    assert!(close(v.fraction, lit.area() / light_rect().area(), 1e-9));
}

/// Random triangles between a receiver point and a light (a quad, tilted), many overlapping,
/// some sharing edges (quads split in two) or repeated: the boundary path and the partition
/// path agree on the visible fraction and the cosine integral.
fn random_scene(seed: u64) -> (DVec3, DVec3, Vec<DVec3>, Vec<[DVec3; 3]>) {
    let mut z = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let mut r = move || {
        // xorshift64*
        z ^= z >> 12;
        z ^= z << 25;
        z ^= z >> 27;
        (z.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    };
    let tilt = 0.3 * (r() - 0.5);
    let light = vec![
        DVec3::new(-0.5, 2.0 - tilt, -0.5),
        DVec3::new(-0.5, 2.0 - tilt, 0.5),
        DVec3::new(0.5, 2.0 + tilt, 0.5),
        DVec3::new(0.5, 2.0 + tilt, -0.5),
    ];
    let p = DVec3::new(2.0 * r() - 1.0, 0.0, 2.0 * r() - 1.0);
    let n = DVec3::new(0.6 * (r() - 0.5), 1.0, 0.6 * (r() - 0.5)).normalize();
    let mut tris = Vec::new();
    let k = 1 + (r() * 12.0) as usize;
    for _ in 0..k {
        // a point on a segment from p to the light, and a small triangle or quad around it
        let q = DVec3::new(r() - 0.5, 2.0, r() - 0.5);
        let c = p + (0.2 + 0.7 * r()) * (q - p);
        let s = 0.05 + 0.4 * r();
        let a = c + DVec3::new(s * (r() - 0.5), 0.2 * s * (r() - 0.5), s * (r() - 0.5));
        let b = c + DVec3::new(s * (r() - 0.5), 0.2 * s * (r() - 0.5), s * (r() - 0.5));
        let d = c + DVec3::new(s * (r() - 0.5), 0.2 * s * (r() - 0.5), s * (r() - 0.5));
        tris.push([a, b, d]);
        match (r() * 4.0) as u32 {
            // the other half of a quad: shares the edge a-d
            0 => tris.push([a, d, d + (a - b)]),
            // the same triangle again
            1 => tris.push([a, b, d]),
            _ => {}
        }
    }
    (p, n, light, tris)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn boundary_path_agrees_with_partition(seed in any::<u64>()) {
        let (p, n, light, tris) = random_scene(seed);
        let mut fast = Occlusion::new();
        let mut slow = Occlusion::with_method(OcclusionMethod::Partition);
        let v = fast.visible_light(p, n, &light, tris.iter()).unwrap().clone();
        let w = slow.visible_light(p, n, &light, tris.iter()).unwrap().clone();
        prop_assert!((v.fraction - w.fraction).abs() <= 1e-9, "{:?} {:?}", v, w);
        prop_assert!((v.cos_integral - w.cos_integral).abs() <= 1e-9 * w.cos_integral.max(1e-3),
            "{} {}", v.cos_integral, w.cos_integral);
        prop_assert!(v.fraction.is_finite() && v.cos_integral.is_finite());
    }
}

/// Most random scenes take the boundary path (not the fallback) with a partly visible light,
/// so the comparison above really tests it.
#[test]
fn boundary_path_is_taken() {
    let mut fast = Occlusion::new();
    let (mut boundary, mut other, mut partial) = (0, 0, 0);
    for seed in 0..300 {
        let (p, n, light, tris) = random_scene(seed);
        let v = fast.visible_light(p, n, &light, tris.iter()).unwrap();
        match v.path {
            OcclusionPath::Boundary => boundary += 1,
            OcclusionPath::Partitioned => other += 1,
            _ => {}
        }
        if v.fraction > 0.0 && v.fraction < 0.99 {
            partial += 1;
        }
    }
    assert!(
        boundary > 200 && other <= boundary / 50,
        "{boundary} {other}"
    );
    assert!(partial > 150, "{partial}");
}

/// Triangles with vertices on a coarse grid over the unit square (shared vertices, collinear
/// and coincident edges, pencils of edges through grid points, edges on the square's border),
/// clipped to the square: the boundary's area equals the partition's uncovered area (a
/// reference built by spade's triangulation, not by edge sums) whenever the boundary path
/// answers, and it answers for most inputs.
fn grid_case(seed: u64, scale: f64, offset: f64) -> (Vec<glam::DVec2>, Vec<Vec<glam::DVec2>>) {
    use glam::DVec2;
    let mut z = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let mut r = move |k: u64| {
        z ^= z >> 12;
        z ^= z << 25;
        z ^= z >> 27;
        (z.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) % k
    };
    let g = |i: u64| offset + scale * (i as f64 - 1.0) / 6.0; // grid -1/6 .. 7/6 of the square
    let mask = vec![
        DVec2::new(offset, offset),
        DVec2::new(offset + scale, offset),
        DVec2::new(offset + scale, offset + scale),
        DVec2::new(offset, offset + scale),
    ];
    let mut occ = Vec::new();
    for _ in 0..1 + r(10) {
        let t: Vec<DVec2> = (0..3).map(|_| DVec2::new(g(r(9)), g(r(9)))).collect();
        let mut t = t;
        beams::poly::make_ccw(&mut t);
        if beams::poly::signed_area(&t) <= 0.0 {
            continue;
        }
        let c = beams::poly::clip_convex(&t, &mask);
        if c.len() >= 3 && beams::poly::signed_area(&c) > 1e-12 * scale * scale {
            occ.push(c);
        }
    }
    (mask, occ)
}

fn grid_check(scale: f64, offset: f64, cases: u64) {
    use beams::boundary::Boundary;
    use beams::partition::Partitioner;
    let mut part = Partitioner::default();
    let (mut answered, mut total) = (0, 0);
    for seed in 0..cases {
        let (mask, occ) = grid_case(seed, scale, offset);
        if occ.is_empty() {
            continue;
        }
        total += 1;
        let facets: Vec<beams::Facet> = occ
            .iter()
            .map(|v| beams::Facet {
                id: 0,
                verts: v.clone(),
                inv_depth: DVec3::new(0.0, 0.0, 1.0),
                inv_depth_err: DVec3::ZERO,
            })
            .collect();
        let want = match part.partition(&mask, &facets) {
            Ok(p) => p
                .regions
                .iter()
                .find(|r| r.id.is_none())
                .map_or(0.0, |r| r.area),
            Err(_) => continue,
        };
        let mut b = Boundary::new();
        b.push_polygon(&mask).unwrap();
        let pushed = occ.iter().all(|o| b.push_polygon(o).is_ok());
        if pushed && b.build(1e-10 * scale).is_ok() {
            answered += 1;
            let got = b.area();
            // Both merge points within 1e-10 of the scale; coordinates far from the origin
            // carry a rounding of eps * |offset| each, which moves an area by about that
            // times the perimeter per edge (tens of edges): a bound of 100 eps |offset| s.
            let bound =
                1e-9 * scale * scale + 100.0 * f64::EPSILON * (offset.abs() + scale) * scale;
            assert!(
                (got - want).abs() <= bound,
                "seed {seed}: boundary {got} vs partition {want}"
            );
            assert!(got.is_finite());
        }
    }
    assert!(answered * 10 >= total * 9, "{answered} of {total}");
}

#[test]
fn boundary_on_grid_coordinates_agrees_with_partition() {
    grid_check(1.0, 0.0, 1500);
}

#[test]
fn boundary_far_from_origin_and_tiny_agrees_with_partition() {
    grid_check(1.0, 1e6, 500);
    grid_check(1e-6, 0.0, 500);
    grid_check(1e-6, 3.0, 500);
}

/// Sliver occluders: a rectangle at height HO, 1.5 long (across the whole light's shadow) and
/// `w` wide, for w = 1e-3 .. 1e-9, at several offsets: its shadow on the light's plane is
/// again a rectangle, so the closed forms give the answer. The sliver's own share of the
/// light is about w relative; the answer must be right to 1e-12 of the light's, so the
/// sliver is not lost (nor thickened) at any width.
#[test]
fn sliver_occluders_match_the_closed_form() {
    let light = square(0.0, 0.0, H, A);
    let s = H / HO;
    for (k, w) in [1e-3, 1e-5, 1e-7, 1e-9].into_iter().enumerate() {
        for (px, pz, cx) in [(0.0, 0.0, 0.0), (0.2, -0.1, 0.1), (-0.3, 0.25, -0.05)] {
            let (bx, bz) = (0.5 * w, 0.75);
            let occ = vec![
                DVec3::new(cx - bx, HO, -bz),
                DVec3::new(cx - bx, HO, bz),
                DVec3::new(cx + bx, HO, bz),
                DVec3::new(cx + bx, HO, -bz),
            ];
            let p = DVec3::new(px, 0.0, pz);
            let v = visible_light(p, DVec3::Y, &light, [&occ]).unwrap();
            // o -> p + (o - p) H / HO.
            let shadow = Rect {
                x0: px + (cx - bx - px) * s,
                x1: px + (cx + bx - px) * s,
                z0: pz + (-bz - pz) * s,
                z1: pz + (bz - pz) * s,
            };
            let lit = light_rect();
            let hidden = lit.intersect(&shadow);
            let full = rect_integral(&lit, px, pz, 0.0, 1.0);
            let want = full - rect_integral(&hidden, px, pz, 0.0, 1.0);
            assert!(
                full - want > 0.1 * w * full,
                "width {w}: the sliver should hide about w of the light"
            );
            assert!(
                (v.cos_integral - want).abs() <= 1e-12 * full,
                "width {w} ({k}), p ({px}, {pz}): {} vs {want} (full {full})",
                v.cos_integral
            );
        }
    }
}

/// Many tiny occluders (sub-pixel as a camera would see them): (1) the occluder square of
/// half side B = 0.25 tessellated into 40 x 40 cells of two triangles (3200 triangles,
/// alternating diagonals); (2) 40 x 40 separate squares of side 1e-3, 1e-4 and 1e-6 on the
/// same grid (1600 squares). Closed forms: (1) the one square's (`reference`); (2) the light
/// minus the squares' shadows on it, which are disjoint rectangles (the rectangle integrals
/// below). Fraction and cosine integral within 1e-12 of the light's (and for the 1e-6 squares,
/// whose shadows are each 4e-12 of the light, within 1e-3 of what they hide); always on the
/// boundary path, never NaN.
#[test]
fn many_tiny_occluders_match_the_closed_form() {
    let light = square(0.0, 0.0, H, A);
    let n = 40u32;
    let step = 2.0 * B / f64::from(n);
    let at = |i: u32| -B + step * f64::from(i);
    let p3 = |x: f64, z: f64| DVec3::new(x, HO, z);
    let mut tess: Vec<[DVec3; 3]> = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x0, x1, z0, z1) = (at(i), at(i + 1), at(j), at(j + 1));
            if (i + j) % 2 == 0 {
                tess.push([p3(x0, z0), p3(x1, z0), p3(x1, z1)]);
                tess.push([p3(x0, z0), p3(x1, z1), p3(x0, z1)]);
            } else {
                tess.push([p3(x0, z0), p3(x1, z0), p3(x0, z1)]);
                tess.push([p3(x1, z0), p3(x1, z1), p3(x0, z1)]);
            }
        }
    }
    let points = [
        (0.0, 0.0),
        (0.1, 0.05),
        (0.3, -0.2),
        (-0.45, 0.4),
        (0.7, 0.1),
        (-1.0, -0.9),
    ];
    let full_at = |px: f64, pz: f64| rect_integral(&light_rect(), px, pz, 0.0, 1.0);
    let mut occ = Occlusion::default();
    let mut worst = 0.0f64;
    for &(px, pz) in &points {
        let p = DVec3::new(px, 0.0, pz);
        let v = occ.visible_light(p, DVec3::Y, &light, &tess).unwrap();
        let (fr, cos) = reference(px, pz, 0.0, 1.0, B);
        let full = full_at(px, pz);
        worst = worst.max((v.cos_integral - cos).abs() / full);
        assert!(
            v.fraction.is_finite()
                && (v.fraction - fr).abs() <= 1e-12
                && (v.cos_integral - cos).abs() <= 1e-12 * full,
            "tessellated, p ({px}, {pz}): {} {} vs {fr} {cos}, path {:?}",
            v.fraction,
            v.cos_integral,
            v.path
        );
        assert!(
            matches!(v.path, OcclusionPath::Boundary | OcclusionPath::Unoccluded),
            "tessellated, p ({px}, {pz}): {:?}",
            v.path
        );
    }
    eprintln!("tessellated occluder: worst {worst:e} of the light's cosine integral");
    let s = H / HO;
    for side in [1e-3, 1e-4, 1e-6] {
        let h = 0.5 * side;
        let centres: Vec<(f64, f64)> = (0..n * n)
            .map(|k| (at(k % n) + 0.5 * step, at(k / n) + 0.5 * step))
            .collect();
        let squares: Vec<Vec<DVec3>> = centres.iter().map(|&(x, z)| square(x, z, HO, h)).collect();
        let mut worst = 0.0f64;
        for &(px, pz) in &points {
            let p = DVec3::new(px, 0.0, pz);
            let v = occ.visible_light(p, DVec3::Y, &light, &squares).unwrap();
            let lit = light_rect();
            let (mut hid_area, mut hid_cos) = (0.0, 0.0);
            for &(x, z) in &centres {
                let (cx, cz) = (px + (x - px) * s, pz + (z - pz) * s);
                let r = lit.intersect(&Rect {
                    x0: cx - h * s,
                    x1: cx + h * s,
                    z0: cz - h * s,
                    z1: cz + h * s,
                });
                if !r.empty() {
                    hid_area += r.area();
                    hid_cos += rect_integral(&r, px, pz, 0.0, 1.0);
                }
            }
            let full = full_at(px, pz);
            let (fr, cos) = (1.0 - hid_area / lit.area(), full - hid_cos);
            let err = (v.cos_integral - cos).abs();
            worst = worst.max(err / full);
            assert!(
                v.fraction.is_finite()
                    && (v.fraction - fr).abs() <= 1e-12
                    && err <= 1e-12 * full
                    && err <= 1e-3 * hid_cos + 1e-15 * full,
                "squares {side}, p ({px}, {pz}): {} {} vs {fr} {cos} (hidden {hid_cos}), path {:?}",
                v.fraction,
                v.cos_integral,
                v.path
            );
            assert!(
                matches!(v.path, OcclusionPath::Boundary | OcclusionPath::Unoccluded),
                "squares {side}, p ({px}, {pz}): {:?}",
                v.path
            );
        }
        eprintln!("{side:e} squares: worst {worst:e} of the light's cosine integral");
    }
}
