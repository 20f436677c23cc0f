//! `svazek sweep`: speed against accuracy, measured in one run on one machine.
//!
//! Renders one scene with point rays at 1, 4, 16, ... samples per pixel and with beams (at
//! several quadrature densities when shading is full), times each render (wall time of the
//! render alone: the KD-tree is built before the clock starts, identically for every method),
//! measures its error against a reference, and writes `sweep.csv`, `sweep.svg` and `sweep.png`
//! (error against time, log-log, one line per method; see [`crate::chart`]).
//!
//! The reference is a given EXR, or a high-spp point-ray render that the sweep makes and
//! caches in the output folder under a name derived from everything that determines it (scene
//! file contents, size, shading, light samples, reference spp, seed), so a second sweep of the
//! same scene reuses it.

use crate::chart::{self, Series, SweepPoint};
use crate::compare::compare;
use crate::error::{Error, Result};
use crate::output::Image;
use crate::scene::Scene;
use crate::shading::{
    DEFAULT_FILTER_RADIUS, Filter, Method, RenderContext, RenderOptions, Shading, Shadows,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    /// Point-ray spp values: 1, 4, 16, ... up to this.
    pub max_spp: u32,
    /// Quadrature densities (points per pixel area) of the beam renders in full shading; flat
    /// shading needs one beam render (it is exact).
    pub beam_spp: Vec<u32>,
    /// Reference: this EXR, or (None) a point-ray render with `reference_spp`.
    pub reference: Option<PathBuf>,
    pub reference_spp: u32,
    /// Base options: shading, light samples, seed, threads (method and spp are set per render).
    pub base: RenderOptions,
    /// Folder for sweep.csv, sweep.svg, sweep.png and the cached reference.
    pub out_dir: PathBuf,
    /// Names the scene in the CSV and the chart title.
    pub scene_name: String,
    /// Soft shadows (full shading, scenes with area lights): point rays at `shadow_spp` with
    /// 1, 4, 16, ... light samples up to this, against exact shadow beams at the same spp.
    /// 0 leaves the comparison out.
    pub max_light_samples: u32,
    pub shadow_spp: u32,
    /// Cones against point rays with the same disk filter (radius 0.5), written as
    /// `sweep-cones.{csv,svg,png}` with a disk-filtered reference.
    pub cones: bool,
}

/// The point-ray spp values of a sweep: powers of 4 from 1 up to `max_spp`.
pub fn ray_spp_values(max_spp: u32) -> Vec<u32> {
    let mut v = vec![1u32];
    while let Some(&last) = v.last() {
        match last.checked_mul(4) {
            Some(n) if n <= max_spp => v.push(n),
            _ => break,
        }
    }
    v
}

/// FNV-1a, 64 bit: a stable hash for the cache file name (not for security).
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The cache path of the reference render for this configuration and scene size.
pub fn reference_cache_path(cfg: &SweepConfig, scene: &Scene) -> PathBuf {
    // Everything the reference depends on: the loaded geometry, materials, lights and
    // camera (so an edited mesh file changes the key), the size and the render options.
    let o = &cfg.base;
    let key = format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{}x{}|{:?}|ls{}|spp{}|seed{}|{:?}",
        scene.camera,
        scene.positions,
        scene.triangles,
        scene.materials,
        scene.lights,
        scene.width,
        scene.height,
        o.shading,
        o.light_samples,
        cfg.reference_spp,
        o.seed,
        o.filter
    );
    let key = key.as_bytes();
    cfg.out_dir
        .join(format!("reference-{:016x}.exr", fnv1a(key)))
}

/// One render's measurement.
struct Measured {
    image: Image,
    seconds: f64,
    rays: u64,
}

fn render_once(scene: &Scene, opts: RenderOptions) -> Result<Measured> {
    let ctx = RenderContext::new(scene, opts)?;
    let quiet = |_n: u64| {};
    let start = Instant::now();
    let r = crate::render_with_threads(&ctx, opts.threads, &quiet).map_err(Error::Usage)?;
    let (image, rays) = (r.to_image(), r.counts.total());
    Ok(Measured {
        seconds: start.elapsed().as_secs_f64(),
        image,
        rays,
    })
}

/// Loads or renders (and caches) the reference image.
fn load_reference(cfg: &SweepConfig, scene: &Scene, log: &mut dyn FnMut(&str)) -> Result<Image> {
    load_reference_seeded(cfg, scene, true, log)
}

/// [`load_reference`]; `own_seed` false renders it with the base seed itself, so that it
/// shares the measured point-ray renders' film samples.
fn load_reference_seeded(
    cfg: &SweepConfig,
    scene: &Scene,
    own_seed: bool,
    log: &mut dyn FnMut(&str),
) -> Result<Image> {
    if let Some(p) = &cfg.reference {
        let img = Image::read(p)?;
        if (img.width, img.height) != (scene.width, scene.height) {
            return Err(Error::Usage(format!(
                "reference {} is {}x{}, the sweep renders {}x{}",
                p.display(),
                img.width,
                img.height,
                scene.width,
                scene.height
            )));
        }
        if img.rgb.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::Usage(format!(
                "reference {} contains NaN or infinite values",
                p.display()
            )));
        }
        return Ok(img);
    }
    let path = reference_cache_path(cfg, scene);
    if path.exists() {
        let img = Image::read(&path)?;
        if (img.width, img.height) == (scene.width, scene.height) {
            log(&format!("reference: cached {}", path.display()));
            return Ok(img);
        }
    }
    let opts = RenderOptions {
        method: Method::Ray,
        spp: cfg.reference_spp,
        // The reference uses its own seed stream, so it is independent of the measured
        // point-ray renders (which use the base seed).
        seed: if own_seed {
            cfg.base.seed ^ 0x005e_ed0f_2e7e_2e4c
        } else {
            cfg.base.seed
        },
        ..cfg.base
    };
    log(&format!(
        "reference: rendering {} spp point rays (cached as {})",
        cfg.reference_spp,
        path.display()
    ));
    let m = render_once(scene, opts)?;
    m.image.write(&path)?;
    Ok(m.image)
}

/// Renders `method` with `opts` (on top of `cfg.base`), compares it with `reference` and logs.
fn measure(
    scene: &Scene,
    reference: &Image,
    opts: RenderOptions,
    label: String,
    log: &mut dyn FnMut(&str),
) -> Result<SweepPoint> {
    let m = render_once(scene, opts)?;
    let e = compare(&m.image, reference)?;
    let exact = if opts.shadows == Shadows::Exact {
        "+exact"
    } else {
        ""
    };
    log(&format!(
        "{:>11} {:>14}: {:9.3} s, rmse {:.4e}, max abs {:.4e}",
        format!("{:?}{exact}", opts.method).to_lowercase(),
        label,
        m.seconds,
        e.rmse,
        e.max_abs
    ));
    Ok(SweepPoint {
        label,
        seconds: m.seconds,
        rmse: e.rmse,
        max_abs: e.max_abs,
        rays: m.rays,
    })
}

/// Writes `<stem>.csv`, `<stem>.svg` and `<stem>.png`.
fn write_outputs(
    cfg: &SweepConfig,
    scene: &Scene,
    stem: &str,
    what: &str,
    series: &[Series],
    log: &mut dyn FnMut(&str),
) -> Result<()> {
    chart::write_csv(
        &cfg.out_dir.join(format!("{stem}.csv")),
        &cfg.scene_name,
        series,
    )?;
    let title = format!(
        "{} {}x{}, {what}: RMSE against time",
        cfg.scene_name, scene.width, scene.height
    );
    for ext in ["svg", "png"] {
        let notes = chart::write_chart(&cfg.out_dir.join(format!("{stem}.{ext}")), &title, series)?;
        let s = chart::notes_summary(&notes);
        if !s.is_empty() {
            log(&s);
        }
    }
    Ok(())
}

/// Whether [`run`] makes the soft-shadow comparison (and writes `sweep-shadows.*`): light
/// samples asked for, an area light, full shading.
pub fn compares_shadows(cfg: &SweepConfig, scene: &Scene) -> bool {
    let has_area = scene
        .lights
        .iter()
        .any(|l| matches!(l, crate::scene::Light::Area { .. }));
    cfg.max_light_samples > 0 && has_area && cfg.base.shading == Shading::Full
}

/// Runs the sweep and writes its CSV and charts; returns the measured series (those of
/// `sweep.*`, then those of `sweep-cones.*` when asked for).
pub fn run(cfg: &SweepConfig, scene: &Scene, log: &mut dyn FnMut(&str)) -> Result<Vec<Series>> {
    std::fs::create_dir_all(&cfg.out_dir).map_err(|e| Error::Image {
        path: cfg.out_dir.clone(),
        msg: format!("cannot create the output folder: {e}"),
    })?;
    let base = RenderOptions {
        filter: Filter::Box,
        shadows: Shadows::Sampled,
        ..cfg.base
    };
    let box_cfg = SweepConfig {
        base,
        ..cfg.clone()
    };
    let reference = load_reference(&box_cfg, scene, log)?;
    let with = |method: Method, spp: u32| RenderOptions {
        method,
        spp,
        ..base
    };
    // Step 1: point rays at 1, 4, 16, ... spp.
    let mut ray = Series {
        method: "ray".into(),
        points: Vec::new(),
    };
    for spp in ray_spp_values(cfg.max_spp) {
        let p = measure(
            scene,
            &reference,
            with(Method::Ray, spp),
            format!("{spp} spp"),
            log,
        )?;
        ray.points.push(p);
    }
    // Step 2: beams (exact coverage; in full shading at several quadrature densities).
    let mut beam = Series {
        method: "beam".into(),
        points: Vec::new(),
    };
    if base.shading == Shading::Flat {
        let p = measure(
            scene,
            &reference,
            with(Method::Beam, 1),
            "exact".into(),
            log,
        )?;
        beam.points.push(p);
    } else {
        for &q in &cfg.beam_spp {
            let p = measure(
                scene,
                &reference,
                with(Method::Beam, q),
                format!("{q} q/px"),
                log,
            )?;
            beam.points.push(p);
        }
    }
    let mut series = vec![ray, beam];
    // Step 3: soft shadows. Exact shadow beams with exact coverage (the product's best mode)
    // against the same reference; then, in a chart of their own, point rays at `shadow_spp`
    // with 1, 4, 16, ... light samples against exact shadows at the same spp. Those share
    // their film samples (same seed: the pixel's generator draws the film positions first),
    // so their reference is a render with the same film samples and max(`reference_spp /
    // spp`, 4 x `max_light_samples`) light samples: only the shadow error is left.
    let shadows = compares_shadows(cfg, scene);
    let exact = |method, spp| RenderOptions {
        shadows: Shadows::Exact,
        ..with(method, spp)
    };
    if shadows {
        let mut beam_exact = Series {
            method: "beam + exact shadows".into(),
            points: Vec::new(),
        };
        for &q in &cfg.beam_spp {
            let opts = exact(Method::Beam, q);
            let p = measure(scene, &reference, opts, format!("{q} q/px"), log)?;
            beam_exact.points.push(p);
        }
        series.push(beam_exact);
    }
    let what = shading_name(base.shading);
    write_outputs(cfg, scene, "sweep", &what, &series, log)?;
    if shadows {
        let spp = cfg.shadow_spp;
        // At least 4x the largest measured light-sample count, so that no measured render
        // is (nearly) the reference itself.
        let ref_ls = (cfg.reference_spp / spp).max(4 * cfg.max_light_samples);
        let shadow_cfg = SweepConfig {
            base: RenderOptions {
                light_samples: ref_ls,
                ..with(Method::Ray, spp)
            },
            reference_spp: spp,
            reference: None,
            ..cfg.clone()
        };
        log(&format!(
            "shadow reference: {spp} spp x {ref_ls} light samples on the sweep's film samples"
        ));
        let shadow_ref = load_reference_seeded(&shadow_cfg, scene, false, log)?;
        let mut sampled = Series {
            method: format!("ray {spp} spp, sampled shadows"),
            points: Vec::new(),
        };
        for ls in ray_spp_values(cfg.max_light_samples) {
            let opts = RenderOptions {
                light_samples: ls,
                ..with(Method::Ray, spp)
            };
            let p = measure(scene, &shadow_ref, opts, format!("{ls} ls"), log)?;
            sampled.points.push(p);
        }
        let p = measure(
            scene,
            &shadow_ref,
            exact(Method::Ray, spp),
            "exact".into(),
            log,
        )?;
        let shadow_series = vec![
            sampled,
            Series {
                method: format!("ray {spp} spp, exact shadows"),
                points: vec![p],
            },
        ];
        let what = format!("soft shadows at {spp} spp");
        write_outputs(cfg, scene, "sweep-shadows", &what, &shadow_series, log)?;
        series.extend(shadow_series);
    }
    // Step 4: cones against point rays with the same disk filter.
    if cfg.cones {
        let filter = Filter::Disk {
            radius: DEFAULT_FILTER_RADIUS,
        };
        let disk_cfg = SweepConfig {
            base: RenderOptions { filter, ..base },
            ..cfg.clone()
        };
        let disk_ref = load_reference(&disk_cfg, scene, log)?;
        let with_disk = |method: Method, spp: u32| RenderOptions {
            filter,
            ..with(method, spp)
        };
        let mut ray_disk = Series {
            method: "ray, disk filter".into(),
            points: Vec::new(),
        };
        for spp in ray_spp_values(cfg.max_spp) {
            let p = measure(
                scene,
                &disk_ref,
                with_disk(Method::Ray, spp),
                format!("{spp} spp"),
                log,
            )?;
            ray_disk.points.push(p);
        }
        let mut cone = Series {
            method: "cone".into(),
            points: Vec::new(),
        };
        if base.shading == Shading::Flat {
            let p = measure(
                scene,
                &disk_ref,
                with_disk(Method::Cone, 1),
                "exact".into(),
                log,
            )?;
            cone.points.push(p);
        } else {
            for &q in &cfg.beam_spp {
                let p = measure(
                    scene,
                    &disk_ref,
                    with_disk(Method::Cone, q),
                    format!("{q} q/px"),
                    log,
                )?;
                cone.points.push(p);
            }
        }
        let cone_series = vec![ray_disk, cone];
        let what = format!("{}, disk filter r = 0.5", shading_name(base.shading));
        write_outputs(cfg, scene, "sweep-cones", &what, &cone_series, log)?;
        series.extend(cone_series);
    }
    Ok(series)
}

fn shading_name(s: Shading) -> String {
    format!("{} shading", format!("{s:?}").to_lowercase())
}

/// Whether `p` is a folder we may write into (for early, clear errors).
pub fn check_out_dir(p: &Path) -> Result<()> {
    if p.exists() && !p.is_dir() {
        return Err(Error::Usage(format!(
            "{} exists and is not a folder",
            p.display()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spp_values_are_powers_of_four() {
        assert_eq!(ray_spp_values(1), vec![1]);
        assert_eq!(ray_spp_values(64), vec![1, 4, 16, 64]);
        assert_eq!(ray_spp_values(100), vec![1, 4, 16, 64]);
        assert_eq!(ray_spp_values(u32::MAX).len(), 16);
    }

    #[test]
    fn cache_key_changes_with_what_determines_the_reference() {
        let scene = crate::load::default_scene().unwrap();
        let cfg = SweepConfig {
            max_spp: 4,
            beam_spp: vec![1],
            reference: None,
            reference_spp: 64,
            base: RenderOptions::default(),
            out_dir: PathBuf::from("x"),
            scene_name: "s".into(),
            max_light_samples: 0,
            shadow_spp: 4,
            cones: false,
        };
        let a = reference_cache_path(&cfg, &scene);
        let mut c2 = cfg.clone();
        c2.reference_spp = 128;
        let mut c4 = cfg.clone();
        c4.base.shading = Shading::Flat;
        for c in [c2, c4] {
            assert_ne!(a, reference_cache_path(&c, &scene));
        }
        let mut moved = scene.clone();
        moved.positions[0].x += 1e-9;
        assert_ne!(a, reference_cache_path(&cfg, &moved));
        assert_eq!(a, reference_cache_path(&cfg.clone(), &scene));
    }
}
