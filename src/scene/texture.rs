//! Image textures as glTF uses them: 8-bit RGBA texels, a wrap mode per
//! axis, a UV transform (`KHR_texture_transform`), bilinear filtering.
//!
//! Conventions (glTF 2.0): UV (0, 0) is the image's top-left corner, u runs
//! right and v down; texel centres sit at half-integers. Colour textures
//! (base colour, emissive) are sRGB-encoded and decoded per texel before
//! filtering; data textures (metallic-roughness, normal, transmission) are
//! linear.

use glam::{Vec2, Vec4};

/// How a texture coordinate outside [0, 1) is brought back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    /// `GL_REPEAT`
    Repeat,
    /// `GL_MIRRORED_REPEAT`
    Mirror,
    /// `GL_CLAMP_TO_EDGE`
    Clamp,
}

impl Wrap {
    /// The texel index for integer coordinate `i` on an axis of `n` texels.
    #[inline]
    fn index(self, i: i64, n: u32) -> u32 {
        let n = n as i64;
        (match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::Clamp => i.clamp(0, n - 1),
            Wrap::Mirror => {
                let k = i.rem_euclid(2 * n);
                if k < n { k } else { 2 * n - 1 - k }
            }
        }) as u32
    }
}

/// A decoded image: `width × height` RGBA texels, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// texels across
    pub width: u32,
    /// texels down
    pub height: u32,
    /// row-major RGBA
    pub texels: Vec<[u8; 4]>,
}

/// sRGB-encoded byte to linear, exactly (IEC 61966-2-1).
fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The 256 linear values of sRGB bytes, computed once.
fn srgb_table() -> &'static [f32; 256] {
    static TABLE: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| srgb_to_linear(i as u8)))
}

/// One use of a texture by a material: which image, which UV set, the
/// wrap modes and the UV transform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// index into `Scene::textures`
    pub texture: u32,
    /// `TEXCOORD_n` (snell reads sets 0 and 1)
    pub texcoord: u32,
    /// wrap along u and v
    pub wrap: [Wrap; 2],
    /// `uv' = m · uv + offset` (`KHR_texture_transform`: scale, rotation, offset)
    pub m: [Vec2; 2],
    /// added after `m`
    pub offset: Vec2,
    /// colour data (sRGB-decoded) rather than linear data
    pub srgb: bool,
}

impl TextureRef {
    /// A reference to `texture` with UV set 0, no transform.
    pub fn new(texture: u32, wrap: [Wrap; 2], srgb: bool) -> TextureRef {
        TextureRef {
            texture,
            texcoord: 0,
            wrap,
            m: [Vec2::X, Vec2::Y],
            offset: Vec2::ZERO,
            srgb,
        }
    }

    /// Applies `KHR_texture_transform`: `T · R · S`, where R turns (1, 0)
    /// to (cos r, −sin r), the sense the extension's worked example (the
    /// lower-left quadrant, turned 90° clockwise) needs.
    pub fn with_transform(mut self, offset: Vec2, rotation: f32, scale: Vec2) -> TextureRef {
        let (s, c) = rotation.sin_cos();
        self.m = [Vec2::new(c, -s) * scale.x, Vec2::new(s, c) * scale.y];
        self.offset = offset;
        self
    }

    /// The transformed coordinate of `uv`.
    #[inline]
    pub fn uv(&self, uv: Vec2) -> Vec2 {
        self.m[0] * uv.x + self.m[1] * uv.y + self.offset
    }

    /// The bilinearly filtered value at `uv` (before the transform is
    /// applied: this applies it), linear RGBA; alpha is always linear.
    pub fn sample(&self, textures: &[Texture], uv: Vec2) -> Vec4 {
        let t = &textures[self.texture as usize];
        let st = self.uv(uv);
        let x = st.x * t.width as f32 - 0.5;
        let y = st.y * t.height as f32 - 0.5;
        if !(x.is_finite() && y.is_finite()) {
            return Vec4::ZERO;
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let table = srgb_table();
        let texel = |i: i64, j: i64| {
            let (i, j) = (
                self.wrap[0].index(i, t.width),
                self.wrap[1].index(j, t.height),
            );
            let [r, g, b, a] = t.texels[(j * t.width + i) as usize];
            if self.srgb {
                Vec4::new(
                    table[r as usize],
                    table[g as usize],
                    table[b as usize],
                    a as f32 / 255.0,
                )
            } else {
                Vec4::new(r as f32, g as f32, b as f32, a as f32) / 255.0
            }
        };
        let top = texel(x0, y0).lerp(texel(x0 + 1, y0), fx);
        let bottom = texel(x0, y0 + 1).lerp(texel(x0 + 1, y0 + 1), fx);
        top.lerp(bottom, fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Vec<Texture> {
        // 2×2: black, white / white, black (sRGB 255 = linear 1).
        vec![Texture {
            width: 2,
            height: 2,
            texels: vec![
                [0, 0, 0, 255],
                [255, 255, 255, 255],
                [255, 255, 255, 0],
                [0, 0, 0, 0],
            ],
        }]
    }

    #[test]
    fn texel_centres_return_their_texel_and_midpoints_the_mean() {
        let t = checker();
        let r = TextureRef::new(0, [Wrap::Clamp; 2], true);
        assert_eq!(
            r.sample(&t, Vec2::new(0.25, 0.25)),
            Vec4::new(0.0, 0.0, 0.0, 1.0)
        );
        assert_eq!(r.sample(&t, Vec2::new(0.75, 0.25)), Vec4::ONE);
        let mid = r.sample(&t, Vec2::new(0.5, 0.25));
        assert!((mid.x - 0.5).abs() < 1e-6, "{mid}");
        // Clamped edges keep the edge texel.
        assert_eq!(r.sample(&t, Vec2::new(-3.0, 0.25)).x, 0.0);
    }

    #[test]
    fn wrap_modes_repeat_mirror_and_clamp() {
        assert_eq!(Wrap::Repeat.index(-1, 4), 3);
        assert_eq!(Wrap::Repeat.index(5, 4), 1);
        assert_eq!(Wrap::Mirror.index(4, 4), 3);
        assert_eq!(Wrap::Mirror.index(-1, 4), 0);
        assert_eq!(Wrap::Clamp.index(9, 4), 3);
    }

    #[test]
    fn srgb_is_decoded_before_filtering() {
        assert!((srgb_to_linear(188) - 0.5029).abs() < 1e-3);
        let t = vec![Texture {
            width: 1,
            height: 1,
            texels: vec![[188, 188, 188, 255]],
        }];
        let lin = TextureRef::new(0, [Wrap::Repeat; 2], false).sample(&t, Vec2::splat(0.5));
        let srgb = TextureRef::new(0, [Wrap::Repeat; 2], true).sample(&t, Vec2::splat(0.5));
        assert!((lin.x - 188.0 / 255.0).abs() < 1e-6);
        assert!((srgb.x - 0.5029).abs() < 1e-3);
    }

    #[test]
    fn texture_transform_scales_rotates_and_offsets() {
        // A quarter turn: KHR_texture_transform's example maps (1, 0) to (0, −1).
        let r = TextureRef::new(0, [Wrap::Repeat; 2], false).with_transform(
            Vec2::new(0.5, 0.0),
            std::f32::consts::FRAC_PI_2,
            Vec2::new(2.0, 1.0),
        );
        let p = r.uv(Vec2::new(1.0, 0.0));
        assert!((p - Vec2::new(0.5, -2.0)).length() < 1e-6, "{p}");
    }
}
