//! Surfaces whose glTF material varies over them: the textures read at a
//! hit, bound into the BRDF plugin's instance (ABI v1.4 `bind`), the normal
//! map bending the shading normal, the emissive texture, and alpha cut-outs.
//!
//! A bound instance is plain data the plugin writes into host memory: a
//! ring of [`SLOTS`] per thread, so that it lives on for the next
//! `SLOTS − 1` textured hits of that thread (the ABI's promise: 63 `trace`
//! calls) and costs no allocation.

use crate::scene::pbr::{AlphaMode, Pbr};
use crate::scene::texture::{Texture, TextureRef};
use glam::{Vec2, Vec3};
use snell_plugin::Rgb;
use snell_plugin::abi::{BrdfTableGltf, BsdfRef, STATUS_OK, TexelC};
use std::cell::{Cell, UnsafeCell};
use std::ffi::c_void;

/// Bound instances kept per thread.
pub const SLOTS: usize = 64;
/// Bytes a bound instance may take.
pub const SLOT_BYTES: usize = 256;

#[derive(Clone, Copy)]
#[repr(C, align(16))]
struct Slot([u8; SLOT_BYTES]);

thread_local! {
    static RING: (Cell<usize>, UnsafeCell<[Slot; SLOTS]>) =
        const { (Cell::new(0), UnsafeCell::new([Slot([0; SLOT_BYTES]); SLOTS])) };
}

/// What a hit on a textured surface looks like.
#[derive(Clone, Copy, Debug)]
pub struct Shaded {
    /// the BRDF with the texture values bound in
    pub bsdf: BsdfRef,
    /// emitted radiance, if an emissive texture sets it
    pub le: Option<Rgb>,
    /// the shading normal, bent by the normal map
    pub ns: Vec3,
}

/// The varying part of one surface's material.
#[derive(Clone)]
pub struct Textured {
    bind: Option<&'static BrdfTableGltf>,
    pbr: Pbr,
}

// SAFETY: the table is static data in a library that is never unloaded.
unsafe impl Send for Textured {}
// SAFETY: as above.
unsafe impl Sync for Textured {}

impl Textured {
    /// The varying part of `pbr`, if anything varies; `gltf` is the
    /// surface's plugin's glTF table, if it has one (else the BRDF keeps
    /// its factors and only normals, emission and alpha vary).
    pub fn new(pbr: &Pbr, gltf: Option<&'static BrdfTableGltf>) -> Option<Textured> {
        if !pbr.varies() {
            return None;
        }
        let fits = |g: &&BrdfTableGltf| {
            g.instance_size as usize <= SLOT_BYTES && g.instance_align as usize <= 16
        };
        let reads = pbr.base_color.is_some()
            || pbr.metallic_roughness.is_some()
            || pbr.transmission.is_some();
        Some(Textured {
            bind: gltf.filter(fits).filter(|_| reads),
            pbr: pbr.clone(),
        })
    }

    /// True if alpha cuts the surface.
    pub fn cuts(&self) -> bool {
        self.pbr.alpha_mode != AlphaMode::Opaque
    }

    /// True if the emitted radiance varies over the surface.
    pub fn varies_emission(&self) -> bool {
        self.pbr.varies_emission()
    }

    /// True if the plugin does not read textures it would need.
    pub fn ignores_textures(&self) -> bool {
        self.bind.is_none() && self.pbr.textures_the_brdf()
    }

    /// Alpha at `uv`: the factor times the base colour texture's alpha.
    fn alpha(&self, textures: &[Texture], uv: Vec2) -> f32 {
        let a = self.pbr.alpha;
        match &self.pbr.base_color {
            Some(t) => a * t.sample(textures, uv).w,
            None => a,
        }
    }

    /// True if the surface is absent at `uv` (for a blend, if `u` ≥ alpha).
    pub fn cut_away(&self, textures: &[Texture], uv: Vec2, u: f32) -> bool {
        match self.pbr.alpha_mode {
            AlphaMode::Opaque => false,
            AlphaMode::Mask(cutoff) => self.alpha(textures, uv) < cutoff,
            AlphaMode::Blend => u >= self.alpha(textures, uv),
        }
    }

    /// The material at a hit: `uv` its texture coordinate, `tangents` the
    /// surface's ∂p/∂u and ∂p/∂v, `ng`/`ns` its normals, `bsdf` the
    /// surface's own instance.
    pub fn shade(
        &self,
        textures: &[Texture],
        uv: Vec2,
        tangents: Option<(Vec3, Vec3)>,
        ng: Vec3,
        ns: Vec3,
        bsdf: &BsdfRef,
    ) -> Shaded {
        let p = &self.pbr;
        let read = |t: &Option<TextureRef>| t.as_ref().map(|t| t.sample(textures, uv));
        let mut out = Shaded {
            bsdf: *bsdf,
            le: None,
            ns,
        };
        if let Some(e) = read(&p.emissive) {
            let le = p.emissive_factor * e.truncate();
            out.le = Some(Rgb::new(le.x, le.y, le.z));
        }
        if let (Some((t, scale)), Some((dpdu, dpdv))) = (&p.normal, tangents) {
            out.ns = normal_mapped(
                t.sample(textures, uv).truncate(),
                *scale,
                dpdu,
                dpdv,
                ng,
                ns,
            );
        }
        if let Some(g) = self.bind {
            let mut texel = TexelC::ONE;
            if let Some(c) = read(&p.base_color) {
                texel.base_color = Rgb::new(c.x, c.y, c.z);
            }
            if let Some(mr) = read(&p.metallic_roughness) {
                texel.roughness = mr.y;
                texel.metallic = mr.z;
            }
            if let Some(t) = read(&p.transmission) {
                texel.transmission = t.x;
            }
            if let Some(inst) = bind(g, bsdf.inst, &texel) {
                out.bsdf.inst = inst;
            }
        }
        out
    }
}

/// Writes `inst` bound to `texel` into this thread's next slot.
fn bind(g: &BrdfTableGltf, inst: *const c_void, texel: &TexelC) -> Option<*const c_void> {
    RING.with(|(next, ring)| {
        let i = next.get();
        next.set((i + 1) % SLOTS);
        // SAFETY: the ring is this thread's; slot i was handed out SLOTS
        // binds ago, past the lifetime the ABI promises for it.
        let slot = unsafe { (*ring.get()).as_mut_ptr().add(i) } as *mut c_void;
        ((g.bind)(inst, texel, slot) == STATUS_OK).then_some(slot as *const c_void)
    })
}

/// glTF's tangent-space normal map: `n = (2 rgb − 1)·(scale, scale, 1)` in
/// the frame (T, B, N) with T along ∂p/∂u and B along −∂p/∂v (the texture's
/// +Y is up, while v runs down the image), orthonormalised around `ns`. The
/// result stays on the face's side of `ng`.
fn normal_mapped(rgb: Vec3, scale: f32, dpdu: Vec3, dpdv: Vec3, ng: Vec3, ns: Vec3) -> Vec3 {
    let m = rgb * 2.0 - Vec3::ONE;
    let m = Vec3::new(m.x * scale, m.y * scale, m.z);
    let t = (dpdu - ns * ns.dot(dpdu)).normalize_or_zero();
    if t == Vec3::ZERO {
        return ns;
    }
    let mut b = ns.cross(t);
    if b.dot(dpdv) > 0.0 {
        b = -b;
    }
    let n = (t * m.x + b * m.y + ns * m.z).normalize_or_zero();
    if n.dot(ng) > 0.0 { n } else { ns }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_normal_map_leaves_the_normal_and_a_tilted_one_tilts_along_u() {
        let (dpdu, dpdv) = (Vec3::X, -Vec3::Y);
        let n = normal_mapped(Vec3::new(0.5, 0.5, 1.0), 1.0, dpdu, dpdv, Vec3::Z, Vec3::Z);
        assert!((n - Vec3::Z).length() < 1e-6);
        // +X in the texture tilts towards ∂p/∂u, +Y towards −∂p/∂v.
        let n = normal_mapped(Vec3::new(1.0, 0.5, 0.75), 1.0, dpdu, dpdv, Vec3::Z, Vec3::Z);
        assert!(n.x > 0.85 && n.y.abs() < 1e-6 && n.z > 0.4, "{n}");
        let n = normal_mapped(Vec3::new(0.5, 1.0, 0.75), 1.0, dpdu, dpdv, Vec3::Z, Vec3::Z);
        assert!(n.y > 0.85, "{n}");
        // A map pointing below the face keeps the interpolated normal.
        let n = normal_mapped(Vec3::new(1.0, 0.5, 0.5), 1.0, dpdu, dpdv, Vec3::Z, Vec3::Z);
        assert_eq!(n, Vec3::Z);
    }
}
