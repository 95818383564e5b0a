#![allow(clippy::unwrap_used)]
//! Plots carry their text anywhere: every PNG of dem-analysis and dem-lab is drawn with the
//! font embedded in dem-analysis (`dem_analysis::plot`), never a system font.
//!
//! - The sources of both crates contain no filesystem font lookup (no font folder, no
//!   font-configuration library, no font-loading crate, no font path from the environment), no
//!   manifest enables plotters' `ttf` feature, and no system-font crate is in the lock file.
//! - A profile plot has its text where text goes (axis titles, tick values, legend), and the
//!   PNG file written decodes to the pixels drawn; the same plot gives the same bytes twice.

use dem_analysis::plot::{Canvas, FONT_FAMILY, FONT_NAME, FONT_TTF};
use dem_analysis::{profile_canvas, ProfileCurve};
use std::path::{Path, PathBuf};

/// The workspace root (two levels above this crate's manifest).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every file under `dir` (recursively) whose name ends in one of `exts`.
fn files(dir: &Path, exts: &[&str], out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files(&p, exts, out);
        } else if exts.iter().any(|e| p.to_string_lossy().ends_with(e)) {
            out.push(p);
        }
    }
}

/// The strings that would mark a font lookup on the system. Built at run time, so that this
/// file (which is scanned too) does not contain them.
fn needles() -> Vec<String> {
    [
        ["/usr/share/", "fonts"].concat(),
        ["/usr/local/share/", "fonts"].concat(),
        ["font", "config"].concat(),
        ["font", "-kit"].concat(),
        ["font", "_kit"].concat(),
        ["DEM_", "FONT"].concat(),
        [".fonts", "/"].concat(),
        ["C:\\Windows\\", "Fonts"].concat(),
        ["/Library/", "Fonts"].concat(),
    ]
    .into_iter()
    .map(|s| s.to_lowercase())
    .collect()
}

/// The sources and manifests of dem-analysis and dem-lab name no system font: no font folder,
/// no font-configuration library or font-loading crate, no font path from the environment.
#[test]
fn sources_contain_no_system_font_lookup() {
    let mut scanned = Vec::new();
    for krate in ["crates/dem-analysis", "crates/dem-lab"] {
        let base = root().join(krate);
        for sub in ["src", "tests", "examples"] {
            files(&base.join(sub), &[".rs"], &mut scanned);
        }
        scanned.push(base.join("Cargo.toml"));
    }
    assert!(scanned.len() > 20, "only {} files found under {}", scanned.len(), root().display());
    assert!(scanned.iter().any(|p| p.ends_with("dem-lab/src/plot.rs")));
    let needles = needles();
    let mut hits = Vec::new();
    for p in &scanned {
        let text = std::fs::read_to_string(p).unwrap().to_lowercase();
        for n in &needles {
            if text.contains(n.as_str()) {
                hits.push(format!("{}: `{n}`", p.display()));
            }
        }
    }
    assert!(hits.is_empty(), "system font lookups in the sources:\n{}", hits.join("\n"));
}

/// No workspace manifest enables plotters' `ttf` feature (which loads the system's fonts),
/// and the lock file holds no system-font crate.
#[test]
fn no_system_font_crate_is_built() {
    let mut manifests = vec![root().join("Cargo.toml")];
    for dir in ["crates", "examples"] {
        let Ok(entries) = std::fs::read_dir(root().join(dir)) else {
            continue;
        };
        for e in entries.flatten() {
            let m = e.path().join("Cargo.toml");
            if m.is_file() {
                manifests.push(m);
            }
        }
    }
    assert!(manifests.len() >= 9, "{manifests:?}");
    for m in &manifests {
        let text = std::fs::read_to_string(m).unwrap();
        for line in text.lines().filter(|l| l.trim_start().starts_with("plotters")) {
            assert!(
                !line.contains("\"ttf\""),
                "{}: plotters with the `ttf` feature: {line}",
                m.display()
            );
            assert!(
                line.contains("default-features = false"),
                "{}: plotters with its default features (which include `ttf`): {line}",
                m.display()
            );
        }
    }
    let lock = std::fs::read_to_string(root().join("Cargo.lock")).unwrap();
    for krate in [
        ["font", "-kit"].concat(),
        ["yeslogic-", "font", "config-sys"].concat(),
        ["servo-", "font", "config"].concat(),
        ["dwrote"].concat(),
        ["core-", "text"].concat(),
    ] {
        assert!(
            !lock.contains(&format!("name = \"{krate}\"")),
            "Cargo.lock holds `{krate}`, a crate that reads the system's fonts"
        );
    }
}

/// The embedded font is a TrueType file in the library; it is the only family plotters knows.
#[test]
fn the_embedded_font_is_the_only_one() {
    assert_eq!(&FONT_TTF[..4], &[0, 1, 0, 0], "{FONT_NAME} is not a TrueType file");
    assert!(FONT_TTF.len() > 100_000);
    dem_analysis::plot::register_font().unwrap();
    use plotters::style::{FontDesc, FontFamily, FontStyle};
    assert!(FontDesc::new(FontFamily::Name(FONT_FAMILY), 16.0, FontStyle::Normal)
        .box_size("σc / kPa")
        .is_ok());
    for family in ["DejaVu Sans", "Liberation Sans", "Helvetica", "serif", "monospace"] {
        assert!(
            FontDesc::new(FontFamily::Name(family), 16.0, FontStyle::Normal)
                .box_size("abc")
                .is_err(),
            "font family `{family}` was found: not the embedded font"
        );
    }
}

fn profile(titles: (&str, &str), names: [&str; 2]) -> Canvas {
    let z: Vec<f64> = (0..30).map(|k| 1e-3 * k as f64).collect();
    let a: Vec<f64> = z.iter().map(|z| 2e3 * (0.03 - z)).collect();
    let b: Vec<f64> = z.iter().map(|z| 8e2 * (0.03 - z) + 1e5 * z * z).collect();
    let curves = [
        ProfileCurve {
            values: &a,
            colour: [31, 119, 180],
            name: names[0],
        },
        ProfileCurve {
            values: &b,
            colour: [214, 39, 40],
            name: names[1],
        },
    ];
    profile_canvas(&z, &curves, titles.0, titles.1, (640, 480)).unwrap()
}

/// A profile plot has text (dark pixels) in the axis-title strips, the tick-value strips and
/// the legend strip; the same layout with blank text has none in the title and legend strips.
/// The PNG written decodes to the same pixels, and two renders give the same bytes.
#[test]
fn profile_png_has_its_text_and_is_deterministic() {
    let labelled = profile(("stress / Pa", "z / m"), ["pressure / Pa", "s_zz / Pa"]);
    let blank = profile((" ", " "), [" ", " "]);
    let (w, h) = labelled.size();
    assert_eq!((w, h), (640, 480));
    // x-axis title along the bottom, y-axis title along the left edge, legend along the top
    for (what, xs, ys) in [
        ("x axis title", 150..600, h - 30..h),
        ("y axis title", 0..34, 60..h - 60),
        ("legend", 12..w, 0..30),
    ] {
        let (a, b) = (
            labelled.dark_pixels(xs.clone(), ys.clone()),
            blank.dark_pixels(xs.clone(), ys.clone()),
        );
        assert!(a > 60, "{what}: {a} dark pixels");
        assert_eq!(b, 0, "{what}: {b} dark pixels without text");
    }
    // tick values: left of the frame and under it, in both
    for c in [&labelled, &blank] {
        assert!(c.dark_pixels(40..100, 40..h - 70) > 100, "y tick values");
        assert!(c.dark_pixels(120..620, h - 60..h - 36) > 100, "x tick values");
    }
    let bytes = labelled.png().unwrap();
    assert_eq!(
        bytes,
        profile(("stress / Pa", "z / m"), ["pressure / Pa", "s_zz / Pa"]).png().unwrap()
    );
    let path = std::env::temp_dir().join(format!("dem-analysis-fonts-{}.png", std::process::id()));
    labelled.save(&path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), bytes);
    let mut reader = png::Decoder::new(std::fs::File::open(&path).unwrap()).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (w, h));
    assert_eq!(&buf[..info.buffer_size()], labelled.rgb());
    let _ = std::fs::remove_file(&path);
}
