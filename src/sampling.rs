//! Deterministic sampling: a small PCG32 generator seeded per pixel, stratified 2D samples and
//! stratified uniform sampling of a polygon's area.
//!
//! Every pixel gets its own generator from a hash of (seed, i, j, purpose), so an image does
//! not depend on the order pixels are rendered in, nor on the thread count.

use glam::{DVec2, DVec3};

/// What a generator is used for; part of its seed so streams of one pixel are independent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Film positions, light samples and everything else of a point-ray pixel.
    Pixel = 1,
    /// Free for other renderers (the beam renderer's quadrature points, tests).
    Other = 2,
}

/// SplitMix64 finaliser: a bijective 64-bit mixer (used to hash seeds).
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hash of (seed, i, j, purpose) by chained mixing (each step is a bijection of the running
/// state plus one input, so distinct inputs give unrelated outputs).
pub fn hash_pixel(seed: u64, i: u32, j: u32, purpose: Purpose) -> u64 {
    let mut h = mix64(seed);
    h = mix64(h ^ u64::from(i));
    h = mix64(h ^ (u64::from(j) << 32));
    mix64(h ^ purpose as u64)
}

/// PCG32 (XSH RR, 64-bit state; O'Neill 2014).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    state: u64,
    inc: u64,
}

const PCG_MULT: u64 = 6_364_136_223_846_793_005;

impl Rng {
    /// A generator from a 64-bit seed and stream selector.
    pub fn new(seed: u64, stream: u64) -> Rng {
        let mut r = Rng {
            state: 0,
            inc: (stream << 1) | 1,
        };
        r.next_u32();
        r.state = r.state.wrapping_add(seed);
        r.next_u32();
        r
    }

    /// The generator of pixel (i, j) for `purpose` under the image seed `seed`.
    pub fn for_pixel(seed: u64, i: u32, j: u32, purpose: Purpose) -> Rng {
        let h = hash_pixel(seed, i, j, purpose);
        Rng::new(h, mix64(h))
    }

    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        let hi = u64::from(self.next_u32()) << 21;
        let lo = u64::from(self.next_u32()) >> 11;
        ((hi | lo) as f64) * (1.0 / (1u64 << 53) as f64)
    }
}

/// Grid dimensions (nx, ny) with nx * ny = n and nx the largest divisor of n not above
/// sqrt(n) (so nx <= ny; a prime n gives a 1 x n grid, still stratified along y). n >= 1.
pub fn grid_dims(n: u32) -> (u32, u32) {
    debug_assert!(n >= 1);
    let n = n.max(1);
    let mut nx = (f64::from(n).sqrt() as u32).max(1);
    // Correct a float sqrt that is one off either way.
    while nx * nx > n {
        nx -= 1;
    }
    while (nx + 1) * (nx + 1) <= n {
        nx += 1;
    }
    while !n.is_multiple_of(nx) {
        nx -= 1;
    }
    (nx, n / nx)
}

/// Appends `n` jittered samples of the unit square, one per cell of an nx x ny grid
/// ([`grid_dims`]), in row-major cell order. All points lie in [0, 1)^2.
pub fn stratified_2d(n: u32, rng: &mut Rng, out: &mut Vec<DVec2>) {
    let (nx, ny) = grid_dims(n);
    let (sx, sy) = (1.0 / f64::from(nx), 1.0 / f64::from(ny));
    for cy in 0..ny {
        for cx in 0..nx {
            let x = (f64::from(cx) + rng.next_f64()) * sx;
            let y = (f64::from(cy) + rng.next_f64()) * sy;
            // (c + r) / n can round up to 1 when r is just below 1; keep the half-open square.
            out.push(DVec2::new(x.min(ONE_MINUS), y.min(ONE_MINUS)));
        }
    }
}

/// The largest f64 below 1.
const ONE_MINUS: f64 = 1.0 - f64::EPSILON / 2.0;

/// A polygon prepared for area sampling: its triangles, their cumulative area fractions and
/// the unit normal of the side each emits to.
#[derive(Clone, Debug, PartialEq)]
pub struct AreaSampler {
    pub tris: Vec<[DVec3; 3]>,
    /// `cdf[k]` = area of triangles 0..=k over the total; the last entry is exactly 1.
    pub cdf: Vec<f64>,
    pub area: f64,
    /// Per triangle, the unit normal of its front: the polygon's one normal for a planar
    /// light ([`AreaSampler::planar`]), each triangle's own for a folded one
    /// ([`AreaSampler::new`]).
    pub normals: Vec<DVec3>,
}

/// An area sample: the point, its weight `area / N` (the estimator of the integral of f over
/// the polygon is the weighted sum of f at the points) and the unit normal of the front of
/// the triangle it lies on ([`AreaSampler::normals`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaSample {
    pub point: DVec3,
    pub weight: f64,
    pub normal: DVec3,
}

impl AreaSampler {
    /// A sampler of the triangles `tris`, each emitting to its own front (the side its
    /// winding's right-hand normal points to): a light that is not planar is its triangles,
    /// each with its own plane. `None` when the triangles have no area (nothing to sample).
    pub fn new(tris: Vec<[DVec3; 3]>) -> Option<AreaSampler> {
        let normals = tris
            .iter()
            .map(|t| (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero())
            .collect();
        AreaSampler::with_normals(tris, normals)
    }

    /// A sampler of the triangles `tris` of a planar polygon whose front has the unit normal
    /// `normal` (every triangle's, so that a planar light's samples all use the polygon's
    /// normal, not their triangles' rounded ones). `None` as [`AreaSampler::new`].
    pub fn planar(tris: Vec<[DVec3; 3]>, normal: DVec3) -> Option<AreaSampler> {
        let normals = vec![normal; tris.len()];
        AreaSampler::with_normals(tris, normals)
    }

    fn with_normals(tris: Vec<[DVec3; 3]>, normals: Vec<DVec3>) -> Option<AreaSampler> {
        let mut cdf = Vec::with_capacity(tris.len());
        let mut acc = 0.0;
        for t in &tris {
            acc += 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
            cdf.push(acc);
        }
        if !(acc > 0.0 && acc.is_finite()) {
            return None;
        }
        for c in &mut cdf {
            *c /= acc;
        }
        *cdf.last_mut()? = 1.0;
        Some(AreaSampler {
            tris,
            cdf,
            area: acc,
            normals,
        })
    }

    /// Appends `n` stratified uniform samples of the area: stratified unit-square samples
    /// whose first coordinate picks a triangle by the area CDF and is remapped into [0, 1)
    /// within that triangle's span, then mapped square-to-triangle.
    pub fn sample(
        &self,
        n: u32,
        rng: &mut Rng,
        scratch: &mut Vec<DVec2>,
        out: &mut Vec<AreaSample>,
    ) {
        scratch.clear();
        stratified_2d(n, rng, scratch);
        let weight = self.area / f64::from(n.max(1));
        for s in scratch.iter() {
            // Step 1: triangle choice by the CDF (first k with s.x < cdf[k]).
            let k = self
                .cdf
                .partition_point(|&c| c <= s.x)
                .min(self.cdf.len() - 1);
            let lo = if k == 0 { 0.0 } else { self.cdf[k - 1] };
            let span = self.cdf[k] - lo;
            // Step 2: remap s.x into [0, 1) inside that triangle's slice of the CDF.
            let u = if span > 0.0 {
                ((s.x - lo) / span).clamp(0.0, ONE_MINUS)
            } else {
                0.0
            };
            // Step 3: square to triangle (uniform by area).
            let r = u.sqrt();
            let (a, b) = (1.0 - r, s.y * r);
            let [p0, p1, p2] = self.tris[k];
            out.push(AreaSample {
                point: p0 + (p1 - p0) * a + (p2 - p0) * b,
                weight,
                normal: self.normals[k],
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_dims_factor_n() {
        for n in 1..200 {
            let (nx, ny) = grid_dims(n);
            assert_eq!(nx * ny, n);
            assert!(nx <= ny);
            // No divisor of n lies strictly between nx and sqrt(n).
            for d in nx + 1..=ny {
                if d * d <= n {
                    assert_ne!(n % d, 0, "n={n} d={d}");
                }
            }
        }
        assert_eq!(grid_dims(16), (4, 4));
        assert_eq!(grid_dims(12), (3, 4));
        assert_eq!(grid_dims(7), (1, 7));
    }

    #[test]
    fn stratified_samples_fill_each_cell_once() {
        let mut rng = Rng::new(7, 3);
        for n in [1u32, 6, 16, 17] {
            let mut v = Vec::new();
            stratified_2d(n, &mut rng, &mut v);
            let (nx, ny) = grid_dims(n);
            let mut seen = vec![0; n as usize];
            for p in &v {
                assert!((0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y));
                let c = (p.y * f64::from(ny)) as u32 * nx + (p.x * f64::from(nx)) as u32;
                seen[c as usize] += 1;
            }
            assert!(seen.iter().all(|&s| s == 1), "n={n}");
        }
    }

    #[test]
    fn rng_is_deterministic_and_roughly_uniform() {
        let mut a = Rng::for_pixel(5, 10, 20, Purpose::Pixel);
        let mut b = Rng::for_pixel(5, 10, 20, Purpose::Pixel);
        let mut c = Rng::for_pixel(5, 20, 10, Purpose::Pixel);
        let (xa, xb, xc) = (a.next_u32(), b.next_u32(), c.next_u32());
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
        // Mean of 1e5 uniforms: SE = 1/sqrt(12e5) ~ 9.1e-4; allow 5 SE.
        let n = 100_000;
        let mean: f64 = (0..n).map(|_| a.next_f64()).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 5.0 * 9.2e-4, "{mean}");
    }

    #[test]
    fn area_samples_are_uniform_over_an_l_shape() {
        // L-shape = unit squares [0,1]x[0,1] and [1,2]x[0,1] and [0,1]x[1,2], as 6 triangles
        // of unequal total per square (split differently); each square must get 1/3.
        let q = |x: f64, y: f64| DVec3::new(x, y, 0.0);
        let tris = vec![
            [q(0., 0.), q(1., 0.), q(1., 1.)],
            [q(0., 0.), q(1., 1.), q(0., 1.)],
            [q(1., 0.), q(2., 0.), q(2., 1.)],
            [q(1., 0.), q(2., 1.), q(1., 1.)],
            [q(0., 1.), q(1., 1.), q(1., 2.)],
            [q(0., 1.), q(1., 2.), q(0., 2.)],
        ];
        let s = AreaSampler::new(tris).unwrap();
        assert!((s.area - 3.0).abs() < 1e-15);
        let mut rng = Rng::new(1, 1);
        let (mut scratch, mut out) = (Vec::new(), Vec::new());
        s.sample(3600, &mut rng, &mut scratch, &mut out);
        assert_eq!(out.len(), 3600);
        let total_w: f64 = out.iter().map(|a| a.weight).sum();
        assert!((total_w - 3.0).abs() < 1e-12);
        let mut counts = [0usize; 3];
        for a in &out {
            let p = a.point;
            assert!(p.x >= 0.0 && p.y >= 0.0 && p.x <= 2.0 && p.y <= 2.0);
            assert!(!(p.x > 1.0 && p.y > 1.0), "outside the L: {p:?}");
            let k = if p.x > 1.0 {
                1
            } else if p.y > 1.0 {
                2
            } else {
                0
            };
            counts[k] += 1;
        }
        // A 60 x 60 grid: the CDF steps 1/3, 2/3 fall on column edges, so stratification
        // gives each square exactly 1200 samples (a plain random choice would be off by ~28).
        for c in counts {
            assert!((c as i64 - 1200).abs() <= 1, "{counts:?}");
        }
    }

    #[test]
    fn zero_area_polygon_has_no_sampler() {
        let p = DVec3::ONE;
        assert!(AreaSampler::new(vec![[p, p, p]]).is_none());
        assert!(AreaSampler::new(vec![]).is_none());
    }
}
