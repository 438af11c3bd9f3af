//! PNG beside an SVG plot, for slides and documents that take no SVG (`fleet plot DIR --png`).
//!
//! The SVG is rendered as it is, by resvg, at twice its size (a figure of 1326 x 791 points
//! becomes 2652 x 1582 pixels, sharp on a projector), on white. Its text needs a font: the
//! system's fonts are loaded and the figures' `sans-serif` is the first of DejaVu Sans,
//! Liberation Sans or any other family found; a system with no font at all gets an error
//! rather than a figure without its labels.

use resvg::{tiny_skia, usvg};
use std::path::{Path, PathBuf};

/// Pixels per SVG unit.
pub const SCALE: f32 = 2.0;

/// Why a PNG could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PngError {
    /// The SVG could not be read or parsed.
    #[error("{path}: cannot read the SVG: {detail}")]
    Read {
        /// The SVG.
        path: PathBuf,
        /// Why.
        detail: String,
    },
    /// No font to draw the figure's text with.
    #[error(
        "{path}: no font on this system to draw the figure's text with (on Debian: apt-get \
         install fonts-dejavu-core)"
    )]
    NoFont {
        /// The SVG.
        path: PathBuf,
    },
    /// The PNG could not be written.
    #[error("{path}: cannot write the PNG: {detail}")]
    Write {
        /// The PNG.
        path: PathBuf,
        /// Why.
        detail: String,
    },
}

/// The system's fonts, with `sans-serif` set to one that is there.
fn fonts() -> Option<usvg::fontdb::Database> {
    let mut db = usvg::fontdb::Database::new();
    db.load_system_fonts();
    let families: Vec<String> = db
        .faces()
        .filter_map(|f| f.families.first().map(|(name, _)| name.clone()))
        .collect();
    let sans = ["DejaVu Sans", "Liberation Sans"]
        .iter()
        .find(|want| families.iter().any(|f| f == *want))
        .map(|s| s.to_string())
        .or_else(|| families.first().cloned())?;
    db.set_sans_serif_family(sans);
    Some(db)
}

/// Renders the SVG `svg` to a PNG of the same name beside it; returns the PNG's path.
pub fn write_beside(svg: &Path) -> Result<PathBuf, PngError> {
    let read = |detail: String| PngError::Read {
        path: svg.to_path_buf(),
        detail,
    };
    let data = std::fs::read(svg).map_err(|e| read(e.to_string()))?;
    let fontdb = fonts().ok_or_else(|| PngError::NoFont {
        path: svg.to_path_buf(),
    })?;
    let options = usvg::Options {
        fontdb: std::sync::Arc::new(fontdb),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_data(&data, &options).map_err(|e| read(e.to_string()))?;
    let size = tree.size().to_int_size().scale_by(SCALE).ok_or_else(|| {
        read(format!(
            "a figure of {} x {} cannot be scaled by {SCALE}",
            tree.size().width(),
            tree.size().height()
        ))
    })?;
    let out = svg.with_extension("png");
    let write = |detail: String| PngError::Write {
        path: out.clone(),
        detail,
    };
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| write(format!("no {} x {} image", size.width(), size.height())))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(SCALE, SCALE),
        &mut pixmap.as_mut(),
    );
    pixmap.save_png(&out).map_err(|e| write(e.to_string()))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plot_becomes_a_png_twice_its_size_with_its_text_drawn() {
        let dir = std::env::temp_dir().join(format!("fleet-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        // Black text on white, nothing else: any dark pixel is the text.
        let svg = dir.join("label.svg");
        std::fs::write(
            &svg,
            r##"<svg width="120" height="40" xmlns="http://www.w3.org/2000/svg">
<rect x="0" y="0" width="120" height="40" fill="#FFFFFF"/>
<text x="10" y="28" font-family="sans-serif" font-size="20" fill="#000000">x [m]</text>
</svg>"##,
        )
        .expect("written");
        if fonts().is_none() {
            // A system without any font: the figure is refused, not drawn without its text.
            let e = write_beside(&svg).expect_err("no font");
            assert!(matches!(e, PngError::NoFont { .. }), "{e}");
            return;
        }
        let png = write_beside(&svg).expect("rendered");
        assert_eq!(png, dir.join("label.png"));
        let image = tiny_skia::Pixmap::load_png(&png).expect("a PNG");
        assert_eq!((image.width(), image.height()), (240, 80));
        let dark = image
            .pixels()
            .iter()
            .filter(|p| p.red() < 100 && p.alpha() > 200)
            .count();
        assert!(dark > 50, "the label is drawn: {dark} dark pixels");
        let e = write_beside(&dir.join("missing.svg")).expect_err("no such file");
        assert!(e.to_string().contains("missing.svg"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
