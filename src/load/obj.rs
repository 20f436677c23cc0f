//! OBJ and MTL meshes through tobj, with a pre-scan of the text that finds the line of every
//! error tobj would report without one (and of inputs on which tobj would panic).

use super::{Files, radiance_beyond_f32};
use crate::error::{Error, Result};
use crate::scene::{Material, Scene};
use crate::triangulate::planarity_defect;
use beams::tol::AREA_LIGHT_PLANARITY_REL;
use glam::DVec3;
use std::collections::HashMap;
use std::io::Cursor;
use std::path::Path;

/// What the pre-scan of an OBJ found.
struct ObjScan {
    /// (the `mtllib` line's argument as written, 1-based line); the line is handed to tobj as
    /// `mtllib K`, K its index here, so that tobj's loader gets it whatever it names.
    mtllibs: Vec<(String, usize)>,
    /// (material name as tobj looks it up, 1-based line, number of `mtllib` lines before it:
    /// tobj looks the name up in the libraries loaded so far).
    usemtl: Vec<(String, usize, usize)>,
    /// Whether there are `l` (polyline) lines: tobj 4.0.5 turns those of three or more
    /// vertices into faces despite `ignore_lines`, so they are blanked in the text it reads.
    has_lines: bool,
    /// `f` lines with at least three vertices.
    faces: usize,
    /// `f` lines with one or two vertices (tobj drops them; they count as degenerate).
    short_faces: usize,
    /// The first face whose vertices mix the OBJ forms (`f 1/1 2 3`), as "line: first, other",
    /// and how many such faces there are: a warning (only positions are read, so they load).
    mixed_forms: Option<(usize, String, String)>,
    mixed_faces: usize,
}

/// The remainder of `line` after its first space, trimmed, as tobj takes `usemtl` arguments
/// (so that our names equal tobj's).
fn tobj_argument(line: &str) -> String {
    line.split_once(' ')
        .map(|(_, r)| r.trim())
        .unwrap_or_default()
        .to_owned()
}

/// The material library files an `mtllib` line's argument names: the whole argument when it
/// is one word or names a file (a name with spaces), else each word (the OBJ format's
/// `mtllib a.mtl b.mtl`).
fn mtllib_files(files: &Files, dir: &Path, arg: &str) -> Vec<String> {
    let words: Vec<&str> = arg.split_whitespace().collect();
    if words.len() <= 1 || files.exists(&files.resolve(dir, arg)) {
        vec![arg.to_owned()]
    } else {
        words.into_iter().map(str::to_owned).collect()
    }
}

/// The argument after the keyword, as a person reads it.
fn argument_after_keyword(line: &str, keyword: &str) -> String {
    line.trim_start()
        .strip_prefix(keyword)
        .unwrap_or_default()
        .trim()
        .to_owned()
}

fn parse_f64(tok: &str) -> Option<f64> {
    tok.parse::<f64>().ok()
}

/// Checks every line tobj interprets; returns the first problem with its line.
fn prescan_obj(text: &str, path: &Path) -> Result<ObjScan> {
    let err = |ln: usize, msg: String| Error::input(path, Some(ln), msg);
    let mut scan = ObjScan {
        mtllibs: Vec::new(),
        usemtl: Vec::new(),
        faces: 0,
        short_faces: 0,
        has_lines: false,
        mixed_forms: None,
        mixed_faces: 0,
    };
    let (mut nv, mut nvt, mut nvn) = (0usize, 0usize, 0usize);
    // Line of the first vertex and whether it has a colour (r g b): tobj keeps colours in one
    // list indexed like the vertices, so either every vertex has one or none.
    let mut first_colour: Option<(usize, bool)> = None;
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        match key {
            "v" => {
                // x y z, then nothing, w, or r g b (tobj's reading).
                if !matches!(rest.len(), 3 | 4 | 6) {
                    return Err(err(
                        ln,
                        format!("malformed vertex: expected 3 coordinates, got `{line}`"),
                    ));
                }
                let mut xyz = [0.0; 3];
                for (k, tok) in rest.iter().take(3).enumerate() {
                    xyz[k] = parse_f64(tok)
                        .ok_or_else(|| err(ln, format!("malformed vertex coordinate `{tok}`")))?;
                }
                let coloured = rest.len() == 6;
                if coloured && rest[3..].iter().any(|t| parse_f64(t).is_none()) {
                    return Err(err(
                        ln,
                        format!("malformed vertex colour (r g b) in `{}`", line.trim()),
                    ));
                }
                match first_colour {
                    None => first_colour = Some((ln, coloured)),
                    Some((fl, fc)) if fc != coloured => {
                        let (has, hasnt) = if coloured { (ln, fl) } else { (fl, ln) };
                        return Err(err(
                            ln,
                            format!(
                                "vertex colours must be given for every vertex or none: the \
                                 vertex of line {has} has one, the vertex of line {hasnt} not"
                            ),
                        ));
                    }
                    Some(_) => {}
                }
                if rest.len() == 4 {
                    let w = parse_f64(rest[3])
                        .ok_or_else(|| err(ln, format!("malformed vertex weight `{}`", rest[3])))?;
                    if w == 0.0 || !w.is_finite() {
                        return Err(err(
                            ln,
                            format!("vertex weight w = {} is not usable", crate::error::num(w)),
                        ));
                    }
                    xyz = xyz.map(|c| c / w);
                }
                if xyz.iter().any(|c| !c.is_finite()) {
                    return Err(err(
                        ln,
                        format!(
                            "vertex {} has a non-finite coordinate ({}, {}, {})",
                            nv + 1,
                            xyz[0],
                            xyz[1],
                            xyz[2]
                        ),
                    ));
                }
                nv += 1;
            }
            "vt" | "vn" => {
                let need = if key == "vt" { 2 } else { 3 };
                if rest.len() < need || rest.iter().take(need).any(|t| parse_f64(t).is_none()) {
                    return Err(err(ln, format!("malformed `{key}` line `{line}`")));
                }
                if key == "vt" {
                    nvt += 1;
                } else {
                    nvn += 1;
                }
            }
            "f" | "l" => {
                if rest.is_empty() {
                    return Err(err(ln, format!("malformed `{key}` line: no vertices")));
                }
                if key == "l" {
                    scan.has_lines = true;
                }
                // The form of the first vertex (which indices it has: v, vt, vn): OBJ gives
                // every vertex of an element the same form; a mix is a warning.
                let mut form: Option<(&str, [bool; 3])> = None;
                let mut mixed = false;
                for tok in &rest {
                    let parts: Vec<&str> = tok.split('/').collect();
                    // The OBJ forms are v, v/vt, v/vt/vn and v//vn: only the texture index
                    // of a three-part vertex may be empty (tobj also takes `1/`, `1//` and
                    // `1/2/`, reading the empty index as absent).
                    let empty_ok = |k: usize| k == 1 && parts.len() == 3;
                    if parts.len() > 3
                        || parts
                            .iter()
                            .enumerate()
                            .any(|(k, p)| p.is_empty() && !empty_ok(k))
                    {
                        return Err(err(
                            ln,
                            format!(
                                "malformed face vertex `{tok}` (expected v, v/vt, v/vt/vn or v//vn)"
                            ),
                        ));
                    }
                    let has: [bool; 3] =
                        std::array::from_fn(|k| parts.get(k).is_some_and(|p| !p.is_empty()));
                    match form {
                        None => form = Some((tok, has)),
                        Some((first, f)) if f != has && !mixed => {
                            mixed = true;
                            scan.mixed_faces += 1;
                            if scan.mixed_forms.is_none() {
                                scan.mixed_forms = Some((ln, first.to_string(), tok.to_string()));
                            }
                        }
                        Some(_) => {}
                    }
                    for (k, part) in parts.iter().enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        let what = ["vertex", "texture coordinate", "normal"][k];
                        let count = [nv, nvt, nvn][k];
                        let x: i64 = part.parse().map_err(|_| {
                            err(ln, format!("malformed face index `{part}` in `{tok}`"))
                        })?;
                        if x == 0 {
                            return Err(err(
                                ln,
                                format!("face {what} index 0 (OBJ indices start at 1)"),
                            ));
                        }
                        let ok = if x > 0 {
                            (x as u64) <= count as u64
                        } else {
                            x.unsigned_abs() <= count as u64
                        };
                        if !ok {
                            return Err(err(
                                ln,
                                format!(
                                    "face {what} index {x} is out of range: {count} defined \
                                     before this line"
                                ),
                            ));
                        }
                    }
                }
                if key == "f" {
                    if rest.len() >= 3 {
                        scan.faces += 1;
                    } else {
                        scan.short_faces += 1;
                    }
                }
            }
            "mtllib" => {
                let file = argument_after_keyword(line, "mtllib");
                if file.is_empty() {
                    return Err(err(ln, "`mtllib` without a file name".into()));
                }
                scan.mtllibs.push((file, ln));
            }
            "usemtl" => {
                let name = tobj_argument(line);
                if name.is_empty() {
                    return Err(err(ln, "`usemtl` without a material name".into()));
                }
                scan.usemtl.push((name, ln, scan.mtllibs.len()));
            }
            _ => {}
        }
    }
    Ok(scan)
}

/// What the pre-scan of an MTL found.
#[derive(Debug)]
struct MtlScan {
    warnings: Vec<String>,
    /// Material names as tobj takes them, in order.
    names: Vec<String>,
    /// The text to hand to tobj when it differs from the file's (one-number colours written
    /// out as three), line for line.
    tobj_text: Option<String>,
}

/// Checks every MTL line tobj interprets and our own rules: `Kd` and `Ke` one number (grey,
/// `Kd r [g b]` in the MTL format) or three, finite and non-negative, inside a material.
/// tobj reads colours as exactly three numbers and panics on fewer, so a one-number `Ka`,
/// `Kd`, `Ks` or `Ke` is handed to it as `K r r r`; two numbers are an error.
fn prescan_mtl(text: &str, path: &Path) -> Result<MtlScan> {
    let err = |ln: usize, msg: String| Error::input(path, Some(ln), msg);
    let mut scan = MtlScan {
        warnings: Vec::new(),
        names: Vec::new(),
        tobj_text: None,
    };
    let mut defined: HashMap<String, usize> = HashMap::new();
    // (0-based line, its text for tobj) of the one-number colours and the ignored lines.
    let mut grey: Vec<(usize, String)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        let line = raw.trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        match key {
            "newmtl" => {
                let name = line[6..].trim();
                if name.is_empty() {
                    return Err(err(ln, "`newmtl` without a name".into()));
                }
                if let Some(first) = defined.insert(name.to_owned(), ln) {
                    scan.warnings.push(format!(
                        "{}:{ln}: material `{name}` is defined again (first at line {first}); \
                         this later definition is used",
                        path.display()
                    ));
                }
                scan.names.push(name.to_owned());
            }
            "Ka" | "Kd" | "Ks" | "Ke" => {
                let nums: Vec<f64> = rest.iter().take(3).map_while(|t| parse_f64(t)).collect();
                let form = rest.first().copied().unwrap_or("");
                let vals = match (rest.len(), nums.len()) {
                    (1, 1) => {
                        grey.push((i, format!("{key} {0} {0} {0}", rest[0])));
                        [nums[0]; 3]
                    }
                    (n, 3) if n >= 3 => [nums[0], nums[1], nums[2]],
                    _ if matches!(form, "spectral" | "xyz") && matches!(key, "Ka" | "Ks") => {
                        // Ambient and specular colours are not used; tobj cannot read these
                        // forms, so the line is left out of what it sees.
                        scan.warnings.push(format!(
                            "{}:{ln}: `{key} {form}` colours are not supported; svazek uses \
                             only Kd and Ke, this line is ignored",
                            path.display()
                        ));
                        grey.push((i, String::new()));
                        continue;
                    }
                    _ if matches!(form, "spectral" | "xyz") => {
                        return Err(err(
                            ln,
                            format!(
                                "`{key} {form}` colours are not supported: give `{key} r g b` \
                                 (or one number for grey)"
                            ),
                        ));
                    }
                    _ => {
                        return Err(err(
                            ln,
                            format!(
                                "`{key}` needs one number (grey) or three numbers (r g b), got \
                                 `{line}`"
                            ),
                        ));
                    }
                };
                if key == "Kd" || key == "Ke" {
                    if rest.len() > 3 {
                        return Err(err(
                            ln,
                            format!(
                                "`{key}` takes one number (grey) or three numbers (r g b), got \
                                 {} values in `{line}`",
                                rest.len()
                            ),
                        ));
                    }
                    if scan.names.is_empty() {
                        // tobj drops it silently: it belongs to no material.
                        return Err(err(
                            ln,
                            format!("`{key}` before the first `newmtl` belongs to no material"),
                        ));
                    }
                    if vals.iter().any(|v| !v.is_finite()) {
                        return Err(err(ln, format!("`{key}` has a non-finite value")));
                    }
                    if vals.iter().any(|&v| v < 0.0) {
                        let what = if key == "Kd" { "albedo" } else { "emission" };
                        return Err(err(ln, format!("negative {what} in `{line}`")));
                    }
                    if key == "Ke" {
                        let at = format!("{}:{ln}", path.display());
                        let w = radiance_beyond_f32(&at, "emission", DVec3::from_array(vals), true);
                        scan.warnings.extend(w);
                    }
                    if key == "Kd" && vals.iter().any(|&v| v > 1.0) {
                        scan.warnings.push(format!(
                            "{}:{ln}: albedo above 1 reflects more light than it receives",
                            path.display()
                        ));
                    }
                }
            }
            "Ns" | "Ni" | "d" if rest.first().and_then(|t| parse_f64(t)).is_none() => {
                return Err(err(ln, format!("`{key}` needs a number")));
            }
            "illum" if rest.first().and_then(|t| t.parse::<u8>().ok()).is_none() => {
                return Err(err(ln, "`illum` needs a small integer".into()));
            }
            "map_Ka" | "map_Kd" | "map_Ks" | "map_Bump" | "map_bump" | "map_Ns" | "map_ns"
            | "map_NS" | "bump" | "map_d"
                if rest.is_empty() =>
            {
                return Err(err(ln, format!("`{key}` without a file name")));
            }
            _ => {}
        }
    }
    if !grey.is_empty() {
        let mut lines: Vec<&str> = text.lines().collect();
        for (i, l) in &grey {
            lines[*i] = l.as_str();
        }
        scan.tobj_text = Some(lines.join("\n"));
    }
    Ok(scan)
}

/// Per-scene state shared by the meshes of one load.
#[derive(Default)]
pub(super) struct MeshCtx {
    /// The 0.8 grey material, added once when a face needs it.
    grey: Option<u32>,
}

/// Loads one OBJ (and its material libraries) into `scene`.
pub(super) fn load_obj(
    scene: &mut Scene,
    ctx: &mut MeshCtx,
    files: &Files,
    obj_path: &Path,
) -> Result<()> {
    let text = files.read_named(obj_path)?;
    let scan = prescan_obj(&text, obj_path)?;
    if scan.faces == 0 {
        return Err(Error::input(
            obj_path,
            None,
            "the mesh has no faces (an OBJ needs `f` lines with three or more vertices)",
        ));
    }
    scene.stats.degenerate_faces += scan.short_faces;
    if let Some((ln, first, other)) = &scan.mixed_forms {
        let more = match scan.mixed_faces {
            1 => String::new(),
            n => format!(" ({} more such faces)", n - 1),
        };
        scene.stats.warnings.push(format!(
            "{}:{ln}: face vertices `{first}` and `{other}` mix the OBJ forms (v, v/vt, \
             v/vt/vn, v//vn: one per face){more}; only the positions are read",
            obj_path.display()
        ));
    }

    // Material libraries, relative to the OBJ's directory; a missing one is an error.
    let dir = obj_path.parent().map(Path::to_path_buf).unwrap_or_default();
    // The texts (for tobj) of each `mtllib` line's libraries, and their material names, in
    // order.
    let mut lib_texts: Vec<Vec<String>> = Vec::new();
    let mut lib_names: Vec<Vec<String>> = Vec::new();
    // Which library first defined each material name, and the libraries read so far (a
    // library named again is not checked again: its warnings would repeat).
    let mut defined_in: HashMap<String, (std::path::PathBuf, std::path::PathBuf)> = HashMap::new();
    let mut read: Vec<std::path::PathBuf> = Vec::new();
    for (arg, ln) in &scan.mtllibs {
        let names = mtllib_files(files, &dir, arg);
        let (mut texts, mut mat_names) = (Vec::new(), Vec::new());
        for (k, file) in names.iter().enumerate() {
            let mtl_path = files.resolve(&dir, file);
            let which = if names.len() > 1 {
                format!(
                    " (name {} of {} on the line: `{arg}` as one name is no file, so it is \
                     split at white space)",
                    k + 1,
                    names.len()
                )
            } else {
                String::new()
            };
            let mtl = files.read_named(&mtl_path).map_err(|e| match e {
                Error::Input { msg, .. } => Error::input(
                    obj_path,
                    Some(*ln),
                    format!("material library {}{which}: {msg}", mtl_path.display()),
                ),
                other => other,
            })?;
            let m = prescan_mtl(&mtl, &mtl_path)?;
            // The same file under two names (`m.mtl`, `../dir/m.mtl`) is one library.
            let key = std::fs::canonicalize(&mtl_path).unwrap_or_else(|_| mtl_path.clone());
            if !read.contains(&key) {
                scene.stats.warnings.extend(m.warnings);
                for name in &m.names {
                    match defined_in.get(name) {
                        Some((first_key, first)) if *first_key != key => {
                            scene.stats.warnings.push(format!(
                                "{}:{ln}: material `{name}` of {} is defined in {} too; the \
                                 later definition is used",
                                obj_path.display(),
                                mtl_path.display(),
                                first.display()
                            ));
                        }
                        Some(_) => {}
                        None => {
                            defined_in.insert(name.clone(), (key.clone(), mtl_path.clone()));
                        }
                    }
                }
                read.push(key);
            }
            mat_names.extend(m.names);
            texts.push(m.tobj_text.unwrap_or(mtl));
        }
        lib_texts.push(texts);
        lib_names.push(mat_names);
    }

    let opts = tobj::LoadOptions {
        triangulate: false,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    // The text tobj reads, line for line: `mtllib` lines become `mtllib K` (K the index into
    // `lib_texts`: tobj takes the rest of the line as one file name); `l` lines of three or
    // more vertices, which tobj reads as faces (ignore_lines notwithstanding), are blanked.
    let tobj_text: std::borrow::Cow<str> = if scan.has_lines || !scan.mtllibs.is_empty() {
        let mut k = 0usize;
        text.lines()
            .map(|l| -> std::borrow::Cow<str> {
                match l.split_whitespace().next() {
                    Some("l") => "".into(),
                    Some("mtllib") => {
                        k += 1;
                        format!("mtllib {}", k - 1).into()
                    }
                    _ => l.into(),
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
            .into()
    } else {
        text.as_str().into()
    };
    // The materials of one `mtllib` line: its libraries' in order, later names winning (as
    // tobj merges libraries).
    let load_libs = |p: &Path| -> tobj::MTLLoadResult {
        let texts = p
            .to_str()
            .and_then(|k| k.parse::<usize>().ok())
            .and_then(|k| lib_texts.get(k))
            .ok_or(tobj::LoadError::OpenFileFailed)?;
        let mut libs = texts
            .iter()
            .map(|t| tobj::load_mtl_buf(&mut Cursor::new(t.as_bytes())));
        let (mut mats, mut map) = libs.next().ok_or(tobj::LoadError::OpenFileFailed)??;
        for lib in libs {
            let (more, more_map) = lib?;
            for (name, i) in more_map {
                map.insert(name, i + mats.len());
            }
            mats.extend(more);
        }
        Ok((mats, map))
    };
    let (models, mats) =
        tobj::load_obj_buf(&mut Cursor::new(tobj_text.as_bytes()), &opts, load_libs)
            .map_err(|e| Error::input(obj_path, None, format!("OBJ: {e}")))?;
    let mats = mats.map_err(|e| Error::input(obj_path, None, format!("material library: {e}")))?;

    // Materials: Kd -> albedo (0.8 grey when absent), Ke -> emission.
    let names: HashMap<&str, usize> = mats
        .iter()
        .enumerate()
        .map(|(i, m)| (m.name.as_str(), i))
        .collect();
    for (name, ln, libs_before) in &scan.usemtl {
        if !names.contains_key(name.as_str()) {
            scene.stats.warnings.push(format!(
                "{}:{ln}: material `{name}` is not defined; its faces are 0.8 grey",
                obj_path.display()
            ));
        } else if !lib_names[..*libs_before]
            .iter()
            .any(|l| l.iter().any(|n| n == name))
        {
            // tobj looks the name up among the libraries loaded so far.
            scene.stats.warnings.push(format!(
                "{}:{ln}: material `{name}` is used before the `mtllib` that defines it; its \
                 faces are 0.8 grey",
                obj_path.display()
            ));
        }
    }
    let mat_base = scene.materials.len() as u32;
    for m in &mats {
        let albedo = m.diffuse.map_or(DVec3::splat(0.8), DVec3::from_array);
        let emission = m.emissive.map_or(DVec3::ZERO, DVec3::from_array);
        scene.add_material(Material {
            name: m.name.clone(),
            albedo,
            emission,
        });
    }

    // Polygons: tobj's per-model positions are appended; face_arities is empty when all
    // faces are triangles.
    let mut added = 0usize;
    let out_of_range_before = scene.stats.out_of_range_faces;
    // This mesh's degenerate faces so far are its short ones (counted above).
    let degenerate_before = scene.stats.degenerate_faces - scan.short_faces;
    let mut emitters: Vec<u32> = Vec::new();
    for model in &models {
        let mesh = &model.mesh;
        if mesh.positions.len() % 3 != 0 {
            return Err(Error::input(obj_path, None, "OBJ: malformed positions"));
        }
        let v_base = scene.positions.len() as u64;
        scene.positions.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2])),
        );
        let material = match mesh.material_id {
            Some(i) if i < mats.len() => mat_base + i as u32,
            _ => *ctx
                .grey
                .get_or_insert_with(|| scene.add_material(Material::default_grey())),
        };
        let arities: Vec<u32> = if mesh.face_arities.is_empty() {
            vec![3; mesh.indices.len() / 3]
        } else {
            mesh.face_arities.clone()
        };
        let total: u64 = arities.iter().map(|&a| a as u64).sum();
        if total != mesh.indices.len() as u64
            || v_base + mesh.positions.len() as u64 / 3 > u32::MAX as u64
        {
            return Err(Error::input(obj_path, None, "OBJ: inconsistent face data"));
        }
        let mut off = 0usize;
        let mut idx: Vec<u32> = Vec::new();
        for &a in &arities {
            let a = a as usize;
            idx.clear();
            idx.extend(
                mesh.indices[off..off + a]
                    .iter()
                    .map(|&i| (v_base + i as u64) as u32),
            );
            off += a;
            if let Some(p) = scene.add_polygon_indexed(&idx, material) {
                added += 1;
                if scene.materials[material as usize].is_emissive() {
                    emitters.push(p);
                }
            }
        }
    }
    // Emissive faces should be planar (the light integrals assume it); warn, do not refuse.
    let folded = emitters
        .iter()
        .filter(|&&p| {
            let v: Vec<DVec3> = scene.polygon_positions(p).collect();
            planarity_defect(&v).is_some_and(|d| d > AREA_LIGHT_PLANARITY_REL)
        })
        .count();
    if folded > 0 {
        scene.stats.warnings.push(format!(
            "{}: {folded} emissive face(s) are not planar (beyond {AREA_LIGHT_PLANARITY_REL:.0e} \
             of their size)",
            obj_path.display()
        ));
    }
    if added == 0 {
        let far = scene.stats.out_of_range_faces - out_of_range_before;
        let degenerate = scene.stats.degenerate_faces - degenerate_before;
        let why = if far == 0 {
            "all are degenerate".to_owned()
        } else {
            format!(
                "{far} out of range: their areas are beyond the f64 range (sides beyond about \
                 1e+-154){}",
                if degenerate > 0 {
                    format!("; {degenerate} degenerate")
                } else {
                    String::new()
                }
            )
        };
        return Err(Error::input(
            obj_path,
            None,
            format!("the mesh has no usable faces ({why})"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan_err(text: &str) -> String {
        match prescan_obj(text, Path::new("m.obj")) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("expected an error for {text:?}"),
        }
    }

    #[test]
    fn prescan_finds_lines() {
        let base = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        assert!(prescan_obj(&format!("{base}f 1 2 3\n"), Path::new("m.obj")).is_ok());
        assert!(scan_err(&format!("{base}f 1 2 4\n")).starts_with("m.obj:4:"));
        assert!(scan_err(&format!("{base}f 0 1 2\n")).contains("index 0"));
        assert!(scan_err(&format!("{base}f -4 1 2\n")).starts_with("m.obj:4:"));
        assert!(scan_err(&format!("{base}\nf 1/1 2 3\n")).starts_with("m.obj:5:"));
        assert!(scan_err("v 0 nan 0\n").starts_with("m.obj:1:"));
        assert!(scan_err("v 0 0 0\nv inf 0 0\n").starts_with("m.obj:2:"));
        assert!(scan_err("v 0 0 0 0\n").contains("weight"));
        assert!(scan_err("v 0 0\n").contains("malformed vertex"));
        assert!(scan_err(&format!("{base}f 1 x 3\n")).contains("malformed face index"));
        // Only the texture index of v//vn may be empty.
        for bad in [
            "f 1/ 2 3",
            "f 1 2// 3",
            "f 1 2 3//",
            "f 1/1/ 2 3",
            "f 1//1/ 2 3",
        ] {
            assert!(scan_err(&format!("{base}vt 0 0\n{bad}\n")).starts_with("m.obj:5:"));
        }
        let ok = format!("{base}vt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\nf 1 2 3\n");
        let scan = prescan_obj(&ok, Path::new("m.obj")).unwrap();
        assert_eq!((scan.mixed_faces, scan.mixed_forms), (0, None));
        // Mixed forms load, and the first is reported with its line and the count.
        let mixed = format!("{base}vt 0 0\nvn 0 0 1\nf 1//1 2/1/1 3/1\nf 1 2 3\nf 1/1 2 3/1\n");
        let scan = prescan_obj(&mixed, Path::new("m.obj")).unwrap();
        assert_eq!(scan.mixed_faces, 2);
        assert_eq!(scan.mixed_forms, Some((6, "1//1".into(), "2/1/1".into())));
        // Relative indices within range are fine.
        assert!(prescan_obj(&format!("{base}f -3 -2 -1\n"), Path::new("m.obj")).is_ok());
    }

    #[test]
    fn prescan_mtl_rules() {
        let p = Path::new("m.mtl");
        assert!(prescan_mtl("newmtl a\nKd 0.5 0.5 0.5\nKe 1 2 3\n", p).is_ok());
        for bad in [
            "newmtl a\nKd 0.5 0.5\n",
            "newmtl a\nKa 0.5 0.5\n",
            "newmtl a\nKe 0.5 x\n",
            "newmtl a\nKd x\n",
            "newmtl a\nKs\n",
            "newmtl a\nKd -0.1 0.5 0.5\n",
            "newmtl a\nKe nan 1 1\n",
            "newmtl a\nKd 0.5 x 0.5\n",
            "newmtl\n",
            "newmtl a\nNs\n",
            "newmtl a\nKd 0.5 0.5 0.5 0.5\n",
            "Kd 0.5 0.5 0.5\nnewmtl a\n",
        ] {
            let e = prescan_mtl(bad, p).expect_err(bad).to_string();
            assert!(e.starts_with("m.mtl:"), "{e}");
        }
    }

    #[test]
    fn one_number_colours_are_grey() {
        // `K r [g b]`: tobj needs three numbers (and panics on fewer), so it reads them written
        // out, line for line.
        let text = "newmtl a\r\nKa 0.1\nKd 0.5\n  Ks 1e-3  \nKe 2.5\nNs 10\n";
        let m = prescan_mtl(text, Path::new("m.mtl")).unwrap();
        let t = m.tobj_text.unwrap();
        assert_eq!(
            t,
            "newmtl a\nKa 0.1 0.1 0.1\nKd 0.5 0.5 0.5\nKs 1e-3 1e-3 1e-3\nKe 2.5 2.5 2.5\nNs 10"
        );
        let (mats, _) = tobj::load_mtl_buf(&mut Cursor::new(t.as_bytes())).unwrap();
        assert_eq!(mats[0].diffuse, Some([0.5; 3]));
        assert_eq!(mats[0].emissive, Some([2.5; 3]));
        assert_eq!(mats[0].ambient, Some([0.1; 3]));
        // Three numbers need no rewriting.
        let m = prescan_mtl("newmtl a\nKd 0.5 0.5 0.5\n", Path::new("m.mtl")).unwrap();
        assert!(m.tobj_text.is_none());
    }
}
