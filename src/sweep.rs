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
use crate::shading::{Method, RenderContext, RenderOptions, Shading};
use crate::{beamtrace, raytrace};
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
        "{:?}|{:?}|{:?}|{:?}|{:?}|{}x{}|{:?}|ls{}|spp{}|seed{}",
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
        o.seed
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
    let (image, rays) = match opts.method {
        Method::Ray => {
            let r =
                raytrace::render_with_threads(&ctx, opts.threads, &quiet).map_err(Error::Usage)?;
            (r.to_image(), r.counts.total())
        }
        Method::Beam => {
            let r =
                beamtrace::render_with_threads(&ctx, opts.threads, &quiet).map_err(Error::Usage)?;
            (r.image.to_image(), r.image.counts.total())
        }
        Method::Cone => {
            return Err(Error::Usage("the sweep does not render cones yet".into()));
        }
    };
    Ok(Measured {
        seconds: start.elapsed().as_secs_f64(),
        image,
        rays,
    })
}

/// Loads or renders (and caches) the reference image.
fn reference(cfg: &SweepConfig, scene: &Scene, log: &mut dyn FnMut(&str)) -> Result<Image> {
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
        seed: cfg.base.seed ^ 0x005e_ed0f_2e7e_2e4c,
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

/// Runs the sweep and writes its CSV and charts; returns the measured series.
pub fn run(cfg: &SweepConfig, scene: &Scene, log: &mut dyn FnMut(&str)) -> Result<Vec<Series>> {
    std::fs::create_dir_all(&cfg.out_dir).map_err(|e| Error::Image {
        path: cfg.out_dir.clone(),
        msg: format!("cannot create the output folder: {e}"),
    })?;
    let reference = reference(cfg, scene, log)?;
    let mut measure = |method: Method, spp: u32, label: String| -> Result<SweepPoint> {
        let opts = RenderOptions {
            method,
            spp,
            ..cfg.base
        };
        let m = render_once(scene, opts)?;
        let e = compare(&m.image, &reference)?;
        log(&format!(
            "{:>5} {:>10}: {:9.3} s, rmse {:.4e}, max abs {:.4e}",
            format!("{method:?}").to_lowercase(),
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
    };
    let mut ray = Series {
        method: "ray".into(),
        points: Vec::new(),
    };
    for spp in ray_spp_values(cfg.max_spp) {
        ray.points
            .push(measure(Method::Ray, spp, format!("{spp} spp"))?);
    }
    let mut beam = Series {
        method: "beam".into(),
        points: Vec::new(),
    };
    if cfg.base.shading == Shading::Flat {
        beam.points.push(measure(Method::Beam, 1, "exact".into())?);
    } else {
        for &q in &cfg.beam_spp {
            beam.points
                .push(measure(Method::Beam, q, format!("{q} q/px"))?);
        }
    }
    let series = vec![ray, beam];
    chart::write_csv(&cfg.out_dir.join("sweep.csv"), &cfg.scene_name, &series)?;
    let title = format!(
        "{} {}x{}, {} shading: RMSE against time",
        cfg.scene_name,
        scene.width,
        scene.height,
        format!("{:?}", cfg.base.shading).to_lowercase()
    );
    for name in ["sweep.svg", "sweep.png"] {
        let notes = chart::write_chart(&cfg.out_dir.join(name), &title, &series)?;
        let s = chart::notes_summary(&notes);
        if !s.is_empty() {
            log(&s);
        }
    }
    Ok(series)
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
