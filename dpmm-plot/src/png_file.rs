//! Rendering into memory and writing the PNG file: plotters draws into an
//! RGB buffer (`BitMapBackend::with_buffer`) and the `png` crate encodes it.
//! (plotters' own encoder goes through `image` 0.24 and `png` 0.17, which
//! would put a second `bitflags` in the dependency tree.)

use crate::{PlotError, Result};
use plotters::coord::Shift;
use plotters::prelude::{BitMapBackend, DrawingArea, IntoDrawingArea};

/// Draw a `size` = (width, height) figure with `draw`, then write it to the
/// PNG `path`. White background; `draw` must call `present` on the area.
pub(crate) fn render_png<F>(path: &str, size: (u32, u32), draw: F) -> Result<()>
where
    F: FnOnce(DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
{
    let mut pixels = vec![255u8; size.0 as usize * size.1 as usize * 3];
    draw(BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area())?;
    write_rgb_png(path, size, &pixels)
}

/// Write 8-bit RGB `pixels` (row-major, `3 * width * height` bytes) as a PNG.
fn write_rgb_png(path: &str, (width, height): (u32, u32), pixels: &[u8]) -> Result<()> {
    let err = |what: &str, e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_string(),
        message: format!("{what}: {e}"),
    };
    let file = std::fs::File::create(path).map_err(|e| err("cannot create the file", &e))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .map_err(|e| err("cannot write the PNG header", &e))?;
    writer
        .write_image_data(pixels)
        .map_err(|e| err("cannot write the PNG data", &e))?;
    writer
        .finish()
        .map_err(|e| err("cannot finish the PNG file", &e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn written_png_decodes_to_the_drawn_pixels() {
        let dir = std::env::temp_dir().join(format!("dpmm-plot-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("px.png");
        let path = path.to_str().unwrap();
        render_png(path, (4, 3), |root| {
            root.fill(&WHITE).unwrap();
            root.draw_pixel((1, 2), &RGBColor(10, 20, 30)).unwrap();
            root.present().unwrap();
            Ok(())
        })
        .unwrap();
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (4, 3));
        let px = |x: usize, y: usize| &buf[(y * 4 + x) * 3..(y * 4 + x) * 3 + 3];
        assert_eq!(px(1, 2), &[10, 20, 30]);
        assert_eq!(px(0, 0), &[255, 255, 255]);
        assert!(render_png("/nonexistent-dir/x.png", (2, 2), |_| Ok(())).is_err());
    }
}
