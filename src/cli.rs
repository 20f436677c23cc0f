//! The command line of CONVENTIONS.md:
//!
//! ```text
//! svazek render [SCENE] [-o OUT.exr|OUT.png] [--method ray|beam|cone] [--spp N]
//!               [--light-samples M] [--shading full|flat] [--width W] [--height H]
//!               [--threads T] [--seed S] [--shadows sampled|exact]
//!               [--filter box|disk] [--filter-radius R]
//! svazek sweep [SCENE] [--out-dir DIR] [--reference REF.exr] ...
//! svazek compare A B [--layer NAME]
//! svazek                      (renders the embedded default scene to render.png)
//! ```
//!
//! Every failure is one line `svazek: error: ...` on stderr and a non-zero exit code.

/// `println!` that ignores write errors: a closed stdout (`svazek render | head -1`) or
/// stderr is not a failure of the render, and `println!` would panic on it.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

/// `eprintln!` that ignores write errors (see [`say!`]).
macro_rules! tell {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($t)*);
    }};
}

use crate::compare::compare;
use crate::error::{Error, Result};
use crate::load::{SizeOverride, default_scene, load_scene_sized};
use crate::output::{Image, format_of};
use crate::raytrace::{Rendered, render_with_threads};
use crate::scene::Scene;
use crate::shading::{
    DEFAULT_FILTER_RADIUS, Filter, Method, RenderContext, RenderOptions, Shading, Shadows,
};
use clap::{Parser, Subcommand, ValueEnum};
use std::ffi::OsString;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Largest image side accepted.
pub const MAX_SIDE: u32 = 32_768;
/// Largest pixel count accepted (2^26, about 8192 x 8192; 1.3 GB of f32 buffers).
pub const MAX_PIXELS: u64 = 1 << 26;
/// Largest samples per pixel and light samples accepted (keeps counts far from overflow).
pub const MAX_SAMPLES: u32 = 1 << 20;
/// Largest thread count accepted.
pub const MAX_THREADS: usize = 1024;
/// Output file of a render without `-o`.
pub const DEFAULT_OUTPUT: &str = "render.png";

#[derive(Parser, Debug)]
#[command(
    name = "svazek",
    version,
    about = "Generalized-ray (beam and cone) tracer",
    after_help = "Without a subcommand, `svazek` renders the embedded default scene (the Cornell \
                  box) to render.png, as `svazek render` does."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene (the embedded default scene without SCENE).
    Render(RenderArgs),
    /// Print RMSE, relative MSE, PSNR and max abs error of image A against reference B.
    Compare {
        /// The image to assess (.exr or .png; RGB compared unless --layer names a layer).
        a: PathBuf,
        /// The reference image, of the same size.
        b: PathBuf,
        /// Compare this EXR layer of both instead of RGB (Z, shadow, fallback, regions).
        #[arg(long)]
        layer: Option<String>,
    },
    /// Speed against accuracy: point rays at 1, 4, 16, ... spp and beams, timed and compared
    /// with a reference; writes sweep.{csv,svg,png}, and sweep-shadows.* (soft shadows) and
    /// sweep-cones.* (--cones).
    Sweep(SweepArgs),
}

/// Flags shared by `render` and `sweep`: the scene, its size, and the sampling settings.
#[derive(clap::Args, Debug)]
pub struct SceneArgs {
    /// Scene file (TOML); without it the embedded default scene (the Cornell box).
    pub scene: Option<PathBuf>,
    /// Area-light samples per shaded point and per area light (at least 16 where an exact
    /// shadow falls back to sampling).
    #[arg(allow_negative_numbers = true, long = "light-samples", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_SAMPLES)))]
    pub light_samples: u32,
    /// Shading: full (direct illumination from every light) or flat (the unlit colour:
    /// albedo, emitters' radiance).
    #[arg(long, value_enum, default_value = "full")]
    pub shading: ShadingArg,
    /// Image width (overrides the scene's [image]).
    #[arg(allow_negative_numbers = true, long, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_SIDE)))]
    pub width: Option<u32>,
    /// Image height (overrides the scene's [image]).
    #[arg(allow_negative_numbers = true, long, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_SIDE)))]
    pub height: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(allow_negative_numbers = true, long, value_parser = clap::value_parser!(u64).range(1..=MAX_THREADS as u64))]
    pub threads: Option<u64>,
    /// Seed of every random sample.
    #[arg(allow_negative_numbers = true, long, default_value_t = 0)]
    pub seed: u64,
}

impl SceneArgs {
    /// Loads the scene (or the embedded one), prints its warnings, applies --width and
    /// --height and checks the size. Also returns a short name of the scene.
    fn load(&self) -> Result<(Scene, String)> {
        let (mut scene, name) = match &self.scene {
            Some(p) => (
                load_scene_sized(
                    p,
                    SizeOverride {
                        width: self.width,
                        height: self.height,
                    },
                )?,
                p.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| p.display().to_string()),
            ),
            None => (default_scene()?, "cornell-box".to_string()),
        };
        report_warnings(&scene);
        if let Some(w) = self.width {
            scene.width = w;
        }
        if let Some(h) = self.height {
            scene.height = h;
        }
        check_size(&scene).map_err(|e| match (&self.scene, self.width.zip(self.height)) {
            // Some side came from the scene file's [image]: say so.
            (Some(p), None) => Error::Usage(format!("{}: {e} (see its [image])", p.display())),
            _ => e,
        })?;
        Ok((scene, name))
    }

    /// The render options these flags set (method, spp, shadows and filter at defaults).
    fn base_options(&self) -> RenderOptions {
        RenderOptions {
            light_samples: self.light_samples,
            shading: match self.shading {
                ShadingArg::Full => Shading::Full,
                ShadingArg::Flat => Shading::Flat,
            },
            seed: self.seed,
            threads: self.threads.unwrap_or(0) as usize,
            ..RenderOptions::default()
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    pub common: SceneArgs,
    /// Folder for sweep.csv, sweep.svg, sweep.png and the cached reference.
    #[arg(long = "out-dir", default_value = "sweep")]
    pub out_dir: PathBuf,
    /// Reference image (.exr or .png); default: a point-ray render with --reference-spp,
    /// cached.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Samples per pixel of the rendered reference.
    #[arg(allow_negative_numbers = true, long = "reference-spp", default_value_t = 4096,
          value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_SAMPLES)))]
    pub reference_spp: u32,
    /// Largest point-ray spp of the sweep (1, 4, 16, ... up to it).
    #[arg(allow_negative_numbers = true, long = "max-spp", default_value_t = 256,
          value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_SAMPLES)))]
    pub max_spp: u32,
    /// Quadrature points per pixel of the beam renders (full shading), comma-separated.
    #[arg(long = "beam-spp", value_delimiter = ',', default_value = "1,4,16",
          value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_SAMPLES)))]
    pub beam_spp: Vec<u32>,
    /// Soft shadows: point rays with 1, 4, 16, ... light samples up to this (0: leave the
    /// comparison out), against exact shadow beams, all at --shadow-spp.
    #[arg(allow_negative_numbers = true, long = "max-light-samples", default_value_t = 256,
          value_parser = clap::value_parser!(u32).range(0..=i64::from(MAX_SAMPLES)))]
    pub max_light_samples: u32,
    /// Film samples per pixel of the soft-shadow comparison's renders.
    #[arg(allow_negative_numbers = true, long = "shadow-spp", default_value_t = 4,
          value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_SAMPLES)))]
    pub shadow_spp: u32,
    /// Also compare cones with disk-filtered point rays (sweep-cones.*).
    #[arg(long)]
    pub cones: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    Ray,
    Beam,
    Cone,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FilterArg {
    Box,
    Disk,
}

/// Largest disk-filter radius accepted, in pixels.
pub const MAX_FILTER_RADIUS: f64 = 64.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ShadingArg {
    Full,
    Flat,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ShadowsArg {
    Sampled,
    Exact,
}

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub common: SceneArgs,
    /// Output image, .exr (linear f32 R, G, B, Z, shadow) or .png (8-bit sRGB).
    #[arg(short = 'o', long = "output", default_value = DEFAULT_OUTPUT)]
    pub output: PathBuf,
    /// Renderer: ray (stratified point rays, the Monte Carlo reference), beam (exact box-filter
    /// coverage by pyramid beams) or cone (exact disk-filter coverage by cones).
    #[arg(long, value_enum, default_value = "ray")]
    pub method: MethodArg,
    /// Film samples per pixel.
    #[arg(allow_negative_numbers = true, long, default_value_t = 16,
          value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_SAMPLES)))]
    pub spp: u32,
    /// Area-light shadows: sampled shadow rays, or exact shadow beams.
    #[arg(long, value_enum, default_value = "sampled")]
    pub shadows: ShadowsArg,
    /// Pixel filter: box (the pixel square; default of ray and beam) or disk (about the pixel
    /// centre; always used by cone). Giving --filter-radius selects the disk for ray.
    #[arg(long, value_enum)]
    pub filter: Option<FilterArg>,
    /// Radius of the disk filter in pixels (default 0.5).
    #[arg(allow_negative_numbers = true, long = "filter-radius")]
    pub filter_radius: Option<f64>,
}

impl RenderArgs {
    /// The arguments of a bare `svazek` (no subcommand): those of `svazek render`, taken
    /// from the parser itself so that they cannot drift from the flags' defaults.
    fn defaults() -> Result<RenderArgs> {
        match Cli::try_parse_from(["svazek", "render"]) {
            Ok(Cli {
                command: Some(Command::Render(a)),
            }) => Ok(a),
            _ => Err(Error::Usage(
                "cannot build the default render arguments".into(),
            )),
        }
    }

    /// The pixel filter: `cone` always uses the disk; `ray` the box unless `--filter disk`
    /// or `--filter-radius` is given; `beam` only the box. Errors name the bad flag.
    pub fn pixel_filter(&self) -> Result<Filter> {
        let radius = self.filter_radius.unwrap_or(DEFAULT_FILTER_RADIUS);
        if !(radius > 0.0 && radius <= MAX_FILTER_RADIUS) {
            return Err(Error::Usage(format!(
                "--filter-radius must be in (0, {MAX_FILTER_RADIUS}] pixels, got {}",
                crate::error::num(radius)
            )));
        }
        let disk = match (self.method, self.filter) {
            (MethodArg::Cone, Some(FilterArg::Box)) => {
                return Err(Error::Usage(
                    "--method cone uses the disk filter; --filter box is not available".into(),
                ));
            }
            (MethodArg::Cone, _) => true,
            (MethodArg::Beam, f) if f == Some(FilterArg::Disk) || self.filter_radius.is_some() => {
                return Err(Error::Usage(
                    "--method beam uses the box filter; use --method cone for a disk".into(),
                ));
            }
            (_, Some(FilterArg::Box)) if self.filter_radius.is_some() => {
                return Err(Error::Usage(
                    "--filter-radius applies to the disk filter, not --filter box".into(),
                ));
            }
            (_, Some(FilterArg::Disk)) => true,
            (_, None) => self.filter_radius.is_some(),
            (_, Some(FilterArg::Box)) => false,
        };
        Ok(if disk {
            Filter::Disk { radius }
        } else {
            Filter::Box
        })
    }

    pub fn options(&self) -> RenderOptions {
        RenderOptions {
            method: match self.method {
                MethodArg::Ray => Method::Ray,
                MethodArg::Beam => Method::Beam,
                MethodArg::Cone => Method::Cone,
            },
            spp: self.spp,
            shadows: match self.shadows {
                ShadowsArg::Sampled => Shadows::Sampled,
                ShadowsArg::Exact => Shadows::Exact,
            },
            filter: self.pixel_filter().unwrap_or_default(),
            ..self.common.base_options()
        }
    }
}

/// Runs the command line `args` (program name first). Returns the exit code; prints results
/// on stdout, and warnings and the one-line error on stderr.
pub fn run<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                use std::io::Write as _;
                let _ = write!(std::io::stdout().lock(), "{e}");
                return 0;
            }
            tell!("svazek: error: {}", one_line_clap(&e));
            return 2;
        }
    };
    let result = match cli.command {
        None => RenderArgs::defaults().and_then(|a| render_command(&a, true)),
        Some(Command::Render(a)) => render_command(&a, false),
        Some(Command::Compare { a, b, layer }) => compare_command(&a, &b, layer.as_deref()),
        Some(Command::Sweep(a)) => sweep_command(&a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            tell!("svazek: error: {}", one_line(&e.to_string()));
            1
        }
    }
}

/// Clap's message as one line: its first paragraph joined, plus the possible values if it
/// lists them, without the `error: ` prefix and the usage block.
fn one_line_clap(e: &clap::Error) -> String {
    let s = e.render().to_string();
    let mut parts: Vec<&str> = Vec::new();
    for l in s.lines() {
        let t = l.trim();
        if t.is_empty() || t.starts_with("Usage:") || t.starts_with("For more information") {
            if parts.is_empty() {
                continue;
            }
            break;
        }
        parts.push(t);
    }
    if let Some(pv) = s
        .lines()
        .map(str::trim)
        .find(|l| l.starts_with("[possible values"))
        && !parts.contains(&pv)
    {
        parts.push(pv);
    }
    let line = parts.join(" ");
    let line = line.trim_start_matches("error:").trim();
    if line.is_empty() {
        "invalid arguments".into()
    } else {
        line.to_string()
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn compare_command(a: &Path, b: &Path, layer: Option<&str>) -> Result<()> {
    let ia = Image::read(a)?;
    let ib = Image::read(b)?;
    // Errors name both files (and the layer).
    let which = |e: Error| {
        Error::Usage(format!(
            "{} against {}{}: {e}",
            a.display(),
            b.display(),
            layer.map(|l| format!(", layer `{l}`")).unwrap_or_default()
        ))
    };
    let m = match layer {
        None => compare(&ia, &ib).map_err(which)?,
        Some(name) => crate::compare::compare_layer(&ia, &ib, name).map_err(which)?,
    };
    say!("{m}");
    Ok(())
}

fn render_command(args: &RenderArgs, bare: bool) -> Result<()> {
    // Cheap checks first: output format, folder and method, before any loading.
    format_of(&args.output)?;
    crate::output::check_writable(&args.output)?;
    args.pixel_filter()?;
    let opts = args.options();
    let (scene, _) = args.common.load()?;
    // A camera the render cannot use (the loader checks it too, but not every case) is the
    // scene file's: the error names it.
    let ctx = RenderContext::new(&scene, opts).map_err(|e| match (&e, &args.common.scene) {
        (Error::Scene(msg), Some(p)) => Error::Scene(format!("{}: {msg}", p.display())),
        _ => e,
    })?;
    let pixels = u64::from(scene.width) * u64::from(scene.height);
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(pixels)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let start = Instant::now();
    let c_extra = |c: &crate::shading::RayCounts| {
        [
            ("shadow beams", c.shadow_beams),
            ("shadow gathers", c.shadow_gathers),
            ("shadow partitions", c.shadow_partitions),
            ("shadow fallbacks", c.shadow_fallbacks),
        ]
    };
    if opts.method == Method::Beam {
        let out = crate::beamtrace::render_with_threads(&ctx, opts.threads, &|n| bar.inc(n))
            .map_err(Error::Usage)?;
        let secs = start.elapsed().as_secs_f64();
        bar.finish_and_clear();
        let mut img = out.image.to_image();
        img.layers.push(("fallback".into(), out.fallback.clone()));
        img.layers.push(("regions".into(), out.regions.clone()));
        img.write(&args.output)?;
        let st = &out.stats;
        let mut extra = vec![
            ("tile beams", st.tile_beams),
            ("pixel partitions", st.partitions),
            ("regions", st.regions),
            ("quadrature points", st.quad_points),
            ("splits", st.splits),
            ("fallbacks", st.fallbacks),
        ];
        if st.light_beams + st.shadow_fallbacks > 0 {
            extra.extend([
                ("point-light beams", st.light_beams),
                ("shadow-edge splits", st.shadow_splits),
                ("point-shadow fallbacks", st.shadow_fallbacks),
            ]);
        }
        if st.round_cones + st.round_fallbacks > 0 {
            extra.extend([
                ("round-light shadow cones", st.round_cones),
                ("round-light shadow fallbacks", st.round_fallbacks),
            ]);
        }
        if opts.shadows == Shadows::Exact {
            extra.extend(c_extra(&out.image.counts));
        }
        say!("{}", summary_line(&out.image, "beam", secs, &extra));
    } else if opts.method == Method::Cone {
        let out = crate::conetrace::render_with_threads(&ctx, opts.threads, &|n| bar.inc(n))
            .map_err(Error::Usage)?;
        let secs = start.elapsed().as_secs_f64();
        bar.finish_and_clear();
        let mut img = out.image.to_image();
        img.layers.push(("fallback".into(), out.fallback.clone()));
        img.layers.push(("regions".into(), out.regions.clone()));
        write_with_filter(&img, &args.output, &out.filter)?;
        let st = &out.stats;
        let mut extra = vec![
            ("tile beams", st.tile_beams),
            ("pixel partitions", st.partitions),
            ("regions", st.regions),
            ("quadrature points", st.quad_points),
            ("fallbacks", st.fallbacks),
            ("round-light shadow cones", st.shadow_cones),
            ("round-light shadow fallbacks", st.shadow_fallbacks),
        ];
        if opts.shadows == Shadows::Exact {
            // The area lights' exact shadows, named as in the ray and beam summaries.
            extra.extend(c_extra(&out.image.counts));
        }
        say!("{}", summary_line(&out.image, "cone", secs, &extra));
    } else {
        let out = render_with_threads(&ctx, opts.threads, &|n| bar.inc(n)).map_err(Error::Usage)?;
        let secs = start.elapsed().as_secs_f64();
        bar.finish_and_clear();
        if opts.filter == Filter::Box {
            write_rendered(&out, &args.output)?;
        } else {
            write_with_filter(&out.to_image(), &args.output, &opts.filter.describe())?;
        }
        let shadow_counts = c_extra(&out.counts);
        let extra: &[(&str, u64)] = if opts.shadows == Shadows::Exact {
            &shadow_counts
        } else {
            &[]
        };
        say!("{}", summary_line(&out, "ray", secs, extra));
    }
    if bare {
        say!(
            "svazek: rendered the default scene to {} (see `svazek --help`)",
            args.output.display()
        );
    } else {
        say!("svazek: wrote {}", args.output.display());
    }
    Ok(())
}

fn sweep_command(args: &SweepArgs) -> Result<()> {
    crate::sweep::check_out_dir(&args.out_dir)?;
    let (scene, name) = args.common.load()?;
    let cfg = crate::sweep::SweepConfig {
        max_spp: args.max_spp,
        beam_spp: args.beam_spp.clone(),
        reference: args.reference.clone(),
        reference_spp: args.reference_spp,
        base: args.common.base_options(),
        out_dir: args.out_dir.clone(),
        scene_name: name,
        max_light_samples: args.max_light_samples,
        shadow_spp: args.shadow_spp,
        cones: args.cones,
    };
    let start = Instant::now();
    crate::sweep::run(&cfg, &scene, &mut |line| tell!("svazek: sweep: {line}"))?;
    let mut stems = vec!["sweep"];
    if crate::sweep::compares_shadows(&cfg, &scene) {
        stems.push("sweep-shadows");
    }
    if cfg.cones {
        stems.push("sweep-cones");
    }
    let written: Vec<String> = stems
        .iter()
        .map(|s| {
            args.out_dir
                .join(format!("{s}.{{csv,svg,png}}"))
                .display()
                .to_string()
        })
        .collect();
    say!(
        "svazek: sweep of {} at {}x{} in {:.1} s: wrote {}",
        cfg.scene_name,
        scene.width,
        scene.height,
        start.elapsed().as_secs_f64(),
        written.join(", ")
    );
    Ok(())
}

fn report_warnings(scene: &Scene) {
    let st = &scene.stats;
    for w in &st.warnings {
        tell!("svazek: warning: {}", one_line(w));
    }
    let plural = |n: usize, one: &'static str, many: &'static str| if n == 1 { one } else { many };
    if st.degenerate_faces > 0 {
        let n = st.degenerate_faces;
        let faces = plural(n, "face", "faces");
        tell!(
            "svazek: warning: skipped {n} degenerate {faces} (fewer than 3 distinct vertices or zero area)"
        );
    }
    if st.degenerate_triangles > 0 {
        let n = st.degenerate_triangles;
        let tris = plural(n, "triangle", "triangles");
        tell!("svazek: warning: dropped {n} zero-area {tris}");
    }
    if st.out_of_range_faces > 0 {
        let n = st.out_of_range_faces;
        let faces = plural(n, "face", "faces");
        tell!(
            "svazek: warning: skipped {n} {faces} out of range (area beyond the f64 range: sides beyond about 1e+-154)"
        );
    }
}

fn check_size(scene: &Scene) -> Result<()> {
    let (w, h) = (scene.width, scene.height);
    let pixels = u64::from(w) * u64::from(h);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE || pixels > MAX_PIXELS {
        return Err(Error::Usage(format!(
            "image size {w}x{h} out of range (sides 1..={MAX_SIDE}, at most {MAX_PIXELS} pixels)"
        )));
    }
    Ok(())
}

/// Writes `img`; to EXR with the text attribute `filter` (e.g. `disk r=0.5`) in the header.
/// (A PNG has no such header; the summary line names the method.)
pub fn write_with_filter(img: &Image, path: &Path, filter: &str) -> Result<()> {
    use crate::output::Format;
    use exr::prelude::{
        AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, LayerAttributes, Text,
    };
    if format_of(path)? != Format::Exr {
        return img.write(path);
    }
    // As Image::write_exr, plus the attribute (output.rs has no attribute hook yet).
    let mut chans: Vec<AnyChannel<FlatSamples>> = Vec::new();
    for (k, name) in ["R", "G", "B"].into_iter().enumerate() {
        let v = img.rgb.iter().map(|p| p[k]).collect();
        chans.push(AnyChannel::new(name, FlatSamples::F32(v)));
    }
    for (name, v) in &img.layers {
        chans.push(AnyChannel::new(name.as_str(), FlatSamples::F32(v.clone())));
    }
    let mut attrs = LayerAttributes::default();
    attrs.other.insert(
        Text::from("filter"),
        AttributeValue::Text(Text::from(filter)),
    );
    let size = (img.width as usize, img.height as usize);
    let layer = exr::prelude::Layer::new(
        size,
        attrs,
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(chans.into()),
    );
    exr::prelude::WritableImage::write(&exr::prelude::Image::from_layer(layer))
        .to_file(path)
        .map_err(|e| Error::Image {
            path: path.into(),
            msg: e.to_string(),
        })
}

/// Writes RGB and, to EXR, the depth as layer Z.
pub fn write_rendered(out: &Rendered, path: &Path) -> Result<()> {
    out.to_image().write(path)
}

/// The summary line: size, method, seconds, rays, rays per second, then `extra` counters
/// (name, value) such as the beam renderer's beams, splits and fallbacks.
pub fn summary_line(out: &Rendered, method: &str, secs: f64, extra: &[(&str, u64)]) -> String {
    let rays = out.counts.total();
    let rate = if secs > 0.0 { rays as f64 / secs } else { 0.0 };
    let mut s = format!(
        "svazek: {}x{} method {method}: {secs:.3} s, {rays} rays ({} primary, {} shadow), \
         {:.3} Mrays/s",
        out.width,
        out.height,
        out.counts.primary,
        out.counts.shadow,
        rate * 1e-6
    );
    for (name, v) in extra {
        s.push_str(&format!(", {v} {name}"));
    }
    s
}
