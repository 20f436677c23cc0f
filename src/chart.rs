//! Speed-versus-accuracy output of `svazek sweep`: a CSV of the measured points and a log-log
//! chart of error (RMSE) against wall time, one line per method.
//!
//! This module only formats data; it measures nothing. Values that cannot go on a log axis
//! (zero, negative, NaN, infinite) never panic: NaN/Inf/negative points are skipped, zeros are
//! clamped to an axis floor, and both are reported in [`ChartNotes`] and printed under the plot.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::error::{Error, Result};
use crate::tol::{CHART_DECADE_SLACK, CHART_FALLBACK_FLOOR, CHART_FLOOR_FACTOR, CHART_RANGE_PAD};

/// One measured render of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// Short label drawn next to the marker, e.g. "16 spp".
    pub label: String,
    /// Wall time of the render in seconds.
    pub seconds: f64,
    /// Root-mean-square error against the reference image.
    pub rmse: f64,
    /// Largest absolute per-channel error against the reference image.
    pub max_abs: f64,
    /// Number of rays (or beams) traced.
    pub rays: u64,
}

/// The points of one method, in sweep order (the chart's line joins them in this order).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Method name shown in the legend, e.g. "ray", "beam", "beam + exact shadows".
    pub method: String,
    pub points: Vec<SweepPoint>,
}

/// What [`write_chart`] had to do to put the data on log axes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChartNotes {
    /// "method label" of each point left out (NaN, infinite or negative seconds or RMSE).
    pub skipped: Vec<String>,
    /// "method label" of each point whose zero seconds or RMSE was drawn at the axis floor.
    pub clamped: Vec<String>,
}

/// Chart size used by [`write_chart`], in pixels (SVG user units).
pub const DEFAULT_SIZE: (u32, u32) = (1024, 720);
/// Smallest accepted chart width or height: below this, tick labels, axis titles and the
/// legend overlap.
pub const MIN_SIZE: u32 = 320;
/// Largest accepted chart width or height (keeps the PNG buffer below ~200 MB).
pub const MAX_SIZE: u32 = 8192;

/// Most point names listed in one note line under the chart (the rest are counted).
const NOTE_NAMES: usize = 5;

/// The CSV header line (without line ending).
pub const CSV_HEADER: &str = "scene,method,label,seconds,rmse,max_abs,rays";

/// DejaVu Sans (Bitstream Vera licence, see assets/DejaVuSans-LICENSE.txt), embedded so PNG
/// text needs no system font libraries.
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Line and marker colours, cycled per series (the "tab10" palette: distinct and readable on
/// white, also in greyscale print order).
const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

// ---- CSV --------------------------------------------------------------------------------------

/// The CSV text: [`CSV_HEADER`], then one row per point, `\n` line endings. Fields containing a
/// comma, quote, CR or LF are quoted as in RFC 4180. Non-finite numbers are written as empty
/// fields (missing values), so the file never contains NaN or Inf. Numbers use Rust's shortest
/// round-trip formatting, so parsing them back gives the same `f64`.
pub fn csv_string(scene: &str, series: &[Series]) -> Result<String> {
    if series.is_empty() {
        return Err(Error::Usage("sweep CSV: no series to write".into()));
    }
    let mut out =
        String::with_capacity(64 * (1 + series.iter().map(|s| s.points.len()).sum::<usize>()));
    out.push_str(CSV_HEADER);
    out.push('\n');
    for s in series {
        for p in &s.points {
            let fields = [
                csv_field(scene),
                csv_field(&s.method),
                csv_field(&p.label),
                csv_number(p.seconds),
                csv_number(p.rmse),
                csv_number(p.max_abs),
                p.rays.to_string(),
            ];
            out.push_str(&fields.join(","));
            out.push('\n');
        }
    }
    Ok(out)
}

/// Write [`csv_string`] to `path`.
pub fn write_csv(path: &Path, scene: &str, series: &[Series]) -> Result<()> {
    let text = csv_string(scene, series)?;
    std::fs::write(path, text).map_err(|e| Error::Image {
        path: path.to_path_buf(),
        msg: format!("cannot write CSV: {e}"),
    })
}

/// One text field, quoted only when RFC 4180 requires it.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\r', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// One number: shortest round-trip form, empty when not finite.
fn csv_number(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

// ---- Chart data preparation -------------------------------------------------------------------

/// One point as it goes on the chart.
#[derive(Debug, Clone, PartialEq)]
struct PlotPoint {
    x: f64,
    y: f64,
    label: String,
    /// x or y was zero and is drawn at the axis floor.
    clamped: bool,
}

/// Everything the drawing code needs: finite positive coordinates and decade-aligned ranges.
#[derive(Debug, Clone)]
struct Prepared {
    lines: Vec<(String, Vec<PlotPoint>)>,
    x_range: (f64, f64),
    y_range: (f64, f64),
    notes: ChartNotes,
}

/// A value can be plotted as is, clamped to the floor (zero), or not at all.
fn usable(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

/// The smallest positive value of an axis times [`CHART_FLOOR_FACTOR`], so clamped zeros sit
/// visibly below every real measurement.
fn axis_floor(values: impl Iterator<Item = f64>) -> f64 {
    let min = values
        .filter(|v| usable(*v) && *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    if min.is_finite() {
        min * CHART_FLOOR_FACTOR
    } else {
        CHART_FALLBACK_FLOOR
    }
}

/// `[lo, hi]` padded by [`CHART_RANGE_PAD`] and widened to whole decades, so the log axis always
/// has at least two labelled powers of ten and no marker sits on the frame.
fn decade_range(lo: f64, hi: f64) -> (f64, f64) {
    debug_assert!(lo > 0.0 && hi >= lo && hi.is_finite());
    let a = (lo / CHART_RANGE_PAD).log10().floor();
    let mut b = (hi * CHART_RANGE_PAD).log10().ceil();
    if b <= a {
        b = a + 1.0;
    }
    (
        10f64.powf(a) * (1.0 - CHART_DECADE_SLACK),
        10f64.powf(b) * (1.0 + CHART_DECADE_SLACK),
    )
}

fn prepare(series: &[Series]) -> Result<Prepared> {
    if series.is_empty() {
        return Err(Error::Usage("sweep chart: no series to plot".into()));
    }
    // Floors come from the points that will be plotted (both coordinates usable).
    let all = || {
        series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| usable(p.seconds) && usable(p.rmse))
    };
    let x_floor = axis_floor(all().map(|p| p.seconds));
    let y_floor = axis_floor(all().map(|p| p.rmse));

    let mut notes = ChartNotes::default();
    let mut lines = Vec::with_capacity(series.len());
    let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for s in series {
        let mut pts = Vec::with_capacity(s.points.len());
        for p in &s.points {
            let name = format!("{} {}", s.method, p.label);
            // Skip what has no place on a log axis; clamp zeros to the floor.
            if !usable(p.seconds) || !usable(p.rmse) {
                notes.skipped.push(name);
                continue;
            }
            let clamped = p.seconds == 0.0 || p.rmse == 0.0;
            if clamped {
                notes.clamped.push(name);
            }
            let x = if p.seconds > 0.0 { p.seconds } else { x_floor };
            let y = if p.rmse > 0.0 { p.rmse } else { y_floor };
            (lo_x, hi_x) = (lo_x.min(x), hi_x.max(x));
            (lo_y, hi_y) = (lo_y.min(y), hi_y.max(y));
            pts.push(PlotPoint {
                x,
                y,
                label: p.label.clone(),
                clamped,
            });
        }
        lines.push((s.method.clone(), pts));
    }
    // No plottable point at all: empty axes around the fallback floor, with the notes.
    if !lo_x.is_finite() {
        (lo_x, hi_x) = (CHART_FALLBACK_FLOOR, CHART_FALLBACK_FLOOR);
    }
    if !lo_y.is_finite() {
        (lo_y, hi_y) = (CHART_FALLBACK_FLOOR, CHART_FALLBACK_FLOOR);
    }
    Ok(Prepared {
        lines,
        x_range: decade_range(lo_x, hi_x),
        y_range: decade_range(lo_y, hi_y),
        notes,
    })
}

/// Tick label: plain decimal between 1e-3 and 1e4, else scientific; at most 3 significant
/// digits (ticks are 1..9 times a power of ten, the rest is rounding noise).
fn fmt_tick(v: f64) -> String {
    if !v.is_finite() || v <= 0.0 {
        return String::new();
    }
    let (lo, hi) = (1e-3, 1e4);
    if (lo..hi).contains(&v) {
        let digits = (2 - v.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.2e}");
        let (mant, exp) = s.split_once('e').unwrap_or((&s, "0"));
        let mant = if mant.contains('.') {
            mant.trim_end_matches('0').trim_end_matches('.')
        } else {
            mant
        };
        format!("{mant}e{exp}")
    }
}

// ---- Drawing ----------------------------------------------------------------------------------

/// Register the embedded font once for all backends (plotters with `ab_glyph` lays out SVG text
/// with it too).
fn ensure_font() -> std::result::Result<(), String> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| "embedded chart font is not a valid TrueType font".to_string())
        })
        .clone()
}

/// At most [`NOTE_NAMES`] names, then "and N more", so a note line fits under the plot.
fn name_list(names: &[String]) -> String {
    let shown = names.len().min(NOTE_NAMES);
    let mut s = names[..shown].join(", ");
    if names.len() > shown {
        let _ = write!(s, " and {} more", names.len() - shown);
    }
    s
}

fn check_size(width: u32, height: u32) -> std::result::Result<(), String> {
    let ok = |v: u32| (MIN_SIZE..=MAX_SIZE).contains(&v);
    if ok(width) && ok(height) {
        Ok(())
    } else {
        Err(format!(
            "chart size {width}x{height} outside {MIN_SIZE}..={MAX_SIZE} pixels per side"
        ))
    }
}

/// Draw the whole chart on `root`. Errors are plotters' drawing errors as text.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    data: &Prepared,
) -> std::result::Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
    let (w, h) = root.dim_in_pixel();
    // Sizes scale with the chart (given for 720 px), text never below a readable 11 px.
    let scale = f64::from(h.min(w)) / 720.0;
    let px = |base: f64| (base * scale).max(11.0);
    let (title_px, desc_px, tick_px, label_px, legend_px) =
        (px(28.0), px(20.0), px(17.0), px(16.0), px(18.0));
    root.fill(&WHITE).map_err(e)?;

    // Notes under the plot, one line each.
    let mut note_lines = Vec::new();
    if !data.notes.clamped.is_empty() {
        note_lines.push(format!(
            "* zero time or RMSE drawn at the axis floor: {}",
            name_list(&data.notes.clamped)
        ));
    }
    if !data.notes.skipped.is_empty() {
        note_lines.push(format!(
            "not plotted (NaN, infinite or negative): {}",
            name_list(&data.notes.skipped)
        ));
    }
    let note_px = px(15.0);
    let note_h = (note_lines.len() as f64 * note_px * 1.5).ceil() as u32;
    let (plot_area, note_area) = root.split_vertically(h.saturating_sub(note_h));
    for (i, line) in note_lines.iter().enumerate() {
        note_area
            .draw_text(
                line,
                &("sans-serif", note_px).into_font().color(&BLACK),
                ((10.0 * scale) as i32, (i as f64 * note_px * 1.5) as i32),
            )
            .map_err(e)?;
    }

    let (x0, x1) = data.x_range;
    let (y0, y1) = data.y_range;
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(title, ("sans-serif", title_px))
        .margin((16.0 * scale) as u32)
        // The last x tick label is centred on the frame's right edge.
        .margin_right((16.0 * scale).max(2.0 * tick_px) as u32)
        // Room for one line of ticks plus the axis title; y ticks are up to ~5 characters.
        .x_label_area_size((1.8 * (tick_px + desc_px)) as u32)
        .y_label_area_size((3.4 * tick_px + 1.8 * desc_px) as u32)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(e)?;
    let tick = |v: &f64| fmt_tick(*v);
    chart
        .configure_mesh()
        .x_desc("wall time (s)")
        .y_desc("RMSE against reference")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(("sans-serif", tick_px))
        .axis_desc_style(("sans-serif", desc_px))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(e)?;

    let radius = (5.0 * scale).max(2.0) as i32;
    let label_font = ("sans-serif", label_px).into_font();
    for (i, (method, pts)) in data.lines.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let line_style = colour.stroke_width((2.0 * scale).max(1.0) as u32);
        // Line through the points in sweep order (a one-point series is a lone marker).
        if pts.len() >= 2 {
            chart
                .draw_series(LineSeries::new(pts.iter().map(|p| (p.x, p.y)), line_style))
                .map_err(e)?;
        }
        // Markers (hollow when clamped) with their labels; this series carries the legend.
        let font = label_font.clone().color(&colour.mix(0.9));
        chart
            .draw_series(pts.iter().map(|p| {
                let marker = if p.clamped {
                    colour.stroke_width(2)
                } else {
                    colour.filled()
                };
                let text = if p.clamped {
                    format!("{}*", p.label)
                } else {
                    p.label.clone()
                };
                EmptyElement::at((p.x, p.y))
                    + Circle::new((0, 0), radius, marker)
                    + Text::new(text, (radius + 3, -radius - label_px as i32), font.clone())
            }))
            .map_err(e)?
            .label(method.as_str())
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (20, 0)], line_style)
                    + Circle::new((10, 0), radius, colour.filled())
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", legend_px))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// The chart as SVG text.
pub fn render_svg(
    title: &str,
    series: &[Series],
    width: u32,
    height: u32,
) -> Result<(String, ChartNotes)> {
    let fail = |msg: String| Error::Usage(format!("sweep chart: {msg}"));
    check_size(width, height).map_err(fail)?;
    let data = prepare(series)?;
    ensure_font().map_err(fail)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        draw(&root, title, &data).map_err(fail)?;
    }
    Ok((svg, data.notes))
}

/// The chart as an RGB8 pixel buffer, row-major, `width * height * 3` bytes.
pub fn render_rgb(
    title: &str,
    series: &[Series],
    width: u32,
    height: u32,
) -> Result<(Vec<u8>, ChartNotes)> {
    let fail = |msg: String| Error::Usage(format!("sweep chart: {msg}"));
    check_size(width, height).map_err(fail)?;
    let data = prepare(series)?;
    ensure_font().map_err(fail)?;
    let mut buf = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        draw(&root, title, &data).map_err(fail)?;
    }
    Ok((buf, data.notes))
}

/// Write the chart at [`DEFAULT_SIZE`]; the format follows the extension (`.svg` or `.png`).
pub fn write_chart(path: &Path, title: &str, series: &[Series]) -> Result<ChartNotes> {
    write_chart_sized(path, title, series, DEFAULT_SIZE.0, DEFAULT_SIZE.1)
}

/// Write the chart at `width` x `height` pixels; the format follows the extension.
pub fn write_chart_sized(
    path: &Path,
    title: &str,
    series: &[Series],
    width: u32,
    height: u32,
) -> Result<ChartNotes> {
    let io_err = |msg: String| Error::Image {
        path: path.to_path_buf(),
        msg,
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => {
            let (svg, notes) = render_svg(title, series, width, height)?;
            std::fs::write(path, svg).map_err(|e| io_err(format!("cannot write SVG: {e}")))?;
            Ok(notes)
        }
        Some("png") => {
            let (buf, notes) = render_rgb(title, series, width, height)?;
            image::save_buffer_with_format(
                path,
                &buf,
                width,
                height,
                image::ExtendedColorType::Rgb8,
                image::ImageFormat::Png,
            )
            .map_err(|e| io_err(format!("cannot write PNG: {e}")))?;
            Ok(notes)
        }
        _ => Err(io_err("chart file must end in .svg or .png".to_string())),
    }
}

/// A one-line summary of the notes for the CLI ("" when nothing was skipped or clamped).
pub fn notes_summary(notes: &ChartNotes) -> String {
    let mut s = String::new();
    if !notes.clamped.is_empty() {
        let _ = write!(
            s,
            "{} point(s) clamped to the axis floor",
            notes.clamped.len()
        );
    }
    if !notes.skipped.is_empty() {
        if !s.is_empty() {
            s.push_str("; ");
        }
        let _ = write!(
            s,
            "{} point(s) not plotted (NaN/Inf/negative)",
            notes.skipped.len()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(label: &str, seconds: f64, rmse: f64) -> SweepPoint {
        SweepPoint {
            label: label.into(),
            seconds,
            rmse,
            max_abs: rmse * 3.0,
            rays: 1,
        }
    }

    #[test]
    fn csv_field_quotes_only_when_needed() {
        assert_eq!(csv_field("plain"), "plain");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_field("two\nlines"), "\"two\nlines\"");
    }

    #[test]
    fn csv_numbers_never_nan_or_inf() {
        assert_eq!(csv_number(f64::NAN), "");
        assert_eq!(csv_number(f64::INFINITY), "");
        assert_eq!(csv_number(0.1), "0.1");
        assert_eq!(csv_number(1e-300).parse::<f64>().unwrap(), 1e-300);
    }

    #[test]
    fn decade_range_contains_points_and_two_decades() {
        for &(lo, hi) in &[
            (0.02, 0.08),
            (1.0, 1.0),
            (3e-7, 42.0),
            (0.1, 0.1),
            (10.0, 1000.0),
        ] {
            let (a, b) = decade_range(lo, hi);
            assert!(a < lo && b > hi, "{lo}..{hi} -> {a}..{b}");
            let decades = (b / a).log10();
            assert!(decades >= 1.0 - 1e-12, "{decades}");
            // Ends are powers of ten.
            for end in [a, b] {
                let l = end.log10();
                assert!((l - l.round()).abs() < 1e-9, "{end}");
            }
        }
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(fmt_tick(0.1), "0.1");
        assert_eq!(fmt_tick(0.30000000000000004), "0.3");
        assert_eq!(fmt_tick(1.0), "1");
        assert_eq!(fmt_tick(200.0), "200");
        let noisy = 2e-5 * (1.0 + 4.0 * f64::EPSILON);
        assert_ne!(noisy, 2e-5);
        assert_eq!(fmt_tick(noisy), "2e-5");
        assert_eq!(fmt_tick(1e6), "1e6");
        assert_eq!(fmt_tick(0.0), "");
        assert_eq!(fmt_tick(f64::NAN), "");
    }

    #[test]
    fn prepare_clamps_zero_and_skips_nan() {
        let s = vec![Series {
            method: "ray".into(),
            points: vec![
                pt("1 spp", 0.5, 0.2),
                pt("4 spp", 0.0, 0.1),
                pt("16 spp", 2.0, 0.0),
                pt("64 spp", f64::NAN, 0.01),
                pt("256 spp", 8.0, -1.0),
                pt("1024 spp", f64::INFINITY, 0.01),
            ],
        }];
        let p = prepare(&s).unwrap();
        assert_eq!(
            p.notes.skipped,
            vec!["ray 64 spp", "ray 256 spp", "ray 1024 spp"]
        );
        assert_eq!(p.notes.clamped, vec!["ray 4 spp", "ray 16 spp"]);
        let pts = &p.lines[0].1;
        assert_eq!(pts.len(), 3);
        // Floors are a factor below the smallest positive value of each axis.
        assert_eq!(pts[1].x, 0.5 * CHART_FLOOR_FACTOR);
        assert_eq!(pts[2].y, 0.1 * CHART_FLOOR_FACTOR);
        for q in pts {
            assert!(q.x > p.x_range.0 && q.x < p.x_range.1);
            assert!(q.y > p.y_range.0 && q.y < p.y_range.1);
        }
    }

    #[test]
    fn prepare_all_unplottable_still_has_ranges() {
        let s = vec![Series {
            method: "beam".into(),
            points: vec![pt("exact", f64::NAN, f64::NAN)],
        }];
        let p = prepare(&s).unwrap();
        assert!(p.lines[0].1.is_empty());
        assert!(p.x_range.0 > 0.0 && p.x_range.1 > p.x_range.0);
        assert!(p.y_range.0 > 0.0 && p.y_range.1 > p.y_range.0);
    }

    #[test]
    fn empty_is_an_error() {
        assert!(prepare(&[]).is_err());
        assert!(csv_string("s", &[]).is_err());
    }

    #[test]
    fn long_note_lists_are_cut() {
        let names: Vec<String> = (0..8).map(|i| format!("p{i}")).collect();
        assert_eq!(name_list(&names[..2]), "p0, p1");
        assert_eq!(name_list(&names), "p0, p1, p2, p3, p4 and 3 more");
    }

    #[test]
    fn size_limits() {
        assert!(check_size(MIN_SIZE, MAX_SIZE).is_ok());
        assert!(check_size(0, 500).is_err());
        assert!(check_size(500, MAX_SIZE + 1).is_err());
    }
}
