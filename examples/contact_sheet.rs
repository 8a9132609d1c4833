//! Tiles PNG images into one contact sheet, row by row, on a dark ground.
//!
//! `cargo run --release --example contact_sheet -- OUT.png COLUMNS A.png B.png …`
//! (used by `bench/contact-sheet.sh`, which makes `docs/images/assets.png`).

use image::{Rgb, RgbImage};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [out, columns, inputs @ ..] = &args[..] else {
        return Err("usage: contact_sheet OUT.png COLUMNS IMAGE.png...".into());
    };
    let columns: u32 = columns.parse()?;
    if columns == 0 || inputs.is_empty() {
        return Err("need at least one column and one image".into());
    }
    let tiles: Vec<RgbImage> = inputs
        .iter()
        .map(|p| {
            image::open(p)
                .map(|i| i.to_rgb8())
                .map_err(|e| format!("{p}: {e}"))
        })
        .collect::<Result<_, _>>()?;
    let (w, h) = tiles
        .iter()
        .fold((0, 0), |(w, h), t| (w.max(t.width()), h.max(t.height())));
    let gap = 4;
    let rows = (tiles.len() as u32).div_ceil(columns);
    let mut sheet = RgbImage::from_pixel(
        columns * (w + gap) + gap,
        rows * (h + gap) + gap,
        Rgb([24, 24, 24]),
    );
    for (k, t) in tiles.iter().enumerate() {
        let (c, r) = (k as u32 % columns, k as u32 / columns);
        image::imageops::replace(
            &mut sheet,
            t,
            (gap + c * (w + gap)) as i64,
            (gap + r * (h + gap)) as i64,
        );
    }
    sheet.save(out)?;
    println!("wrote {out} ({} images, {columns} columns)", tiles.len());
    Ok(())
}
