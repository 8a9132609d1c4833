//! The scene as the renderer sees it: primitives in BVH order with their
//! surfaces (BRDF plugin instances or emitters), normals and lights.

use super::lights::{Light, Lights};
use crate::accel::{Accel, Quality};
use crate::geometry::{Cylinder, Prim, offset_at, triangle};
use crate::plugin::{BrdfInstance, OwnedParams, Plugin, PluginError};
use crate::scene::{Geometry, Scene};
use glam::Vec3;
use snell_plugin::abi::{BsdfRef, HitC};
use snell_plugin::{Lobes, Rgb, V3};

/// Per-primitive data, in BVH order.
#[derive(Clone, Copy, Debug)]
pub struct PrimAttr {
    /// index into `World::surfaces`
    pub surface: u32,
    /// light index or `u32::MAX`
    pub light: u32,
    /// index into `World::vertex_normals` or `u32::MAX`
    pub normals: u32,
}

/// A surface ready for shading.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceRt {
    /// the BRDF (null table for emitters)
    pub bsdf: BsdfRef,
    /// emitted radiance
    pub le: Rgb,
    /// Beer's-law transmittance per unit distance inside
    pub attenuation: Rgb,
    /// emits from both sides, not only the front
    pub two_sided: bool,
}

/// Everything the render callbacks read; immutable during a render.
pub struct World {
    /// BVH and primitives
    pub accel: Accel,
    /// per-primitive attributes, in BVH order
    pub attrs: Vec<PrimAttr>,
    /// smooth-shading normals of triangles that have them
    pub vertex_normals: Vec<[Vec3; 3]>,
    /// surfaces
    pub surfaces: Vec<SurfaceRt>,
    /// lights
    pub lights: Lights,
    /// diagonal of the scene bounds (scales ray offsets)
    pub extent: f32,
    _brdfs: Vec<BrdfInstance>,
}

// SAFETY: the raw pointers inside `surfaces` point to BRDF instances owned by
// `_brdfs` (immutable, Send + Sync) and static tables in loaded libraries.
unsafe impl Send for World {}
// SAFETY: as above.
unsafe impl Sync for World {}

/// Counts describing what a world holds.
#[derive(Clone, Copy, Debug, Default)]
pub struct WorldSummary {
    /// triangles
    pub triangles: usize,
    /// spheres, boxes, cylinders
    pub analytic: usize,
    /// emitting primitives
    pub lights: usize,
    /// reflective materials
    pub materials: usize,
    /// materials with glossy or specular lobes
    pub glossy: usize,
    /// materials that transmit
    pub transmissive: usize,
    /// transmissive materials that absorb inside (Beer's law)
    pub absorbing: usize,
    /// lights by shape: spheres, boxes, cylinders, triangles
    pub light_shapes: [usize; 4],
    /// lit by an environment
    pub environment: bool,
}

impl WorldSummary {
    /// What the scene uses, for the log: the features a render pays for.
    pub fn features(&self) -> String {
        let mut f = Vec::new();
        f.push(if self.glossy == 0 {
            "diffuse only".to_string()
        } else {
            format!("{} glossy/specular materials", self.glossy)
        });
        f.push(if self.transmissive == 0 {
            "no transmission".into()
        } else {
            format!("{} transmissive", self.transmissive)
        });
        f.push(if self.absorbing == 0 {
            "no media".into()
        } else {
            format!("{} absorbing media", self.absorbing)
        });
        let mut kinds: Vec<String> = ["sphere", "box", "cylinder", "triangle"]
            .iter()
            .zip(self.light_shapes)
            .filter(|(_, n)| *n > 0)
            .map(|(k, n)| format!("{n} {k}"))
            .collect();
        if self.environment {
            kinds.push("environment".into());
        }
        f.push(if kinds.is_empty() {
            "no lights".into()
        } else {
            format!("lights: {}", kinds.join(", "))
        });
        f.join("; ")
    }
}

fn v3(v: Vec3) -> V3 {
    V3::new(v.x, v.y, v.z)
}

impl World {
    /// Builds the world: BRDF instances for each material (with the plugin
    /// and options `brdf` gives for surface index `i`), the BVH, the lights.
    /// An error names the surface it came from.
    pub fn build<'p>(
        scene: &Scene,
        brdf: &dyn Fn(usize) -> Option<(&'p Plugin, &'p OwnedParams)>,
        quality: Quality,
    ) -> Result<World, (usize, PluginError)> {
        let mut brdfs = Vec::new();
        let mut surfaces = Vec::with_capacity(scene.surfaces.len());
        for (i, s) in scene.surfaces.iter().enumerate() {
            let le = s.emission().unwrap_or(Vec3::ZERO);
            let le = Rgb::new(le.x, le.y, le.z);
            surfaces.push(match s.material() {
                Some(m) => {
                    let (plugin, params) = brdf(i).expect(
                        "World::build: the scene has materials but no BRDF plugin was given",
                    );
                    let inst = plugin.create_brdf(m, params).map_err(|e| (i, e))?;
                    let bsdf = BsdfRef {
                        table: inst.table,
                        inst: inst.inst,
                        lobes: inst.lobes,
                    };
                    brdfs.push(inst);
                    SurfaceRt {
                        bsdf,
                        le,
                        attenuation: m.attenuation,
                        two_sided: s.two_sided(),
                    }
                }
                None => SurfaceRt {
                    bsdf: BsdfRef {
                        table: std::ptr::null(),
                        inst: std::ptr::null(),
                        lobes: 0,
                    },
                    le,
                    attenuation: Rgb::WHITE,
                    two_sided: s.two_sided(),
                },
            });
        }
        let mut prims = Vec::with_capacity(scene.shapes.len());
        let mut cylinders = Vec::new();
        let mut vertex_normals = Vec::new();
        let mut attrs_in = Vec::with_capacity(scene.shapes.len());
        for shape in &scene.shapes {
            let mut normals = u32::MAX;
            prims.push(match shape.geometry {
                Geometry::Sphere { center, radius } => Prim::Sphere { center, radius },
                Geometry::Cuboid { min, max } => Prim::Cuboid { min, max },
                Geometry::Cylinder { base, axis, radius } => {
                    cylinders.push(Cylinder::new(base, axis, radius));
                    Prim::Cylinder((cylinders.len() - 1) as u32)
                }
                Geometry::Triangle { p, n } => {
                    if let Some(n) = n {
                        vertex_normals.push(n);
                        normals = (vertex_normals.len() - 1) as u32;
                    }
                    Prim::Triangle(p)
                }
            });
            attrs_in.push(PrimAttr {
                surface: shape.surface,
                light: u32::MAX,
                normals,
            });
        }
        let (lo, hi) = scene.bounds();
        let extent = (hi - lo).length();
        let mut accel = Accel::build(prims, cylinders, quality);
        let order = std::mem::take(&mut accel.order);
        let mut attrs: Vec<PrimAttr> = order.iter().map(|&i| attrs_in[i as usize]).collect();
        let mut lights = Vec::new();
        for (i, a) in attrs.iter_mut().enumerate() {
            if let Some(le) = scene.surfaces[a.surface as usize].emission() {
                a.light = lights.len() as u32;
                lights.push(Light {
                    prim: i as u32,
                    le,
                    two_sided: scene.surfaces[a.surface as usize].two_sided(),
                    area: accel.prims[i].area(&accel.cylinders),
                });
            }
        }
        Ok(World {
            accel,
            attrs,
            vertex_normals,
            surfaces,
            lights: Lights::new(lights),
            extent,
            _brdfs: brdfs,
        })
    }

    /// Lights the scene with `env` besides its own lights.
    pub fn set_environment(&mut self, env: super::environment::Environment) {
        let lights = std::mem::take(&mut self.lights);
        self.lights = lights.with_environment(env, 0.5 * self.extent);
    }

    /// Bytes held by geometry, BVH and shading data (not the BRDF instances).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of_val;
        self.accel.bytes()
            + size_of_val(self.attrs.as_slice())
            + size_of_val(self.vertex_normals.as_slice())
            + size_of_val(self.surfaces.as_slice())
            + self.lights.bytes()
    }

    /// What the world holds.
    pub fn summary(&self) -> WorldSummary {
        let triangles = self
            .accel
            .prims
            .iter()
            .filter(|p| matches!(p, Prim::Triangle(_)))
            .count();
        let with_brdf = || self.surfaces.iter().filter(|s| !s.bsdf.table.is_null());
        let has = |bits: u32| with_brdf().filter(|s| s.bsdf.lobes & bits != 0).count();
        let mut light_shapes = [0; 4];
        for l in &self.lights.lights {
            let k = match self.accel.prims[l.prim as usize] {
                Prim::Sphere { .. } => 0,
                Prim::Cuboid { .. } => 1,
                Prim::Cylinder(_) => 2,
                Prim::Triangle(_) => 3,
            };
            light_shapes[k] += 1;
        }
        WorldSummary {
            triangles,
            analytic: self.accel.prims.len() - triangles,
            lights: self.lights.lights.len(),
            materials: with_brdf().count(),
            glossy: has(Lobes::GLOSSY | Lobes::SPECULAR),
            transmissive: has(Lobes::TRANSMISSION),
            absorbing: with_brdf()
                .filter(|s| s.bsdf.lobes & Lobes::TRANSMISSION != 0 && s.attenuation != Rgb::WHITE)
                .count(),
            light_shapes,
            environment: self.lights.environment().is_some(),
        }
    }

    /// The full hit record for primitive `prim` hit at `t` along `(o, d)`.
    #[inline]
    pub fn hit_record(&self, prim: u32, h: crate::geometry::PrimHit, o: Vec3, d: Vec3) -> HitC {
        let shape = &self.accel.prims[prim as usize];
        let attr = &self.attrs[prim as usize];
        let p = match shape {
            Prim::Triangle(v) => triangle::point(v, h.uv),
            _ => o + d * h.t,
        };
        let ng = shape.normal(p, &self.accel.cylinders);
        let ns = if attr.normals != u32::MAX {
            let n = &self.vertex_normals[attr.normals as usize];
            let (b1, b2) = h.uv;
            let s = (n[0] * (1.0 - b1 - b2) + n[1] * b1 + n[2] * b2).normalize_or_zero();
            // Shading normals on the other side of the face are mesh errors; keep the face's side.
            if s.dot(ng) > 0.0 { s } else { ng }
        } else {
            ng
        };
        let surface = &self.surfaces[attr.surface as usize];
        // A one-sided emitter is dark from behind (a ray along its normal).
        let le = if surface.two_sided || d.dot(ng) < 0.0 {
            surface.le
        } else {
            Rgb::BLACK
        };
        HitC {
            t: h.t,
            p: v3(p),
            ng: v3(ng),
            ns: v3(ns),
            offset: offset_at(p, self.extent),
            le,
            attenuation: surface.attenuation,
            light: attr.light,
            prim,
            bsdf: surface.bsdf,
        }
    }
}
