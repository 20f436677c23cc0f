//! Integration tests of the beam and cone geometry against independent references:
//! slab ray-box tests (culling), Moller-Trumbore ray-triangle hits and sample grids
//! (projection), slice-by-slice numerical integration (areas), Monte Carlo integration and a
//! catalogue form factor (irradiance).

use beams::Aabb;
use beams::area::{polygon_area, polygon_disk_area, polygon_ellipse_area};
use beams::beam::{Beam, Frame};
use beams::clip::{ClipScratch, project_polygon, project_polygon_cone, project_polygon_with};
use beams::cone::{Cone, Ellipse};
use beams::cull::{BeamCuller, ConeCuller, Cull};
use beams::irradiance::{emitter_faces, lambert};
use beams::poly::{self, Plane};
use glam::{DVec2, DVec3};
use proptest::prelude::*;
use std::f64::consts::PI;

// ---- helpers -----------------------------------------------------------------------------

/// splitmix64: a small deterministic generator for sampling inside tests.
struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn f(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
    fn v3(&mut self, s: f64) -> DVec3 {
        DVec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s))
    }
}

/// Slab test of the segment `o + t d`, `t in [t0, t1]`, against a box.
fn segment_hits_box(o: DVec3, d: DVec3, t0: f64, t1: f64, b: &Aabb) -> bool {
    let (mut lo, mut hi) = (t0, t1);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < b.min[k] || o[k] > b.max[k] {
                return false;
            }
        } else {
            let (a, c) = ((b.min[k] - o[k]) / d[k], (b.max[k] - o[k]) / d[k]);
            lo = lo.max(a.min(c));
            hi = hi.min(a.max(c));
        }
    }
    lo <= hi
}

/// Moller-Trumbore: ray parameter of the hit of `o + t d` with triangle `a b c`.
fn ray_triangle(o: DVec3, d: DVec3, a: DVec3, b: DVec3, c: DVec3) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let s = o - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    if u < 0.0 || v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(q) / det)
}

/// Nearest positive hit of a ray with a convex polygon (fan triangulation).
fn ray_convex_polygon(o: DVec3, d: DVec3, poly: &[DVec3]) -> Option<f64> {
    (1..poly.len() - 1)
        .filter_map(|i| ray_triangle(o, d, poly[0], poly[i], poly[i + 1]))
        .find(|&t| t > 0.0)
}

/// A random beam: apex, well-conditioned frame, convex section (affine image of a regular
/// k-gon), near/far.
fn random_beam(rng: &mut Rng) -> Option<Beam> {
    // One beam in four sits about 1e6 away from the origin.
    let far_away = if rng.next_u64().is_multiple_of(4) {
        DVec3::new(1e6, -7e5, 3e5)
    } else {
        DVec3::ZERO
    };
    let apex = far_away + rng.v3(5.0);
    let origin = apex + rng.v3(3.0);
    let frame = Frame {
        origin,
        u: rng.v3(1.0),
        v: rng.v3(1.0),
    };
    let w = origin - apex;
    if frame.normal().dot(w).abs() < 0.1 * frame.u.length() * frame.v.length() * w.length() {
        return None;
    }
    let k = 3 + (rng.next_u64() % 5) as usize;
    let c = DVec2::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
    let (sx, sy, sh) = (
        rng.range(0.05, 2.0),
        rng.range(0.05, 2.0),
        rng.range(-1.0, 1.0),
    );
    let ph = rng.range(0.0, 6.3);
    let sec: Vec<DVec2> = (0..k)
        .map(|i| {
            let a = ph + 2.0 * PI * i as f64 / k as f64;
            let (x, y) = (a.cos(), a.sin());
            c + DVec2::new(sx * x + sh * y, sy * y)
        })
        .collect();
    let near = if rng.f() < 0.5 {
        0.0
    } else {
        rng.range(0.0, 2.0)
    };
    let far = if rng.f() < 0.5 {
        f64::INFINITY
    } else {
        near + rng.range(0.1, 5.0)
    };
    Beam::new(apex, frame, sec, near, far)
}

/// A uniformly random point of a convex polygon's interior (random convex combination of a
/// fan triangle, picked by area).
fn point_in_convex(rng: &mut Rng, p: &[DVec2]) -> DVec2 {
    let areas: Vec<f64> = (1..p.len() - 1)
        .map(|i| poly::orient2d(p[0], p[i], p[i + 1]).abs())
        .collect();
    let total: f64 = areas.iter().sum();
    let mut r = rng.f() * total;
    let mut i = 0;
    while i + 1 < areas.len() && r > areas[i] {
        r -= areas[i];
        i += 1;
    }
    let (mut a, mut b) = (rng.f(), rng.f());
    if a + b > 1.0 {
        a = 1.0 - a;
        b = 1.0 - b;
    }
    p[0] + a * (p[i + 1] - p[0]) + b * (p[i + 2] - p[0])
}

fn random_box_near(rng: &mut Rng, x: DVec3) -> Aabb {
    let s = 10f64.powf(rng.range(-4.0, 1.0));
    let lo = x - DVec3::new(rng.f(), rng.f(), rng.f()) * s;
    let hi = x + DVec3::new(rng.f(), rng.f(), rng.f()) * s;
    Aabb::new(lo, hi)
}

/// Is the 3D point in the beam (with a relative slack, generous to the point)?
fn in_beam(b: &Beam, p: DVec3, slack: f64) -> bool {
    let pr = b.project(p);
    if !pr.in_front {
        return false;
    }
    let t_ok = pr.t >= b.near * (1.0 - slack) - slack && pr.t <= b.far * (1.0 + slack) + slack;
    let m = b.section.len();
    let scale = 1.0 + pr.xy.length();
    let xy_ok = (0..m).all(|i| {
        let (a, c) = (b.section[i], b.section[(i + 1) % m]);
        poly::orient2d(a, c, pr.xy) >= -slack * scale * (c - a).length()
    });
    t_ok && xy_ok
}

// ---- culling -----------------------------------------------------------------------------

#[test]
fn beam_culling_is_conservative_and_inside_is_true() {
    let mut rng = Rng(1);
    let mut n_beams = 0;
    let (mut n_out, mut n_in) = (0, 0);
    while n_beams < 300 {
        let Some(beam) = random_beam(&mut rng) else {
            continue;
        };
        n_beams += 1;
        let c = BeamCuller::new(&beam);
        let tmax = beam.far.min(beam.near + 10.0);
        for _ in 0..40 {
            // A box around a point of the beam must not be rejected.
            let s = point_in_convex(&mut rng, &beam.section);
            let (o, d) = beam.ray(s);
            let x = o + rng.range(beam.near, tmax) * d;
            let bx = random_box_near(&mut rng, x);
            assert_ne!(c.classify(&bx), Cull::Outside, "{beam:?} {bx:?}");
            // A box whose corner is a boundary point of the beam (on a side face, at the near
            // or far end), extending into a random octant: it touches the beam, so it must not
            // be rejected. This checks that the slack covers rounding.
            let m = beam.section.len();
            let i = (rng.next_u64() % m as u64) as usize;
            let e = beam.section[i].lerp(beam.section[(i + 1) % m], rng.f());
            let (o, d) = beam.ray(e);
            let t = match rng.next_u64() % 3 {
                0 => beam.near,
                1 => tmax,
                _ => rng.range(beam.near, tmax),
            };
            let x = o + t * d;
            let s = 10f64.powf(rng.range(-6.0, 1.0));
            let dir = DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            let bx = Aabb::from_points(&[x, x + s * dir.signum()]);
            assert_ne!(c.classify(&bx), Cull::Outside, "{beam:?} {bx:?}");
            // A box holding the apex (even when near > 0) is never rejected.
            let bx = random_box_near(&mut rng, beam.apex);
            assert_ne!(c.classify(&bx), Cull::Outside, "{beam:?} {bx:?}");
            // A random box: rejection must agree with sampled rays (slab test).
            let x = beam.apex + rng.v3(8.0);
            let bx = random_box_near(&mut rng, x);
            let cls = c.classify(&bx);
            if cls == Cull::Outside {
                n_out += 1;
                for _ in 0..64 {
                    let s = point_in_convex(&mut rng, &beam.section);
                    let (o, d) = beam.ray(s);
                    assert!(
                        !segment_hits_box(o, d, beam.near, beam.far, &bx),
                        "{beam:?} {bx:?}"
                    );
                }
            }
            if cls == Cull::Inside {
                n_in += 1;
                for p in bx.corners() {
                    assert!(in_beam(&beam, p, 1e-9), "{beam:?} {bx:?} {p}");
                }
            }
        }
    }
    // The sample exercised both verdicts.
    assert!(n_out > 1000 && n_in > 10, "{n_out} {n_in}");
}

#[test]
fn beam_culling_rejects_small_boxes_outside() {
    // Tightness: a small box around a point whose ray passes well outside the section (the
    // section scaled by 3 about its centroid, beyond the section) is rejected.
    let mut rng = Rng(2);
    let mut n = 0;
    while n < 300 {
        let Some(beam) = random_beam(&mut rng) else {
            continue;
        };
        n += 1;
        let c = BeamCuller::new(&beam);
        let cen = poly::centroid(&beam.section).unwrap();
        let v = beam.section[(rng.next_u64() % beam.section.len() as u64) as usize];
        let out = cen + 3.0 * (v - cen);
        let (o, d) = beam.ray(out);
        let t = rng.range(beam.near.max(0.1), beam.far.min(beam.near + 10.0));
        let x = o + t * d;
        let h = 1e-4 * (x - beam.apex).length();
        let bx = Aabb::new(x - DVec3::splat(h), x + DVec3::splat(h));
        assert_eq!(c.classify(&bx), Cull::Outside, "{beam:?} {bx:?}");
        // Behind the apex, away from it.
        let back = o - 1.0 * (beam.frame.point(cen) - o);
        let bx = Aabb::new(back - DVec3::splat(h), back + DVec3::splat(h));
        assert_eq!(c.classify(&bx), Cull::Outside);
    }
}

fn random_cone(rng: &mut Rng) -> Option<Cone> {
    let b = random_beam(rng)?;
    let e = Ellipse {
        center: DVec2::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)),
        semi_axes: DVec2::new(rng.range(0.01, 2.0), rng.range(0.01, 2.0)),
        angle: rng.range(0.0, 6.3),
    };
    Cone::new(b.apex, b.frame, e, b.near, b.far)
}

#[test]
fn cone_culling_is_conservative_and_inside_is_true() {
    let mut rng = Rng(3);
    let mut n = 0;
    let (mut n_out, mut n_in) = (0, 0);
    while n < 300 {
        let Some(cone) = random_cone(&mut rng) else {
            continue;
        };
        n += 1;
        let c = ConeCuller::new(&cone);
        let disk = cone.ellipse.from_unit_disk();
        let tmax = cone.far.min(cone.near + 10.0);
        let sample = |rng: &mut Rng| loop {
            let q = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            if q.length_squared() <= 1.0 {
                break disk.transform_point2(q);
            }
        };
        for _ in 0..40 {
            let (o, d) = cone.ray(sample(&mut rng));
            let x = o + rng.range(cone.near, tmax) * d;
            let bx = random_box_near(&mut rng, x);
            assert_ne!(c.classify(&bx), Cull::Outside);
            let bx = random_box_near(&mut rng, cone.apex);
            assert_ne!(c.classify(&bx), Cull::Outside);
            // A box with a corner on the cone's boundary (see the beam test).
            let a = rng.range(0.0, 2.0 * PI);
            let (o, d) = cone.ray(disk.transform_point2(DVec2::new(a.cos(), a.sin())));
            let x = o + rng.range(cone.near, tmax) * d;
            let s = 10f64.powf(rng.range(-6.0, 1.0));
            let dir = DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            let bx = Aabb::from_points(&[x, x + s * dir.signum()]);
            assert_ne!(c.classify(&bx), Cull::Outside, "{cone:?} {bx:?}");
            let x = cone.apex + rng.v3(8.0);
            let bx = random_box_near(&mut rng, x);
            match c.classify(&bx) {
                Cull::Outside => {
                    n_out += 1;
                    for _ in 0..64 {
                        let (o, d) = cone.ray(sample(&mut rng));
                        assert!(!segment_hits_box(o, d, cone.near, cone.far, &bx));
                    }
                }
                Cull::Inside => {
                    n_in += 1;
                    for p in bx.corners() {
                        assert!(cone.contains_point(p), "{cone:?} {bx:?}");
                    }
                }
                Cull::Intersects => {}
            }
        }
    }
    assert!(n_out > 1000 && n_in > 10, "{n_out} {n_in}");
}

#[test]
fn cone_culling_rejects_small_boxes_outside() {
    // Tightness: small boxes around points whose rays pass outside the ellipse scaled by 1.2
    // (beyond the circumscribed octagon, which exceeds the ellipse by 1/cos(pi/8) = 1.082).
    let mut rng = Rng(8);
    let mut n = 0;
    while n < 300 {
        let Some(cone) = random_cone(&mut rng) else {
            continue;
        };
        n += 1;
        let c = ConeCuller::new(&cone);
        let a = rng.range(0.0, 2.0 * PI);
        let out = cone
            .ellipse
            .from_unit_disk()
            .transform_point2(1.2 * DVec2::new(a.cos(), a.sin()));
        let (o, d) = cone.ray(out);
        let t = rng.range(cone.near.max(0.1), cone.far.min(cone.near + 10.0));
        let x = o + t * d;
        // Box half-size well below the gap between the ray and the octagon pyramid.
        let sec = cone.ellipse.semi_axes.min_element();
        let gap = 0.05 * sec * t * cone.frame.u.length().min(cone.frame.v.length());
        let h = 0.1 * gap / (1.0 + cone.frame.u.length().max(cone.frame.v.length()));
        let bx = Aabb::new(x - DVec3::splat(h), x + DVec3::splat(h));
        assert_eq!(c.classify(&bx), Cull::Outside, "{cone:?} {bx:?}");
    }
}

// ---- projection and clipping -------------------------------------------------------------

/// A random convex planar polygon (regular k-gon in a random plane), near `centre`.
fn random_polygon_3d(rng: &mut Rng, centre: DVec3, size: f64) -> Vec<DVec3> {
    let n = rng.v3(1.0).normalize_or(DVec3::Z);
    let a = n.any_orthonormal_vector();
    let b = n.cross(a);
    let k = 3 + (rng.next_u64() % 4) as usize;
    let r = size * rng.range(0.2, 1.0);
    let ph = rng.range(0.0, 6.3);
    (0..k)
        .map(|i| {
            let t = ph + 2.0 * PI * i as f64 / k as f64;
            centre + r * (t.cos() * a + t.sin() * b)
        })
        .collect()
}

#[test]
fn facets_agree_with_ray_casting() {
    // For random beams and polygons (many passing behind the apex), a grid of rays through
    // the section's bounding box: inside the facet <=> the ray meets the polygon within
    // near..far (away from the facet boundary), and there 1/q equals the ray's t. The area
    // agrees with the grid count within the boundary band (perimeter x cell diagonal).
    let mut rng = Rng(4);
    let mut scratch = ClipScratch::default();
    let mut done = 0;
    let mut with_facet = 0;
    while done < 200 {
        let Some(beam) = random_beam(&mut rng) else {
            continue;
        };
        done += 1;
        let s = point_in_convex(&mut rng, &beam.section);
        let (o, d) = beam.ray(s);
        let centre = o + rng.range(-1.0, 3.0) * d;
        let size = rng.range(0.1, 6.0);
        let poly3 = random_polygon_3d(&mut rng, centre, size);
        let facet = project_polygon(&beam, &poly3, &[], 3);
        // Reused scratch buffers give the same facet.
        assert_eq!(
            project_polygon_with(&mut scratch, &beam, &poly3, &[], 3),
            facet
        );
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for &q in &beam.section {
            lo = lo.min(q);
            hi = hi.max(q);
        }
        let n = 120;
        let cell = (hi - lo) / n as f64;
        let mut hits = 0usize;
        for i in 0..n {
            for j in 0..n {
                let xy = lo + DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * cell;
                if !poly::point_in_polygon(xy, &beam.section) {
                    continue;
                }
                let (o, d) = beam.ray(xy);
                let t = ray_convex_polygon(o, d, &poly3);
                let hit = matches!(t, Some(t) if t >= beam.near && t <= beam.far);
                if hit {
                    hits += 1;
                }
                if let (Some(f), Some(t)) = (&facet, t)
                    && hit
                    && poly::point_in_polygon(xy, &f.verts)
                {
                    let q = f.inv_depth.x * xy.x + f.inv_depth.y * xy.y + f.inv_depth.z;
                    assert!((q * t - 1.0).abs() < 1e-8, "q {q} t {t}");
                }
            }
        }
        let grid_area = hits as f64 * cell.x * cell.y;
        let (area, perim) = match &facet {
            Some(f) => {
                with_facet += 1;
                let m = f.verts.len();
                let per: f64 = (0..m)
                    .map(|i| (f.verts[(i + 1) % m] - f.verts[i]).length())
                    .sum();
                (polygon_area(&f.verts), per)
            }
            None => (0.0, 0.0),
        };
        let band = (perim + 1e-12) * cell.length() + 2.0 * cell.x * cell.y;
        assert!(
            (grid_area - area).abs() <= band.max(4.0 * cell.x * cell.y),
            "{beam:?} {poly3:?} grid {grid_area} facet {area} band {band}"
        );
    }
    assert!(with_facet > 50, "{with_facet}");
}

#[test]
fn facets_are_translation_and_scale_invariant() {
    let mut rng = Rng(5);
    let mut done = 0;
    while done < 100 {
        let Some(beam) = random_beam(&mut rng) else {
            continue;
        };
        let s = point_in_convex(&mut rng, &beam.section);
        let (o, d) = beam.ray(s);
        let poly3 = random_polygon_3d(&mut rng, o + 2.0 * d, 2.0);
        let Some(f0) = project_polygon(&beam, &poly3, &[], 0) else {
            continue;
        };
        done += 1;
        let a0 = polygon_area(&f0.verts);
        for (shift, scale) in [
            (DVec3::splat(1e6), 1.0),
            (DVec3::ZERO, 1e-6),
            (DVec3::new(-3e5, 7e5, 1e6), 1e3),
        ] {
            let map = |p: DVec3| p * scale + shift;
            let mut b2 = beam.clone();
            b2.apex = map(beam.apex);
            b2.frame = Frame {
                origin: map(beam.frame.origin),
                u: beam.frame.u * scale,
                v: beam.frame.v * scale,
            };
            let p2: Vec<DVec3> = poly3.iter().map(|&p| map(p)).collect();
            let f = project_polygon(&b2, &p2, &[], 0).expect("same facet");
            let a = polygon_area(&f.verts);
            assert!(
                (a - a0).abs() <= 1e-6 * (a0 + 1e-3 * beam.section_area()),
                "{a} vs {a0}"
            );
            let c = poly::centroid(&f.verts).unwrap();
            let q0 = f0.inv_depth.dot(c.extend(1.0));
            let q = f.inv_depth.dot(c.extend(1.0));
            assert!((q - q0).abs() <= 1e-6 * q0.abs(), "{q} vs {q0}");
        }
    }
}

#[test]
fn cone_facets_keep_ellipse_areas() {
    // A big fronto-parallel polygon covering the whole cone: facet ∩ ellipse = ellipse.
    let frame = Frame {
        origin: DVec3::new(0.0, 0.0, 1.0),
        u: DVec3::X,
        v: DVec3::Y,
    };
    let e = Ellipse {
        center: DVec2::new(0.2, -0.1),
        semi_axes: DVec2::new(0.3, 0.05),
        angle: 0.3,
    };
    let cone = Cone::new(DVec3::ZERO, frame, e, 0.0, f64::INFINITY).unwrap();
    let big = [
        DVec3::new(-9.0, -9.0, 3.0),
        DVec3::new(9.0, -9.0, 3.0),
        DVec3::new(9.0, 9.0, 3.0),
        DVec3::new(-9.0, 9.0, 3.0),
    ];
    let f = project_polygon_cone(&cone, &big, &[], 1).unwrap();
    assert!((polygon_ellipse_area(&f.verts, &e) - e.area()).abs() < 1e-14);
    // Half of it (x >= 0.2 in the frame: world x >= 0.6 at z = 3): half the ellipse.
    let cut = Plane::through(DVec3::new(0.6, 0.0, 0.0), DVec3::X);
    let f = project_polygon_cone(&cone, &big, &[cut], 1).unwrap();
    assert!((polygon_ellipse_area(&f.verts, &e) - 0.5 * e.area()).abs() < 1e-14);
}

// ---- areas -------------------------------------------------------------------------------

/// Reference area of `poly ∩ ellipse` by slices: for each of `n` vertical lines (midpoint
/// rule), the even-odd intervals of the polygon intersected with the ellipse's chord.
fn slice_area(poly: &[DVec2], e: &Ellipse, n: usize) -> f64 {
    let m = e.to_unit_disk();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &p in poly {
        lo = lo.min(p.x);
        hi = hi.max(p.x);
    }
    let h = (hi - lo) / n as f64;
    let k = poly.len();
    let mut total = 0.0;
    let mut ys = Vec::new();
    for i in 0..n {
        let x = lo + (i as f64 + 0.5) * h;
        // Chord of the ellipse: |A + y B| <= 1.
        let a = m.transform_point2(DVec2::new(x, 0.0));
        let b = m.matrix2 * DVec2::Y;
        let (qa, qb, qc) = (b.length_squared(), a.dot(b), a.length_squared() - 1.0);
        let disc = qb * qb - qa * qc;
        if disc <= 0.0 {
            continue;
        }
        let (c0, c1) = ((-qb - disc.sqrt()) / qa, (-qb + disc.sqrt()) / qa);
        ys.clear();
        for j in 0..k {
            let (p, q) = (poly[j], poly[(j + 1) % k]);
            if (p.x <= x) != (q.x <= x) {
                ys.push(p.y + (x - p.x) / (q.x - p.x) * (q.y - p.y));
            }
        }
        ys.sort_by(f64::total_cmp);
        for w in ys.chunks(2) {
            if w.len() == 2 {
                total += (w[1].min(c1) - w[0].max(c0)).max(0.0);
            }
        }
    }
    total * h
}

/// A random star-shaped (usually concave) simple polygon: angles jittered about a regular
/// spacing so that no angular gap reaches pi (which would let edges cross).
fn star_polygon(rng: &mut Rng, c: DVec2, r: f64) -> Vec<DVec2> {
    let k = 3 + (rng.next_u64() % 10) as usize;
    (0..k)
        .map(|i| {
            let a = 2.0 * PI * (i as f64 + rng.range(0.0, 0.45)) / k as f64;
            c + r * rng.range(0.2, 1.0) * DVec2::new(a.cos(), a.sin())
        })
        .collect()
}

#[test]
fn disk_and_ellipse_areas_match_slice_integration() {
    let mut rng = Rng(6);
    for case in 0..300 {
        let c = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        let r = rng.range(0.1, 3.0);
        let poly = star_polygon(&mut rng, c, r);
        if polygon_area(&poly) < 1e-3 {
            continue;
        }
        let e = if case % 2 == 0 {
            Ellipse::circle(
                DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)),
                rng.range(0.05, 3.0),
            )
        } else {
            Ellipse {
                center: DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)),
                semi_axes: DVec2::new(rng.range(0.01, 3.0), rng.range(0.001, 3.0)),
                angle: rng.range(0.0, PI),
            }
        };
        let exact = if case % 2 == 0 {
            polygon_disk_area(&poly, e.center, e.semi_axes.x)
        } else {
            polygon_ellipse_area(&poly, &e)
        };
        let reference = slice_area(&poly, &e, 40_000);
        // Midpoint slices err by O(h^1.5) at the ellipse's vertical tangents; with 40 000
        // slices over a width w that is below 1e-5 of w * height in these sizes.
        let scale = polygon_area(&poly).max(1e-3);
        assert!(
            (exact - reference).abs() < 2e-5 * scale,
            "{case}: {exact} vs {reference} {poly:?} {e:?}"
        );
        // Reversed winding: same area.
        let mut rev = poly.clone();
        rev.reverse();
        assert!((polygon_ellipse_area(&rev, &e) - exact).abs() < 1e-12 * (1.0 + exact));
    }
}

#[test]
fn area_special_cases() {
    let sq = |c: DVec2, h: f64| {
        vec![
            c + DVec2::new(-h, -h),
            c + DVec2::new(h, -h),
            c + DVec2::new(h, h),
            c + DVec2::new(-h, h),
        ]
    };
    // Polygon fully inside a disk, disk fully inside the polygon, tangent edges.
    assert!((polygon_disk_area(&sq(DVec2::ZERO, 0.7), DVec2::ZERO, 1.0) - 1.96).abs() < 1e-14);
    assert!(
        (polygon_disk_area(&sq(DVec2::ZERO, 5.0), DVec2::new(1.0, 1.0), 1.0) - PI).abs() < 1e-14
    );
    // Square side 2 tangent at one edge to the unit circle from outside: touches only.
    assert!(polygon_disk_area(&sq(DVec2::new(0.0, 2.0), 1.0), DVec2::ZERO, 1.0) < 1e-15);
    // Thin ellipse, polygon cutting it through the middle: half (symmetric).
    let e = Ellipse {
        center: DVec2::ZERO,
        semi_axes: DVec2::new(1e-6, 2.0),
        angle: 0.25,
    };
    let half = [
        DVec2::new(-5.0, 0.0),
        DVec2::new(5.0, 0.0),
        DVec2::new(5.0, 5.0),
        DVec2::new(-5.0, 5.0),
    ];
    assert!((polygon_ellipse_area(&half, &e) - 0.5 * e.area()).abs() < 1e-9 * e.area());
    // Offsets of 1e6 and scales of 1e-6.
    let off = DVec2::new(1e6, -1e6);
    let p: Vec<DVec2> = sq(DVec2::ZERO, 1.0).iter().map(|&v| v + off).collect();
    let a = polygon_disk_area(&p, off + DVec2::new(1.0, 0.0), 1.0);
    assert!((a - PI / 2.0).abs() < 1e-8, "{a}");
    let p: Vec<DVec2> = sq(DVec2::ZERO, 1.0).iter().map(|&v| v * 1e-6).collect();
    let a = polygon_disk_area(&p, DVec2::new(1e-6, 0.0), 1e-6);
    assert!((a - PI / 2.0 * 1e-12).abs() < 1e-24, "{a}");
}

// ---- irradiance --------------------------------------------------------------------------

/// Monte Carlo estimate of the cosine-weighted solid angle: cosine-weighted directions
/// (Malley), `pi * fraction hitting the polygon`. Returns (estimate, standard error).
fn mc_projected_solid_angle(
    rng: &mut Rng,
    p: DVec3,
    n: DVec3,
    poly: &[DVec3],
    samples: usize,
) -> (f64, f64) {
    let a = n.any_orthonormal_vector();
    let b = n.cross(a);
    let mut hits = 0usize;
    for _ in 0..samples {
        let (r, phi) = (rng.f().sqrt(), 2.0 * PI * rng.f());
        let z = (1.0 - r * r).max(0.0).sqrt();
        let d = r * phi.cos() * a + r * phi.sin() * b + z * n;
        if ray_convex_polygon(p, d, poly).is_some() {
            hits += 1;
        }
    }
    let f = hits as f64 / samples as f64;
    (PI * f, PI * (f * (1.0 - f) / samples as f64).sqrt())
}

#[test]
fn lambert_matches_monte_carlo() {
    // Random convex polygons around a receiver, often straddling its tangent plane. The MC
    // estimate has standard error sigma = pi sqrt(f (1 - f) / N); we require agreement within
    // 5 sigma + 1e-4 (a false failure has probability below 1e-6 per case; the generator is
    // seeded, so the outcome is fixed).
    let mut rng = Rng(7);
    let mut straddling = 0;
    for _ in 0..40 {
        let p = rng.v3(2.0);
        let n = rng.v3(1.0).normalize_or(DVec3::Z);
        let c = p + rng.v3(2.0);
        let size = rng.range(0.3, 3.0);
        let poly = random_polygon_3d(&mut rng, c, size);
        let above = poly.iter().filter(|&&x| n.dot(x - p) > 0.0).count();
        if above > 0 && above < poly.len() {
            straddling += 1;
        }
        let exact = lambert(p, n, &poly);
        let (mc, sigma) = mc_projected_solid_angle(&mut rng, p, n, &poly, 100_000);
        assert!(
            (exact - mc).abs() <= 5.0 * sigma + 1e-4,
            "{exact} vs {mc} ± {sigma}"
        );
        assert!((0.0..=PI).contains(&exact));
    }
    assert!(straddling > 5, "{straddling}");
}

#[test]
fn lambert_square_light_over_receiver() {
    // A square light of side s centred at height h over the receiver, parallel: by symmetry
    // four corner rectangles of sides s/2; the form factor of each is the catalogue closed
    // form F(a, b, c) = (1 / 2 pi) [X/sqrt(1+X^2) atan(Y/sqrt(1+X^2)) + (X <-> Y)].
    let f = |a: f64, b: f64, c: f64| {
        let (x, y) = (a / c, b / c);
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
    };
    for &(s, h) in &[(1.0, 1.0), (130.0, 548.7), (0.01, 10.0), (10.0, 0.01)] {
        let l = [
            DVec3::new(-s / 2.0, -s / 2.0, h),
            DVec3::new(-s / 2.0, s / 2.0, h),
            DVec3::new(s / 2.0, s / 2.0, h),
            DVec3::new(s / 2.0, -s / 2.0, h),
        ];
        let offset = DVec3::new(1e6, -2e6, 3e5);
        let lo: Vec<DVec3> = l.iter().map(|&v| v + offset).collect();
        let expect = PI * 4.0 * f(s / 2.0, s / 2.0, h);
        let got = lambert(offset, DVec3::Z, &lo);
        assert!(
            (got - expect).abs() < 1e-9 * expect.max(1e-12) + 1e-12,
            "{s} {h}: {got} vs {expect}"
        );
        // The light faces down, towards the receiver, in this vertex order.
        assert!(emitter_faces(&lo, offset));
    }
}

// ---- bad input never panics, never NaN ---------------------------------------------------

fn special() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(1e300),
        Just(-1e300),
        Just(1e-300),
        -10.0..10.0f64,
        (-10.0..10.0f64).prop_map(|x| x * 1e-6),
        (-10.0..10.0f64).prop_map(|x| x + 1e6),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn degenerate_inputs_do_not_panic_or_nan(v in proptest::collection::vec(special(), 24)) {
        let p2: Vec<DVec2> = v.chunks(2).take(5).map(|c| DVec2::new(c[0], c[1])).collect();
        let p3: Vec<DVec3> = v.chunks(3).take(4).map(|c| DVec3::new(c[0], c[1], c[2])).collect();
        let e = Ellipse { center: DVec2::new(v[20], v[21]), semi_axes: DVec2::new(v[22], v[23]), angle: v[0] };
        prop_assert!(polygon_area(&p2).is_finite());
        prop_assert!(polygon_disk_area(&p2, DVec2::new(v[20], v[21]), v[22]).is_finite());
        prop_assert!(polygon_ellipse_area(&p2, &e).is_finite());
        let n = DVec3::new(v[18], v[19], v[20]).normalize_or_zero();
        let i = lambert(DVec3::new(v[21], v[22], v[23]), n, &p3);
        prop_assert!(i.is_finite() && i >= 0.0);
        let _ = emitter_faces(&p3, DVec3::new(v[0], v[1], v[2]));
        // Beams from garbage: either refused or usable.
        if let Some(b) = Beam::towards_polygon(DVec3::new(v[21], v[22], v[23]), &p3) {
            let c = BeamCuller::new(&b);
            let bx = Aabb::new(DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5]));
            let _ = c.classify(&bx);
            if let Some(f) = project_polygon(&b, &p3, &[], 0) {
                prop_assert!(poly::all_finite2(&f.verts) && f.inv_depth.is_finite());
            }
        }
        let frame = Frame { origin: DVec3::new(v[0], v[1], v[2]), u: DVec3::new(v[3], v[4], v[5]), v: DVec3::new(v[6], v[7], v[8]) };
        if let Some(b) = Beam::new(DVec3::new(v[9], v[10], v[11]), frame, p2.clone(), v[12].abs(), v[13]) {
            let _ = BeamCuller::new(&b).classify(&Aabb::new(DVec3::new(v[14], v[15], v[16]), DVec3::new(v[17], v[18], v[19])));
            if let Some(f) = project_polygon(&b, &p3, &[], 0) {
                prop_assert!(poly::all_finite2(&f.verts) && f.inv_depth.is_finite());
            }
        }
        if let Some(c) = Cone::new(DVec3::new(v[9], v[10], v[11]), frame, e, v[12].abs(), v[13]) {
            let _ = ConeCuller::new(&c).classify(&Aabb::new(DVec3::new(v[14], v[15], v[16]), DVec3::new(v[17], v[18], v[19])));
            if let Some(f) = project_polygon_cone(&c, &p3, &[], 0) {
                prop_assert!(poly::all_finite2(&f.verts) && f.inv_depth.is_finite());
            }
        }
    }
}
