//! Sweep CSV and chart output: round trip, quoting, SVG content, PNG decoding, bad values.

use std::path::PathBuf;

use svazek::chart::{
    CSV_HEADER, ChartNotes, Series, SweepPoint, csv_string, render_rgb, render_svg, write_chart,
    write_chart_sized, write_csv,
};

fn pt(label: &str, seconds: f64, rmse: f64, max_abs: f64, rays: u64) -> SweepPoint {
    SweepPoint {
        label: label.into(),
        seconds,
        rmse,
        max_abs,
        rays,
    }
}

/// A typical sweep: point rays at 1..256 spp (error ~ 1/sqrt(spp), time ~ spp) and one beam
/// render that is fast and accurate.
fn sample() -> Vec<Series> {
    let ray = (0..5)
        .map(|k| {
            let spp = 4u64.pow(k);
            pt(
                &format!("{spp} spp"),
                0.013 * spp as f64,
                0.21 / (spp as f64).sqrt(),
                0.9 / (spp as f64).powf(0.3),
                spp * 640 * 480,
            )
        })
        .collect();
    vec![
        Series {
            method: "ray".into(),
            points: ray,
        },
        Series {
            method: "beam".into(),
            points: vec![pt("exact", 0.4, 0.0031, 0.02, 640 * 480)],
        },
    ]
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("svazek-chart-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Independent RFC 4180 reader: fields may be quoted, `""` inside quotes is a quote, quoted
/// fields may hold commas and line breaks.
fn parse_csv(text: &str) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    let mut row = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => field.push(c),
            (false, '"') => quoted = true,
            (false, ',') => row.push(std::mem::take(&mut field)),
            (false, '\r') => {}
            (false, '\n') => {
                row.push(std::mem::take(&mut field));
                rows.push(std::mem::take(&mut row));
            }
            (false, c) => field.push(c),
        }
    }
    assert!(!quoted, "unterminated quote");
    assert!(
        field.is_empty() && row.is_empty(),
        "last line has no line ending"
    );
    rows
}

/// The trimmed contents of every `<text>` element, and the SVG with those contents removed
/// (the markup: element names, attributes and numbers).
fn svg_texts(svg: &str) -> (Vec<String>, String) {
    let mut texts = Vec::new();
    let mut markup = String::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        let open_end = i + rest[i..].find('>').expect("unclosed <text");
        let close = open_end + rest[open_end..].find("</text>").expect("no </text>");
        markup.push_str(&rest[..=open_end]);
        texts.push(rest[open_end + 1..close].trim().to_string());
        rest = &rest[close..];
    }
    markup.push_str(rest);
    (texts, markup)
}

#[test]
fn csv_round_trip_gives_the_same_numbers() {
    let series = sample();
    let path = tmp("round.csv");
    write_csv(&path, "cornell", &series).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let rows = parse_csv(&text);
    assert_eq!(rows[0].join(","), CSV_HEADER);
    let points: Vec<(&Series, &SweepPoint)> = series
        .iter()
        .flat_map(|s| s.points.iter().map(move |p| (s, p)))
        .collect();
    assert_eq!(rows.len(), 1 + points.len());
    for (row, (s, p)) in rows[1..].iter().zip(&points) {
        assert_eq!(row.len(), 7);
        assert_eq!(row[0], "cornell");
        assert_eq!(row[1], s.method);
        assert_eq!(row[2], p.label);
        // Bit-exact: the CSV keeps the shortest round-trip decimal.
        assert_eq!(
            row[3].parse::<f64>().unwrap().to_bits(),
            p.seconds.to_bits()
        );
        assert_eq!(row[4].parse::<f64>().unwrap().to_bits(), p.rmse.to_bits());
        assert_eq!(
            row[5].parse::<f64>().unwrap().to_bits(),
            p.max_abs.to_bits()
        );
        assert_eq!(row[6].parse::<u64>().unwrap(), p.rays);
    }
}

#[test]
fn csv_quotes_commas_quotes_and_newlines() {
    let series = vec![Series {
        method: "beam, \"exact\" shadows".into(),
        points: vec![
            pt("16 spp, jittered", 1.5, 0.01, 0.1, 7),
            pt("two\nlines", 2.5, 0.02, 0.2, 8),
        ],
    }];
    let text = csv_string("my,scene", &series).unwrap();
    assert!(text.contains("\"beam, \"\"exact\"\" shadows\""), "{text}");
    assert!(text.contains("\"16 spp, jittered\""), "{text}");
    let rows = parse_csv(&text);
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[1][0], "my,scene");
    assert_eq!(rows[1][1], "beam, \"exact\" shadows");
    assert_eq!(rows[1][2], "16 spp, jittered");
    assert_eq!(rows[2][2], "two\nlines");
    assert_eq!(rows[1][3], "1.5");
    // Unquoted plain fields stay unquoted.
    assert!(text.starts_with(CSV_HEADER));
    assert!(!text.contains("\"1.5\""));
}

#[test]
fn csv_writes_non_finite_as_empty_fields() {
    let series = vec![Series {
        method: "ray".into(),
        points: vec![pt("1 spp", f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 3)],
    }];
    let text = csv_string("s", &series).unwrap();
    let lower = text.to_ascii_lowercase();
    assert!(!lower.contains("nan") && !lower.contains("inf"), "{text}");
    let rows = parse_csv(&text);
    assert_eq!(rows[1], vec!["s", "ray", "1 spp", "", "", "", "3"]);
}

#[test]
fn svg_is_well_formed_and_names_every_series_and_label() {
    let series = sample();
    let (svg, notes) = render_svg("Cornell box: error vs time", &series, 900, 600).unwrap();
    assert_eq!(notes, ChartNotes::default());
    assert!(
        svg.trim_start().starts_with("<svg"),
        "{}",
        &svg[..80.min(svg.len())]
    );
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("width=\"900\"") && svg.contains("height=\"600\""));
    // XML-ish: every opened element is closed, in order.
    let mut stack: Vec<String> = Vec::new();
    let mut rest = svg.as_str();
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let end = rest.find('>').expect("unclosed tag");
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "mismatched </{name}>"
            );
        } else if !tag.ends_with('/') {
            let name = tag.split_whitespace().next().unwrap().to_string();
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed elements {stack:?}");
    // Title, axis titles, legend names and point labels are all there as text.
    let (texts, markup) = svg_texts(&svg);
    for needle in [
        "Cornell box: error vs time",
        "wall time (s)",
        "RMSE against reference",
        "ray",
        "beam",
        "1 spp",
        "16 spp",
        "256 spp",
        "exact",
    ] {
        assert!(
            texts.iter().any(|t| t == needle),
            "SVG lacks text {needle}: {texts:?}"
        );
    }
    // Every number in the markup is finite.
    let lower = markup.to_ascii_lowercase();
    assert!(!lower.contains("nan") && !lower.contains("inf"));
}

#[test]
fn png_decodes_at_requested_size_and_shows_drawing() {
    let path = tmp("chart.png");
    let notes = write_chart_sized(&path, "sweep", &sample(), 640, 480).unwrap();
    assert_eq!(notes, ChartNotes::default());
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (640, 480));
    let px: Vec<_> = img.pixels().copied().collect();
    let white = px.iter().filter(|p| p.0 == [255, 255, 255]).count();
    let dark = px.iter().filter(|p| p.0.iter().all(|&c| c < 80)).count();
    // Series colours: the first is blue-dominant, the second orange (red-dominant).
    let blue = px
        .iter()
        .filter(|p| p.0[2] > 150 && p.0[0] < 80 && p.0[1] < 150)
        .count();
    let orange = px
        .iter()
        .filter(|p| p.0[0] > 220 && p.0[1] > 90 && p.0[1] < 160 && p.0[2] < 60)
        .count();
    assert!(white > px.len() / 2, "background mostly white: {white}");
    assert!(dark > 500, "axes and text drawn in black: {dark}");
    assert!(blue > 200, "ray series drawn: {blue}");
    assert!(orange > 30, "beam marker drawn: {orange}");
}

#[test]
fn svg_by_extension_and_unknown_extension_errors() {
    let path = tmp("chart.SVG");
    write_chart(&path, "t", &sample()).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("<svg"));
    let err = write_chart(&tmp("chart.jpg"), "t", &sample()).unwrap_err();
    assert!(err.to_string().contains(".svg or .png"), "{err}");
    assert!(write_chart(&tmp("noext"), "t", &sample()).is_err());
}

#[test]
fn zeros_nan_and_single_points_do_not_panic() {
    let series = vec![
        Series {
            method: "ray".into(),
            points: vec![
                pt("1 spp", 0.0, 0.3, 1.0, 1),
                pt("4 spp", 0.02, 0.0, 0.5, 4),
                pt("16 spp", f64::NAN, 0.1, 0.2, 16),
                pt("64 spp", 0.3, f64::INFINITY, f64::NAN, 64),
                pt("256 spp", -1.0, 0.05, 0.1, 256),
            ],
        },
        Series {
            method: "beam".into(),
            points: vec![pt("exact", 0.1, 1e-9, 1e-8, 1)],
        },
        Series {
            method: "cone".into(),
            points: vec![],
        },
    ];
    let (svg, notes) = render_svg("bad values", &series, 800, 600).unwrap();
    assert_eq!(notes.clamped, vec!["ray 1 spp", "ray 4 spp"]);
    assert_eq!(
        notes.skipped,
        vec!["ray 16 spp", "ray 64 spp", "ray 256 spp"]
    );
    let (texts, markup) = svg_texts(&svg);
    let lower = markup.to_ascii_lowercase();
    assert!(
        !lower.contains("nan") && !lower.contains("inf"),
        "non-finite number in SVG"
    );
    assert!(
        texts.iter().any(|t| t == "cone"),
        "empty series still in the legend"
    );
    assert!(
        texts.iter().any(|t| t == "1 spp*"),
        "clamped point marked: {texts:?}"
    );
    assert!(texts.iter().any(|t| t.starts_with("not plotted")));
    let (rgb, _) = render_rgb("bad values", &series, 800, 600).unwrap();
    assert_eq!(rgb.len(), 800 * 600 * 3);
    let notes_png = write_chart(&tmp("bad.png"), "bad values", &series).unwrap();
    assert_eq!(notes_png, notes);
    // Every point unplottable: still a chart, with the note.
    let none = vec![Series {
        method: "ray".into(),
        points: vec![pt("1 spp", f64::NAN, f64::NAN, f64::NAN, 0)],
    }];
    let (svg, notes) = render_svg("nothing", &none, 400, 320).unwrap();
    assert_eq!(notes.skipped.len(), 1);
    assert!(svg.contains("</svg>"));
    // Single point with zero time and zero error.
    let zero = vec![Series {
        method: "beam".into(),
        points: vec![pt("exact", 0.0, 0.0, 0.0, 1)],
    }];
    write_chart_sized(&tmp("zero.png"), "zero", &zero, 400, 320).unwrap();
}

#[test]
fn empty_input_and_bad_sizes_error() {
    let err = render_svg("t", &[], 800, 600).unwrap_err();
    assert!(err.to_string().contains("no series"), "{err}");
    assert!(write_chart(&tmp("empty.png"), "t", &[]).is_err());
    assert!(!tmp("empty.png").exists());
    assert!(write_csv(&tmp("empty.csv"), "s", &[]).is_err());
    assert!(render_rgb("t", &sample(), 0, 100).is_err());
    assert!(render_svg("t", &sample(), 100_000, 100).is_err());
}

#[test]
fn unwritable_path_errors() {
    let dir = tmp("no-such-dir").join("x");
    assert!(write_csv(&dir.join("a.csv"), "s", &sample()).is_err());
    assert!(write_chart(&dir.join("a.png"), "t", &sample()).is_err());
}

#[test]
fn svg_escapes_markup_in_names() {
    let series = vec![Series {
        method: "beam & <soft> \"shadows\"".into(),
        points: vec![pt("a<b", 0.5, 0.01, 0.1, 1)],
    }];
    let (svg, _) = render_svg("x & y", &series, 640, 480).unwrap();
    let (texts, _) = svg_texts(&svg);
    assert!(texts.iter().any(|t| t == "x &amp; y"), "{texts:?}");
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("beam &amp; &lt;soft&gt;")),
        "{texts:?}"
    );
    assert!(texts.iter().any(|t| t == "a&lt;b"), "{texts:?}");
    // No raw markup characters leaked into text content.
    for t in &texts {
        assert!(!t.contains('<') && !t.contains('>'), "{t}");
    }
}
