//! glTF's own material: the factors as the file gives them, the textures
//! they are multiplied by, and how alpha cuts the surface.

use super::texture::TextureRef;
use glam::Vec3;
use snell_plugin::abi::GltfMaterialC;

/// `alphaMode`: how the base colour's alpha cuts the surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// alpha is ignored
    Opaque,
    /// the surface is absent where alpha < cutoff
    Mask(f32),
    /// the surface is present with probability alpha (stochastic
    /// transparency: a path tracer's unbiased form of blending)
    Blend,
}

/// A glTF material as the `gltf-pbr` plugin and the host's texture lookups see it.
#[derive(Clone, Debug, PartialEq)]
pub struct Pbr {
    /// the factors (base colour, metallic, roughness, ior, transmission, specular, thin)
    pub factors: GltfMaterialC,
    /// `baseColorFactor`'s alpha
    pub alpha: f32,
    /// `alphaMode` and `alphaCutoff`
    pub alpha_mode: AlphaMode,
    /// `baseColorTexture` (sRGB; alpha in its fourth channel)
    pub base_color: Option<TextureRef>,
    /// `metallicRoughnessTexture` (linear: G roughness, B metallic)
    pub metallic_roughness: Option<TextureRef>,
    /// `normalTexture` and its `scale`
    pub normal: Option<(TextureRef, f32)>,
    /// `emissiveTexture` (sRGB)
    pub emissive: Option<TextureRef>,
    /// `emissiveFactor` × `KHR_materials_emissive_strength`
    pub emissive_factor: Vec3,
    /// `KHR_materials_transmission` `transmissionTexture` (linear, R)
    pub transmission: Option<TextureRef>,
}

impl Pbr {
    /// True if anything varies over the surface (a texture or alpha).
    pub fn varies(&self) -> bool {
        self.textures_the_brdf()
            || self.normal.is_some()
            || self.emissive.is_some()
            || self.alpha_mode != AlphaMode::Opaque
    }

    /// True if a texture varies what the surface emits (such an emitter is
    /// not a light: light sampling could not say what it sends).
    pub fn varies_emission(&self) -> bool {
        self.emissive.is_some()
    }

    /// True if a texture feeds the BRDF itself (base colour,
    /// metallic-roughness, transmission), not only the host's normals,
    /// emission or alpha.
    pub fn textures_the_brdf(&self) -> bool {
        self.base_color.is_some()
            || self.metallic_roughness.is_some()
            || self.transmission.is_some()
    }
}
