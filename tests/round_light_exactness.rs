//! Independent checks of the round lights' exact shadow cones (from an independent review
//! of f3a9758): `disk_flux` against an area-integral reference (polar coordinates of the
//! gnomonic plane, the radial integral in closed form, the
//! angular one by Gauss-Legendre split at every vertex and rim crossing), not Stokes.

use glam::{DVec2, DVec3};
use std::f64::consts::{PI, TAU};
use svazek::roundlight::{Cap, RoundLight, disk_flux};

fn cap_of(alpha: f64) -> Cap {
    RoundLight::distant(DVec3::Z, 2.0 * alpha, DVec3::ONE)
        .unwrap()
        .cap(DVec3::ZERO)
        .unwrap()
}

/// Legendre P_n(x) and its derivative.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
}

/// Gauss-Legendre nodes/weights on [-1, 1] (Newton on P_n).
fn gauss(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in 0..n {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, dp) = legendre(n, x);
            let dx = p / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let (_, dp) = legendre(n, x);
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

/// The ray t u (t >= 0) inside the convex CCW polygon: [t0, t1] or None.
fn ray_interval(poly: &[DVec2], u: DVec2) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    let n = poly.len();
    for k in 0..n {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        let e = q - p;
        // inside: e x (x - p) >= 0  ->  e x (t u) - e x p >= 0
        let a = e.perp_dot(u);
        let b = e.perp_dot(p);
        if a.abs() < 1e-300 {
            if -b < 0.0 {
                return None;
            }
        } else if a > 0.0 {
            t0 = t0.max(b / a);
        } else {
            t1 = t1.min(b / a);
        }
    }
    (t0 < t1).then_some((t0, t1))
}

/// Radial antiderivatives (in the cap's unit: rho = tan theta): the flux integrand
/// omega * rho / (1 + rho^2)^(3/2) drho = (rho u, 1) rho / (1 + rho^2)^2 drho.
fn radial(rho: f64) -> (f64, f64) {
    // integral of rho^2/(1+rho^2)^2 and of rho/(1+rho^2)^2 from 0
    let w = 1.0 + rho * rho;
    // atan(rho) - rho / w without cancellation for small rho (its series).
    let a = if rho < 0.1 {
        let (mut sum, mut pw, r2) = (0.0, rho * rho * rho, rho * rho);
        for k in 1..40 {
            let t = 2.0 * k as f64 / (2.0 * k as f64 + 1.0) * pw;
            sum += if k % 2 == 1 { t } else { -t };
            pw *= r2;
        }
        sum
    } else {
        rho.atan() - rho / w
    };
    (0.5 * a, 0.5 * rho * rho / w)
}

/// Reference Phi for a convex polygon (either orientation) intersected with disk(r).
fn reference(poly: &[DVec2], r: f64) -> DVec3 {
    let mut poly = poly.to_vec();
    let area: f64 = (0..poly.len())
        .map(|k| poly[k].perp_dot(poly[(k + 1) % poly.len()]))
        .sum();
    if area < 0.0 {
        poly.reverse();
    }
    // Break points: vertex angles, rim crossings, and 64 uniform ones.
    let mut br: Vec<f64> = (0..64).map(|k| TAU * k as f64 / 64.0).collect();
    let n = poly.len();
    for k in 0..n {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        br.push(p.y.atan2(p.x).rem_euclid(TAU));
        let d = q - p;
        let (a, b, c) = (d.dot(d), p.dot(d), p.dot(p) - r * r);
        let disc = b * b - a * c;
        if disc > 0.0 {
            for t in [(-b - disc.sqrt()) / a, (-b + disc.sqrt()) / a] {
                if (0.0..=1.0).contains(&t) {
                    let m = p + d * t;
                    br.push(m.y.atan2(m.x).rem_euclid(TAU));
                }
            }
        }
    }
    br.sort_by(f64::total_cmp);
    br.push(TAU);
    let g = gauss(24);
    let mut phi = DVec3::ZERO;
    for w in br.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a <= 0.0 {
            continue;
        }
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        for &(x, wt) in &g {
            let f = mid + half * x;
            let u = DVec2::new(f.cos(), f.sin());
            if let Some((t0, t1)) = ray_interval(&poly, u) {
                let (t0, t1) = (t0.min(r), t1.min(r));
                if t1 > t0 {
                    let (a1, b1) = radial(t1);
                    let (a0, b0) = radial(t0);
                    let s = wt * half;
                    phi += DVec3::new(u.x * (a1 - a0), u.y * (a1 - a0), b1 - b0) * s;
                }
            }
        }
    }
    phi
}

struct Lcg(u64);
impl Lcg {
    fn f(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn check(poly: &[DVec2], alpha: f64, tol_rel: f64, what: &str) -> f64 {
    let cap = cap_of(alpha);
    let got = disk_flux(poly, &cap);
    let want = reference(poly, cap.tan_half);
    let scale = cap.solid_angle();
    // Rounding floor of the Stokes sum: its terms are of size sin(alpha) times the polygon's
    // extent in units of tan(alpha), so the x, y components carry an absolute error of a few
    // ulps of that (harmless: 1e-16 / alpha of the light's full value at most).
    let extent = poly.iter().map(|p| p.length()).fold(1.0f64, f64::max) / cap.tan_half;
    let floor = 64.0 * f64::EPSILON * cap.sin_half * extent.max(1.0);
    let err = ((got - want).length() - floor).max(0.0) / scale;
    assert!(
        err < tol_rel,
        "{what}: alpha {alpha}: got {got} want {want} (err {err:e} of the solid angle)"
    );
    if std::env::var("RAW").is_ok() {
        eprintln!(
            "{what:>22} alpha {alpha:.1e}: raw err {:.2e} of Omega, z err {:.2e} of Omega",
            (got - want).length() / scale,
            (got.z - want.z).abs() / scale
        );
    }
    err
}

#[test]
fn reference_is_sane() {
    for alpha in [1e-6, 0.0046, 0.3, 1.2, 1.5, 1.5706] {
        let cap = cap_of(alpha);
        let big = 10.0 * cap.tan_half;
        let sq = [
            DVec2::new(-big, -big),
            DVec2::new(big, -big),
            DVec2::new(big, big),
            DVec2::new(-big, big),
        ];
        let r = reference(&sq, cap.tan_half);
        let s = alpha.sin();
        assert!(
            (r - DVec3::new(0.0, 0.0, PI * s * s)).length() < 1e-13 * s * s,
            "{r}"
        );
    }
}

#[test]
fn disk_flux_random_convex_polygons_against_area_reference() {
    let mut rng = Lcg(12345);
    let mut worst = 0.0f64;
    for alpha in [1e-8f64, 1e-4, 0.0046, 0.1, 0.5, 1.0, 1.4, 1.55, 1.5706] {
        let r = alpha.tan();
        for _ in 0..300 {
            // A random triangle or quad (convex hull of random points) at scale 0.1..10 r.
            let sc = r * 10f64.powf(2.0 * rng.f() - 1.0);
            let c = DVec2::new(2.0 * rng.f() - 1.0, 2.0 * rng.f() - 1.0) * 1.5 * r;
            let m = 3 + (rng.f() * 3.0) as usize;
            let mut ang: Vec<f64> = (0..m).map(|_| rng.f() * TAU).collect();
            ang.sort_by(f64::total_cmp);
            let poly: Vec<DVec2> = ang
                .iter()
                .map(|a| c + DVec2::new(a.cos(), a.sin()) * sc * (0.5 + rng.f()))
                .collect();
            // Keep convex: use points on a circle-ish star; re-hull by checking convexity.
            let convex = (0..m).all(|k| {
                let (a, b, cc) = (poly[k], poly[(k + 1) % m], poly[(k + 2) % m]);
                (b - a).perp_dot(cc - b) > 0.0
            });
            if !convex {
                continue;
            }
            let e = check(&poly, alpha, 1e-11, "random");
            worst = worst.max(e);
            let rev: Vec<DVec2> = poly.iter().rev().copied().collect();
            worst = worst.max(check(&rev, alpha, 1e-11, "random reversed"));
        }
    }
    eprintln!("random convex polygons: worst {worst:e} of the solid angle");
}

#[test]
fn disk_flux_degenerate_positions() {
    let mut worst = 0.0f64;
    for alpha in [1e-6f64, 0.0046, 0.4, 1.3, 1.5706] {
        let r = alpha.tan();
        let v = DVec2::new;
        let cases: Vec<(&str, Vec<DVec2>)> = vec![
            // A vertex exactly at the origin.
            (
                "vertex at origin",
                vec![v(0.0, 0.0), v(2.0 * r, 0.1 * r), v(0.3 * r, 1.7 * r)],
            ),
            // An edge through the origin.
            (
                "edge through origin",
                vec![
                    v(-2.0 * r, -2.0 * r),
                    v(2.0 * r, 2.0 * r),
                    v(-1.5 * r, 1.8 * r),
                ],
            ),
            // Vertices exactly on the rim (to rounding).
            (
                "vertices on rim",
                (0..3)
                    .map(|k| {
                        let a = 0.3 + TAU * k as f64 / 3.0;
                        v(a.cos(), a.sin()) * r
                    })
                    .collect(),
            ),
            // Edge tangent to the rim.
            (
                "tangent edge",
                vec![v(-3.0 * r, r), v(3.0 * r, r), v(0.0, 4.0 * r)],
            ),
            // Edge along a chord from rim point to rim point, the rest outside.
            ("rim chord", vec![v(r, 0.0), v(0.0, r), v(3.0 * r, 3.0 * r)]),
            // A huge triangle, coordinates 1e6 r, edges crossing the disk.
            (
                "huge",
                vec![v(-1e6 * r, -0.5 * r), v(1e6 * r, -0.4 * r), v(0.0, 1e6 * r)],
            ),
            (
                "huge2",
                vec![v(-1e6 * r, 0.3 * r), v(1e6 * r, 0.2 * r), v(0.0, 1e6 * r)],
            ),
            // Tiny triangle at the rim.
            (
                "tiny at rim",
                vec![
                    v(r * (1.0 - 1e-9), 0.0),
                    v(r * (1.0 + 1e-9), 0.0),
                    v(r, 1e-9 * r),
                ],
            ),
        ];
        for (what, poly) in &cases {
            worst = worst.max(check(poly, alpha, 1e-10, what));
            let rev: Vec<DVec2> = poly.iter().rev().copied().collect();
            worst = worst.max(check(&rev, alpha, 1e-10, what));
        }
    }
    eprintln!("degenerate positions: worst {worst:e} of the solid angle");
}

/// The projected solid angle h . Phi of a thin sliver of the sun above the horizon, relative
/// to its own size (not the solid angle): the cancellation the Stokes sum may suffer.
#[test]
fn sun_sliver_above_horizon_relative_accuracy() {
    let mut worst = 0.0f64;
    for alpha in [0.0046f64, 1e-4, 1e-6] {
        let cap = cap_of(alpha);
        let r = cap.tan_half;
        for frac in [0.999, 0.99, 0.9, 0.5, 0.0, -0.5, -0.9, -0.99] {
            // Horizon line x = -frac r (normal n with n_w = frac r / sqrt(1 + (frac r)^2)).
            let nw = frac * r;
            let h = DVec3::new(1.0, 0.0, nw).normalize();
            let big = 4.0 * r;
            let x0 = -nw; // h.x x + h.z >= 0  <=> x >= -nw
            let poly = [
                DVec2::new(x0, -big),
                DVec2::new(big, -big),
                DVec2::new(big, big),
                DVec2::new(x0, big),
            ];
            let got = h.dot(disk_flux(&poly, &cap));
            let want = h.dot(reference(&poly, r));
            // Relative to its own value, above the Stokes sum's rounding floor of a few ulps
            // of sin(alpha) (see `check`).
            let rel =
                ((got - want).abs() - 64.0 * f64::EPSILON * cap.sin_half).max(0.0) / want.abs();
            worst = worst.max(rel);
            assert!(
                rel < 1e-9,
                "alpha {alpha} frac {frac}: got {got:e} want {want:e} rel {rel:e}"
            );
        }
    }
    eprintln!("sun slivers above the horizon: worst relative {worst:e}");
}

// ---------------------------------------------------------------------------------------
// Whole shadow cones: an occluder wholly inside the cap and above the horizon hides exactly
// its own projected solid angle (Lambert's closed form for a polygon), at any cap width.

use svazek::roundlight::{ShadowScratch, shadow_cone_projected};
use svazek::scene::{Camera, Material, Scene};
use svazek::shading::{RenderContext, RenderOptions};

/// Projected solid angle (normal n) of the polygon `v` seen from `p` (Lambert: half the sum
/// over edges of the edge's angle times n . its unit normal), for a polygon above the horizon.
fn lambert(p: DVec3, n: DVec3, v: &[DVec3]) -> f64 {
    let mut s = 0.0;
    for k in 0..v.len() {
        let (a, b) = (
            (v[k] - p).normalize(),
            (v[(k + 1) % v.len()] - p).normalize(),
        );
        let c = a.cross(b);
        let g = c.length().atan2(a.dot(b));
        s += g * n.dot(c / c.length());
    }
    0.5 * s.abs()
}

fn scene_with(occ: Option<&[DVec3]>) -> Scene {
    let cam = Camera {
        eye: DVec3::new(0.0, 5.0, -10.0),
        target: DVec3::ZERO,
        up: DVec3::Y,
        fov_y_deg: 40.0,
    };
    let mut s = Scene::new(cam, 8, 8);
    let m = s.add_material(Material {
        name: "m".into(),
        albedo: DVec3::splat(0.5),
        emission: DVec3::ZERO,
    });
    let l = 50.0;
    let p = DVec3::new;
    s.add_polygon(
        &[p(-l, 0.0, -l), p(-l, 0.0, l), p(l, 0.0, l), p(l, 0.0, -l)],
        m,
    )
    .unwrap();
    if let Some(o) = occ {
        s.add_polygon(o, m).unwrap();
    }
    s
}

#[test]
fn wide_caps_hide_exactly_lamberts_projected_solid_angle() {
    let p = DVec3::new;
    let q = p(0.1, 1e-7, -0.2);
    let n = DVec3::Y;
    let opts = RenderOptions::default();
    let bare = scene_with(None);
    let ctx0 = RenderContext::new(&bare, opts).unwrap();
    let mut scratch = ShadowScratch::default();
    let mut worst = 0.0f64;
    let mut report = Vec::new();
    let mut refused = 0;
    // Occluders: squares of half side h at height 1 above q (offset sideways), and a tilted
    // triangle.
    let mut occs: Vec<Vec<DVec3>> = Vec::new();
    for (h, dx) in [(0.3, 0.0), (0.05, 0.4), (1e-3, -0.7), (0.2, 1.5)] {
        let c = q + p(dx, 1.0, 0.3 * dx);
        occs.push(vec![
            c + p(-h, 0.0, -h),
            c + p(-h, 0.0, h),
            c + p(h, 0.0, h),
            c + p(h, 0.0, -h),
        ]);
    }
    occs.push(vec![
        q + p(-0.5, 0.4, 0.1),
        q + p(0.3, 1.2, -0.4),
        q + p(0.2, 0.7, 0.6),
    ]);
    for (oi, occ) in occs.iter().enumerate() {
        let sc = scene_with(Some(occ));
        let ctx = RenderContext::new(&sc, opts).unwrap();
        for tan in [0.5f64, 3.0, 30.0, 300.0, 3e3, 9.9e3] {
            for dir in [p(0.3, 1.0, 0.2), p(1.0, 0.15, -0.3), p(0.0, 1.0, 0.0)] {
                let light = RoundLight::distant(dir, 2.0 * tan.atan(), DVec3::ONE).unwrap();
                let cap = light.cap(q).unwrap();
                // Only occluders wholly inside the cap.
                if occ
                    .iter()
                    .any(|v| (*v - q).normalize().dot(cap.axis) <= cap.cos_half * (1.0 + 1e-9))
                {
                    continue;
                }
                let full = shadow_cone_projected(&ctx0, &cap, q, n, Some(0), &mut scratch).unwrap();
                let Some(lit) = shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch)
                else {
                    // Occluder 2 (2e-3 wide at depth 1) under the widest caps is smaller than
                    // the projection's zero-area test there; the cone then refuses (sampled
                    // by the caller) rather than lose it (ROUND_LIGHT_DROPPED_REL).
                    assert!(oi == 2 && tan > 5e3, "occluder {oi}, tan {tan}: refused");
                    refused += 1;
                    continue;
                };
                let want = lambert(q, n, occ);
                let got = full - lit;
                let rel = (got - want).abs() / want;
                report.push(format!("occ {oi} tan {tan:e} dir {dir}: hidden {got:.9e} lambert {want:.9e} rel {rel:.1e}"));
                // Relative to the hidden part, or (a tiny occluder under a wide cap) to the
                // cap: the frame's rounding is about 1e-16 of the cap's solid angle.
                let abs_ok = (got - want).abs() < 1e-12 * cap.solid_angle();
                worst = worst.max(rel);
                assert!(
                    rel < 1e-8 || abs_ok,
                    "occluder {oi}, tan {tan}, dir {dir}: hidden {got:e}, Lambert {want:e} (rel {rel:e})"
                );
            }
        }
    }
    if std::env::var("RAW").is_ok() {
        for r in &report {
            eprintln!("{r}");
        }
    }
    eprintln!(
        "wide caps: {} cases, worst relative error of the hidden part {worst:e}",
        report.len()
    );
    assert!(
        report.len() > 40 && refused >= 1,
        "{} cases, {refused} refused",
        report.len()
    );
}

/// A review finding (failed at f3a9758): under a cap of tan(alpha) = 9.9e3 (allowed by
/// ROUND_LIGHT_MAX_TAN = 1e4) a 0.3 x 0.3 square at height 1, tessellated into 1.5e-3 quads,
/// cast no shadow at all: each triangle's gnomonic image (1.1e-6) is below
/// DEGENERATE_AREA_REL = 1e-14 of the squared extent of the 16-gon section (2 tan alpha)^2,
/// so `project_polygon_cone` dropped every facet, none counted against MAX_SHADOW_FACETS, and
/// the point was reported fully lit instead of falling back on sampling. Lambert's value of
/// the square is 0.083 (2.7 % of the unoccluded pi); at tan 3 the same scene correctly falls
/// back on sampling (80 000 facets > 64). Now the dropped facets' areas are summed and the
/// cone refuses (ROUND_LIGHT_DROPPED_REL).
#[test]
fn tessellated_occluder_vanishes_under_a_wide_cap() {
    let p = DVec3::new;
    let q = p(0.1, 1e-7, -0.2);
    let n = DVec3::Y;
    let (k, h) = (200usize, 1.5e-3);
    let c0 = q + p(-0.5 * k as f64 * h, 1.0, -0.5 * k as f64 * h);
    let mut sc = scene_with(None);
    let m = 0;
    for i in 0..k {
        for j in 0..k {
            let a = c0 + p(i as f64 * h, 0.0, j as f64 * h);
            sc.add_polygon(&[a, a + p(0.0, 0.0, h), a + p(h, 0.0, h)], m)
                .unwrap();
            sc.add_polygon(&[a, a + p(h, 0.0, h), a + p(h, 0.0, 0.0)], m)
                .unwrap();
        }
    }
    let big = k as f64 * h;
    let want = lambert(
        q,
        n,
        &[
            c0,
            c0 + p(0.0, 0.0, big),
            c0 + p(big, 0.0, big),
            c0 + p(big, 0.0, 0.0),
        ],
    );
    let ctx = RenderContext::new(&sc, RenderOptions::default()).unwrap();
    let bare = scene_with(None);
    let ctx0 = RenderContext::new(&bare, RenderOptions::default()).unwrap();
    let mut scratch = ShadowScratch::default();
    // A narrow cap: too many facets, refused (sampled by the caller): correct.
    let light = RoundLight::distant(DVec3::Y, 2.0 * 3f64.atan(), DVec3::ONE).unwrap();
    let cap = light.cap(q).unwrap();
    assert!(shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch).is_none());
    // The widest allowed cap: must hide Lambert's value or refuse.
    let light = RoundLight::distant(DVec3::Y, 2.0 * 9.9e3f64.atan(), DVec3::ONE).unwrap();
    let cap = light.cap(q).unwrap();
    let full = shadow_cone_projected(&ctx0, &cap, q, n, Some(0), &mut scratch).unwrap();
    let exact = shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch);
    assert!(
        exact.is_none(),
        "the tiny facets must make the cone refuse: {exact:?}"
    );
    if let Some(lit) = exact {
        let hidden = full - lit;
        assert!(
            (hidden - want).abs() < 1e-6 * want,
            "full {full}, lit {lit}: hidden {hidden:e}, Lambert {want:e} ({} facets gathered)",
            scratch.facets.len()
        );
    }
}

/// A review finding (2026-12-25, old code e2dc946): under a cap of 179.9 degrees (tan alpha
/// 1146) small quads just below the cap's rim, in the corners of the section's bounding square
/// (outside the cone; its frame axes from a vertical axis are x and z), gathered because
/// occluders inside the cone share their KD leaves, were added to the dropped-facet total
/// (their image boxes meet the section's box) and pushed it over `ROUND_LIGHT_DROPPED_REL`:
/// the cone refused and the point was sampled, though they can hide nothing. Triangles whose
/// box lies outside the cone's outer pyramid are now skipped before that count: the cone
/// gives the value of the scene without them, bit for bit.
#[test]
fn occluders_outside_a_wide_cap_do_not_make_its_cone_refuse() {
    let p = DVec3::new;
    // Vertical quads across the diagonals, 4 wide, centre 100 sqrt 2 * `r` away, `lo .. hi`.
    let corners = |s: &mut Scene, r: f64, lo: f64, hi: f64| {
        for (sx, sz) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let c = p(100.0 * r * sx, 0.0, 100.0 * r * sz);
            let t = p(sz, 0.0, -sx) * std::f64::consts::SQRT_2;
            let (a, b) = (p(0.0, lo, 0.0), p(0.0, hi, 0.0));
            s.add_polygon(&[c + t + a, c - t + a, c - t + b, c + t + b], 0)
                .unwrap();
        }
    };
    // Inside the cone (their tops rise above the rim): they share the leaves.
    let mut inside = scene_with(None);
    corners(&mut inside, 1.0013, 0.09, 0.3);
    // The same, and below the rim the quads outside the cone.
    let mut both = scene_with(None);
    corners(&mut both, 1.0013, 0.09, 0.3);
    corners(&mut both, 1.0, 0.095, 0.11);
    let ctx_in = RenderContext::new(&inside, RenderOptions::default()).unwrap();
    let ctx = RenderContext::new(&both, RenderOptions::default()).unwrap();
    let light = RoundLight::distant(DVec3::Y, 179.9f64.to_radians(), DVec3::ONE).unwrap();
    let mut scratch = ShadowScratch::default();
    let n = DVec3::Y;
    for q in [p(0.0, 0.0, 0.0), p(0.3, 0.0, -0.2), p(-1.5, 0.0, 2.0)] {
        let cap = light.cap(q).unwrap();
        assert!(cap.tan_half > 1000.0);
        let want = shadow_cone_projected(&ctx_in, &cap, q, n, Some(0), &mut scratch)
            .expect("the occluders inside the cone alone are exact");
        let got = shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch);
        assert_eq!(got, Some(want), "at {q}");
    }
}
