//! Display transforms: exposure, an operator, then the sRGB curve.

/// A tone-mapping operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Operator {
    /// clamp to [0, 1]
    Linear,
    /// `x / (1 + x)` per channel (Reinhard et al. 2002, simple form)
    Reinhard,
    /// Narkowicz's 2015 fit of the ACES filmic curve
    #[default]
    Aces,
}

impl std::fmt::Display for Operator {
    /// The name a pipeline writes (`aces`), not the Rust variant.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Operator::Linear => "linear",
            Operator::Reinhard => "reinhard",
            Operator::Aces => "aces",
        })
    }
}

/// Operator and exposure (in stops).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToneMap {
    /// operator
    pub operator: Operator,
    /// exposure in stops: radiance is scaled by 2^exposure first
    pub exposure: f32,
}

/// The sRGB opto-electronic transfer function (IEC 61966-2-1).
#[inline]
pub fn srgb_encode(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

impl ToneMap {
    /// Maps linear radiance to display-referred [0, 1] (before the sRGB curve).
    #[inline]
    pub fn apply(&self, x: f32) -> f32 {
        let x = (x * self.exposure.exp2()).max(0.0);
        let y = match self.operator {
            Operator::Linear => x,
            Operator::Reinhard => x / (1.0 + x),
            Operator::Aces => (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14),
        };
        if y.is_nan() { 0.0 } else { y.clamp(0.0, 1.0) }
    }

    /// 8-bit sRGB pixels from linear RGB.
    pub fn to_srgb8(&self, rgb: &[[f32; 3]]) -> Vec<u8> {
        rgb.iter()
            .flat_map(|p| p.map(|c| (srgb_encode(self.apply(c)) * 255.0 + 0.5) as u8))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn operators_are_monotone_and_bounded() {
        for op in [Operator::Linear, Operator::Reinhard, Operator::Aces] {
            let t = ToneMap {
                operator: op,
                exposure: 0.0,
            };
            let mut last = -1.0;
            for i in 0..1000 {
                let y = t.apply(i as f32 * 0.01);
                assert!((0.0..=1.0).contains(&y));
                assert!(y >= last);
                last = y;
            }
            assert_eq!(t.apply(f32::NAN), 0.0);
            assert_eq!(t.apply(-1.0), 0.0);
        }
        let lin = ToneMap {
            operator: Operator::Linear,
            exposure: 1.0,
        };
        assert_eq!(lin.apply(0.25), 0.5);
        assert!((srgb_encode(0.5) - 0.735_357).abs() < 1e-5);
        assert_eq!(lin.to_srgb8(&[[0.0, 0.5, 1.0]]), vec![0, 255, 255]);
    }
}
