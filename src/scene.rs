//! The scene model: flat arrays of vertices, polygons, triangles, materials and lights.
//!
//! Polygons stay polygons: each is a loop of vertex indices; its triangles (from a
//! triangulation that is correct for concave and slightly non-planar polygons) index the same
//! vertex array and keep the polygon's winding, and `tri_polygon` maps each triangle back to its
//! polygon, so later code can tell a real edge from an internal diagonal.

use crate::triangulate;
use beams::Aabb;
use glam::DVec3;

/// Pinhole camera (CONVENTIONS.md): `fov_y_deg` is the full vertical field of view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: DVec3,
    pub target: DVec3,
    pub up: DVec3,
    pub fov_y_deg: f64,
}

/// Lambertian, two-sided; `emission` is the radiance of the front side (zero: not emissive).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub albedo: DVec3,
    pub emission: DVec3,
}

impl Material {
    /// The material of faces that have none: 0.8 grey.
    pub fn default_grey() -> Material {
        Material {
            name: "default".into(),
            albedo: DVec3::splat(0.8),
            emission: DVec3::ZERO,
        }
    }

    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

/// A polygon: `polygon_verts[first .. first + count]` are indices into `positions`;
/// `triangles[first_tri .. first_tri + tri_count]` are its triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polygon {
    pub first: u32,
    pub count: u32,
    pub first_tri: u32,
    pub tri_count: u32,
    pub material: u32,
    /// Unit normal by Newell's method (right-hand rule over the vertex order).
    pub normal: DVec3,
    /// Area (sum of its triangles' areas).
    pub area: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// Intensity in W/sr per channel; hard shadows.
    Point { position: DVec3, intensity: DVec3 },
    /// An emissive polygon (its material's `emission` is the radiance of its front side).
    Area { polygon: u32 },
    /// A sphere of uniform radiance (W/(m^2 sr) per channel) seen from every side. It only
    /// lights the scene: it is not geometry, so the camera does not see it and it casts no
    /// shadow. Soft shadows (exact by shadow cones, or sampled uniformly in its cone).
    Sphere {
        center: DVec3,
        radius: f64,
        radiance: DVec3,
    },
    /// A distant round light (the sun): a disk of directions about the unit `direction`
    /// (pointing FROM the scene TOWARD the light) of full angular diameter
    /// `angular_diameter` (radians), of uniform radiance; invisible to the camera.
    Distant {
        direction: DVec3,
        angular_diameter: f64,
        radiance: DVec3,
    },
}

/// What loading skipped or noticed, reported in the render summary.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadStats {
    /// Faces with fewer than 3 distinct vertices or zero area.
    pub degenerate_faces: usize,
    /// Triangles of otherwise valid polygons dropped for zero area.
    pub degenerate_triangles: usize,
    /// Faces whose vertex loop is not a simple polygon (self-crossing, winding round twice, or
    /// folded by non-planarity); they are kept, filled by the nonzero winding rule
    /// ([`crate::triangulate::Triangulation::partition`]).
    pub non_simple_faces: usize,
    /// Of those, the emissive ones (area lights).
    pub non_simple_lights: usize,
    /// Of the non-simple faces, those not partitioned: too large or crossing themselves too
    /// often ([`crate::triangulate::WINDING_MAX_VERTICES`],
    /// [`crate::triangulate::WINDING_MAX_CROSSINGS`],
    /// [`crate::triangulate::WINDING_MAX_TOUCHES`]), or whose rounded arrangement spade refused
    /// also after the coarser snapping (`tol::WINDING_SNAP_RETRY_REL`; none in the tests'
    /// random and lattice loops): ear clipping's triangles, which may overlap and stray
    /// outside the face.
    pub unpartitioned_faces: usize,
    /// Of those, the emissive ones: their light is wrong where the triangles overlap.
    pub unpartitioned_lights: usize,
    /// Faces skipped because their area is out of the f64 range (overflows, or is below the
    /// smallest normal double): sides beyond about 1e+-154.
    pub out_of_range_faces: usize,
    pub warnings: Vec<String>,
}

#[derive(Clone, Debug)]
pub struct Scene {
    pub camera: Camera,
    pub width: u32,
    pub height: u32,
    pub positions: Vec<DVec3>,
    pub polygon_verts: Vec<u32>,
    pub polygons: Vec<Polygon>,
    pub triangles: Vec<[u32; 3]>,
    pub tri_polygon: Vec<u32>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    pub stats: LoadStats,
}

impl Scene {
    pub fn new(camera: Camera, width: u32, height: u32) -> Scene {
        Scene {
            camera,
            width,
            height,
            positions: Vec::new(),
            polygon_verts: Vec::new(),
            polygons: Vec::new(),
            triangles: Vec::new(),
            tri_polygon: Vec::new(),
            materials: Vec::new(),
            lights: Vec::new(),
            stats: LoadStats::default(),
        }
    }

    pub fn add_material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        (self.materials.len() - 1) as u32
    }

    /// Vertex positions of polygon `p`, in order.
    pub fn polygon_positions(&self, p: u32) -> impl Iterator<Item = DVec3> + '_ {
        let poly = &self.polygons[p as usize];
        self.polygon_verts[poly.first as usize..(poly.first + poly.count) as usize]
            .iter()
            .map(|&i| self.positions[i as usize])
    }

    /// The three corners of triangle `t`.
    pub fn triangle_positions(&self, t: u32) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t as usize];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Adds a polygon with its own new vertices. Returns its index, or `None` when it is
    /// degenerate (fewer than 3 distinct vertices or zero area): then it is skipped and
    /// counted in `stats`. Emissive materials make it an area light.
    pub fn add_polygon(&mut self, verts: &[DVec3], material: u32) -> Option<u32> {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(verts);
        let idx: Vec<u32> = (0..verts.len() as u32).map(|i| base + i).collect();
        let r = self.add_polygon_indexed(&idx, material);
        if r.is_none() {
            self.positions.truncate(base as usize);
        }
        r
    }

    /// Adds a polygon over existing vertices (`idx` into `positions`). Returns `None` (and
    /// counts it in `stats.degenerate_faces`) when it is degenerate or an index is out of
    /// range, or (counted in `stats.out_of_range_faces`) when its area is out of the f64
    /// range. Degeneracy is scale-free: the same polygon at any scale is kept or not alike. Its triangles come from [`crate::triangulate::triangulate`], correct for concave
    /// and slightly non-planar polygons; zero-area triangles are dropped and counted in
    /// `stats.degenerate_triangles`.
    pub fn add_polygon_indexed(&mut self, idx: &[u32], material: u32) -> Option<u32> {
        if idx.iter().any(|&i| i as usize >= self.positions.len())
            || material as usize >= self.materials.len()
        {
            self.stats.degenerate_faces += 1;
            return None;
        }
        let pts: Vec<DVec3> = idx.iter().map(|&i| self.positions[i as usize]).collect();
        let Some(tri) = triangulate::triangulate(&pts) else {
            self.stats.degenerate_faces += 1;
            return None;
        };
        // Areas and the normal on the loop scaled by a power of two (exact), so that they do
        // not overflow or vanish at any scale; the area is scaled back at the end.
        let Some((spts, k)) = triangulate::normalize_scale(&pts) else {
            self.stats.degenerate_faces += 1;
            return None;
        };
        // Keep the triangles with nonzero 3D area (a projected-positive ear always has one,
        // but a relaxed ear of a non-simple loop may not).
        // A non-simple loop's partition adds vertices where its edges cross: appended to
        // `positions` once the polygon is kept (indices from `base` on).
        if tri.steiner.iter().any(|p| !p.is_finite()) {
            self.stats.degenerate_faces += 1;
            return None;
        }
        let base = self.positions.len();
        let sst: Vec<DVec3> = tri
            .steiner
            .iter()
            .map(|&p| beams::poly::scale_pow2(p, -k))
            .collect();
        let scaled = |i: usize| {
            if i < spts.len() {
                spts[i]
            } else {
                sst[i - spts.len()]
            }
        };
        let index = |i: usize| {
            if i < idx.len() {
                idx[i]
            } else {
                (base + i - idx.len()) as u32
            }
        };
        let mut kept: Vec<[u32; 3]> = Vec::with_capacity(tri.tris.len());
        let mut area = 0.0;
        for t in &tri.tris {
            let [a, b, c] = t.map(scaled);
            let ta = 0.5 * (b - a).cross(c - a).length();
            if ta > 0.0 && ta.is_finite() {
                kept.push(t.map(index));
                area += ta;
            } else {
                self.stats.degenerate_triangles += 1;
            }
        }
        let n = triangulate::newell(&spts);
        let nlen = n.length();
        if kept.is_empty() || nlen == 0.0 || !nlen.is_finite() {
            self.stats.degenerate_faces += 1;
            return None;
        }
        // The true area is area * 4^k: beyond the f64 range (sides beyond about 1e+-154) the
        // polygon cannot be rendered (light sampling and shading divide by its area).
        let area = beams::poly::scale_pow2_f64(area, 2 * k);
        if !(area.is_finite() && area >= f64::MIN_POSITIVE) {
            self.stats.out_of_range_faces += 1;
            return None;
        }
        if !tri.simple {
            let emissive = self.materials[material as usize].is_emissive();
            self.stats.non_simple_faces += 1;
            self.stats.non_simple_lights += emissive as usize;
            if !tri.partition {
                self.stats.unpartitioned_faces += 1;
                self.stats.unpartitioned_lights += emissive as usize;
            }
        }
        self.positions.extend_from_slice(&tri.steiner);
        let p = self.polygons.len() as u32;
        let first_tri = self.triangles.len() as u32;
        for t in kept {
            self.triangles.push(t);
            self.tri_polygon.push(p);
        }
        let first = self.polygon_verts.len() as u32;
        self.polygon_verts.extend_from_slice(idx);
        self.polygons.push(Polygon {
            first,
            count: idx.len() as u32,
            first_tri,
            tri_count: self.triangles.len() as u32 - first_tri,
            material,
            normal: n / nlen,
            area,
        });
        if self.materials[material as usize].is_emissive() {
            self.lights.push(Light::Area { polygon: p });
        }
        Some(p)
    }

    /// Bounding box of the triangles' vertices (empty for a scene without triangles). Vertices
    /// no triangle uses (those of skipped degenerate faces, unused OBJ `v` lines) are not
    /// geometry: a skipped face at 1e100 once set the scene's scale and rendered it black.
    pub fn bounds(&self) -> Aabb {
        self.triangle_vertices().fold(Aabb::EMPTY, Aabb::grow)
    }

    /// The bounding box of polygon `p`'s vertices.
    pub fn polygon_bounds(&self, p: u32) -> Aabb {
        self.polygon_positions(p).fold(Aabb::EMPTY, Aabb::grow)
    }

    /// The vertices of every triangle (repeated where shared).
    pub fn triangle_vertices(&self) -> impl Iterator<Item = DVec3> + '_ {
        self.triangles
            .iter()
            .flatten()
            .map(|&i| self.positions[i as usize])
    }

    /// Adds a sphere light (not geometry: see [`Light::Sphere`]).
    pub fn add_sphere_light(&mut self, center: DVec3, radius: f64, radiance: DVec3) {
        self.lights.push(Light::Sphere {
            center,
            radius,
            radiance,
        });
    }

    /// Adds a distant light; `direction` (toward the light) is normalised here,
    /// `angular_diameter` is in radians.
    pub fn add_distant_light(&mut self, direction: DVec3, angular_diameter: f64, radiance: DVec3) {
        self.lights.push(Light::Distant {
            direction: direction.normalize_or_zero(),
            angular_diameter,
            radiance,
        });
    }

    pub fn add_point_light(&mut self, position: DVec3, intensity: DVec3) {
        self.lights.push(Light::Point {
            position,
            intensity,
        });
    }

    /// The same scene with every length multiplied by `2^k`: vertex positions, the camera's
    /// eye and target, polygon areas (by `4^k`), point and sphere lights' positions, sphere
    /// radii and point intensities (by `4^k`, so that irradiance `I / r^2` stays the same).
    /// Radiances, albedos, directions and angles do not change. Powers of two are exact in
    /// binary floating point, so the scaled scene is the same scene in other units, bit for
    /// bit, as long as no value leaves the normal f64 range (areas go out of it first: sides
    /// beyond about 1e+-154, the loader's limit).
    pub fn scaled_pow2(&self, k: i32) -> Scene {
        use beams::poly::{scale_pow2, scale_pow2_f64};
        let mut s = self.clone();
        for p in &mut s.positions {
            *p = scale_pow2(*p, k);
        }
        for p in &mut s.polygons {
            p.area = scale_pow2_f64(p.area, 2 * k);
        }
        s.camera.eye = scale_pow2(s.camera.eye, k);
        s.camera.target = scale_pow2(s.camera.target, k);
        for l in &mut s.lights {
            match l {
                Light::Point {
                    position,
                    intensity,
                } => {
                    *position = scale_pow2(*position, k);
                    *intensity = scale_pow2(*intensity, 2 * k);
                }
                Light::Sphere { center, radius, .. } => {
                    *center = scale_pow2(*center, k);
                    *radius = scale_pow2_f64(*radius, k);
                }
                Light::Area { .. } | Light::Distant { .. } => {}
            }
        }
        s
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// An empty 8 x 8 scene seen from (0, 0, -5) with the default grey as material 0 (also
    /// used by other modules' unit tests).
    pub(crate) fn scene() -> Scene {
        let cam = Camera {
            eye: DVec3::new(0.0, 0.0, -5.0),
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov_y_deg: 40.0,
        };
        let mut s = Scene::new(cam, 8, 8);
        s.add_material(Material::default_grey());
        s
    }

    #[test]
    fn concave_polygon_keeps_area_and_winding() {
        // A U shape (area 5) in z = 0, counter-clockwise seen from +z.
        let mut s = scene();
        let u = [
            (0.0, 0.0),
            (3.0, 0.0),
            (3.0, 2.0),
            (2.0, 2.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
        ]
        .map(|(x, y)| DVec3::new(x, y, 0.0));
        let p = s.add_polygon(&u, 0).unwrap();
        let poly = s.polygons[p as usize];
        assert_eq!(poly.area, 5.0);
        assert_eq!(poly.normal, DVec3::Z);
        assert_eq!(poly.tri_count, 6);
        for t in 0..s.triangles.len() as u32 {
            let [a, b, c] = s.triangle_positions(t);
            assert!((b - a).cross(c - a).z > 0.0);
        }
        assert!(s.lights.is_empty());
        assert_eq!(s.bounds().max, DVec3::new(3.0, 2.0, 0.0));
    }

    #[test]
    fn degenerate_polygons_are_skipped_and_counted() {
        let mut s = scene();
        let line = [DVec3::ZERO, DVec3::X, 2.0 * DVec3::X];
        assert!(s.add_polygon(&line, 0).is_none());
        assert!(s.add_polygon(&line[..2], 0).is_none());
        assert!(
            s.add_polygon(&[DVec3::ZERO, DVec3::NAN, DVec3::Y], 0)
                .is_none()
        );
        assert!(s.add_polygon_indexed(&[0, 1, 99], 0).is_none());
        assert_eq!(s.stats.degenerate_faces, 4);
        assert!(s.positions.is_empty() && s.polygons.is_empty());
        assert!(s.bounds().is_empty());
    }

    /// Polygons of any size whose area the doubles can hold load with the unit polygon's
    /// normal and triangles (areas of 1e+-75 once left the f64 range while squared and the
    /// faces were dropped as degenerate); beyond, they are counted as out of range, not as
    /// degenerate.
    #[test]
    fn polygons_load_at_every_representable_scale() {
        let u = [(0.0, 0.0), (3.0, 0.0), (3.0, 2.0), (1.0, 1.0), (0.0, 2.0)]
            .map(|(x, y)| DVec3::new(x, 0.5 * x, y));
        let mut s0 = scene();
        let p0 = s0.add_polygon(&u, 0).unwrap();
        let want = s0.polygons[p0 as usize];
        for e in [-150, -100, -80, -75, -60, 60, 75, 80, 100, 150] {
            let f = 10f64.powi(e);
            let mut s = scene();
            let p = s.add_polygon(&u.map(|v| v * f), 0);
            let p = p.unwrap_or_else(|| panic!("scale {f:e} dropped: {:?}", s.stats));
            let got = s.polygons[p as usize];
            // Rounding of the scaled coordinates moves the normal by ulps.
            assert!((got.normal - want.normal).length() <= 1e-12, "scale {f:e}");
            assert_eq!(got.tri_count, want.tri_count);
            assert!((got.area / (f * f) - want.area).abs() <= 1e-12 * want.area);
        }
        for f in [1e-160, 1e160, 1e300] {
            let mut s = scene();
            assert!(s.add_polygon(&u.map(|v| v * f), 0).is_none());
            assert_eq!(
                (s.stats.out_of_range_faces, s.stats.degenerate_faces),
                (1, 0)
            );
        }
    }

    #[test]
    fn emissive_polygon_becomes_an_area_light() {
        let mut s = scene();
        let m = s.add_material(Material {
            name: "lamp".into(),
            albedo: DVec3::ZERO,
            emission: DVec3::ONE,
        });
        let sq = [DVec3::ZERO, DVec3::Z, DVec3::new(1.0, 0.0, 1.0), DVec3::X];
        let p = s.add_polygon(&sq, m).unwrap();
        assert_eq!(s.lights, vec![Light::Area { polygon: p }]);
        assert_eq!(s.polygons[p as usize].normal, DVec3::Y);
    }
}
