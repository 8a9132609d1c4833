//! glTF 2.0 (`.gltf`, `.glb`) through the `gltf` crate.
//!
//! Mapping (see docs/scenes.md): node transforms compose down the hierarchy;
//! triangle primitives become triangles (other modes are skipped with a
//! warning); the first camera in the default scene becomes the camera.
//! Materials: `Kd = base·(1−metallic)·(1−transmission)`,
//! `Ks = mix(0.04, base, metallic)`, GGX roughness `a = roughness²` turned
//! into the seed's exponent `alpha = 2/a² − 2`; `KHR_materials_transmission`
//! gives `Kt = base·transmission`; `KHR_materials_ior` the ior (default 1.5);
//! `KHR_materials_volume` attenuation gives the Beer's-law transmittance per
//! unit distance `attenuationColor^(1/attenuationDistance)`; a non-black
//! `emissiveFactor` (times `KHR_materials_emissive_strength`) makes the
//! material an area light; it also reflects by its base colour unless that
//! is black.
//!
//! Beside that mapping (which the seed's plugins read) every material keeps
//! glTF's own model ([`Pbr`]): the factors, `KHR_materials_specular`, thin
//! walls (no `KHR_materials_volume`, or thickness 0), the alpha mode and the
//! textures with their samplers' wrap modes and `KHR_texture_transform`,
//! for the `gltf-pbr` plugin and the host's texture lookups. Images are
//! decoded once each (PNG, JPEG), from the binary chunk, a buffer view or a
//! file beside the glTF.

use super::pbr::{AlphaMode, Pbr};
use super::texture::{Texture, TextureRef, Wrap};
use super::{Camera, Placement, Scene, SceneError, Surface};
use glam::{Mat3, Mat4, Vec2, Vec3};
use snell_plugin::abi::GltfMaterialC;
use snell_plugin::{MaterialParams, Rgb};
use std::path::Path;

/// Loads `path` into `scene`; `surface` overrides the file's materials.
pub fn load(
    path: &Path,
    placement: &Placement,
    surface: Option<u32>,
    scene: &mut Scene,
) -> Result<(), SceneError> {
    let err = |m: String| SceneError::file(path, m);
    let gltf = gltf::Gltf::open(path).map_err(|e| err(format!("invalid glTF: {e}")))?;
    let base = path.parent().unwrap_or(Path::new("."));
    // The crate's error names no file: say which buffer is missing, and where.
    for b in gltf.document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = b.source()
            && let Some(file) = plain_file(base, uri)
            && !file.is_file()
        {
            return Err(err(format!(
                "buffer {} `{uri}`: no file {}",
                b.index(),
                file.display()
            )));
        }
    }
    let buffers = gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone())
        .map_err(|e| err(format!("cannot load glTF buffers: {e}")))?;
    let doc = &gltf.document;
    let Some(gscene) = doc.default_scene().or_else(|| doc.scenes().next()) else {
        return Err(err("the glTF file has no scene".into()));
    };
    let root = Mat4::from_scale_rotation_translation(
        Vec3::splat(placement.scale),
        placement.rotation,
        placement.translate,
    );
    let mut ctx = Ctx {
        path,
        base,
        buffers: &buffers,
        images: doc.images().map(|_| None).collect(),
        other_texcoords: 0,
        surface,
        materials: doc.materials().map(|_| None).collect(),
        default_surface: None,
        skipped: 0,
        other_modes: 0,
        camera_found: false,
    };
    for node in gscene.nodes() {
        ctx.visit(&node, root, scene)?;
    }
    super::warn_skipped(scene, path, ctx.skipped);
    if ctx.other_texcoords > 0 {
        scene.warnings.push(format!(
            "{}: {} texture(s) use a UV set other than TEXCOORD_0, which snell does not read; they read TEXCOORD_0",
            path.display(),
            ctx.other_texcoords
        ));
    }
    if ctx.other_modes > 0 {
        scene.warnings.push(format!(
            "{}: skipped {} non-triangle primitive(s) (points/lines)",
            path.display(),
            ctx.other_modes
        ));
    }
    Ok(())
}

struct Ctx<'a> {
    path: &'a Path,
    base: &'a Path,
    buffers: &'a [gltf::buffer::Data],
    /// scene texture of each glTF image, once decoded
    images: Vec<Option<u32>>,
    other_texcoords: usize,
    surface: Option<u32>,
    materials: Vec<Option<u32>>,
    default_surface: Option<u32>,
    skipped: usize,
    other_modes: usize,
    camera_found: bool,
}

impl Ctx<'_> {
    fn visit(
        &mut self,
        node: &gltf::Node,
        parent: Mat4,
        scene: &mut Scene,
    ) -> Result<(), SceneError> {
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        if !world.is_finite() {
            return Err(SceneError::file(
                self.path,
                format!("node {} has a non-finite transform", node.index()),
            ));
        }
        if let (Some(cam), false) = (node.camera(), self.camera_found)
            && let gltf::camera::Projection::Perspective(p) = cam.projection()
        {
            {
                let (_, rotation, eye) = world.to_scale_rotation_translation();
                let ry = (p.yfov() * 0.5).tan();
                if ry.is_finite() && ry > 0.0 && scene.camera.is_none() {
                    scene.camera = Some(Camera {
                        eye,
                        rotation: rotation.normalize(),
                        ry,
                    });
                }
                self.camera_found = true;
            }
        }
        if let Some(mesh) = node.mesh() {
            self.mesh(&mesh, world, scene)?;
        }
        for child in node.children() {
            self.visit(&child, world, scene)?;
        }
        Ok(())
    }

    fn mesh(
        &mut self,
        mesh: &gltf::Mesh,
        world: Mat4,
        scene: &mut Scene,
    ) -> Result<(), SceneError> {
        let normal_m = Mat3::from_mat4(world).inverse().transpose();
        let flip = Mat3::from_mat4(world).determinant() < 0.0;
        for prim in mesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                self.other_modes += 1;
                continue;
            }
            // Refuse absurd sizes from the accessors' declared counts, before reading them.
            let declared = prim
                .indices()
                .map(|a| a.count())
                .or_else(|| prim.get(&gltf::Semantic::Positions).map(|a| a.count()));
            if declared.is_some_and(|n| n / 3 + scene.shapes.len() > super::MAX_PRIMITIVES) {
                return Err(SceneError::file(
                    self.path,
                    format!(
                        "mesh {}: more than {} triangles",
                        mesh.index(),
                        super::MAX_PRIMITIVES
                    ),
                ));
            }
            let surface = self.surface_of(&prim.material(), scene)?;
            let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
            // The reader gives `None` both for an attribute that is not
            // there and for one whose data lies outside its buffer: the
            // second is a broken file, said as such.
            // (An accessor with no buffer view is all zeros by the spec:
            // the crate reads none, and it is left out as before.)
            let unreadable = |what: &str, a: Option<gltf::Accessor>| match a {
                Some(a) if a.view().is_some() || a.sparse().is_some() => Err(SceneError::file(
                    self.path,
                    format!(
                        "mesh {} primitive {}: {what} accessor {} ({} items) reads past the end of its buffer view or buffer",
                        mesh.index(),
                        prim.index(),
                        a.index(),
                        a.count()
                    ),
                )),
                _ => Ok(()),
            };
            let Some(positions) = reader.read_positions() else {
                unreadable("POSITION", prim.get(&gltf::Semantic::Positions))?;
                continue;
            };
            let positions: Vec<Vec3> = positions
                .map(|p| world.transform_point3(Vec3::from(p)))
                .collect();
            let normals: Option<Vec<Vec3>> = reader.read_normals().map(|it| {
                it.map(|n| (normal_m * Vec3::from(n)).normalize_or_zero())
                    .collect()
            });
            if normals.is_none() {
                unreadable("NORMAL", prim.get(&gltf::Semantic::Normals))?;
            }
            let uvs: Option<Vec<Vec2>> = reader
                .read_tex_coords(0)
                .map(|it| it.into_f32().map(Vec2::from).collect());
            if uvs.is_none() {
                unreadable("TEXCOORD_0", prim.get(&gltf::Semantic::TexCoords(0)))?;
            }
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => {
                    unreadable("indices", prim.indices())?;
                    (0..positions.len() as u32).collect()
                }
            };
            for tri in indices.chunks_exact(3) {
                let mut t = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
                if flip {
                    t.swap(1, 2);
                }
                if t.iter().any(|&i| i >= positions.len()) {
                    return Err(SceneError::file(
                        self.path,
                        format!(
                            "mesh {}: index {} out of range ({} vertices)",
                            mesh.index(),
                            t.iter().max().unwrap(),
                            positions.len()
                        ),
                    ));
                }
                let p = t.map(|i| positions[i]);
                let n = normals
                    .as_ref()
                    .filter(|n| n.len() == positions.len())
                    .map(|n| t.map(|i| n[i]));
                let uv = uvs
                    .as_ref()
                    .filter(|uv| uv.len() == positions.len())
                    .map(|uv| t.map(|i| uv[i]));
                if !scene.add_textured_triangle(p, n, uv, surface) {
                    self.skipped += 1;
                }
            }
            if scene.shapes.len() > super::MAX_PRIMITIVES {
                return Err(SceneError::file(
                    self.path,
                    format!("more than {} primitives", super::MAX_PRIMITIVES),
                ));
            }
        }
        Ok(())
    }

    fn surface_of(&mut self, m: &gltf::Material, scene: &mut Scene) -> Result<u32, SceneError> {
        if let Some(s) = self.surface {
            return Ok(s);
        }
        let cached = match m.index() {
            Some(i) => self.materials[i],
            None => self.default_surface,
        };
        if let Some(s) = cached {
            return Ok(s);
        }
        let name = match m.index() {
            Some(i) => m
                .name()
                .map_or_else(|| format!("material{i}"), str::to_string),
            None => "default".to_string(),
        };
        // An emission too large for f32 (or NaN) would drop the emitter
        // without a word: the file's numbers are wrong, say which.
        let e = emission(m);
        if !e.is_finite() || e.min_element() < 0.0 {
            return Err(SceneError::file(
                self.path,
                format!(
                    "material `{name}`: emissiveFactor {:?} × emissive strength {} is not a finite radiance >= 0",
                    m.emissive_factor(),
                    m.emissive_strength().unwrap_or(1.0)
                ),
            ));
        }
        let pbr = self.pbr(m, scene)?;
        let s = scene.add_gltf_surface(material(m), &name, pbr);
        match m.index() {
            Some(i) => self.materials[i] = Some(s),
            None => self.default_surface = Some(s),
        }
        Ok(s)
    }

    /// glTF's own model of `m`, its textures decoded into `scene`.
    fn pbr(&mut self, m: &gltf::Material, scene: &mut Scene) -> Result<Pbr, SceneError> {
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, a] = pbr.base_color_factor();
        let (specular, specular_color) = m.specular().map_or((1.0, [1.0; 3]), |s| {
            (s.specular_factor(), s.specular_color_factor())
        });
        let thin = m.volume().is_none_or(|v| !(v.thickness_factor() > 0.0));
        let factors = GltfMaterialC {
            base_color: Rgb::new(r, g, b),
            metallic: pbr.metallic_factor(),
            roughness: pbr.roughness_factor(),
            ior: m
                .ior()
                .filter(|n| *n >= 1.0 && n.is_finite())
                .unwrap_or(1.5),
            transmission: m.transmission().map_or(0.0, |t| t.transmission_factor()),
            specular,
            specular_color: Rgb::new(specular_color[0], specular_color[1], specular_color[2]),
            thin: thin as u32,
        };
        let alpha_mode = match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => AlphaMode::Mask(m.alpha_cutoff().unwrap_or(0.5)),
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        };
        let base_color = self.info(pbr.base_color_texture(), true, scene)?;
        let metallic_roughness = self.info(pbr.metallic_roughness_texture(), false, scene)?;
        let emissive = self.info(m.emissive_texture(), true, scene)?;
        let transmission = self.info(
            m.transmission().and_then(|t| t.transmission_texture()),
            false,
            scene,
        )?;
        let normal = match m.normal_texture() {
            Some(n) => {
                if n.tex_coord() != 0 {
                    self.other_texcoords += 1;
                }
                let t = self.texture(&n.texture(), false, scene)?;
                Some((t, n.scale()))
            }
            None => None,
        };
        Ok(Pbr {
            factors,
            alpha: a,
            alpha_mode,
            base_color,
            metallic_roughness,
            normal,
            emissive,
            emissive_factor: emission(m),
            transmission,
        })
    }

    /// A texture reference with its transform, if `info` is present.
    fn info(
        &mut self,
        info: Option<gltf::texture::Info>,
        srgb: bool,
        scene: &mut Scene,
    ) -> Result<Option<TextureRef>, SceneError> {
        let Some(info) = info else {
            return Ok(None);
        };
        let mut t = self.texture(&info.texture(), srgb, scene)?;
        let mut set = info.tex_coord();
        if let Some(x) = info.texture_transform() {
            set = x.tex_coord().unwrap_or(set);
            t = t.with_transform(Vec2::from(x.offset()), x.rotation(), Vec2::from(x.scale()));
        }
        if set != 0 {
            self.other_texcoords += 1;
        }
        Ok(Some(t))
    }

    /// The decoded image of `texture`, with its sampler's wrap modes.
    fn texture(
        &mut self,
        texture: &gltf::Texture,
        srgb: bool,
        scene: &mut Scene,
    ) -> Result<TextureRef, SceneError> {
        let image = texture.source();
        let i = image.index();
        let index = match self.images[i] {
            Some(k) => k,
            None => {
                let t = decode(&image, self.base, self.buffers).map_err(|e| {
                    let name = image.name().map(|n| format!(" `{n}`")).unwrap_or_default();
                    SceneError::file(self.path, format!("image {i}{name}: {e}"))
                })?;
                scene.textures.push(t);
                let k = (scene.textures.len() - 1) as u32;
                self.images[i] = Some(k);
                k
            }
        };
        let wrap = |w: gltf::texture::WrappingMode| match w {
            gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        };
        let s = texture.sampler();
        Ok(TextureRef::new(
            index,
            [wrap(s.wrap_s()), wrap(s.wrap_t())],
            srgb,
        ))
    }
}

/// The file a relative URI names, where it is a plain path: no scheme
/// (`data:`, `file:`, `http:`) and no percent-escapes, which the crate
/// decodes its own way (so for those its error speaks instead).
fn plain_file(base: &Path, uri: &str) -> Option<std::path::PathBuf> {
    (!uri.contains(':') && !uri.contains('%')).then(|| base.join(uri))
}

/// Decodes a glTF image into 8-bit RGBA texels.
fn decode(
    image: &gltf::Image,
    base: &Path,
    buffers: &[gltf::buffer::Data],
) -> Result<Texture, String> {
    if let gltf::image::Source::View { view, .. } = image.source() {
        // gltf slices the buffer without checking the view's range.
        let len = buffers.get(view.buffer().index()).map_or(0, |b| b.0.len());
        if view
            .offset()
            .checked_add(view.length())
            .is_none_or(|end| end > len)
        {
            return Err(format!(
                "its buffer view {} reaches byte {} of a {len}-byte buffer",
                view.index(),
                view.offset().saturating_add(view.length())
            ));
        }
    }
    // The crate's error names no file: say which image file is missing.
    if let gltf::image::Source::Uri { uri, .. } = image.source()
        && let Some(file) = plain_file(base, uri)
        && !file.is_file()
    {
        return Err(format!("`{uri}`: no file {}", file.display()));
    }
    let data = gltf::image::Data::from_source(image.source(), Some(base), buffers)
        .map_err(|e| format!("cannot be decoded ({e})"))?;
    use gltf::image::Format;
    let (w, h) = (data.width, data.height);
    let n = w as usize * h as usize;
    if n == 0 {
        return Err("is empty (0 pixels)".into());
    }
    // Channels per pixel and bytes per channel.
    let (k, size) = match data.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT => (3, 4),
        Format::R32G32B32A32FLOAT => (4, 4),
    };
    let px = &data.pixels;
    if px.len() < n * k * size {
        return Err("decoded to fewer pixels than its size".into());
    }
    // Channel c of pixel i as a byte: 16-bit keeps its high byte, float is
    // clamped to [0, 1] and rounded.
    let byte = |i: usize, c: usize| -> u8 {
        let o = (i * k + c) * size;
        match size {
            1 => px[o],
            2 => (u16::from_ne_bytes([px[o], px[o + 1]]) >> 8) as u8,
            _ => {
                let v = f32::from_ne_bytes([px[o], px[o + 1], px[o + 2], px[o + 3]]);
                (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
            }
        }
    };
    let texels: Vec<[u8; 4]> = (0..n)
        .map(|i| match k {
            1 => [byte(i, 0), byte(i, 0), byte(i, 0), 255],
            2 => [byte(i, 0), byte(i, 1), 0, 255],
            3 => [byte(i, 0), byte(i, 1), byte(i, 2), 255],
            _ => [byte(i, 0), byte(i, 1), byte(i, 2), byte(i, 3)],
        })
        .collect();
    Ok(Texture {
        width: w,
        height: h,
        texels,
    })
}

/// The radiance `m` emits: its emissive factor times its strength.
fn emission(m: &gltf::Material) -> Vec3 {
    Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0)
}

/// The snell surface of a glTF material (mapping in the module docs).
pub fn material(m: &gltf::Material) -> Surface {
    let e = emission(m);
    let emits = e.max_element() > 0.0 && e.is_finite();
    let pbr = m.pbr_metallic_roughness();
    if emits && pbr.base_color_factor()[..3].iter().all(|&c| !(c > 0.0)) {
        return Surface::Light {
            le: e,
            two_sided: m.double_sided(),
        };
    }
    let [r, g, b, _] = pbr.base_color_factor();
    let base = Vec3::new(r, g, b).clamp(Vec3::ZERO, Vec3::ONE);
    let metallic = pbr.metallic_factor().clamp(0.0, 1.0);
    let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
    let transmission = m
        .transmission()
        .map(|t| t.transmission_factor().clamp(0.0, 1.0))
        .unwrap_or(0.0);
    let kd = base * (1.0 - metallic) * (1.0 - transmission);
    let ks = Vec3::splat(0.04).lerp(base, metallic);
    let kt = base * transmission * (1.0 - metallic);
    // roughness 0 is a perfectly smooth surface: an infinite exponent,
    // which the micro-facet plugins turn into delta lobes.
    let a = roughness * roughness;
    let alpha = if a > 0.0 {
        2.0 / (a * a) - 2.0
    } else {
        f32::INFINITY
    };
    let attenuation = match m.volume() {
        Some(v) if v.attenuation_distance().is_finite() && v.attenuation_distance() > 0.0 => {
            Vec3::from(v.attenuation_color())
                .clamp(Vec3::ZERO, Vec3::ONE)
                .powf(1.0 / v.attenuation_distance())
        }
        _ => Vec3::ONE,
    };
    let c = |v: Vec3| Rgb::new(v.x, v.y, v.z);
    let material = MaterialParams {
        kd: c(kd),
        ks: c(ks),
        alpha,
        kt: c(kt),
        ior: m.ior().filter(|n| *n > 0.0 && n.is_finite()).unwrap_or(1.5),
        attenuation: c(attenuation),
    };
    if emits {
        Surface::Emissive {
            le: e,
            material,
            two_sided: m.double_sided(),
        }
    } else {
        Surface::Brdf(material)
    }
}
