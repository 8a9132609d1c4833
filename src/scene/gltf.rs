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

use super::{Camera, Placement, Scene, SceneError, Surface};
use glam::{Mat3, Mat4, Vec3};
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
        buffers: &buffers,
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
    buffers: &'a [gltf::buffer::Data],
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
            let surface = self.surface_of(&prim.material(), scene);
            let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(positions) = reader.read_positions() else {
                continue;
            };
            let positions: Vec<Vec3> = positions
                .map(|p| world.transform_point3(Vec3::from(p)))
                .collect();
            let normals: Option<Vec<Vec3>> = reader.read_normals().map(|it| {
                it.map(|n| (normal_m * Vec3::from(n)).normalize_or_zero())
                    .collect()
            });
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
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
                if !scene.add_triangle(p, n, surface) {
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

    fn surface_of(&mut self, m: &gltf::Material, scene: &mut Scene) -> u32 {
        if let Some(s) = self.surface {
            return s;
        }
        match m.index() {
            Some(i) => {
                if let Some(s) = self.materials[i] {
                    return s;
                }
                let name = m
                    .name()
                    .map_or_else(|| format!("material{i}"), str::to_string);
                let s = scene.add_surface(material(m), &name);
                self.materials[i] = Some(s);
                s
            }
            None => *self
                .default_surface
                .get_or_insert_with(|| scene.add_surface(material(m), "default")),
        }
    }
}

/// The snell surface of a glTF material (mapping in the module docs).
pub fn material(m: &gltf::Material) -> Surface {
    let strength = m.emissive_strength().unwrap_or(1.0);
    let e = Vec3::from(m.emissive_factor()) * strength;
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
