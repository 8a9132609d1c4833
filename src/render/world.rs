//! The scene as the renderer sees it: primitives in BVH order with their
//! surfaces (BRDF plugin instances or emitters), normals and lights.

use super::lights::{Light, Lights};
use super::textured::Textured;
use crate::accel::{Accel, Quality};
use crate::geometry::{Cylinder, Prim, offset_at, triangle};
use crate::plugin::{BrdfInstance, OwnedParams, Plugin, PluginError};
use crate::scene::texture::Texture;
use crate::scene::{Geometry, Scene};
use glam::{Vec2, Vec3};
use snell_plugin::abi::{BsdfRef, HitC};
use snell_plugin::brdf::BrdfBatchHandle;
use snell_plugin::{Lobes, Rgb, V3};

/// Per-primitive data, in BVH order.
#[derive(Clone, Copy, Debug)]
pub struct PrimAttr {
    /// index into `World::surfaces`
    pub surface: u32,
    /// light index or `u32::MAX`
    pub light: u32,
    /// index into `World::vertex_normals` (and `World::uvs`, where the
    /// scene has textures) or `u32::MAX`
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
    /// index into `World::textured` or `u32::MAX`: what varies over it
    pub textured: u32,
    /// Kd, where the BRDF is the shipped `diffuse` plugin's (made from the
    /// material alone): the kernel shades such a surface itself
    pub lambert: Option<Rgb>,
    /// index into `World::batches` of the BRDF's plugin (`u32::MAX` for emitters)
    pub batch: u32,
}

/// How the host's path kernel shades this scene (`render/kernel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shading {
    /// every surface with a BRDF has the shipped `diffuse` one: Lambert in
    /// the kernel, and nothing else compiled in
    Lambert,
    /// other BRDFs too, through their plugins' batch entries
    Plugins,
}

/// Everything the render callbacks read; immutable during a render.
pub struct World {
    /// BVH and primitives
    pub accel: Accel,
    /// per-primitive attributes, in BVH order
    pub attrs: Vec<PrimAttr>,
    /// smooth-shading normals of triangles that have them
    pub vertex_normals: Vec<[Vec3; 3]>,
    /// texture coordinates, beside `vertex_normals` (empty in a scene
    /// without textures; kept out of `PrimAttr`, whose 12 bytes every
    /// primitive pays)
    pub uvs: Vec<[Vec2; 3]>,
    /// surfaces whose material varies over them (textures, alpha)
    pub textured: Vec<Textured>,
    /// the images those read
    pub textures: Vec<Texture>,
    /// some surface is cut by its alpha: rays look past the cut-out parts
    pub alpha_cut: bool,
    /// surfaces
    pub surfaces: Vec<SurfaceRt>,
    /// lights
    pub lights: Lights,
    /// diagonal of the scene bounds (scales ray offsets)
    pub extent: f32,
    /// the batch entries of each BRDF plugin the surfaces use (ABI v1.6)
    pub batches: Vec<BrdfBatchHandle>,
    /// how the path kernel shades this scene
    pub shading: Shading,
    _brdfs: Vec<BrdfInstance>,
}

// SAFETY: the raw pointers inside `surfaces` and `textured` point to BRDF
// instances owned by `_brdfs` (immutable, Send + Sync) and static tables in
// loaded libraries; those in `batches` to static tables too (a library's,
// or the host's adapter).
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
        let tree = if self.light_shapes.iter().sum::<usize>() > 1 {
            ", chosen by a light tree"
        } else {
            ""
        };
        f.push(if kinds.is_empty() {
            "no lights".into()
        } else {
            format!("lights: {}{tree}", kinds.join(", "))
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
        let mut batches = Vec::new();
        let mut surfaces = Vec::with_capacity(scene.surfaces.len());
        let mut textured = Vec::new();
        for (i, s) in scene.surfaces.iter().enumerate() {
            let le = s.emission().unwrap_or(Vec3::ZERO);
            let le = Rgb::new(le.x, le.y, le.z);
            let pbr = scene.pbr.get(i).and_then(Option::as_ref);
            let mut rt = SurfaceRt {
                bsdf: BsdfRef::NONE,
                le,
                attenuation: Rgb::WHITE,
                two_sided: s.two_sided(),
                textured: u32::MAX,
                lambert: None,
                batch: u32::MAX,
            };
            let mut bind = None;
            if let Some(m) = s.material() {
                let (plugin, params) = brdf(i)
                    .expect("World::build: the scene has materials but no BRDF plugin was given");
                // glTF's own model where the file has it and the plugin speaks it.
                let inst = match pbr.and_then(|g| plugin.create_brdf_gltf(m, &g.factors, params)) {
                    Some(r) => {
                        bind = plugin.gltf_table();
                        r
                    }
                    None => plugin.create_brdf(m, params),
                }
                .map_err(|e| (i, e))?;
                rt.bsdf = BsdfRef {
                    table: inst.table,
                    inst: inst.inst,
                    lobes: inst.lobes,
                };
                // The Kd its `create` takes (it reads nothing else).
                rt.lambert = (bind.is_none() && plugin.is_shipped("diffuse")).then_some(m.kd);
                // A thin wall has no inside to absorb in.
                rt.attenuation = if pbr.is_some_and(|g| g.factors.thin != 0) {
                    Rgb::WHITE
                } else {
                    m.attenuation
                };
                brdfs.push(inst);
                let batch = plugin.brdf_batch();
                rt.batch = match batches
                    .iter()
                    .position(|b: &BrdfBatchHandle| b.table == batch.table)
                {
                    Some(i) => i,
                    None => {
                        batches.push(batch);
                        batches.len() - 1
                    }
                } as u32;
            }
            if let Some(t) = pbr.and_then(|g| Textured::new(g, bind)) {
                textured.push(t);
                rt.textured = (textured.len() - 1) as u32;
            }
            surfaces.push(rt);
        }
        let mut prims = Vec::with_capacity(scene.shapes.len());
        let mut cylinders = Vec::new();
        let mut vertex_normals = Vec::new();
        let mut uvs = Vec::new();
        let textured_scene = !textured.is_empty();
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
                Geometry::Triangle { p, n, uv } => {
                    // Model only what the scene needs: UVs where a texture reads them.
                    let uv = uv.filter(|_| surfaces[shape.surface as usize].textured != u32::MAX);
                    if n.is_some() || uv.is_some() {
                        // A textured triangle without normals shades flat:
                        // its face normal at every vertex.
                        let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
                        vertex_normals.push(n.unwrap_or([face; 3]));
                        if textured_scene {
                            uvs.push(uv.unwrap_or([Vec2::NAN; 3]));
                        }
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
            // An emitter whose texture varies its radiance is not a light: a
            // light sample could not say what it sends. Its hit records carry
            // the texture's emission, which paths that meet it count.
            let varies = surfaces[a.surface as usize].textured != u32::MAX
                && textured[surfaces[a.surface as usize].textured as usize].varies_emission();
            if let Some(le) = scene.surfaces[a.surface as usize].emission()
                && !varies
            {
                a.light = lights.len() as u32;
                lights.push(Light {
                    prim: i as u32,
                    le,
                    two_sided: scene.surfaces[a.surface as usize].two_sided(),
                    area: accel.prims()[i].area(&accel.cylinders),
                });
            }
        }
        let alpha_cut = textured.iter().any(Textured::cuts);
        // Textures and alpha need nothing of the kernel: the hit records
        // and shadow rays it shares with the callbacks bind and cut them.
        let shading = if surfaces
            .iter()
            .all(|s| s.bsdf.table.is_null() || s.lambert.is_some())
        {
            Shading::Lambert
        } else {
            Shading::Plugins
        };
        let lights = Lights::new(lights, &accel);
        Ok(World {
            accel,
            attrs,
            vertex_normals,
            uvs,
            textured,
            textures: scene.textures.clone(),
            alpha_cut,
            surfaces,
            lights,
            extent,
            batches,
            shading,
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
            + size_of_val(self.uvs.as_slice())
            + self
                .textures
                .iter()
                .map(|t| size_of_val(t.texels.as_slice()))
                .sum::<usize>()
            + size_of_val(self.surfaces.as_slice())
            + self.lights.bytes()
    }

    /// What the world holds.
    pub fn summary(&self) -> WorldSummary {
        let triangles = self.accel.stats.triangles;
        let with_brdf = || self.surfaces.iter().filter(|s| !s.bsdf.table.is_null());
        let has = |bits: u32| with_brdf().filter(|s| s.bsdf.lobes & bits != 0).count();
        let mut light_shapes = [0; 4];
        for l in self.lights.lights() {
            let k = match self.accel.prims()[l.prim as usize] {
                Prim::Sphere { .. } => 0,
                Prim::Cuboid { .. } => 1,
                Prim::Cylinder(_) => 2,
                Prim::Triangle(_) => 3,
            };
            light_shapes[k] += 1;
        }
        WorldSummary {
            triangles,
            analytic: self.accel.prims().len() - triangles,
            lights: self.lights.lights().len(),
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

    /// Asks for the attributes [`World::hit_record`] reads first for
    /// `prim`, so that the misses of several hits overlap (a large mesh's
    /// records miss the cache: about 4% of igea on a floor's run waited on
    /// them and the normals they point to).
    #[inline(always)]
    pub(crate) fn prefetch_attrs(&self, prim: u32) {
        prefetch_span(self.attrs.as_ptr().wrapping_add(prim as usize));
    }

    /// Asks for the smooth normals `prim`'s record reads next, reading its
    /// attributes (ask for them first with [`World::prefetch_attrs`]).
    #[inline(always)]
    pub(crate) fn prefetch_normals(&self, prim: u32) {
        let i = self.attrs[prim as usize].normals;
        if i != u32::MAX {
            prefetch_span(self.vertex_normals.as_ptr().wrapping_add(i as usize));
        }
    }

    /// The full hit record for primitive `prim` hit at `t` along `(o, d)`.
    #[inline(always)]
    pub fn hit_record(&self, prim: u32, h: crate::geometry::PrimHit, o: Vec3, d: Vec3) -> HitC {
        let shape = &self.accel.prims()[prim as usize];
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
        let (mut bsdf, mut le_front, mut ns) = (surface.bsdf, surface.le, ns);
        if surface.textured != u32::MAX && attr.normals != u32::MAX {
            let t = &self.textured[surface.textured as usize];
            let (uv, tangents) = self.uv_at(prim, h.uv);
            let s = t.shade(&self.textures, uv, tangents, ng, ns, &surface.bsdf);
            (bsdf, le_front, ns) = (s.bsdf, s.le.unwrap_or(le_front), s.ns);
        }
        // A one-sided emitter is dark from behind (a ray along its normal).
        let le = if surface.two_sided || d.dot(ng) < 0.0 {
            le_front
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
            bsdf,
        }
    }

    /// Surfaces with textures their BRDF plugin does not read (it has no
    /// glTF entry): their colours come from the factors alone.
    pub fn surfaces_ignoring_textures(&self) -> Vec<usize> {
        (0..self.surfaces.len())
            .filter(|&i| {
                let t = self.surfaces[i].textured;
                t != u32::MAX && self.textured[t as usize].ignores_textures()
            })
            .collect()
    }

    /// The texture coordinate at barycentrics `b` of triangle `prim` (on a
    /// textured surface, with vertex data), and the surface's derivatives
    /// along u and v. A triangle without UVs reads (0, 0).
    #[inline]
    pub fn uv_at(&self, prim: u32, b: (f32, f32)) -> (Vec2, Option<(Vec3, Vec3)>) {
        let attr = &self.attrs[prim as usize];
        let t = &self.uvs[attr.normals as usize];
        if t[0].is_nan() {
            return (Vec2::ZERO, None);
        }
        let (b1, b2) = b;
        let uv = t[0] * (1.0 - b1 - b2) + t[1] * b1 + t[2] * b2;
        let Prim::Triangle(p) = &self.accel.prims()[prim as usize] else {
            return (uv, None);
        };
        let (dp1, dp2) = (p[1] - p[0], p[2] - p[0]);
        let (d1, d2) = (t[1] - t[0], t[2] - t[0]);
        let det = d1.x * d2.y - d1.y * d2.x;
        if !(det.abs() > 0.0) {
            return (uv, None);
        }
        let dpdu = (dp1 * d2.y - dp2 * d1.y) / det;
        let dpdv = (dp2 * d1.x - dp1 * d2.x) / det;
        (uv, Some((dpdu, dpdv)))
    }

    /// True if the surface of `prim` is cut away at the hit `h` (alpha
    /// below its mask's cutoff, or a blended surface passed by the hash `u`).
    #[inline]
    pub fn cut_away(&self, prim: u32, h: crate::geometry::PrimHit, u: f32) -> bool {
        let attr = &self.attrs[prim as usize];
        let surface = &self.surfaces[attr.surface as usize];
        if surface.textured == u32::MAX {
            return false;
        }
        let t = &self.textured[surface.textured as usize];
        if !t.cuts() {
            return false;
        }
        let uv = if attr.normals != u32::MAX {
            self.uv_at(prim, h.uv).0
        } else {
            Vec2::ZERO
        };
        t.cut_away(&self.textures, uv, u)
    }
}

/// Asks for the cache lines of the `T` at `p`: its first byte's and its
/// last's, which differ where it straddles two (two attributes in sixteen,
/// and many triangles' normals).
#[inline(always)]
fn prefetch_span<T>(p: *const T) {
    let first = p as *const u8;
    crate::accel::prefetch_lines(first, 1);
    crate::accel::prefetch_lines(first.wrapping_add(size_of::<T>() - 1), 1);
}
