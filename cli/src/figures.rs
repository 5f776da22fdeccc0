//! The figures: `arm.svg` (the arm at snapshot times, [`arm`]), `lyapunov.svg` and `joints.svg`
//! (time series, [`charts`]), all written as SVG by hand on float coordinates with axes from
//! [`axis`]; `report.html` ([`report`]), which inlines them and animates the arm; and PNG copies.
//!
//! Not plotters: its drawing backends take integer pixel coordinates (curves print as
//! staircases), its log axes label one decade or none over a short range, and its text carries no
//! classes for tests to find.

pub mod arm;
pub(crate) mod axis;
mod charts;
mod labels;
mod report;
pub(crate) mod svg;

pub use arm::arm_svg;
pub use charts::{joints_svg, lyapunov_svg};
pub use report::{Page, page_bytes_max, write_report};

use crate::error::{CliError, Result};
use crate::source::Loaded;

/// PNG pixels per SVG pixel: a 520 px figure becomes 1560 px, 466 dpi at 85 mm.
const PNG_SCALE: f32 = 3.0;

/// An upper bound of the bytes of `arm.svg`, `lyapunov.svg` and `joints.svg` for `loaded` and at
/// most `samples` samples, which `simulate` holds until it has written them and the report, and
/// of what making one of them holds beside them: a curve's pixels and points before they are
/// written (32 bytes a sample), an arm's joints and their text (32 bytes a link).
pub fn bytes_max(loaded: &Loaded, samples: f64) -> f64 {
    let [arm, lyapunov, joints] = each_bytes_max(loaded, samples);
    let making = 32.0 * (samples + loaded.scenario.links() as f64) + svg::FIXED_BYTES;
    arm + lyapunov + joints + making
}

/// [`arm::bytes_max`], [`charts::lyapunov_bytes_max`] and [`charts::joints_bytes_max`].
pub(crate) fn each_bytes_max(loaded: &Loaded, samples: f64) -> [f64; 3] {
    [
        arm::bytes_max(loaded, samples),
        charts::lyapunov_bytes_max(&loaded.scenario, samples),
        charts::joints_bytes_max(&loaded.scenario, samples),
    ]
}

/// Bytes of the tree [`svg_to_png`] renders, with the XML document it is parsed from, per byte of
/// SVG (6.3 measured on `joints.svg` of 10⁵ links, 6 on `arm.svg` of 10⁴).
const TREE_BYTES_PER_SVG_BYTE: f64 = 10.0;

/// An upper bound of the bytes of the system fonts' faces that [`png_support`] loads.
const FONTS_BYTES: f64 = (64 << 20) as f64;

/// An upper bound of the bytes rendering the PNG copies holds beside the figures: the fonts, the
/// largest figure's tree, and five images (the one drawn, its copy while it is encoded, and the
/// three PNGs made, none larger than an image). The tallest figure is the arm's: its title
/// (wrapped from the name, and at most 16 lines more), its panel at most 1.2 times as tall as
/// wide, and its caption, below 1200 px.
pub fn png_bytes_max(loaded: &Loaded, samples: f64) -> f64 {
    let tree = each_bytes_max(loaded, samples)
        .into_iter()
        .fold(0.0, f64::max);
    let lines = svg::title_lines(&loaded.name, svg::WIDTH - 16.0) + 16;
    let height = 1200.0 + lines as f64 * svg::LARGE * 1.25;
    let scale = f64::from(PNG_SCALE);
    let image = 4.0 * (scale * svg::WIDTH) * (scale * height);
    FONTS_BYTES + TREE_BYTES_PER_SVG_BYTE * tree + 5.0 * image
}

fn plot_error<E: std::fmt::Display>(e: E) -> CliError {
    CliError::internal(format!("cannot draw a figure: {e}"))
}

/// The system's fonts, for rendering the figures' text into PNGs; an error if there are none,
/// since a PNG without its labels would mislead.
pub fn png_support() -> Result<std::sync::Arc<resvg::usvg::fontdb::Database>> {
    let mut fonts = resvg::usvg::fontdb::Database::new();
    fonts.load_system_fonts();
    if fonts.is_empty() {
        return Err(CliError::input(
            "--png needs a TrueType or OpenType font for the figures' text, and none was found in \
             the system font folders (such as /usr/share/fonts); install one (for example the \
             fonts-dejavu-core package) or convert the SVG files with another tool",
        ));
    }
    // The figures fall back to the generic "sans-serif", which fontdb maps to Arial: map it to a
    // font that is there, DejaVu Sans if possible.
    let family = fonts
        .faces()
        .flat_map(|face| face.families.iter().map(|(name, _)| name.clone()))
        .find(|name| name == "DejaVu Sans")
        .or_else(|| {
            fonts
                .faces()
                .next()
                .and_then(|f| f.families.first().map(|(n, _)| n.clone()))
        });
    if let Some(family) = family {
        fonts.set_sans_serif_family(family);
    }
    Ok(std::sync::Arc::new(fonts))
}

/// A PNG rendering of `svg` at [`PNG_SCALE`] times its own size, with `fonts` for the text.
pub fn svg_to_png(
    svg: &str,
    fonts: &std::sync::Arc<resvg::usvg::fontdb::Database>,
) -> Result<Vec<u8>> {
    use resvg::{tiny_skia, usvg};
    let options = usvg::Options {
        fontdb: fonts.clone(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options).map_err(plot_error)?;
    let size = tree.size().to_int_size().scale_by(PNG_SCALE);
    let size = size.ok_or_else(|| CliError::internal("cannot size the PNG image"))?;
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| CliError::internal("cannot allocate the PNG image"))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    let scale = tiny_skia::Transform::from_scale(PNG_SCALE, PNG_SCALE);
    resvg::render(&tree, scale, &mut pixmap.as_mut());
    pixmap.encode_png().map_err(plot_error)
}
