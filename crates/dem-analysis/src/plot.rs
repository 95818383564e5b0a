//! PNG rendering shared by every plot of the workspace: the profiles of [`crate::output`] and
//! the powder tester's, blade test's and concrete test's plots in dem-lab.
//!
//! Text is drawn with **DejaVu Sans 2.37 embedded in the library** (`fonts/DejaVuSans.ttf` of
//! this crate, from Debian's `fonts-dejavu-core`; licence in `fonts/LICENSE`: the Bitstream Vera
//! and Arev font licences, DejaVu changes in the public domain) through plotters' pure-Rust
//! `ab_glyph` rasteriser. No system font is looked up, so a plot has its labels, and the same
//! pixels, on every machine. Images are drawn into an RGB buffer ([`Canvas`]) and encoded with
//! the `png` crate (no image-codec stack).

use anyhow::{bail, Context};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::OnceLock;

/// Family name the embedded font is registered under; plotters text styles such as
/// `("sans-serif", 16)` use it (bold and oblique styles fall back to the same face).
pub const FONT_FAMILY: &str = "sans-serif";

/// Name and version of the embedded font.
pub const FONT_NAME: &str = "DejaVu Sans 2.37";

/// The embedded TrueType font file ([`FONT_NAME`]).
pub static FONT_TTF: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Registers [`FONT_TTF`] with plotters as [`FONT_FAMILY`], once per process; every later call
/// returns the first result. [`Canvas::new`] calls it.
pub fn register_font() -> anyhow::Result<()> {
    static OK: OnceLock<bool> = OnceLock::new();
    if *OK.get_or_init(|| plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_TTF).is_ok()) {
        Ok(())
    } else {
        bail!("plot: the embedded font {FONT_NAME} could not be parsed")
    }
}

/// Turns a plotters drawing error into an [`anyhow::Error`].
pub fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("plot: {e:?}")
}

/// A white RGB image of a given size to draw on with plotters ([`Canvas::area`]), then to
/// encode as PNG ([`Canvas::png`], [`Canvas::save`]).
pub struct Canvas {
    size: (u32, u32),
    rgb: Vec<u8>,
}

impl Canvas {
    /// A white canvas of `size` = (width, height) pixels, with the embedded font registered.
    pub fn new(size: (u32, u32)) -> anyhow::Result<Self> {
        register_font()?;
        if size.0 == 0 || size.1 == 0 || size.0 > 16384 || size.1 > 16384 {
            bail!("plot: image size {size:?} out of range; allowed: 1 to 16384 pixels a side");
        }
        Ok(Self {
            size,
            rgb: vec![255; 3 * size.0 as usize * size.1 as usize],
        })
    }

    /// The whole image as a plotters drawing area (bitmap backend on the RGB buffer).
    pub fn area(&mut self) -> DrawingArea<BitMapBackend<'_>, Shift> {
        BitMapBackend::with_buffer(&mut self.rgb, self.size).into_drawing_area()
    }

    /// (width, height) in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// The pixels, row by row from the top, 3 bytes (R, G, B) each.
    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// The (R, G, B) of pixel (`x`, `y`), from the top-left corner; `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.size.0 || y >= self.size.1 {
            return None;
        }
        let i = 3 * (y as usize * self.size.0 as usize + x as usize);
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }

    /// Pixels in the rectangle `xs` × `ys` (clipped to the image) for which `pred` holds.
    pub fn count_pixels(&self, xs: std::ops::Range<u32>, ys: std::ops::Range<u32>, pred: impl Fn([u8; 3]) -> bool) -> usize {
        let (w, h) = self.size;
        (ys.start..ys.end.min(h))
            .flat_map(|y| (xs.start..xs.end.min(w)).map(move |x| (x, y)))
            .filter(|&(x, y)| self.pixel(x, y).is_some_and(&pred))
            .count()
    }

    /// Dark pixels (every channel below 100: text and black lines, not the light grid or the
    /// tints) in the rectangle `xs` × `ys`.
    pub fn dark_pixels(&self, xs: std::ops::Range<u32>, ys: std::ops::Range<u32>) -> usize {
        self.count_pixels(xs, ys, |p| p.iter().all(|&v| v < 100))
    }

    /// The image encoded as PNG (8-bit RGB); the same pixels give the same bytes.
    pub fn png(&self) -> anyhow::Result<Vec<u8>> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.size.0, self.size.1);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().context("png: cannot encode")?;
            w.write_image_data(&self.rgb).context("png: cannot encode")?;
        }
        Ok(out)
    }

    /// Writes [`Canvas::png`] to `path`; errors name the path.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        std::fs::write(path, self.png()?).with_context(|| format!("{}: cannot write the PNG", path.display()))
    }
}

/// A plotters drawing area on a [`Canvas`], in pixels from its top-left corner.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A chart with `f64` axes drawn on a [`Canvas`].
pub type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The embedded font at `size` pixels, black.
pub fn font(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font())
}

/// Width and height in pixels of `text` drawn in [`font`]`(size)` (registering the font first,
/// so a layout can be planned before any [`Canvas`] exists); (0, 0) if the font cannot be
/// registered.
pub fn text_size(text: &str, size: u32) -> (u32, u32) {
    if register_font().is_err() {
        return (0, 0);
    }
    (FONT_FAMILY, size).into_font().box_size(text).unwrap_or((0, 0))
}

/// Short tick label: plain decimals (up to 4 places) for 1e-3 ≤ |v| < 1e5, else mantissa `e`
/// exponent (`2.5e-7`).
pub fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { format!("{v}") };
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let e = a.log10().floor() as i32;
        let m = format!("{:.2}", v / 10f64.powi(e));
        format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
    }
}

/// Pattern of a line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    /// Continuous.
    Solid,
    /// Dashes of 14 px, gaps of 6 px.
    Long,
    /// Dashes of 7 px, gaps of 5 px.
    Dashed,
    /// Dots of 2 px, gaps of 4 px.
    Dotted,
}

impl Dash {
    /// (dash, gap) in pixels; `None` for [`Dash::Solid`].
    fn pattern(self) -> Option<(u32, u32)> {
        match self {
            Dash::Solid => None,
            Dash::Long => Some((14, 6)),
            Dash::Dashed => Some((7, 5)),
            Dash::Dotted => Some((2, 4)),
        }
    }
}

/// How a curve is drawn (and shown in a legend, [`draw_legend`]): colour, width, dash pattern
/// and optional filled circle markers at the points.
#[derive(Clone, Copy, Debug)]
pub struct LineStyle {
    /// Colour.
    pub colour: RGBColor,
    /// Line width in pixels; 0 draws the markers only.
    pub width: u32,
    /// Dash pattern.
    pub dash: Dash,
    /// Radius in pixels of a filled circle at every point; `None` for none.
    pub marker: Option<u32>,
}

impl LineStyle {
    /// A solid line of `width` pixels in `colour`, no markers.
    pub fn solid(colour: RGBColor, width: u32) -> Self {
        Self {
            colour,
            width,
            dash: Dash::Solid,
            marker: None,
        }
    }

    /// Filled circles of radius `r` pixels in `colour`, no line.
    pub fn markers(colour: RGBColor, r: u32) -> Self {
        Self {
            colour,
            width: 0,
            dash: Dash::Solid,
            marker: Some(r),
        }
    }

    /// The same style with dash pattern `dash`.
    pub fn dashed(self, dash: Dash) -> Self {
        Self { dash, ..self }
    }

    /// The same style with markers of radius `r` pixels.
    pub fn with_marker(self, r: u32) -> Self {
        Self { marker: Some(r), ..self }
    }

    /// Draws the polyline through `pts` (any plotters coordinates of `area`) in this style.
    pub fn draw<DB: DrawingBackend, CT: CoordTranslate>(&self, area: &DrawingArea<DB, CT>, pts: &[CT::From]) -> anyhow::Result<()>
    where
        CT::From: Clone,
    {
        let stroke = self.colour.stroke_width(self.width);
        if self.width > 0 && pts.len() > 1 {
            match self.dash.pattern() {
                None => area.draw(&PathElement::new(pts.to_vec(), stroke)).map_err(plot_err)?,
                Some((d, g)) => area
                    .draw(&DashedPathElement::new(pts.iter().cloned(), d, g, stroke))
                    .map_err(plot_err)?,
            }
        }
        if let Some(r) = self.marker {
            for p in pts {
                area.draw(&Circle::new(p.clone(), r, self.colour.filled())).map_err(plot_err)?;
            }
        }
        Ok(())
    }
}

/// One row of a legend: a sample of a [`LineStyle`] or a filled swatch (an area's colour), then
/// its text; neither for a row of text only (a heading or a note).
pub struct LegendEntry {
    /// The text.
    pub label: String,
    /// The line sample drawn before it.
    pub style: Option<LineStyle>,
    /// The colour of a filled swatch drawn before it (when `style` is `None`).
    pub fill: Option<RGBColor>,
}

impl LegendEntry {
    /// A row with a line sample.
    pub fn line(label: impl Into<String>, style: LineStyle) -> Self {
        Self {
            label: label.into(),
            style: Some(style),
            fill: None,
        }
    }

    /// A row with a filled swatch of `colour` (thin grey border).
    pub fn swatch(label: impl Into<String>, colour: RGBColor) -> Self {
        Self {
            label: label.into(),
            style: None,
            fill: Some(colour),
        }
    }

    /// A row of text only.
    pub fn text(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            style: None,
            fill: None,
        }
    }

    /// Draws the sample (line, markers or swatch) `width` pixels wide, vertically centred on
    /// `yc`, from `x`; whether there was one.
    fn draw_sample(&self, area: &Area<'_>, x: i32, yc: i32, width: i32, row: i32) -> anyhow::Result<bool> {
        if let Some(s) = &self.style {
            if s.width > 0 {
                LineStyle { marker: None, ..*s }.draw(area, &[(x, yc), (x + width, yc)])?;
            }
            if s.marker.is_some() {
                s.draw(area, &[(x + width / 2, yc)])?;
            }
            return Ok(true);
        }
        if let Some(c) = self.fill {
            let h = (row * 3 / 10).max(3);
            area.draw(&Rectangle::new([(x, yc - h), (x + width, yc + h)], c.filled()))
                .map_err(plot_err)?;
            area.draw(&Rectangle::new(
                [(x, yc - h), (x + width, yc + h)],
                RGBColor(120, 120, 120).stroke_width(1),
            ))
            .map_err(plot_err)?;
            return Ok(true);
        }
        Ok(false)
    }
}

/// Height in pixels of one legend row in [`font`]`(size)`.
pub fn legend_row_height(size: u32) -> i32 {
    (size as f64 * 1.45).round() as i32
}

/// (width, height) in pixels of the box [`draw_legend`] draws for `entries` in
/// [`font`]`(size)`, to plan a layout before drawing.
pub fn legend_size(entries: &[LegendEntry], size: u32) -> (i32, i32) {
    let (pad, sample) = (8, 36);
    let text_w = entries.iter().map(|e| text_size(&e.label, size).0 as i32).max().unwrap_or(0);
    (
        2 * pad + sample + 8 + text_w,
        2 * pad + legend_row_height(size) * entries.len() as i32,
    )
}

/// Draws a legend box (white, thin black border) with its top-left corner at `at` (pixels of
/// `area`): one row per entry, a 36 px sample then the text in [`font`]`(size)`. Returns the
/// box's (width, height) in pixels. Meant for a margin or side panel, outside the data.
pub fn draw_legend(area: &Area<'_>, at: (i32, i32), entries: &[LegendEntry], size: u32) -> anyhow::Result<(i32, i32)> {
    let (pad, sample) = (8, 36);
    let row = legend_row_height(size);
    let (w, h) = legend_size(entries, size);
    let (x0, y0) = at;
    area.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], WHITE.filled()))
        .map_err(plot_err)?;
    area.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], BLACK.stroke_width(1)))
        .map_err(plot_err)?;
    for (k, e) in entries.iter().enumerate() {
        let yc = y0 + pad + row * k as i32 + row / 2;
        let tx = if e.draw_sample(area, x0 + pad, yc, sample, row)? {
            x0 + pad + sample + 8
        } else {
            x0 + pad
        };
        area.draw(&Text::new(
            e.label.clone(),
            (tx, yc),
            font(size).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(plot_err)?;
    }
    Ok((w, h))
}

/// Draws legend entries side by side from `at` (pixels of `area`), each a 30 px sample then its
/// text in [`font`]`(size)`, wrapping onto a new row where the area's width runs out; no box.
/// Returns the (width, height) used. Meant for a strip above a chart, outside the data.
pub fn draw_legend_row(area: &Area<'_>, at: (i32, i32), entries: &[LegendEntry], size: u32) -> anyhow::Result<(i32, i32)> {
    let (sample, gap) = (30, 18);
    let row = legend_row_height(size);
    let right = area.dim_in_pixel().0 as i32 - at.0;
    let (mut x, mut y, mut w) = (at.0, at.1, 0);
    for e in entries {
        let tw = text_size(&e.label, size).0 as i32;
        let ew = if e.style.is_some() || e.fill.is_some() {
            sample + 6 + tw
        } else {
            tw
        };
        if x > at.0 && x + ew > at.0 + right {
            x = at.0;
            y += row;
        }
        let yc = y + row / 2;
        let mut tx = x;
        if e.draw_sample(area, x, yc, sample, row)? {
            tx += sample + 6;
        }
        area.draw(&Text::new(
            e.label.clone(),
            (tx, yc),
            font(size).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(plot_err)?;
        x += ew + gap;
        w = w.max(x - gap - at.0);
    }
    Ok((w, y + row - at.1))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Text drawn with the embedded font leaves dark pixels, identical on every render.
    #[test]
    fn embedded_font_draws_text() {
        let draw = || {
            let mut c = Canvas::new((200, 60)).unwrap();
            {
                let a = c.area();
                a.draw(&Text::new("σc = 10 kPa", (10, 20), (FONT_FAMILY, 20).into_font())).unwrap();
                a.present().unwrap();
            }
            c
        };
        let c = draw();
        let dark = c.rgb().chunks(3).filter(|p| p.iter().all(|&v| v < 128)).count();
        assert!(dark > 100, "{dark} dark pixels");
        assert_eq!(c.png().unwrap(), draw().png().unwrap());
        assert!(Canvas::new((0, 10)).is_err());
    }

    /// Only the embedded font exists for plotters: a family installed on most Linux systems
    /// (and on the build machine, where it is checked) is not found, so no text can come from a
    /// system font file; plotters is built with `ab_glyph`, not `ttf` (the system-font loader).
    #[test]
    fn no_system_font_is_looked_up() {
        register_font().unwrap();
        for family in ["DejaVu Sans", "serif", "monospace", "Arial"] {
            let r = FontDesc::new(FontFamily::Name(family), 14.0, FontStyle::Normal).box_size("abc");
            assert!(r.is_err(), "font family {family} resolved to a system font");
        }
        let (w, h) = text_size("abc", 14);
        assert!(w > 15 && h > 5, "{w} × {h}");
        assert!(text_size("abcabc", 14).0 > w);
        // bold falls back to the embedded regular face
        assert!(FontDesc::new(FontFamily::SansSerif, 14.0, FontStyle::Bold).box_size("abc").is_ok());
    }

    /// Tick labels: decimals in range, mantissa-exponent outside.
    #[test]
    fn tick_labels() {
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(-0.004), "-0.004");
        assert_eq!(tick_label(12000.0), "12000");
        assert_eq!(tick_label(2.5e-7), "2.5e-7");
        assert_eq!(tick_label(-3.0e6), "-3e6");
    }

    /// A legend box and a legend row draw their text (dark pixels right of the samples) and
    /// their samples in the entry colours.
    #[test]
    fn legends_draw_text_and_samples() {
        let red = RGBColor(214, 39, 40);
        let entries = [
            LegendEntry::line("solid", LineStyle::solid(red, 2)),
            LegendEntry::line("dotted", LineStyle::solid(red, 2).dashed(Dash::Dotted)),
            LegendEntry::line("points", LineStyle::markers(red, 4)),
            LegendEntry::text("a note"),
        ];
        let mut c = Canvas::new((400, 200)).unwrap();
        let ((bw, bh), (rw, rh)) = {
            let a = c.area();
            let b = draw_legend(&a, (5, 5), &entries, 14).unwrap();
            let r = draw_legend_row(&a, (5, 150), &entries, 14).unwrap();
            a.present().unwrap();
            (b, r)
        };
        assert!(bw > 80 && bh > 4 * 18, "box {bw} × {bh}");
        assert!(rw > 200 && rh >= 18, "row {rw} × {rh}");
        let px = |x: usize, y: usize| {
            let i = 3 * (y * 400 + x);
            &c.rgb()[i..i + 3]
        };
        let count = |x0: usize, x1: usize, y0: usize, y1: usize, f: &dyn Fn(&[u8]) -> bool| {
            (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| f(px(x, y)))
                .count()
        };
        let dark = |p: &[u8]| p.iter().all(|&v| v < 100);
        let is_red = |p: &[u8]| p == [214, 39, 40];
        // box: text column right of the 36 px samples
        assert!(count(60, 5 + bw as usize, 8, 5 + bh as usize, &dark) > 150);
        assert!(count(10, 50, 8, 5 + bh as usize, &is_red) > 60);
        assert!(count(0, 400, 150, 200, &dark) > 150);
    }
}
