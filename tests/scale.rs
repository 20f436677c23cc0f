//! Scale and translation invariance: the same small scene (a floor, an occluder, an area
//! light, camera included) scaled by 10^-150 .. 10^150 or moved far from the origin renders
//! like the unit scene with every method, and every shipped scene scaled by powers of two
//! renders the same bits (depth scaled alike). Floating point is scale-invariant; what is not is any
//! absolute length, and two were found this way: the film plane at distance 1 from the eye
//! (10^15: one unit is a few ulps of the coordinates, primary rays came out wrong and the
//! image mostly black; 10^-15: the scene lay below the beams' smallest clipping parameter, a
//! black image without a single fallback), and the ray offset (the last test).

use glam::DVec3;
use svazek::scene::{Camera, Material, Scene};
use svazek::shading::{Method, RenderContext, RenderOptions, Shadows};

mod common;

fn no_progress(_: u64) {}

/// Every method and shadow mode.
const METHODS: [(Method, Shadows); 5] = [
    (Method::Ray, Shadows::Sampled),
    (Method::Ray, Shadows::Exact),
    (Method::Beam, Shadows::Sampled),
    (Method::Beam, Shadows::Exact),
    (Method::Cone, Shadows::Exact),
];

/// The scene scaled by `s` about the origin, then moved by `t`; its light is a square area
/// light, or with `sphere` a sphere light (round lights: exact shadow cones for beams and
/// cones, sampled for point rays).
fn scene_with(t: DVec3, s: f64, sphere: bool) -> Scene {
    scene_looking(t, s, sphere, 1.0)
}

/// [`scene_with`] with the camera's look-at point `far` times as far from the eye (the same
/// view direction).
fn scene_looking(t: DVec3, s: f64, sphere: bool, far: f64) -> Scene {
    let m = |x: f64, y: f64, z: f64| t + DVec3::new(x, y, z) * s;
    let cam = Camera {
        eye: m(0.0, 3.0, -4.0),
        target: m(0.0, 3.0 - 3.0 * far, -4.0 + 4.0 * far),
        up: DVec3::Y,
        fov_y_deg: 45.0,
    };
    let mut sc = Scene::new(cam, 32, 32);
    let mut material = |albedo, emission| {
        sc.add_material(Material {
            name: "m".into(),
            albedo,
            emission,
        })
    };
    let grey = material(DVec3::splat(0.5), DVec3::ZERO);
    let light = material(DVec3::ZERO, DVec3::splat(3.0));
    let square = |r: f64, y: f64| [m(-r, y, -r), m(-r, y, r), m(r, y, r), m(r, y, -r)];
    let [a, b, c, d] = square(0.5, 2.0);
    let mut polys = vec![(square(2.0, 0.0), grey), (square(0.3, 0.8), grey)];
    if sphere {
        sc.add_sphere_light(m(0.2, 2.2, 0.1), 0.4 * s, DVec3::splat(8.0));
    } else {
        polys.push(([a, d, c, b], light));
    }
    for (verts, mat) in polys {
        assert!(
            sc.add_polygon(&verts, mat).is_some(),
            "scale {s:e}: a polygon was dropped"
        );
    }
    sc
}

/// Red channel and shadow layer of a render.
/// The scene with the area light.
fn scene(t: DVec3, s: f64) -> Scene {
    scene_with(t, s, false)
}

fn render(sc: &Scene, method: Method, shadows: Shadows) -> (Vec<f32>, Vec<f32>) {
    let opts = RenderOptions {
        method,
        shadows,
        spp: 4,
        light_samples: 4,
        ..RenderOptions::default()
    };
    let image = svazek::render(&RenderContext::new(sc, opts).unwrap(), &no_progress);
    (image.rgb.iter().map(|p| p[0]).collect(), image.shadow)
}

fn mean_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn scaled_and_moved_scenes_render_like_the_unit_scene() {
    for ((method, shadows), sphere) in METHODS.into_iter().flat_map(|m| [(m, false), (m, true)]) {
        let (rgb0, shadow0) = render(&scene_with(DVec3::ZERO, 1.0, sphere), method, shadows);
        let mean = rgb0.iter().sum::<f32>() / rgb0.len() as f32;
        assert!(
            mean > 0.02,
            "{method:?}, sphere {sphere}: the unit scene is dark ({mean})"
        );
        for (t, s) in [
            (0.0, 1e-60),
            (0.0, 1e-30),
            (0.0, 1e-15),
            (0.0, 1e-3),
            (0.0, 1e3),
            (0.0, 1e15),
            (0.0, 1e30),
            (0.0, 1e60),
            (0.0, 1e-150),
            (0.0, 1e-100),
            (0.0, 1e100),
            (0.0, 1e150),
            (1e6, 1.0),
            (1e9, 1e3),
            (1e155, 1e150),
        ] {
            let moved = scene_with(DVec3::new(t, -0.5 * t, 0.25 * t), s, sphere);
            let (rgb, shadow) = render(&moved, method, shadows);
            // Same film samples and light samples; what differs is rounding, which can flip
            // a sample grazing the occluder's edge (1/16 of a pixel's shadow) and moves the
            // beams' and cones' quadrature by ulps: a few pixels up to 1e-2, 1e-5 on average
            // (a lost shadow or a black image is 0.03 on average).
            let (d_rgb, d_shadow) = (max_diff(&rgb, &rgb0), max_diff(&shadow, &shadow0));
            let mean = mean_diff(&rgb, &rgb0);
            assert!(
                d_rgb <= 1e-2 && mean <= 5e-5 && d_shadow <= 0.07,
                "{method:?}/{shadows:?}, sphere {sphere}, scale {s:e}, moved {t:e}: radiance \
                 {d_rgb} max, {mean} mean; shadow {d_shadow} max"
            );
        }
    }
}

/// The look-at point only gives the view direction: 10^6 .. 10^20 times farther than the
/// scene, the same image (beams once put their film plane there, and a target 10^12 times
/// beyond the scene blacked their image out).
#[test]
fn a_far_look_at_point_does_not_change_the_image() {
    for (method, shadows) in [
        (Method::Ray, Shadows::Sampled),
        (Method::Beam, Shadows::Exact),
        (Method::Cone, Shadows::Exact),
    ] {
        let (rgb0, _) = render(&scene(DVec3::ZERO, 1.0), method, shadows);
        for far in [1e-3, 1e6, 1e12, 1e20] {
            let (rgb, _) = render(
                &scene_looking(DVec3::ZERO, 1.0, false, far),
                method,
                shadows,
            );
            let d = max_diff(&rgb, &rgb0);
            assert!(
                d <= 5e-3,
                "{method:?}, target {far:e} x farther: max difference {d}"
            );
        }
    }
}

/// Far from the origin the rounding of hit points outgrows `RAY_OFFSET_REL` of the diagonal,
/// and shadow rays then hit the surface they leave: with the offset at that alone, the
/// scene moved 10^8 away (2 * 10^7 diagonals) rendered a shadow layer off by 1.4e-3 on
/// average, up to 0.125 ("acne", growing with the distance). The offset now grows with the
/// coordinates (`RAY_OFFSET_COORD_REL`); the moved scenes' shadow layers are the scene's at
/// the origin but for a sample (of 16 per pixel) that grazes the occluder's edge.
#[test]
fn shadow_rays_far_from_the_origin_do_not_shadow_their_own_surface() {
    let render_shadow = |t: DVec3| {
        let scene = scene(t, 1.0);
        let opts = RenderOptions {
            spp: 4,
            light_samples: 4,
            ..RenderOptions::default()
        };
        let ctx = RenderContext::new(&scene, opts).unwrap();
        svazek::raytrace::render(&ctx, &no_progress).shadow
    };
    let base = render_shadow(DVec3::ZERO);
    for off in [1e6, 1e8, 1e9, 1e10] {
        let got = render_shadow(DVec3::new(off, -0.5 * off, 0.25 * off));
        let diff: Vec<f32> = got.iter().zip(&base).map(|(a, b)| (a - b).abs()).collect();
        let mean = diff.iter().sum::<f32>() / diff.len() as f32;
        let max = diff.iter().fold(0.0f32, |a, &b| a.max(b));
        assert!(
            mean <= 5e-4 && max <= 0.07,
            "offset {off:e}: mean {mean} max {max}"
        );
    }
}

/// Powers of two are exact, so a scene scaled by 2^k is the same scene in other units, and
/// the renderers compute the same bits for it: radiance and shadow layers equal, depth
/// scaled by 2^k. Within `tol::SCENE_EXPONENT_BAND` (largest coordinate up to 2^64) that is
/// the renderers' own equivariance; beyond, they render a copy scaled back into the band.
/// Without that copy the shipped scenes rendered black or wrong from about 2^250 (Cornell
/// box: k = 250) and below about 2^-290 (k = -300): area lights were dropped (a cross
/// product's squares overflow) and sampled geometry terms divide by a fourth power of the
/// scale. k reaches -520 and 480, where the scenes' areas stay normal doubles (the loader
/// holds faces to sides of about 1e+-154). The f32 depth layer is clamped to the positive
/// f32 range (a hit's depth never reads as background, 0).
#[test]
fn shipped_scenes_scaled_by_powers_of_two_render_the_same_bits() {
    for (name, s) in common::shipped_scenes(12) {
        let (_, k0) = svazek::shading::normalized(&s);
        assert_eq!(k0, 0, "{name}: an ordinary scene is used as it is");
        for (method, shadows) in METHODS {
            let opts = RenderOptions {
                method,
                shadows,
                spp: 2,
                light_samples: 2,
                ..RenderOptions::default()
            };
            let base = svazek::render(&RenderContext::new(&s, opts).unwrap(), &no_progress);
            let mean = base.rgb.iter().flatten().sum::<f32>() / base.rgb.len() as f32;
            assert!(mean > 1e-3, "{name} {method:?}: dark ({mean})");
            for k in [
                -520, -400, -250, -100, -60, -1, 1, 7, 60, 100, 250, 400, 480,
            ] {
                let t = s.scaled_pow2(k);
                let ctx = RenderContext::new(&t, opts).unwrap();
                let r = svazek::render(&ctx, &no_progress);
                let at = format!("{name} {method:?}/{shadows:?} scaled by 2^{k}");
                assert!(r.rgb == base.rgb, "{at}: radiance differs");
                assert!(r.shadow == base.shadow, "{at}: shadow layer differs");
                for (z, z0) in r.depth.iter().zip(&base.depth) {
                    let want = if *z0 == 0.0 {
                        0.0
                    } else {
                        (f64::from(*z0) * 2f64.powi(k))
                            .clamp(f64::from(f32::from_bits(1)), f64::from(f32::MAX))
                            as f32
                    };
                    assert_eq!(*z, want, "{at}: depth");
                }
            }
        }
    }
}

/// `Scene::scaled_pow2` is the scene built at that scale: the polygons added afresh over the
/// scaled vertices get the same triangles, normals and areas, bit for bit (the loader computes
/// areas and normals on each face scaled by a power of two, which is exact). The renderers
/// do not read `Polygon::area`, so no render test notices a wrong area; this one does.
#[test]
fn scaled_pow2_is_the_scene_built_at_that_scale() {
    for (name, s) in common::shipped_scenes(4) {
        for k in [-500, -100, -1, 3, 100, 450] {
            let t = s.scaled_pow2(k);
            let mut fresh = Scene::new(t.camera, t.width, t.height);
            fresh.positions = t.positions.clone();
            fresh.materials = t.materials.clone();
            for (i, p) in s.polygons.iter().enumerate() {
                let idx = &s.polygon_verts[p.first as usize..(p.first + p.count) as usize];
                let q = fresh.add_polygon_indexed(idx, p.material);
                assert_eq!(q, Some(i as u32), "{name} 2^{k}: polygon {i} not re-added");
                let (a, b) = (&t.polygons[i], &fresh.polygons[i]);
                assert_eq!(a.area, b.area, "{name} 2^{k}: polygon {i}'s area");
                assert_eq!(a.normal, b.normal, "{name} 2^{k}: polygon {i}'s normal");
            }
            assert_eq!(t.triangles, fresh.triangles, "{name} 2^{k}: triangles");
            assert_eq!(
                t.tri_polygon, fresh.tri_polygon,
                "{name} 2^{k}: tri_polygon"
            );
        }
    }
}

/// The look-at point gives only the view direction, and a far point light only its direction
/// and irradiance; neither makes the scene larger. Before the scaled copy, a target 10^100
/// times beyond the scene and a point light 10^100 away (intensity 10^200, irradiance about 1)
/// rendered like the near ones; normalising on the largest coordinate *including* them
/// shrinks the geometry by about 2^-330, beyond what the renderers follow (2^-290): black.
#[test]
fn a_far_look_at_point_or_point_light_does_not_black_out_the_scene() {
    for (method, shadows) in [
        (Method::Ray, Shadows::Sampled),
        (Method::Beam, Shadows::Exact),
        (Method::Cone, Shadows::Exact),
    ] {
        let (rgb0, _) = render(&scene(DVec3::ZERO, 1.0), method, shadows);
        let (rgb, _) = render(
            &scene_looking(DVec3::ZERO, 1.0, false, 1e100),
            method,
            shadows,
        );
        let d = max_diff(&rgb, &rgb0);
        assert!(
            d <= 5e-3,
            "{method:?}: target 1e100 x farther: max difference {d}"
        );
        let lit = |dist: f64| {
            let mut s = scene(DVec3::ZERO, 1.0);
            s.add_point_light(DVec3::new(0.0, dist, 0.0), DVec3::splat(dist * dist));
            render(&s, method, shadows).0
        };
        // A small scene (scaled up) with a target 1e280 x farther: the target caps the
        // scaling (it must stay finite), and the image is still the unit scene's.
        let (rgb, _) = render(
            &scene_looking(DVec3::ZERO, 1e-30, false, 1e280),
            method,
            shadows,
        );
        let d = max_diff(&rgb, &rgb0);
        assert!(
            d <= 5e-3,
            "{method:?}: scale 1e-30, target 1e280 x farther: {d}"
        );
        let (near, far) = (lit(1e20), lit(1e100));
        let d = max_diff(&far, &near);
        assert!(
            d <= 5e-3,
            "{method:?}: point light 1e100 vs 1e20 away: max difference {d}"
        );
    }
}

/// A point light far above the scene casts, with beams' exact hard shadows, the shadow of a
/// parallel light: lights 10^8 .. 10^30 away (intensity d^2, so the irradiance stays about 1)
/// give the image of one 10^6 away (where the perspective differs by 1e-6). The shadow
/// polygons were projected from the light, `l + (y - l) t`, which cancels to the light's ulps:
/// 10^15 away (ulp 0.125 in a 4-unit scene) the shadow moved by 1-3 pixels (errors up to
/// 0.15; an independent review saw it first). Point rays and cones never did this.
#[test]
fn a_far_point_light_casts_the_shadow_of_a_parallel_light() {
    let lit = |dist: f64, method: Method| {
        let mut s = scene(DVec3::ZERO, 1.0);
        s.add_point_light(DVec3::new(0.0, dist, 0.0), DVec3::splat(dist * dist));
        render(&s, method, Shadows::Exact).0
    };
    for method in [Method::Beam, Method::Cone] {
        let base = lit(1e6, method);
        for dist in [1e8, 1e12, 1e14, 1e15, 2e15, 8e15, 1e17, 1e20, 1e30] {
            let d = max_diff(&lit(dist, method), &base);
            assert!(
                d <= 1e-3,
                "{method:?}: point light {dist:e} away: max difference {d}"
            );
        }
    }
}

/// A camera far from a scene at the origin. Two bugs showed here (an independent review
/// found the first):
/// - the ray offset counted the eye's coordinates (256 ulps of them), so an eye 1e13 away
///   pushed shadow rays 0.57 off the floor, most of the way to the occluder 0.8 above it, and
///   1e14 away past it: point rays lost the shadows. The offset now follows the scene's
///   coordinates; the shaded points are in their triangles' planes (point rays: barycentric
///   points; beams and cones: snapped to the plane);
/// - the beams' film plane lay at the scene's size from the eye (5.7 here), a world point
///   rounded to ulps of the eye's coordinates: from 1e9 away (a pixel 1e-9 wide there) that
///   moved the film by some 80 pixels, and beams and cones rendered black. It now lies at
///   least as far as the scene.
///
/// Each method's image with the eye 1e8 .. 1e14 away is its image from 1e6 away (where the
/// view is already parallel to 1e-6) up to the projection's rounding (ulps of the eye, 0.02
/// units or 0.15 pixels at 1e14), which moves the edges' pixels. At 1e15 that is a pixel.
#[test]
fn a_far_camera_keeps_the_shadows_and_the_scene() {
    let view = |d: f64| {
        let mut s = scene(DVec3::ZERO, 1.0);
        let dir = DVec3::new(0.0, 3.0, -4.0) / 5.0;
        s.camera = Camera {
            eye: dir * d,
            target: DVec3::ZERO,
            up: DVec3::Y,
            // the unit scene's view at the origin: half-height tan(22.5 deg) * 5
            fov_y_deg: 2.0 * (22.5f64.to_radians().tan() * 5.0 / d).atan().to_degrees(),
        };
        s
    };
    for (method, shadows) in METHODS {
        let (rgb0, shadow0) = render(&view(1e6), method, shadows);
        let lit0 = shadow0.iter().sum::<f32>() / shadow0.len() as f32;
        assert!(lit0 > 0.4, "{method:?}/{shadows:?}: lit fraction {lit0}");
        for d in [1e8, 1e9, 1e10, 1e12, 1e13, 1e14] {
            let (rgb, shadow) = render(&view(d), method, shadows);
            let lit = shadow.iter().sum::<f32>() / shadow.len() as f32;
            let mean = mean_diff(&rgb, &rgb0);
            // Before: point rays 1.2e-3 and 0.013 at 1e13; beams and cones 0.028 (black).
            assert!(
                mean <= 6e-4 && (lit - lit0).abs() <= 6e-3,
                "{method:?}/{shadows:?}, eye {d:e} away: radiance differs by {mean} on \
                 average; lit fraction {lit}, want {lit0}"
            );
        }
    }
}

/// One huge triangle far behind a small scene: the ray offset was `RAY_OFFSET_REL` of the
/// whole scene's diagonal, so with a triangle 1e12 across a 4-unit floor's shadow rays
/// started 2.8e3 off it: point rays lost every shadow and the beams' exact point-light
/// shadows took the light for one behind the floor (black). The offset of a point is now at
/// most `RAY_OFFSET_POLYGON_MAX_REL` of its own polygon's size: every method renders the
/// small scene as without the triangle (which the camera does not see), up to 1e18 across
/// (the beams' film plane: see `BEAM_FILM_NEAREST_MAX` and `BEAM_FILM_SCENE_MIN_REL`; a
/// first floor of 1e-6 of the scene clipped the floor's near part at 1e18, an independent
/// review). From about 1e19 up the scene is scaled into the renderers' range and the floor
/// falls below it: the loader warns (tests/scene_load.rs).
#[test]
fn a_huge_triangle_far_behind_does_not_take_the_light_and_shadows() {
    // The scene's own camera, and one nearer the floor (its nearest visible part about 1
    // away, where the first floor of the film plane clipped it at 1e18).
    let near_cam = Camera {
        eye: DVec3::new(0.0, 0.6, -2.5),
        target: DVec3::new(0.0, 0.3, 0.0),
        up: DVec3::Y,
        fov_y_deg: 60.0,
    };
    for ((method, shadows), near) in METHODS.into_iter().flat_map(|m| [(m, false), (m, true)]) {
        let base = || {
            let mut s = scene(DVec3::ZERO, 1.0);
            if near {
                s.camera = near_cam;
            }
            s
        };
        let (rgb0, shadow0) = render(&base(), method, shadows);
        for size in [1e6, 1e9, 1e12, 1e15, 1e18] {
            let mut s = base();
            let m = s.polygons[0].material;
            let z = -size;
            s.add_polygon(
                &[
                    DVec3::new(-size, -size, z),
                    DVec3::new(size, -size, z),
                    DVec3::new(0.0, size, z),
                ],
                m,
            )
            .unwrap();
            let (rgb, shadow) = render(&s, method, shadows);
            let (mean, d_shadow) = (mean_diff(&rgb, &rgb0), mean_diff(&shadow, &shadow0));
            assert!(
                mean <= 1e-4 && d_shadow <= 1e-3,
                "{method:?}/{shadows:?}, near camera {near}, a triangle {size:e} across: \
                 radiance off by {mean} on average, shadow layer by {d_shadow}"
            );
        }
    }
}

/// An eye almost on a surface: the beams' film plane is capped at `BEAM_FILM_NEAREST_MAX`
/// times the eye's distance to the nearest triangle, but never below `1 /
/// BEAM_FILM_NEAREST_MAX` of the scene's size. Without that floor (an independent review of
/// the cap) an eye 1e-25 above the floor put the plane at 1e-19 and the scene at `t` about
/// 1e19: beams and cones rendered garbage (RMSE 1.0 against rays on the Cornell box), and
/// from about 1e-120 every tile fell back to rays. Beams' and cones' images with the eye
/// 1e-12 .. 1e-150 above the floor are their images from 1e-6 above, within 4.6e-3 on
/// average (measured: the floor seen almost edge-on under the eye). Point rays are not
/// compared: from about 1e-16 above a floor 4 units across their triangle test, whose
/// rounding follows the triangle's size, no longer sees the floor (0.03 on average).
#[test]
fn an_eye_almost_on_the_floor_sees_what_it_sees_from_a_little_higher() {
    let view = |h: f64| {
        let mut s = scene(DVec3::ZERO, 1.0);
        s.camera = Camera {
            eye: DVec3::new(0.0, h, -1.9),
            target: DVec3::new(0.0, 0.8, 0.0),
            up: DVec3::Y,
            fov_y_deg: 60.0,
        };
        s
    };
    for (method, shadows) in METHODS.into_iter().filter(|m| m.0 != Method::Ray) {
        let (rgb0, _) = render(&view(1e-6), method, shadows);
        let mean0 = rgb0.iter().sum::<f32>() / rgb0.len() as f32;
        assert!(mean0 > 0.01, "{method:?}: dark ({mean0})");
        for h in [1e-12, 1e-25, 1e-80, 1e-150] {
            let (rgb, _) = render(&view(h), method, shadows);
            let mean = mean_diff(&rgb, &rgb0);
            eprintln!("{method:?}/{shadows:?}, eye {h:e} above the floor: {mean} on average");
            assert!(
                mean <= 6e-3,
                "{method:?}/{shadows:?}, eye {h:e} above the floor: radiance off by {mean} on \
                 average"
            );
        }
    }
}

/// A point light closer to a huge surface than that surface's ray offset (1e-9 of the scene,
/// here a triangle 2e12 across with the light 5 above it: offset 2.8e3): nothing fits between
/// them, and the point rays, which then trace no shadow ray, light the surface. The beams'
/// exact point-light shadows took such a light for one behind the surface: black (an
/// independent review). Beams and cones now light it as the rays do.
#[test]
fn a_point_light_within_a_huge_surfaces_offset_lights_it() {
    let cam = Camera {
        eye: DVec3::new(0.0, 4.0, -6.0),
        target: DVec3::ZERO,
        up: DVec3::Y,
        fov_y_deg: 40.0,
    };
    let mut s = Scene::new(cam, 16, 16);
    let m = s.add_material(Material {
        name: "grey".into(),
        albedo: DVec3::splat(0.5),
        emission: DVec3::ZERO,
    });
    let big = 1e12;
    s.add_polygon(
        &[
            DVec3::new(-big, -0.1 * big, -big),
            DVec3::new(big, 0.1 * big, -big),
            DVec3::new(0.0, 0.0, big),
        ],
        m,
    )
    .unwrap();
    s.add_point_light(DVec3::new(0.5, 5.0, 0.3), DVec3::splat(20.0));
    let mean = |method| {
        let opts = RenderOptions {
            method,
            spp: 4,
            ..RenderOptions::default()
        };
        let img = svazek::render(&RenderContext::new(&s, opts).unwrap(), &no_progress);
        img.rgb.iter().map(|p| f64::from(p[0])).sum::<f64>() / img.rgb.len() as f64
    };
    let ray = mean(Method::Ray);
    assert!(ray > 0.05, "rays: {ray}");
    for method in [Method::Beam, Method::Cone] {
        let m = mean(method);
        assert!(
            (m - ray).abs() <= 0.02 * ray,
            "{method:?}: mean {m}, rays {ray}"
        );
    }
}
