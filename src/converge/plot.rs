//! Pictures of a convergence run: the log-log error plot and per-variant
//! error heat maps, drawn with `plotters` into memory and written as PNGs
//! atomically like every other output.

use super::Sample;
use crate::files::WriteError;
use crate::image::export::write_rgb8;
use plotters::prelude::*;
use std::path::Path;

/// Line colours, one per variant (colour-blind-safe Okabe–Ito order).
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// Makes the embedded DejaVu Sans the plots' font (no system fonts needed).
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Log-axis range covering `values` (positive ones), out to whole decades.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    if !(lo.is_finite() && hi > 0.0) {
        return 1e-3..1.0;
    }
    // Whole decades, so every axis carries labelled powers of ten.
    let lo = 10f64.powf(lo.log10().floor());
    let hi = 10f64.powf(hi.log10().ceil()).max(lo * 10.0);
    lo..hi
}

/// RMSE against time and against samples per pixel, one line per variant,
/// with the ideal Monte Carlo slope −1/2 drawn through each variant's first point.
pub fn convergence(
    path: &Path,
    title: &str,
    variants: &[(String, Vec<Sample>)],
) -> Result<(), WriteError> {
    register_font();
    let (w, h) = (1200u32, 480u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let drawn = draw_convergence(&mut buf, (w, h), title, variants).map_err(|e| WriteError {
        path: path.to_path_buf(),
        message: format!("cannot draw the plot: {e}"),
    });
    drawn?;
    write_rgb8(path, w, h, &buf)
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw_convergence(
    buf: &mut [u8],
    size: (u32, u32),
    title: &str,
    variants: &[(String, Vec<Sample>)],
) -> DrawResult {
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let panels = root.split_evenly((1, 2));
    let all = || variants.iter().flat_map(|(_, s)| s.iter());
    let err_range = log_range(all().map(|s| s.errors.rmse));
    for (panel, by_time) in panels.iter().zip([true, false]) {
        let x = |s: &Sample| if by_time { s.seconds } else { s.spp as f64 };
        let x_range = log_range(all().map(x));
        let mut chart = ChartBuilder::on(panel)
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(x_range.log_scale(), err_range.clone().log_scale())?;
        chart
            .configure_mesh()
            .x_desc(if by_time {
                "render time (s)"
            } else {
                "samples per pixel"
            })
            .y_desc("RMSE")
            .label_style(("sans-serif", 14))
            .draw()?;
        for (i, (name, samples)) in variants.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let pts: Vec<(f64, f64)> = samples
                .iter()
                .filter(|s| x(s) > 0.0 && s.errors.rmse > 0.0)
                .map(|s| (x(s), s.errors.rmse))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            // Ideal slope −1/2 through the first point, dashed in the variant's colour.
            if let (Some(&(x0, y0)), Some(&(x1, _))) = (pts.first(), pts.last()) {
                let steps = 24;
                let ideal: Vec<(f64, f64)> = (0..=steps)
                    .map(|k| {
                        let xk = x0 * (x1 / x0).powf(k as f64 / steps as f64);
                        (xk, y0 * (xk / x0).powf(-0.5))
                    })
                    .collect();
                chart.draw_series(DashedLineSeries::new(
                    ideal,
                    4,
                    4,
                    colour.mix(0.45).stroke_width(1),
                ))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// One log-log panel: x label, y label, and named series of (x, y) points.
pub type Panel = (String, String, Vec<(String, Vec<(f64, f64)>)>);

/// Log-log panels side by side.
pub fn panels(path: &Path, title: &str, panels: &[Panel]) -> Result<(), WriteError> {
    register_font();
    let (w, h) = (420 * panels.len().max(1) as u32, 400u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let err = |e: Box<dyn std::error::Error>| WriteError {
        path: path.to_path_buf(),
        message: format!("cannot draw the plot: {e}"),
    };
    draw_panels(&mut buf, (w, h), title, panels).map_err(err)?;
    write_rgb8(path, w, h, &buf)
}

fn draw_panels(buf: &mut [u8], size: (u32, u32), title: &str, panels: &[Panel]) -> DrawResult {
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (area, (xl, yl, series)) in areas.iter().zip(panels) {
        let pts = || series.iter().flat_map(|(_, p)| p.iter());
        let xr = log_range(pts().map(|p| p.0));
        let yr = log_range(pts().map(|p| p.1));
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(xr.log_scale(), yr.log_scale())?;
        chart
            .configure_mesh()
            .x_desc(xl.as_str())
            .y_desc(yl.as_str())
            .label_style(("sans-serif", 13))
            .draw()?;
        for (i, (name, p)) in series.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(p.iter().copied(), colour.stroke_width(2)))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart.draw_series(p.iter().map(|&q| Circle::new(q, 3, colour.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// An absolute-error map as a false-colour PNG; `scale` maps to full red.
pub fn error_map(
    path: &Path,
    width: u32,
    height: u32,
    err: &[f32],
    scale: f32,
) -> Result<(), WriteError> {
    let bytes: Vec<u8> = err
        .iter()
        .flat_map(|&e| {
            let c = snell_colormap::heat(e / scale.max(f32::MIN_POSITIVE));
            [c.r, c.g, c.b].map(|v| (v * 255.0 + 0.5) as u8)
        })
        .collect();
    write_rgb8(path, width, height, &bytes)
}
