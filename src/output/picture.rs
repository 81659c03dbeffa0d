//! Quick-look pictures of particle fields, written as PNG.
//!
//! This module rasterises one snapshot of a 2-D particle set (or a 2-D slice /
//! projection of a 3-D one) into an RGB image: particles as filled discs
//! coloured by a scalar, an optional sparse field of velocity arrows, a frame
//! around the world box, a title line and a colour bar (or, for
//! [`Colormap::Phase`], a small legend).  All text is drawn with a tiny 5x7
//! bitmap font embedded below (printable ASCII), scaled 2x.
//!
//! The renderer is single threaded, allocation-light and fully deterministic:
//! the same [`PictureSpec`] always produces the same bytes.  Drawing 10^5
//! particles into a 1200 px wide picture takes about 10 ms in release
//! mode; PNG encoding uses the fast deflate setting.
//!
//! Layout (pixels): a title row and a label row at the top, the plot area with
//! a 1 px frame on the left, the colour bar / legend on the right.  The plot
//! area keeps the aspect ratio of the world box; its width is whatever is left
//! of `width_px` after the margins, and the image height follows from it.
//! Both image dimensions are capped at [`MAX_DIM`] pixels.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Largest width or height (pixels) that [`render_rgb`] will produce.
pub const MAX_DIM: u32 = 16_384;

/// How values are turned into colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Colormap {
    /// Perceptually uniform dark-blue → green → yellow map (matplotlib's
    /// `viridis`); good for densities, pressures, speeds.
    Viridis,
    /// Diverging blue → light grey → red map (matplotlib's `coolwarm`); good
    /// for signed quantities with a meaningful centre.
    Coolwarm,
    /// Categorical map for integer phase codes: 0 wall (grey), 1 water
    /// (blue), 2 air (pale cyan), 3 soil (brown); any other finite code is
    /// magenta.  Values are rounded to the nearest integer.  A legend is drawn
    /// instead of a gradient bar and [`PictureSpec::range`] is ignored.
    Phase,
}

/// Everything needed to draw one picture.  Borrowed data only; cheap to copy.
#[derive(Debug, Clone, Copy)]
pub struct PictureSpec<'a> {
    /// Image width in pixels (at least 1, at most [`MAX_DIM`]).  The height
    /// follows from the aspect ratio of the world box plus the margins for
    /// the title and the colour bar.
    pub width_px: u32,
    /// Lower corner of the world box shown, metres (x, vertical).
    pub box_min: [f64; 2],
    /// Upper corner of the world box shown, metres (x, vertical).  An empty
    /// or non-finite extent is replaced by a 1 m wide one.
    pub box_max: [f64; 2],
    /// Particle positions in metres (x, vertical).  The vertical axis points
    /// up in the picture.  Points with non-finite coordinates are skipped and
    /// everything is clipped to the box.
    pub points: &'a [[f32; 2]],
    /// One scalar per point, used for its colour.  Non-finite values (and
    /// missing ones, if `values` is shorter than `points`) are drawn mid-grey.
    pub values: &'a [f32],
    /// Marker radius in metres.  Markers are filled discs of at least one
    /// pixel.
    pub radius_m: f64,
    /// Name of the field shown, e.g. `"p"`; used for the colour bar label.
    pub field_name: &'a str,
    /// Units of the field, e.g. `"Pa"`; the label reads `field_name [units]`
    /// (just `field_name` when `units` is empty).
    pub units: &'a str,
    /// Title line at the top, e.g. `"dam_break_2d   t = 0.1200 s"`.
    /// Drawn at 1x instead of 2x when it would not fit otherwise.
    pub title: &'a str,
    /// Colour range `(lo, hi)`.  `None` (or a non-finite bound) uses the
    /// min/max of the finite values; a reversed range is swapped, and an
    /// empty one is widened symmetrically so that such values get the middle
    /// colour.  Values outside the range are clamped to its end colours.
    pub range: Option<(f32, f32)>,
    /// Colour map used for `values`.
    pub colormap: Colormap,
    /// Optional velocity vectors, one per point (m/s).  When present a thin
    /// dark arrow is drawn from every k-th point, with k chosen so that at
    /// most about 600 arrows appear; arrows are scaled so that the largest
    /// finite speed over all points is 6 % of the image width.
    pub arrows: Option<&'a [[f32; 2]]>,
    /// Polylines in metres (x, vertical) drawn over the particles as dashed white-on-black
    /// lines (the phreatic line; the wetting fronts of several times); consecutive points of
    /// each are joined.
    pub polylines: &'a [Vec<[f32; 2]>],
}

type Rgb = [u8; 3];

const BACKGROUND: Rgb = [255, 255, 255];
const FRAME: Rgb = [40, 40, 40];
const TEXT: Rgb = [0, 0, 0];
const ARROW: Rgb = [20, 20, 20];
/// Colour of particles whose value is NaN or infinite.
const INVALID: Rgb = [128, 128, 128];
/// [`Colormap::Phase`] colours for codes 0 (wall), 1 (water), 2 (air), 3 (soil).
const PHASE_COLOURS: [Rgb; 4] = [[92, 92, 92], [31, 97, 214], [196, 236, 246], [139, 87, 42]];
const PHASE_NAMES: [&str; 4] = ["wall", "water", "air", "soil"];
/// [`Colormap::Phase`] colour for any other code.
const PHASE_OTHER: Rgb = [255, 0, 255];

/// matplotlib `viridis` sampled at 33 equidistant points.
#[rustfmt::skip]
const VIRIDIS: [Rgb; 33] = [
    [68, 1, 84], [71, 13, 96], [72, 24, 106], [72, 35, 116], [71, 45, 123], [69, 55, 129],
    [66, 64, 134], [62, 73, 137], [59, 82, 139], [55, 91, 141], [51, 99, 141], [47, 107, 142],
    [44, 114, 142], [41, 122, 142], [38, 130, 142], [35, 137, 142], [33, 145, 140],
    [31, 152, 139], [31, 160, 136], [34, 167, 133], [40, 174, 128], [50, 182, 122],
    [63, 188, 115], [78, 195, 107], [94, 201, 98], [112, 207, 87], [132, 212, 75],
    [152, 216, 62], [173, 220, 48], [194, 223, 35], [216, 226, 25], [236, 229, 27],
    [253, 231, 37],
];

/// matplotlib `coolwarm` sampled at 33 equidistant points.
#[rustfmt::skip]
const COOLWARM: [Rgb; 33] = [
    [59, 76, 192], [68, 90, 204], [78, 104, 216], [88, 117, 225], [98, 130, 234],
    [108, 143, 241], [119, 154, 247], [130, 166, 251], [141, 176, 254], [152, 185, 255],
    [163, 194, 254], [174, 201, 252], [185, 208, 249], [195, 213, 244], [204, 217, 237],
    [213, 219, 229], [221, 220, 220], [229, 216, 209], [236, 211, 197], [241, 204, 184],
    [245, 196, 172], [247, 186, 159], [247, 176, 147], [246, 165, 134], [244, 152, 122],
    [240, 139, 110], [235, 125, 98], [228, 110, 86], [221, 95, 75], [212, 78, 65],
    [202, 59, 55], [190, 36, 46], [180, 4, 38],
];

// ---------------------------------------------------------------------------
// Bitmap font
// ---------------------------------------------------------------------------

/// 5x7 glyphs for printable ASCII (0x20..=0x7E).  One byte per row, top row
/// first; bit 4 is the leftmost column.
const FONT: [[u8; 7]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // ' '
    [0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x04], // '!'
    [0x0A, 0x0A, 0x0A, 0x00, 0x00, 0x00, 0x00], // '"'
    [0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A], // '#'
    [0x04, 0x0F, 0x14, 0x0E, 0x05, 0x1E, 0x04], // '$'
    [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03], // '%'
    [0x0C, 0x12, 0x14, 0x08, 0x15, 0x12, 0x0D], // '&'
    [0x04, 0x04, 0x08, 0x00, 0x00, 0x00, 0x00], // '\''
    [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02], // '('
    [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08], // ')'
    [0x00, 0x04, 0x15, 0x0E, 0x15, 0x04, 0x00], // '*'
    [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00], // '+'
    [0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08], // ','
    [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00], // '-'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C], // '.'
    [0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00], // '/'
    [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E], // '0'
    [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E], // '1'
    [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F], // '2'
    [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E], // '3'
    [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02], // '4'
    [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E], // '5'
    [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E], // '6'
    [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08], // '7'
    [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E], // '8'
    [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C], // '9'
    [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00], // ':'
    [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x04, 0x08], // ';'
    [0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02], // '<'
    [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00], // '='
    [0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08], // '>'
    [0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04], // '?'
    [0x0E, 0x11, 0x01, 0x0D, 0x15, 0x15, 0x0E], // '@'
    [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11], // 'A'
    [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E], // 'B'
    [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E], // 'C'
    [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C], // 'D'
    [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F], // 'E'
    [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10], // 'F'
    [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F], // 'G'
    [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11], // 'H'
    [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E], // 'I'
    [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C], // 'J'
    [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11], // 'K'
    [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F], // 'L'
    [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11], // 'M'
    [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11], // 'N'
    [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E], // 'O'
    [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10], // 'P'
    [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D], // 'Q'
    [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11], // 'R'
    [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E], // 'S'
    [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04], // 'T'
    [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E], // 'U'
    [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04], // 'V'
    [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A], // 'W'
    [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11], // 'X'
    [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04], // 'Y'
    [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F], // 'Z'
    [0x0E, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0E], // '['
    [0x00, 0x10, 0x08, 0x04, 0x02, 0x01, 0x00], // '\\'
    [0x0E, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0E], // ']'
    [0x04, 0x0A, 0x11, 0x00, 0x00, 0x00, 0x00], // '^'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F], // '_'
    [0x08, 0x04, 0x02, 0x00, 0x00, 0x00, 0x00], // '`'
    [0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F], // 'a'
    [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E], // 'b'
    [0x00, 0x00, 0x0E, 0x10, 0x10, 0x11, 0x0E], // 'c'
    [0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F], // 'd'
    [0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E], // 'e'
    [0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08], // 'f'
    [0x00, 0x0F, 0x11, 0x11, 0x0F, 0x01, 0x0E], // 'g'
    [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11], // 'h'
    [0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E], // 'i'
    [0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0C], // 'j'
    [0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12], // 'k'
    [0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E], // 'l'
    [0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11], // 'm'
    [0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11], // 'n'
    [0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E], // 'o'
    [0x00, 0x00, 0x1E, 0x11, 0x1E, 0x10, 0x10], // 'p'
    [0x00, 0x00, 0x0D, 0x13, 0x0F, 0x01, 0x01], // 'q'
    [0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10], // 'r'
    [0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E], // 's'
    [0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06], // 't'
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D], // 'u'
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x0A, 0x04], // 'v'
    [0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0A], // 'w'
    [0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11], // 'x'
    [0x00, 0x00, 0x11, 0x11, 0x0F, 0x01, 0x0E], // 'y'
    [0x00, 0x00, 0x1F, 0x02, 0x04, 0x08, 0x1F], // 'z'
    [0x02, 0x04, 0x04, 0x08, 0x04, 0x04, 0x02], // '{'
    [0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04], // '|'
    [0x08, 0x04, 0x04, 0x02, 0x04, 0x04, 0x08], // '}'
    [0x00, 0x00, 0x08, 0x15, 0x02, 0x00, 0x00], // '~'
];

/// Integer scale factor of all text.
const TEXT_SCALE: i64 = 2;
/// Height of a line of text in pixels (glyph height at [`TEXT_SCALE`]).
const TEXT_H: i64 = 7 * TEXT_SCALE;

pub(crate) fn glyph(c: char) -> &'static [u8; 7] {
    let code = c as u32;
    if (0x20..=0x7E).contains(&code) {
        &FONT[(code - 0x20) as usize]
    } else if c.is_whitespace() {
        &FONT[0]
    } else {
        &FONT[(b'?' - 0x20) as usize]
    }
}

/// Width in pixels of `text` drawn at `scale` (no trailing gap).
fn text_width(text: &str, scale: i64) -> i64 {
    let n = text.chars().count() as i64;
    if n == 0 {
        0
    } else {
        n * 6 * scale - scale
    }
}

// ---------------------------------------------------------------------------
// Number formatting
// ---------------------------------------------------------------------------

/// Compact number for tick labels: about three significant digits, plain
/// notation for magnitudes in [0.01, 10^4), otherwise `1.23e4` style.
/// Examples: `0`, `-5.0`, `0.012`, `123`, `1.23e4`, `-4.5e-3`.
fn format_number(v: f32) -> String {
    if v.is_nan() {
        return "NaN".to_string();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.to_string();
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let a = v.abs();
    if (0.01..1.0e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        trim_fraction(&s)
    } else {
        let s = format!("{v:.2e}");
        match s.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{exp}", trim_fraction(mantissa)),
            None => s,
        }
    }
}

/// Drops trailing zeros of a decimal fraction, keeping at least one digit
/// after the point (`"-5.00"` → `"-5.0"`, `"0.0120"` → `"0.012"`).
fn trim_fraction(s: &str) -> String {
    if !s.contains('.') {
        return s.to_string();
    }
    let t = s.trim_end_matches('0');
    if t.ends_with('.') {
        format!("{t}0")
    } else {
        t.to_string()
    }
}

// ---------------------------------------------------------------------------
// Colours
// ---------------------------------------------------------------------------

/// Turns values into colours for one picture.
struct ColourScale {
    map: Colormap,
    lo: f32,
    hi: f32,
    lut: [Rgb; 256],
}

impl ColourScale {
    fn new(spec: &PictureSpec) -> Self {
        let (lo, hi) = value_range(spec.range, spec.values);
        let stops: &[Rgb] = match spec.colormap {
            Colormap::Viridis | Colormap::Phase => &VIRIDIS,
            Colormap::Coolwarm => &COOLWARM,
        };
        let mut lut = [[0u8; 3]; 256];
        for (i, entry) in lut.iter_mut().enumerate() {
            *entry = interpolate(stops, i as f64 / 255.0);
        }
        ColourScale {
            map: spec.colormap,
            lo,
            hi,
            lut,
        }
    }

    /// Colour of a value; non-finite values are [`INVALID`] grey.
    fn colour(&self, v: f32) -> Rgb {
        if !v.is_finite() {
            return INVALID;
        }
        match self.map {
            Colormap::Phase => {
                let code = v.round();
                if (0.0..=3.0).contains(&code) {
                    PHASE_COLOURS[code as usize]
                } else {
                    PHASE_OTHER
                }
            }
            Colormap::Viridis | Colormap::Coolwarm => {
                let t = (v as f64 - self.lo as f64) / (self.hi as f64 - self.lo as f64);
                self.lut[(t.clamp(0.0, 1.0) * 255.0).round() as usize]
            }
        }
    }
}

/// Piecewise-linear interpolation between equidistant colour stops.
fn interpolate(stops: &[Rgb], t: f64) -> Rgb {
    let x = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |k: usize| (a[k] as f64 + (b[k] as f64 - a[k] as f64) * f).round() as u8;
    [mix(0), mix(1), mix(2)]
}

/// The colour range actually used: see [`PictureSpec::range`].
fn value_range(range: Option<(f32, f32)>, values: &[f32]) -> (f32, f32) {
    let (lo, hi) = match range {
        Some((a, b)) if a.is_finite() && b.is_finite() => (a.min(b), a.max(b)),
        _ => {
            let mut lo = f32::INFINITY;
            let mut hi = f32::NEG_INFINITY;
            for &v in values.iter().filter(|v| v.is_finite()) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
            if lo > hi {
                (0.0, 1.0)
            } else {
                (lo, hi)
            }
        }
    };
    if hi > lo {
        return (lo, hi);
    }
    // Empty range: widen by half its magnitude (or 0.5) on both sides.
    let c = lo as f64;
    let d = if c == 0.0 { 0.5 } else { 0.5 * c.abs() };
    let max = f32::MAX as f64;
    (((c - d).max(-max)) as f32, ((c + d).min(max)) as f32)
}

// ---------------------------------------------------------------------------
// Raster
// ---------------------------------------------------------------------------

/// Axis-aligned pixel rectangle `[x0, x0 + w) x [y0, y0 + h)`.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
}

impl Rect {
    fn x1(&self) -> i64 {
        self.x0 + self.w
    }
    fn y1(&self) -> i64 {
        self.y0 + self.h
    }
}

/// RGB8 image, row-major, top row first.
struct Canvas {
    w: i64,
    h: i64,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: i64, h: i64) -> Self {
        let mut px = vec![0u8; (w * h * 3) as usize];
        for p in px.chunks_exact_mut(3) {
            p.copy_from_slice(&BACKGROUND);
        }
        Canvas { w, h, px }
    }

    fn full(&self) -> Rect {
        Rect {
            x0: 0,
            y0: 0,
            w: self.w,
            h: self.h,
        }
    }

    /// Fills pixels `xa..=xb` of row `y`, clipped to `clip` and the canvas.
    fn span(&mut self, y: i64, xa: i64, xb: i64, c: Rgb, clip: &Rect) {
        if y < clip.y0.max(0) || y >= clip.y1().min(self.h) {
            return;
        }
        let xa = xa.max(clip.x0).max(0);
        let xb = xb.min(clip.x1() - 1).min(self.w - 1);
        if xa > xb {
            return;
        }
        let row = (y * self.w) as usize;
        let start = (row + xa as usize) * 3;
        let end = (row + xb as usize + 1) * 3;
        for p in self.px[start..end].chunks_exact_mut(3) {
            p.copy_from_slice(&c);
        }
    }

    fn pixel(&mut self, x: i64, y: i64, c: Rgb, clip: &Rect) {
        self.span(y, x, x, c, clip);
    }

    fn fill_rect(&mut self, r: Rect, c: Rgb) {
        let clip = self.full();
        for y in r.y0..r.y1() {
            self.span(y, r.x0, r.x1() - 1, c, &clip);
        }
    }

    /// 1 px outline just outside `r`.
    fn outline(&mut self, r: Rect, c: Rgb) {
        let clip = self.full();
        self.span(r.y0 - 1, r.x0 - 1, r.x1(), c, &clip);
        self.span(r.y1(), r.x0 - 1, r.x1(), c, &clip);
        for y in r.y0..r.y1() {
            self.pixel(r.x0 - 1, y, c, &clip);
            self.pixel(r.x1(), y, c, &clip);
        }
    }

    /// 1 px line between two points given in continuous pixel coordinates.
    fn line(&mut self, a: [f64; 2], b: [f64; 2], c: Rgb, clip: &Rect) {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let steps = dx.abs().max(dy.abs()).ceil().max(1.0) as i64;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let x = (a[0] + t * dx).floor() as i64;
            let y = (a[1] + t * dy).floor() as i64;
            self.pixel(x, y, c, clip);
        }
    }

    /// Draws `text` with its top-left corner at (x, y).
    fn text(&mut self, x: i64, y: i64, text: &str, scale: i64, c: Rgb) {
        let clip = self.full();
        for (i, ch) in text.chars().enumerate() {
            let gx = x + i as i64 * 6 * scale;
            if gx >= self.w {
                break;
            }
            for (row, bits) in glyph(ch).iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        let px = gx + col * scale;
                        let py = y + row as i64 * scale;
                        for sy in 0..scale {
                            self.span(py + sy, px, px + scale - 1, c, &clip);
                        }
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Layout
// ---------------------------------------------------------------------------

const MARGIN_LEFT: i64 = 12;
const MARGIN_RIGHT: i64 = 8;
const MARGIN_BOTTOM: i64 = 12;
const TITLE_Y: i64 = 8;
const LABEL_Y: i64 = TITLE_Y + TEXT_H + 6;
const PLOT_Y: i64 = LABEL_Y + TEXT_H + 8;
/// Gap between the plot frame and the colour bar / legend.
const PANEL_GAP: i64 = 16;
const BAR_W: i64 = 18;
const TICK_LEN: i64 = 4;
const SWATCH: i64 = 14;
const LEGEND_ROW: i64 = 22;
/// Target number of velocity arrows.
const MAX_ARROWS: usize = 600;
/// Length of the longest arrow as a fraction of the image width.
const ARROW_FRACTION: f64 = 0.06;

/// Pixel geometry of one picture.
#[derive(Debug, Clone, Copy)]
struct Layout {
    width: i64,
    height: i64,
    /// Plot area (inside the frame); the world box maps onto it.
    plot: Rect,
    /// Colour bar, or the area of the phase legend.
    panel: Rect,
    /// World box actually used (sanitised), metres.
    box_min: [f64; 2],
    box_max: [f64; 2],
}

impl Layout {
    fn new(spec: &PictureSpec, tick_labels: &[String]) -> Self {
        let width = spec.width_px.clamp(1, MAX_DIM) as i64;
        let mut box_min = [0.0; 2];
        let mut box_max = [1.0; 2];
        for k in 0..2 {
            (box_min[k], box_max[k]) = sanitise_axis(spec.box_min[k], spec.box_max[k]);
        }
        let (panel_w, panel_min_h) = match spec.colormap {
            Colormap::Phase => {
                let names = PHASE_NAMES.iter().map(|n| text_width(n, TEXT_SCALE)).max();
                (
                    SWATCH + 6 + names.unwrap_or(0),
                    PHASE_NAMES.len() as i64 * LEGEND_ROW,
                )
            }
            Colormap::Viridis | Colormap::Coolwarm => {
                let labels = tick_labels.iter().map(|s| text_width(s, TEXT_SCALE)).max();
                (BAR_W + TICK_LEN + 4 + labels.unwrap_or(0), 2 * TEXT_H + 48)
            }
        };
        let plot_w = (width - MARGIN_LEFT - PANEL_GAP - panel_w - MARGIN_RIGHT).max(1);
        let aspect = (box_max[1] - box_min[1]) / (box_max[0] - box_min[0]);
        let max_plot_h = MAX_DIM as i64 - PLOT_Y - MARGIN_BOTTOM;
        let plot_h = ((plot_w as f64 * aspect).round() as i64).clamp(1, max_plot_h);
        let panel_h = plot_h.max(panel_min_h);
        let plot = Rect {
            x0: MARGIN_LEFT,
            y0: PLOT_Y,
            w: plot_w,
            h: plot_h,
        };
        let panel = Rect {
            x0: plot.x1() + PANEL_GAP,
            y0: PLOT_Y,
            w: panel_w,
            h: panel_h,
        };
        let height = (PLOT_Y + panel_h + MARGIN_BOTTOM).min(MAX_DIM as i64);
        Layout {
            width,
            height,
            plot,
            panel,
            box_min,
            box_max,
        }
    }

    /// Continuous pixel coordinates of a world point (vertical axis up).
    fn world_to_px(&self, p: [f32; 2]) -> [f64; 2] {
        let sx = self.plot.w as f64 / (self.box_max[0] - self.box_min[0]);
        let sy = self.plot.h as f64 / (self.box_max[1] - self.box_min[1]);
        [
            self.plot.x0 as f64 + (p[0] as f64 - self.box_min[0]) * sx,
            self.plot.y0 as f64 + (self.box_max[1] - p[1] as f64) * sy,
        ]
    }

    /// Pixels per metre along x.
    fn scale(&self) -> f64 {
        self.plot.w as f64 / (self.box_max[0] - self.box_min[0])
    }
}

/// A usable axis interval: finite and non-empty, swapped if reversed.
fn sanitise_axis(lo: f64, hi: f64) -> (f64, f64) {
    if lo.is_finite() && hi.is_finite() {
        if hi > lo {
            return (lo, hi);
        }
        if lo > hi {
            return (hi, lo);
        }
        return (lo - 0.5, lo + 0.5);
    }
    (0.0, 1.0)
}

// ---------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------

/// Colour scale, tick labels (max, min) and geometry of a picture.
fn prepare(spec: &PictureSpec) -> (ColourScale, [String; 2], Layout) {
    let colours = ColourScale::new(spec);
    let tick_labels = [format_number(colours.hi), format_number(colours.lo)];
    let layout = Layout::new(spec, &tick_labels);
    (colours, tick_labels, layout)
}

/// Renders the picture described by `spec`.
///
/// Returns `(width, height, pixels)` where `pixels` holds `width * height`
/// RGB8 triples, row-major, top row first.  Never panics on odd input
/// (empty point sets, NaNs, degenerate boxes or ranges); the result depends
/// only on `spec`.
pub fn render_rgb(spec: &PictureSpec) -> (u32, u32, Vec<u8>) {
    let (colours, tick_labels, layout) = prepare(spec);
    let mut canvas = Canvas::new(layout.width, layout.height);
    let plot = layout.plot;

    // Particles: later points over earlier ones.  A pixel belongs to a disc
    // when its centre lies inside it; the pixel holding the particle centre
    // is always drawn.  The radius is capped at the image size so that absurd
    // radii stay cheap.
    let radius_px = spec.radius_m * layout.scale();
    let r = if radius_px.is_finite() {
        radius_px.max(0.5)
    } else {
        0.5
    };
    let r = r.min((layout.width + layout.height) as f64);
    let reach = r.ceil() as i64 + 1;
    let margin = reach as f64 + 1.0;
    let (xlo, xhi) = (plot.x0 as f64 - margin, plot.x1() as f64 + margin);
    let (ylo, yhi) = (plot.y0 as f64 - margin, plot.y1() as f64 + margin);
    for (i, &p) in spec.points.iter().enumerate() {
        let [fx, fy] = layout.world_to_px(p);
        // Also rejects NaN coordinates.
        if !(fx >= xlo && fx <= xhi && fy >= ylo && fy <= yhi) {
            continue;
        }
        let c = colours.colour(spec.values.get(i).copied().unwrap_or(f32::NAN));
        let (cx, cy) = (fx.floor() as i64, fy.floor() as i64);
        for y in (cy - reach).max(plot.y0)..=(cy + reach).min(plot.y1() - 1) {
            let dy = y as f64 + 0.5 - fy;
            let rest = r * r - dy * dy;
            let (mut xa, mut xb) = if rest >= 0.0 {
                let half = rest.sqrt();
                (
                    (fx - half - 0.5).ceil() as i64,
                    (fx + half - 0.5).floor() as i64,
                )
            } else {
                (i64::MAX, i64::MIN)
            };
            if y == cy {
                xa = xa.min(cx);
                xb = xb.max(cx);
            }
            if xa <= xb {
                canvas.span(y, xa, xb, c, &plot);
            }
        }
    }

    if let Some(vel) = spec.arrows {
        draw_arrows(&mut canvas, &layout, spec.points, vel);
    }
    for line in spec.polylines {
        draw_dashed(&mut canvas, &layout, line);
    }
    canvas.outline(plot, FRAME);

    // Title (1x if it does not fit at 2x) and colour bar label.
    let room = layout.width - MARGIN_LEFT - MARGIN_RIGHT;
    let scale = if text_width(spec.title, TEXT_SCALE) > room {
        1
    } else {
        TEXT_SCALE
    };
    canvas.text(
        MARGIN_LEFT,
        TITLE_Y + (TEXT_H - 7 * scale) / 2,
        spec.title,
        scale,
        TEXT,
    );
    let label = if spec.units.is_empty() {
        spec.field_name.to_string()
    } else {
        format!("{} [{}]", spec.field_name, spec.units)
    };
    let label_x = layout
        .panel
        .x0
        .min(layout.width - MARGIN_RIGHT - text_width(&label, TEXT_SCALE))
        .max(0);
    canvas.text(label_x, LABEL_Y, &label, TEXT_SCALE, TEXT);

    match spec.colormap {
        Colormap::Phase => draw_legend(&mut canvas, layout.panel),
        Colormap::Viridis | Colormap::Coolwarm => {
            draw_colour_bar(&mut canvas, layout.panel, &colours.lut, &tick_labels)
        }
    }
    (layout.width as u32, layout.height as u32, canvas.px)
}

/// A dashed polyline (8 px on, 5 px off), black with a white edge so that it shows on any
/// colour; see [`PictureSpec::polyline`].
fn draw_dashed(canvas: &mut Canvas, layout: &Layout, line: &[[f32; 2]]) {
    let plot = layout.plot;
    let mut on = vec![];
    let mut run = 0.0f64;
    for w in line.windows(2) {
        let (a, b) = (layout.world_to_px(w[0]), layout.world_to_px(w[1]));
        if !(a.iter().chain(b.iter()).all(|c| c.is_finite())) {
            continue;
        }
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let steps = len.ceil().max(1.0) as i64;
        for s in 0..steps {
            let t = s as f64 / steps as f64;
            if (run + t * len) % 13.0 < 8.0 {
                let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
                on.push((x.floor() as i64, y.floor() as i64));
            }
        }
        run += len;
    }
    for &(x, y) in &on {
        for (dx, dy) in [(0, -1), (0, 1), (-1, 0), (1, 0)] {
            canvas.pixel(x + dx, y + dy, [255, 255, 255], &plot);
        }
    }
    for &(x, y) in &on {
        canvas.pixel(x, y, [0, 0, 0], &plot);
    }
}

/// Velocity arrows for every k-th point, see [`PictureSpec::arrows`].
fn draw_arrows(canvas: &mut Canvas, layout: &Layout, points: &[[f32; 2]], vel: &[[f32; 2]]) {
    let n = points.len().min(vel.len());
    let speed = |v: [f32; 2]| (v[0] as f64).hypot(v[1] as f64);
    let vmax = vel[..n]
        .iter()
        .map(|&v| speed(v))
        .filter(|s| s.is_finite())
        .fold(0.0f64, f64::max);
    if vmax <= 0.0 {
        return;
    }
    let px_per_speed = ARROW_FRACTION * layout.width as f64 / vmax;
    let plot = layout.plot;
    for i in (0..n).step_by(n.div_ceil(MAX_ARROWS).max(1)) {
        let a = layout.world_to_px(points[i]);
        let inside = a[0] >= plot.x0 as f64
            && a[0] < plot.x1() as f64
            && a[1] >= plot.y0 as f64
            && a[1] < plot.y1() as f64;
        let s = speed(vel[i]);
        if !inside || !s.is_finite() {
            continue;
        }
        let len = s * px_per_speed;
        if len < 1.0 {
            continue;
        }
        let u = [vel[i][0] as f64 / s, -(vel[i][1] as f64) / s];
        let tip = [a[0] + u[0] * len, a[1] + u[1] * len];
        canvas.line(a, tip, ARROW, &plot);
        let head = (0.3 * len).clamp(2.0, 6.0).min(len);
        let (sin, cos) = 0.45f64.sin_cos();
        for side in [-1.0, 1.0] {
            // Back direction rotated by ±0.45 rad.
            let bx = -u[0] * cos + side * u[1] * sin;
            let by = -u[1] * cos - side * u[0] * sin;
            canvas.line(tip, [tip[0] + bx * head, tip[1] + by * head], ARROW, &plot);
        }
    }
}

/// Vertical gradient (top = range max) with min/max tick labels.
fn draw_colour_bar(canvas: &mut Canvas, bar: Rect, lut: &[Rgb; 256], labels: &[String; 2]) {
    let bar_rect = Rect { w: BAR_W, ..bar };
    let clip = canvas.full();
    for j in 0..bar_rect.h {
        let t = if bar_rect.h > 1 {
            1.0 - j as f64 / (bar_rect.h - 1) as f64
        } else {
            1.0
        };
        let c = lut[(t * 255.0).round() as usize];
        canvas.span(bar_rect.y0 + j, bar_rect.x0, bar_rect.x1() - 1, c, &clip);
    }
    canvas.outline(bar_rect, FRAME);
    let tick_x = bar_rect.x1() + 1;
    canvas.span(bar_rect.y0, tick_x, tick_x + TICK_LEN - 1, FRAME, &clip);
    canvas.span(
        bar_rect.y1() - 1,
        tick_x,
        tick_x + TICK_LEN - 1,
        FRAME,
        &clip,
    );
    let text_x = tick_x + TICK_LEN + 3;
    canvas.text(text_x, bar_rect.y0, &labels[0], TEXT_SCALE, TEXT);
    canvas.text(text_x, bar_rect.y1() - TEXT_H, &labels[1], TEXT_SCALE, TEXT);
}

/// Swatches and names of the four phases.
fn draw_legend(canvas: &mut Canvas, panel: Rect) {
    for (k, (colour, name)) in PHASE_COLOURS.iter().zip(PHASE_NAMES).enumerate() {
        let y = panel.y0 + k as i64 * LEGEND_ROW;
        let swatch = Rect {
            x0: panel.x0,
            y0: y,
            w: SWATCH,
            h: SWATCH,
        };
        canvas.fill_rect(swatch, *colour);
        canvas.outline(swatch, FRAME);
        canvas.text(panel.x0 + SWATCH + 6, y, name, TEXT_SCALE, TEXT);
    }
}

/// Renders `spec` and writes it as an 8-bit RGB PNG to `path`.
///
/// The file is written to `<path>.tmp` first and then renamed onto `path`,
/// so readers never see a half-written picture.  On error the temporary
/// file is removed.
pub fn write_png(spec: &PictureSpec, path: &Path) -> io::Result<()> {
    let (w, h, rgb) = render_rgb(spec);
    let mut encoded = Vec::with_capacity(rgb.len() / 4);
    {
        let mut encoder = png::Encoder::new(&mut encoded, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Fast);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&rgb)?;
        writer.finish()?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let result = fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(&encoded))
        .and_then(|()| fs::rename(&tmp, path));
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    type Image = (u32, u32, Vec<u8>);

    fn spec<'a>(points: &'a [[f32; 2]], values: &'a [f32]) -> PictureSpec<'a> {
        PictureSpec {
            width_px: 400,
            box_min: [0.0, 0.0],
            box_max: [2.0, 1.0],
            points,
            values,
            radius_m: 0.02,
            field_name: "p",
            units: "Pa",
            title: "test   t = 0.1200 s",
            range: Some((0.0, 1.0)),
            colormap: Colormap::Viridis,
            arrows: None,
            polylines: &[],
        }
    }

    fn at(img: &Image, x: i64, y: i64) -> Rgb {
        assert!(x >= 0 && y >= 0 && x < img.0 as i64 && y < img.1 as i64);
        let i = ((y * img.0 as i64 + x) * 3) as usize;
        [img.2[i], img.2[i + 1], img.2[i + 2]]
    }

    /// Pixel holding the centre of the marker of world point `p`.
    fn centre(s: &PictureSpec, p: [f32; 2]) -> (i64, i64) {
        let [fx, fy] = prepare(s).2.world_to_px(p);
        (fx.floor() as i64, fy.floor() as i64)
    }

    /// Mean row of the plot-area pixels that have colour `c`.
    fn mean_row(img: &Image, plot: Rect, c: Rgb) -> f64 {
        let (mut sum, mut n) = (0.0, 0);
        for y in plot.y0..plot.y1() {
            for x in plot.x0..plot.x1() {
                if at(img, x, y) == c {
                    sum += y as f64;
                    n += 1;
                }
            }
        }
        assert!(n > 0, "colour {c:?} not found in the plot area");
        sum / n as f64
    }

    #[test]
    fn point_at_range_max_gets_top_colour_at_its_location() {
        let points = [[0.5f32, 0.25f32]];
        let values = [1.0f32];
        let s = spec(&points, &values);
        let img = render_rgb(&s);
        let (w, h, px) = &img;
        assert_eq!(px.len(), (*w * *h * 3) as usize);
        assert_eq!(*w, 400);

        let layout = prepare(&s).2;
        let plot = layout.plot;
        // Independent check of the mapping: x = 1/4 of the box, y = 3/4 down.
        let (cx, cy) = centre(&s, points[0]);
        assert!((cx - (plot.x0 + plot.w / 4)).abs() <= 1);
        assert!((cy - (plot.y0 + 3 * plot.h / 4)).abs() <= 1);

        let top = VIRIDIS[VIRIDIS.len() - 1];
        assert_eq!(at(&img, cx, cy), top);
        // The marker is a disc of radius 0.02 m (about 3 px here).
        let r = (0.02 * layout.scale()).floor() as i64;
        assert!(r >= 2);
        for (dx, dy) in [(r - 1, 0), (1 - r, 0), (0, r - 1), (0, 1 - r)] {
            assert_eq!(at(&img, cx + dx, cy + dy), top);
        }
        assert_eq!(at(&img, cx + r + 2, cy), BACKGROUND);
        // Far away inside the plot: background.
        let (fx, fy) = centre(&s, [1.5, 0.75]);
        assert_eq!(at(&img, fx, fy), BACKGROUND);
        // Frame just outside the plot area.
        assert_eq!(at(&img, plot.x0 - 1, plot.y0 + 5), FRAME);
        assert_eq!(at(&img, plot.x1(), plot.y1()), FRAME);
    }

    #[test]
    fn vertical_axis_points_up() {
        let points = [[1.0f32, 0.95f32], [1.0, 0.05]];
        let values = [1.0f32, 0.0];
        let s = spec(&points, &values);
        let img = render_rgb(&s);
        let plot = prepare(&s).2.plot;
        let top_row = mean_row(&img, plot, VIRIDIS[32]);
        let bottom_row = mean_row(&img, plot, VIRIDIS[0]);
        assert!(top_row < plot.y0 as f64 + 0.1 * plot.h as f64, "{top_row}");
        assert!(
            bottom_row > plot.y0 as f64 + 0.9 * plot.h as f64,
            "{bottom_row}"
        );
    }

    #[test]
    fn non_finite_and_missing_values_are_grey() {
        let points = [[0.2f32, 0.5f32], [0.8, 0.5], [1.4, 0.5], [1.8, 0.5]];
        let values = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY]; // last one missing
        for colormap in [Colormap::Viridis, Colormap::Coolwarm, Colormap::Phase] {
            let s = PictureSpec {
                colormap,
                range: None,
                ..spec(&points, &values)
            };
            let img = render_rgb(&s);
            for p in points {
                let (x, y) = centre(&s, p);
                assert_eq!(at(&img, x, y), INVALID, "{colormap:?} {p:?}");
            }
        }
    }

    #[test]
    fn write_png_roundtrip_is_atomic() {
        let points: Vec<[f32; 2]> = (0..200).map(|i| [i as f32 / 100.0, 0.5]).collect();
        let values: Vec<f32> = (0..200).map(|i| i as f32).collect();
        let s = PictureSpec {
            range: None,
            ..spec(&points, &values)
        };
        let dir = std::env::temp_dir();
        let path = dir.join(format!("sanso_picture_test_{}.png", std::process::id()));
        write_png(&s, &path).unwrap();
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        assert!(!PathBuf::from(tmp).exists());

        let decoder = png::Decoder::new(fs::File::open(&path).unwrap());
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let (w, h, rgb) = render_rgb(&s);
        assert_eq!((info.width, info.height), (w, h));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        assert_eq!(&buf[..info.buffer_size()], &rgb[..]);
        fs::remove_file(&path).unwrap();
    }

    #[test]
    fn phase_colours_are_distinct() {
        let points = [
            [0.2f32, 0.5f32],
            [0.6, 0.5],
            [1.0, 0.5],
            [1.4, 0.5],
            [1.8, 0.5],
        ];
        let values = [0.0f32, 1.0, 2.0, 3.0, 7.0];
        let s = PictureSpec {
            colormap: Colormap::Phase,
            ..spec(&points, &values)
        };
        let img = render_rgb(&s);
        let got: Vec<Rgb> = points
            .iter()
            .map(|&p| {
                let (x, y) = centre(&s, p);
                at(&img, x, y)
            })
            .collect();
        assert_eq!(&got[..4], &PHASE_COLOURS[..]);
        for i in 0..4 {
            for j in 0..i {
                assert_ne!(got[i], got[j]);
            }
            assert!(![BACKGROUND, INVALID, PHASE_OTHER].contains(&got[i]));
        }
        assert_eq!(got[4], PHASE_OTHER);
        // Legend swatches in the panel.
        let panel = prepare(&s).2.panel;
        for (k, c) in PHASE_COLOURS.iter().enumerate() {
            let y = panel.y0 + k as i64 * LEGEND_ROW + SWATCH / 2;
            assert_eq!(at(&img, panel.x0 + SWATCH / 2, y), *c);
        }
    }

    #[test]
    fn colour_bar_runs_from_max_at_top_to_min_at_bottom() {
        let s = spec(&[], &[]);
        let img = render_rgb(&s);
        let bar = prepare(&s).2.panel;
        let x = bar.x0 + BAR_W / 2;
        assert_eq!(at(&img, x, bar.y0), VIRIDIS[32]);
        assert_eq!(at(&img, x, bar.y1() - 1), VIRIDIS[0]);
        let s = PictureSpec {
            colormap: Colormap::Coolwarm,
            ..s
        };
        let img = render_rgb(&s);
        assert_eq!(at(&img, x, bar.y0), COOLWARM[32]);
        assert_eq!(at(&img, x, bar.y1() - 1), COOLWARM[0]);
    }

    #[test]
    fn later_points_cover_earlier_ones() {
        let points = [[1.0f32, 0.5f32], [1.0, 0.5]];
        let values = [0.0f32, 1.0];
        let s = spec(&points, &values);
        let img = render_rgb(&s);
        let (x, y) = centre(&s, points[0]);
        assert_eq!(at(&img, x, y), VIRIDIS[32]);
    }

    #[test]
    fn arrows_are_drawn_and_sparse() {
        let n = 5000;
        let points: Vec<[f32; 2]> = (0..n)
            .map(|i| {
                [
                    0.1 + 1.8 * (i % 100) as f32 / 100.0,
                    0.1 + 0.8 * (i / 100) as f32 / 50.0,
                ]
            })
            .collect();
        let values = vec![0.5f32; n];
        let vel: Vec<[f32; 2]> = (0..n).map(|i| [1.0 + (i % 7) as f32, 0.5]).collect();
        let plain = spec(&points, &values);
        let with = PictureSpec {
            arrows: Some(&vel),
            radius_m: 0.001,
            ..plain
        };
        let without = PictureSpec {
            radius_m: 0.001,
            ..plain
        };
        let a = render_rgb(&with);
        let b = render_rgb(&without);
        let dark = a.2.chunks_exact(3).filter(|p| *p == ARROW).count();
        assert!(dark > 600, "{dark}");
        assert_eq!(b.2.chunks_exact(3).filter(|p| *p == ARROW).count(), 0);
        // Zero velocities: no arrows, no panic.
        let zero = vec![[0.0f32; 2]; n];
        let c = render_rgb(&PictureSpec {
            arrows: Some(&zero),
            ..without
        });
        assert_eq!(c.2, b.2);
    }

    #[test]
    fn odd_inputs_do_not_panic_and_output_is_deterministic() {
        let points = [[f32::NAN, 0.0f32], [1e30, -1e30], [0.5, 0.5], [2.0, 1.0]];
        let values = [1.0f32, 2.0, 3.0, 4.0];
        let vel = [[f32::INFINITY, 0.0f32], [1.0, 1.0]];
        let cases = [
            PictureSpec {
                width_px: 0,
                ..spec(&points, &values)
            },
            PictureSpec {
                width_px: 20,
                ..spec(&points, &values)
            },
            PictureSpec {
                box_min: [1.0, 1.0],
                box_max: [1.0, f64::NAN],
                ..spec(&points, &values)
            },
            PictureSpec {
                box_max: [2.0, 1e-9],
                ..spec(&points, &values)
            },
            PictureSpec {
                box_max: [1e-6, 1.0],
                ..spec(&points, &values)
            },
            PictureSpec {
                range: Some((5.0, 5.0)),
                radius_m: f64::NAN,
                ..spec(&points, &values)
            },
            PictureSpec {
                range: Some((2.0, -2.0)),
                radius_m: 1e9,
                ..spec(&points, &values)
            },
            PictureSpec {
                range: None,
                arrows: Some(&vel),
                ..spec(&points, &values[..1])
            },
            PictureSpec {
                title: "ünïcode\ttitle",
                field_name: "",
                units: "",
                ..spec(&[], &[])
            },
        ];
        for s in &cases {
            let a = render_rgb(s);
            assert!(a.0 >= 1 && a.1 >= 1 && a.0 <= MAX_DIM && a.1 <= MAX_DIM);
            assert_eq!(a.2.len(), (a.0 * a.1 * 3) as usize);
            assert_eq!(render_rgb(s), a);
        }
    }

    #[test]
    fn value_range_rules() {
        assert_eq!(
            value_range(None, &[3.0, f32::NAN, -1.0, f32::INFINITY]),
            (-1.0, 3.0)
        );
        assert_eq!(value_range(None, &[]), (0.0, 1.0));
        assert_eq!(value_range(Some((2.0, -2.0)), &[]), (-2.0, 2.0));
        assert_eq!(value_range(Some((f32::NAN, 1.0)), &[4.0, 6.0]), (4.0, 6.0));
        assert_eq!(value_range(Some((4.0, 4.0)), &[]), (2.0, 6.0));
        assert_eq!(value_range(None, &[0.0, 0.0]), (-0.5, 0.5));
    }

    #[test]
    fn numbers_are_compact() {
        let cases = [
            (0.0, "0"),
            (-5.0, "-5.0"),
            (0.012, "0.012"),
            (12345.0, "1.23e4"),
            (10000.0, "1.0e4"),
            (-0.00045, "-4.5e-4"),
            (123.4, "123"),
            (1.5, "1.5"),
            (999.0, "999"),
            (1000.0, "1000"),
            (0.1, "0.1"),
            (1e-7, "1.0e-7"),
            (f32::NAN, "NaN"),
        ];
        for (v, want) in cases {
            assert_eq!(format_number(v), want, "{v}");
        }
    }

    #[test]
    fn font_covers_printable_ascii() {
        assert_eq!(glyph(' '), &[0; 7]);
        assert_eq!(glyph('é'), glyph('?'));
        for c in "0123456789.-+e=/():_ABCxyz[]".chars() {
            assert!(glyph(c).iter().any(|&row| row != 0), "{c}");
            assert!(glyph(c).iter().all(|&row| row < 32), "{c}");
        }
        assert_eq!(text_width("ab", 2), 22);
    }
}
