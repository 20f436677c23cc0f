//! The shipped scenes load, and the Cornell box is the published one, oriented as the
//! conventions require.

use glam::{DVec2, DVec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use svazek::load::{default_scene, load_scene};
use svazek::scene::{Light, Scene};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

fn load(name: &str) -> Scene {
    let p = scenes_dir().join(name);
    load_scene(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn centroid(s: &Scene, p: u32) -> DVec3 {
    let v: Vec<DVec3> = s.polygon_positions(p).collect();
    v.iter().copied().sum::<DVec3>() / v.len() as f64
}

fn material_name(s: &Scene, p: u32) -> &str {
    &s.materials[s.polygons[p as usize].material as usize].name
}

fn area_lights(s: &Scene) -> Vec<u32> {
    s.lights
        .iter()
        .filter_map(|l| match l {
            Light::Area { polygon } => Some(*polygon),
            _ => None,
        })
        .collect()
}

/// Checks the scene-wide invariants every loaded scene must satisfy.
fn check_invariants(name: &str, s: &Scene) {
    assert!(!s.polygons.is_empty(), "{name}: no polygons");
    assert_eq!(s.triangles.len(), s.tri_polygon.len(), "{name}");
    assert!(s.positions.iter().all(|p| p.is_finite()), "{name}");
    for (pi, poly) in s.polygons.iter().enumerate() {
        assert!(
            poly.area > 0.0 && poly.area.is_finite(),
            "{name}: polygon {pi}"
        );
        assert!(
            (poly.normal.length() - 1.0).abs() < 1e-12,
            "{name}: polygon {pi}"
        );
        let mut tri_area = 0.0;
        for t in poly.first_tri..poly.first_tri + poly.tri_count {
            assert_eq!(s.tri_polygon[t as usize], pi as u32, "{name}");
            let [a, b, c] = s.triangle_positions(t);
            let n = (b - a).cross(c - a);
            // Triangles keep the polygon's winding.
            assert!(n.dot(poly.normal) > 0.0, "{name}: triangle {t} flipped");
            tri_area += 0.5 * n.length();
        }
        assert!((tri_area - poly.area).abs() <= 1e-12 * poly.area, "{name}");
        // Every triangle vertex is a vertex of its polygon.
        let verts = &s.polygon_verts[poly.first as usize..(poly.first + poly.count) as usize];
        for t in poly.first_tri..poly.first_tri + poly.tri_count {
            assert!(s.triangles[t as usize].iter().all(|i| verts.contains(i)));
        }
    }
    for l in &s.lights {
        if let Light::Area { polygon } = l {
            let m = &s.materials[s.polygons[*polygon as usize].material as usize];
            assert!(m.is_emissive(), "{name}");
        }
    }
}

#[test]
fn every_shipped_scene_loads() {
    let mut n = 0;
    for e in std::fs::read_dir(scenes_dir()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let s = load_scene(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            check_invariants(&p.display().to_string(), &s);
            assert!(
                s.stats.warnings.is_empty(),
                "{}: {:?}",
                p.display(),
                s.stats.warnings
            );
            assert_eq!(s.stats.degenerate_faces, 0, "{}", p.display());
            n += 1;
        }
    }
    assert!(n >= 6, "only {n} scenes found");
}

#[test]
fn default_scene_is_the_shipped_cornell_box() {
    let d = default_scene().unwrap();
    let f = load("cornell-box.toml");
    assert_eq!(d.positions, f.positions);
    assert_eq!(d.polygons, f.polygons);
    assert_eq!(d.triangles, f.triangles);
    assert_eq!(d.materials, f.materials);
    assert_eq!(d.lights, f.lights);
    assert_eq!(d.camera, f.camera);
    assert_eq!((d.width, d.height), (512, 512));
}

#[test]
fn cornell_box_has_the_published_dimensions() {
    let s = load("cornell-box.toml");
    assert_eq!(s.camera.eye, DVec3::new(278.0, 273.0, -800.0));
    assert_eq!(s.camera.target, DVec3::new(278.0, 273.0, 0.0));
    assert_eq!(s.camera.up, DVec3::Y);
    assert_eq!(s.camera.fov_y_deg, 37.0);
    // 5 walls + 5 faces per block + the light.
    assert_eq!(s.polygons.len(), 16);
    let has = |v: [f64; 3]| s.positions.contains(&DVec3::from_array(v));
    for v in [
        [552.8, 0.0, 0.0],
        [549.6, 0.0, 559.2],
        [0.0, 548.8, 559.2],
        [556.0, 548.8, 0.0],
        [130.0, 165.0, 65.0],
        [82.0, 0.0, 225.0],
        [472.0, 330.0, 406.0],
        [265.0, 0.0, 296.0],
        [343.0, 548.7, 227.0],
        [213.0, 548.7, 332.0],
    ] {
        assert!(has(v), "missing vertex {v:?}");
    }
    let b = s.bounds();
    assert_eq!(b.min, DVec3::ZERO);
    assert_eq!(b.max, DVec3::new(556.0, 548.8, 559.2));
}

#[test]
fn cornell_box_light() {
    let s = load("cornell-box.toml");
    let lights = area_lights(&s);
    assert_eq!(lights.len(), 1);
    assert_eq!(s.lights.len(), 1);
    let p = &s.polygons[lights[0] as usize];
    assert!(
        (p.area - 130.0 * 105.0).abs() < 1e-9 * p.area,
        "area {}",
        p.area
    );
    // Emits downwards, from just below the ceiling.
    assert!((p.normal - DVec3::NEG_Y).length() < 1e-12, "{}", p.normal);
    assert!(s.polygon_positions(lights[0]).all(|v| v.y == 548.7));
    let m = &s.materials[p.material as usize];
    assert_eq!(m.emission, DVec3::new(17.0, 12.0, 4.0));
    assert_eq!(m.albedo, DVec3::ZERO);
}

/// Screen x of `p` with the conventions' camera: right = forward x up.
fn screen_x(s: &Scene, p: DVec3) -> f64 {
    let c = s.camera;
    let f = (c.target - c.eye).normalize();
    let r = f.cross(c.up).normalize();
    (p - c.eye).dot(r) / (p - c.eye).dot(f)
}

#[test]
fn cornell_box_red_wall_is_on_the_left() {
    let s = load("cornell-box.toml");
    let (mut red, mut green) = (0, 0);
    for p in 0..s.polygons.len() as u32 {
        match material_name(&s, p) {
            "red" => {
                red += 1;
                assert!(s.polygon_positions(p).all(|v| screen_x(&s, v) < 0.0));
                assert!(s.polygon_positions(p).all(|v| v.x > 540.0));
            }
            "green" => {
                green += 1;
                assert!(s.polygon_positions(p).all(|v| screen_x(&s, v) > 0.0));
            }
            _ => {}
        }
    }
    assert_eq!((red, green), (1, 1));
    let m = |n: &str| s.materials.iter().find(|m| m.name == n).unwrap().albedo;
    assert_eq!(m("white"), DVec3::new(0.725, 0.71, 0.68));
    assert_eq!(m("red"), DVec3::new(0.63, 0.065, 0.05));
    assert_eq!(m("green"), DVec3::new(0.14, 0.45, 0.091));
}

#[test]
fn cornell_box_normals_face_into_the_box() {
    let s = load("cornell-box.toml");
    let room = DVec3::new(278.0, 274.4, 279.6);
    let short = DVec3::new(185.5, 82.5, 169.0);
    let tall = DVec3::new(368.5, 165.0, 351.25);
    let b = s.bounds();
    let light = area_lights(&s)[0];
    for p in 0..s.polygons.len() as u32 {
        if p == light {
            continue;
        }
        let c = centroid(&s, p);
        let n = s.polygons[p as usize].normal;
        let on_wall = s.polygon_positions(p).all(|v| {
            (0..3).any(|k| (v[k] - b.min[k]).abs() < 8.0 || (v[k] - b.max[k]).abs() < 8.0)
        });
        if on_wall {
            assert!(n.dot(room - c) > 0.0, "wall polygon {p} faces out");
        } else {
            let bc = if c.distance(short) < c.distance(tall) {
                short
            } else {
                tall
            };
            assert!(
                n.dot(c - bc) > 0.0,
                "block polygon {p} faces into its block"
            );
        }
    }
    // The camera looks through the open front: no polygon at z < 0.
    assert!(s.positions.iter().all(|v| v.z >= 0.0));
}

fn shoelace_xy(v: &[DVec3]) -> f64 {
    let mut a = 0.0;
    for i in 0..v.len() {
        let (p, q) = (v[i], v[(i + 1) % v.len()]);
        a += p.x * q.y - q.x * p.y;
    }
    0.5 * a
}

fn winding_xy(v: &[DVec3], p: DVec2) -> i32 {
    let mut w = 0;
    for i in 0..v.len() {
        let (a, b) = (v[i].truncate(), v[(i + 1) % v.len()].truncate());
        if a.y <= p.y {
            if b.y > p.y && (b - a).perp_dot(p - a) > 0.0 {
                w += 1;
            }
        } else if b.y <= p.y && (b - a).perp_dot(p - a) < 0.0 {
            w -= 1;
        }
    }
    w
}

fn in_tri_xy(t: [DVec3; 3], p: DVec2) -> bool {
    let [a, b, c] = t.map(|v| v.truncate());
    let d = [
        (b - a).perp_dot(p - a),
        (c - b).perp_dot(p - b),
        (a - c).perp_dot(p - c),
    ];
    d.iter().all(|&x| x > 0.0) || d.iter().all(|&x| x < 0.0)
}

#[test]
fn concave_polygons_are_triangulated_exactly() {
    let s = load("concave.toml");
    let mut seen = 0;
    for p in 0..s.polygons.len() as u32 {
        let v: Vec<DVec3> = s.polygon_positions(p).collect();
        if v.iter().any(|q| q.z != 0.0) {
            continue; // the area light
        }
        seen += 1;
        let poly = &s.polygons[p as usize];
        // Shoelace area (independent of the triangulation); wound to face -z.
        let a = shoelace_xy(&v);
        assert!(a < 0.0, "polygon {p} should face -z");
        assert!(
            (poly.area - a.abs()).abs() <= 1e-12 * a.abs(),
            "polygon {p}: area {} vs {}",
            poly.area,
            a.abs()
        );
        assert!((poly.normal - DVec3::NEG_Z).length() < 1e-12);
        // Coverage: every sample point is in as many triangles as the polygon winds around it.
        let lo = v
            .iter()
            .fold(DVec2::splat(f64::INFINITY), |m, q| m.min(q.truncate()));
        let hi = v
            .iter()
            .fold(DVec2::splat(f64::NEG_INFINITY), |m, q| m.max(q.truncate()));
        let n = 50;
        for i in 0..n {
            for j in 0..n {
                let q = lo
                    + (hi - lo)
                        * DVec2::new(
                            (i as f64 + 0.414_213_56) / n as f64,
                            (j as f64 + 0.732_050_8) / n as f64,
                        );
                let cover = (poly.first_tri..poly.first_tri + poly.tri_count)
                    .filter(|&t| in_tri_xy(s.triangle_positions(t), q))
                    .count() as i32;
                assert_eq!(cover, winding_xy(&v, q).abs(), "polygon {p} at {q:?}");
            }
        }
    }
    assert_eq!(seen, 5);
}

#[test]
fn icosphere_is_closed_and_outward() {
    let s = load("icosphere.toml");
    let centre = DVec3::new(0.0, 1.2, 0.0);
    // The sphere's triangles: those whose vertices are at distance 1 from the centre.
    let tris: Vec<[u32; 3]> = s
        .triangles
        .iter()
        .copied()
        .filter(|t| {
            t.iter()
                .all(|&i| (s.positions[i as usize].distance(centre) - 1.0).abs() < 1e-9)
        })
        .collect();
    assert_eq!(tris.len(), 320);
    // Every directed edge appears once and its reverse once: closed and consistently wound.
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for t in &tris {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &c) in &edges {
        assert_eq!(c, 1, "edge {a}-{b} used {c} times");
        assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} has no twin");
    }
    let nv = tris
        .iter()
        .flatten()
        .collect::<std::collections::HashSet<_>>()
        .len();
    assert_eq!(nv as i64 - (edges.len() / 2) as i64 + tris.len() as i64, 2);
    for t in &tris {
        let [a, b, c] = t.map(|i| s.positions[i as usize]);
        let n = (b - a).cross(c - a);
        assert!(n.dot((a + b + c) / 3.0 - centre) > 0.0, "inward triangle");
    }
}

/// Irradiance at `x` (normal `n`) from a uniform polygon of radiance 1, by Lambert's formula
/// E = 1/2 sum_i Theta_i (n . g_i).
fn lambert(x: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    let mut e = 0.0;
    for i in 0..poly.len() {
        let a = (poly[i] - x).normalize();
        let b = (poly[(i + 1) % poly.len()] - x).normalize();
        let theta = a.dot(b).clamp(-1.0, 1.0).acos();
        e += theta * n.dot(a.cross(b).normalize());
    }
    (0.5 * e).abs()
}

/// The closed form documented in scenes/README.md: a parallel square of half-side `s` at
/// height 1, centred above the point.
fn centred_square(s: f64) -> f64 {
    let a = s / (1.0 + s * s).sqrt();
    4.0 * a * a.atan()
}

#[test]
fn square_light_matches_its_documented_closed_form() {
    let s = load("square-light.toml");
    let l = area_lights(&s);
    assert_eq!(l.len(), 1);
    let poly: Vec<DVec3> = s.polygon_positions(l[0]).collect();
    assert_eq!(s.polygons[l[0] as usize].area, 1.0);
    assert!((s.polygons[l[0] as usize].normal - DVec3::NEG_Y).length() < 1e-12);
    let e = lambert(DVec3::ZERO, DVec3::Y, &poly);
    assert!((e - centred_square(0.5)).abs() < 1e-12, "{e}");
    assert!((e - 0.752_274_688_454).abs() < 1e-11);
}

#[test]
fn square_occluder_projects_as_documented() {
    let s = load("square-occluder.toml");
    // The occluder: the polygon at y = 0.5.
    let occ = (0..s.polygons.len() as u32)
        .find(|&p| s.polygon_positions(p).all(|v| v.y == 0.5))
        .unwrap();
    // Seen from the receiver's centre, its projection onto y = 1 is the central square of
    // half-side 0.4: the visible light is the ring between half-sides 0.4 and 0.5.
    let proj: Vec<DVec3> = s.polygon_positions(occ).map(|v| v * 2.0).collect();
    assert!(
        proj.iter()
            .all(|v| v.x.abs() == 0.4 && v.z.abs() == 0.4 && v.y == 1.0)
    );
    let e_ring = centred_square(0.5) - centred_square(0.4);
    let l = area_lights(&s)[0];
    let light: Vec<DVec3> = s.polygon_positions(l).collect();
    let e_occ = lambert(DVec3::ZERO, DVec3::Y, &proj);
    assert!((lambert(DVec3::ZERO, DVec3::Y, &light) - e_occ - e_ring).abs() < 1e-12);
}

#[test]
fn load_scene_str_and_crlf_text() {
    // The Cornell box's TOML from a string, meshes relative to the given directory.
    let text = std::fs::read_to_string(scenes_dir().join("cornell-box.toml")).unwrap();
    let s = svazek::load::load_scene_str(&text, &scenes_dir(), "inline.toml").unwrap();
    assert_eq!(s.positions, load("cornell-box.toml").positions);
    // The same scene with CRLF line ends in every file loads identically.
    let dir = std::env::temp_dir().join(format!("svazek-crlf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["cornell-box.toml", "cornell-box.obj", "cornell-box.mtl"] {
        let t = std::fs::read_to_string(scenes_dir().join(f)).unwrap();
        std::fs::write(dir.join(f), t.replace('\n', "\r\n")).unwrap();
    }
    let c = load_scene(&dir.join("cornell-box.toml"));
    let _ = std::fs::remove_dir_all(&dir);
    let c = c.unwrap();
    assert_eq!(c.positions, s.positions);
    assert_eq!(c.materials, s.materials);
    assert_eq!(c.lights, s.lights);
    // Errors in an inline scene name the given name.
    let e = svazek::load::load_scene_str("[camera\n", &scenes_dir(), "inline.toml").unwrap_err();
    assert!(e.to_string().starts_with("inline.toml:1:"), "{e}");
}

/// Vertices no triangle uses are not geometry: an OBJ whose skipped degenerate face lies at
/// 1e100 (or at 1e300, or is a face with an out-of-range index) bounds, scales and renders as
/// the same OBJ without it, bit for bit. (The skipped face's vertices once set the scene's
/// scale: the image was black, with only "skipped 1 degenerate face" said; a review.)
#[test]
fn vertices_of_skipped_faces_do_not_set_the_scale() {
    use svazek::shading::{RenderContext, RenderOptions};
    let dir = std::env::temp_dir().join(format!("svazek-skipped-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let quad = "v -2 0 -2\nv -2 0 2\nv 2 0 2\nv 2 0 -2\nf 1 2 3 4\n";
    let toml = "[camera]\neye = [0.0, 0.9, -4.5]\ntarget = [0.0, 0.2, 0.0]\nfov_y = 45.0\n\
                [image]\nwidth = 8\nheight = 8\n[[mesh]]\npath = \"m.obj\"\n[[light]]\n\
                type = \"point\"\nposition = [0.0, 1.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\n";
    let image = |obj: &str| {
        std::fs::write(dir.join("m.obj"), obj).unwrap();
        std::fs::write(dir.join("s.toml"), toml).unwrap();
        let s = load_scene(&dir.join("s.toml")).unwrap();
        let ctx = RenderContext::new(&s, RenderOptions::default()).unwrap();
        let rgb = svazek::render(&ctx, &|_| {}).rgb;
        (s.bounds(), s.stats.degenerate_faces, rgb)
    };
    let (b0, n0, want) = image(quad);
    assert_eq!(
        (b0.min, b0.max, n0),
        (DVec3::new(-2.0, 0.0, -2.0), DVec3::new(2.0, 0.0, 2.0), 0)
    );
    assert!(want.iter().flatten().any(|&v| v > 0.0));
    for extra in [
        "v 1e100 0 0\nv 1e100 0 0\nv 1e100 1 0\nf 5 6 7\n",
        "v 1e300 0 0\nv 1e300 0 0\nv -1e300 1 0\nf 5 6 7\n",
        "v 1e100 0 0\nv 1e100 1 0\nf 5 6 5\n",
    ] {
        let (b, n, got) = image(&format!("{quad}{extra}"));
        assert_eq!((b.min, b.max), (b0.min, b0.max), "{extra}");
        assert_eq!(n, 1, "{extra}");
        assert!(got == want, "{extra}: the image changed");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// One material library named twice under different paths (`m.mtl`, `../d/m.mtl`) is one
/// library: no "defined in ... too" warning (the paths are compared as canonical paths); two
/// different files defining one name still warn.
#[test]
fn one_library_under_two_paths_is_read_once() {
    let dir = std::env::temp_dir().join(format!("svazek-mtl-paths-{}", std::process::id()));
    let sub = dir.join("d");
    std::fs::create_dir_all(&sub).unwrap();
    let toml = "[camera]\neye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n\
                [[mesh]]\npath = \"m.obj\"\n";
    std::fs::write(sub.join("s.toml"), toml).unwrap();
    std::fs::write(sub.join("m.mtl"), "newmtl a\nKd 0.5 0.5 0.5\n").unwrap();
    std::fs::write(sub.join("n.mtl"), "newmtl a\nKd 0.25 0.5 0.5\n").unwrap();
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
    let warnings = |libs: &str| {
        std::fs::write(sub.join("m.obj"), format!("{libs}{tri}")).unwrap();
        let s = load_scene(&sub.join("s.toml")).unwrap();
        s.stats
            .warnings
            .iter()
            .filter(|w| w.contains("too"))
            .count()
    };
    assert_eq!(warnings("mtllib m.mtl\nmtllib ../d/m.mtl\n"), 0);
    assert_eq!(warnings("mtllib m.mtl\nmtllib ./m.mtl\n"), 0);
    assert_eq!(warnings("mtllib m.mtl\nmtllib n.mtl\n"), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A face whose vertices mix the OBJ forms (`f 1/1 2 3`) loads (only positions are read) with
/// one warning that names the file, the first such face's line and vertices, and the count;
/// a file whose faces each keep one form has no warning. Before, the mix passed silently (a
/// review).
#[test]
fn faces_mixing_vertex_forms_load_with_a_warning() {
    let dir = std::env::temp_dir().join(format!("svazek-mixed-forms-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let toml = "[camera]\neye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n\
                [[mesh]]\npath = \"m.obj\"\n";
    std::fs::write(dir.join("s.toml"), toml).unwrap();
    let base = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvn 0 0 1\n";
    let load = |faces: &str| {
        std::fs::write(dir.join("m.obj"), format!("{base}{faces}")).unwrap();
        let s = load_scene(&dir.join("s.toml")).unwrap();
        assert_eq!(s.triangles.len(), 2, "{faces}");
        // (the scene has no lights: a warning on the scene file, not the OBJ)
        let obj = s.stats.warnings.into_iter().filter(|w| w.contains("m.obj"));
        obj.collect::<Vec<_>>()
    };
    let w = load("f 1/1 2/1 3/1\nf 2//1 4//1 3//1\n");
    assert!(w.is_empty(), "{w:?}");
    let w = load("f 1/1 2 3\nf 2//1 4/1/1 3//1\n");
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("m.obj:7")
            && w[0].contains("`1/1` and `2`")
            && w[0].contains("1 more such faces"),
        "{w:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A face too small beside the scene's largest coordinate (below the renderers' dynamic
/// range once the scene is scaled into it) is a warning even when the whole scene is not:
/// a 4-unit floor beside one triangle 1e150 across rendered black without a word (a review).
/// Beside a triangle 1e12 across the floor renders (tests/scale.rs) and nothing is said.
#[test]
fn faces_below_the_dynamic_range_beside_a_huge_one_are_a_warning() {
    let dir = std::env::temp_dir().join(format!("svazek-small-faces-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let toml = "[camera]\neye = [0.0, 0.9, -4.5]\ntarget = [0.0, 0.2, 0.0]\nfov_y = 45.0\n\
                [[mesh]]\npath = \"m.obj\"\n[[light]]\ntype = \"point\"\n\
                position = [0.0, 1.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\n";
    std::fs::write(dir.join("s.toml"), toml).unwrap();
    let small = |e: i32| {
        let obj = format!(
            "v -2 0 -2\nv -2 0 2\nv 2 0 2\nv 2 0 -2\nf 1 2 3 4\n\
             v 1e{e} 0 1e{e}\nv -1e{e} 0 1e{e}\nv 0 1e{e} 1e{e}\nf 5 6 7\n"
        );
        std::fs::write(dir.join("m.obj"), obj).unwrap();
        let s = load_scene(&dir.join("s.toml")).unwrap();
        assert_eq!(s.polygons.len(), 2);
        s.stats
            .warnings
            .into_iter()
            .filter(|w| w.contains("too small"))
            .collect::<Vec<_>>()
    };
    assert!(small(12).is_empty(), "{:?}", small(12));
    let w = small(150);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("s.toml") && w[0].contains("1 face(s)"),
        "{w:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
