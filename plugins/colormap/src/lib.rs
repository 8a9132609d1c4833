//! The false-colour ramp shared by heat maps: the BVH-cost AOV and the
//! error maps of `snell converge`.

#![warn(missing_docs)]

use snell_plugin::Rgb;

/// Black, blue, green, yellow, red at `x` = 0, ¼, ½, ¾, 1 (clamped; NaN is black).
pub fn heat(x: f32) -> Rgb {
    const STOPS: [(f32, f32, f32); 5] = [
        (0.0, 0.0, 0.0),
        (0.0, 0.1, 0.9),
        (0.0, 0.8, 0.2),
        (0.95, 0.9, 0.0),
        (1.0, 0.0, 0.0),
    ];
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) } * (STOPS.len() - 1) as f32;
    let i = (x as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    Rgb::new(
        a.0 + (b.0 - a.0) * f,
        a.1 + (b.1 - a.1) * f,
        a.2 + (b.2 - a.2) * f,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_runs_black_to_red() {
        assert_eq!(heat(0.0), Rgb::BLACK);
        assert_eq!(heat(1.0), Rgb::new(1.0, 0.0, 0.0));
        assert_eq!(heat(7.0), heat(1.0));
        assert_eq!(heat(f32::NAN), Rgb::BLACK);
        assert!(heat(0.5).g > 0.5);
    }
}
