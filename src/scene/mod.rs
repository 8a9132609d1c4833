//! The scene model and its loaders: the seed's `.scn`, OBJ and glTF.
//!
//! A [`Scene`] is plain data: a camera, surfaces (materials and emitters) and
//! shapes. It knows nothing of BVHs, plugins or the renderer.

pub mod gltf;
pub mod obj;
pub mod pbr;
pub mod scn;
pub mod texture;

use glam::{Quat, Vec2, Vec3};
use snell_plugin::MaterialParams;
use std::path::{Path, PathBuf};

/// The seed's pinhole camera: eye, orientation, `ry = tan(fov_y / 2)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// eye position
    pub eye: Vec3,
    /// rotates camera axes (+X right, +Y up, looking along -Z) into the world
    pub rotation: Quat,
    /// tangent of half the vertical field of view
    pub ry: f32,
}

/// How a surface interacts with light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// Reflects (and transmits) through the pipeline's BRDF plugin.
    Brdf(MaterialParams),
    /// Emits radiance `le`; does not reflect (as in the seed).
    Light {
        /// emitted radiance
        le: Vec3,
        /// emits from both sides (the seed's lights), or only from the front
        /// (the side the outward normal points to)
        two_sided: bool,
    },
    /// Emits `le` and reflects through the BRDF plugin (a glTF material
    /// with both an emissive and a base colour).
    Emissive {
        /// emitted radiance
        le: Vec3,
        /// the reflecting material
        material: MaterialParams,
        /// emits from both sides, or only from the front
        two_sided: bool,
    },
}

impl Surface {
    /// Radiance the surface emits, if it is a light.
    pub fn emission(&self) -> Option<Vec3> {
        match *self {
            Surface::Brdf(_) => None,
            Surface::Light { le, .. } | Surface::Emissive { le, .. } => Some(le),
        }
    }
    /// True if the surface emits from both sides.
    pub fn two_sided(&self) -> bool {
        match *self {
            Surface::Brdf(_) => false,
            Surface::Light { two_sided, .. } | Surface::Emissive { two_sided, .. } => two_sided,
        }
    }
    /// The same surface emitting from both sides (`true`) or the front only.
    pub fn with_sides(self, both: bool) -> Surface {
        match self {
            Surface::Brdf(m) => Surface::Brdf(m),
            Surface::Light { le, .. } => Surface::Light {
                le,
                two_sided: both,
            },
            Surface::Emissive { le, material, .. } => Surface::Emissive {
                le,
                material,
                two_sided: both,
            },
        }
    }
    /// The material the BRDF plugin is built for, if the surface reflects.
    pub fn material(&self) -> Option<&MaterialParams> {
        match self {
            Surface::Brdf(m) | Surface::Emissive { material: m, .. } => Some(m),
            Surface::Light { .. } => None,
        }
    }
}

/// The shape of a primitive, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Geometry {
    /// centre and radius
    Sphere {
        /// centre
        center: Vec3,
        /// radius
        radius: f32,
    },
    /// axis-aligned box
    Cuboid {
        /// lowest corner
        min: Vec3,
        /// highest corner
        max: Vec3,
    },
    /// capped cylinder: base centre, axis (base to top), radius
    Cylinder {
        /// centre of the base cap
        base: Vec3,
        /// from the base centre to the top centre
        axis: Vec3,
        /// radius
        radius: f32,
    },
    /// a triangle with optional per-vertex normals and texture coordinates
    Triangle {
        /// vertices, counter-clockwise seen from outside
        p: [Vec3; 3],
        /// vertex normals, if the mesh has them
        n: Option<[Vec3; 3]>,
        /// texture coordinates (glTF `TEXCOORD_0`), if the mesh has them
        uv: Option<[Vec2; 3]>,
    },
}

/// One primitive and the index of its surface in [`Scene::surfaces`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// geometry in world space
    pub geometry: Geometry,
    /// index into `Scene::surfaces`
    pub surface: u32,
}

/// A loaded scene.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// image size from the scene file (`screen`), if it gave one
    pub size: Option<(u32, u32)>,
    /// camera, if the scene file had one
    pub camera: Option<Camera>,
    /// materials and emitters
    pub surfaces: Vec<Surface>,
    /// the name of each surface, for `[[materials.assign]]`: the glTF
    /// material's name, the MTL `newmtl`, a `.scn` `brdf` line's trailing
    /// `# name` or its number
    pub names: Vec<String>,
    /// glTF's own material of each surface, if it came from a glTF file
    pub pbr: Vec<Option<pbr::Pbr>>,
    /// images the glTF materials' textures read
    pub textures: Vec<texture::Texture>,
    /// primitives
    pub shapes: Vec<Shape>,
    /// harmless problems that were skipped (degenerate triangles, …)
    pub warnings: Vec<String>,
    /// triangles the meshes loaded so far skipped as degenerate
    pub degenerate: usize,
}

/// A scene file could not be loaded; names the file and, where known, the line.
#[derive(Debug, thiserror::Error)]
#[error("{}{}: {message}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct SceneError {
    /// the file at fault
    pub file: PathBuf,
    /// 1-based line, if the format has lines
    pub line: Option<usize>,
    /// what is wrong and what was expected
    pub message: String,
}

impl SceneError {
    /// An error at `file:line`.
    pub fn at(file: &Path, line: usize, message: impl Into<String>) -> SceneError {
        SceneError {
            file: file.to_path_buf(),
            line: Some(line),
            message: message.into(),
        }
    }
    /// An error about `file` as a whole.
    pub fn file(file: &Path, message: impl Into<String>) -> SceneError {
        SceneError {
            file: file.to_path_buf(),
            line: None,
            message: message.into(),
        }
    }
}

/// Where meshes come from and how to place them.
#[derive(Clone, Copy, Debug)]
pub struct Placement {
    /// world = translate + scale * rotation * local
    pub translate: Vec3,
    /// uniform scale
    pub scale: f32,
    /// rotation
    pub rotation: Quat,
}

impl Placement {
    /// No transform.
    pub const IDENTITY: Placement = Placement {
        translate: Vec3::ZERO,
        scale: 1.0,
        rotation: Quat::IDENTITY,
    };
    /// Applies the placement to a point.
    pub fn point(&self, p: Vec3) -> Vec3 {
        self.translate + self.scale * (self.rotation * p)
    }
}

/// Limits that keep a hostile file from exhausting memory.
pub const MAX_PRIMITIVES: usize = 50_000_000;

impl Scene {
    /// Loads a scene by file extension: `.scn`, `.obj`, `.gltf` or `.glb`.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let mut scene = Scene::default();
        match crate::files::extension(path).as_str() {
            "scn" => scn::load(path, &mut scene)?,
            "obj" => obj::load(path, &Placement::IDENTITY, None, &mut scene)?,
            "gltf" | "glb" => gltf::load(path, &Placement::IDENTITY, None, &mut scene)?,
            other => {
                return Err(SceneError::file(
                    path,
                    format!("unknown scene format `.{other}` (expected .scn, .obj, .gltf or .glb)"),
                ));
            }
        }
        if scene.shapes.is_empty() {
            return Err(SceneError::file(path, "the scene has no shapes"));
        }
        Ok(scene)
    }

    /// Adds a surface named `name` and returns its index (an equal surface
    /// of the same name is shared).
    pub fn add_surface(&mut self, s: Surface, name: &str) -> u32 {
        if let Some(i) =
            (0..self.surfaces.len()).find(|&i| self.surfaces[i] == s && self.names[i] == name)
        {
            return i as u32;
        }
        self.surfaces.push(s);
        self.names.push(name.to_string());
        self.pbr.push(None);
        (self.surfaces.len() - 1) as u32
    }

    /// Adds a surface from a glTF material (never shared with another).
    pub fn add_gltf_surface(&mut self, s: Surface, name: &str, pbr: pbr::Pbr) -> u32 {
        self.surfaces.push(s);
        self.names.push(name.to_string());
        self.pbr.push(Some(pbr));
        (self.surfaces.len() - 1) as u32
    }

    /// Adds a triangle, skipping (and counting) degenerate ones; false if skipped.
    pub fn add_triangle(&mut self, p: [Vec3; 3], n: Option<[Vec3; 3]>, surface: u32) -> bool {
        self.add_textured_triangle(p, n, None, surface)
    }

    /// Adds a triangle with texture coordinates (see [`Scene::add_triangle`]).
    pub fn add_textured_triangle(
        &mut self,
        p: [Vec3; 3],
        n: Option<[Vec3; 3]>,
        uv: Option<[Vec2; 3]>,
        surface: u32,
    ) -> bool {
        let area2 = (p[1] - p[0]).cross(p[2] - p[0]).length();
        if !(area2 > 0.0) || !area2.is_finite() {
            return false;
        }
        let n = n.filter(|n| n.iter().all(|v| v.is_finite() && v.length_squared() > 0.0));
        let uv = uv.filter(|uv| uv.iter().all(|t| t.is_finite()));
        self.shapes.push(Shape {
            geometry: Geometry::Triangle {
                p,
                n: n.map(|n| n.map(|v| v.normalize())),
                uv,
            },
            surface,
        });
        true
    }

    /// World-space bounds of every shape.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for s in &self.shapes {
            let (a, b) = s.geometry.bounds();
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (lo, hi)
    }

    /// Moves the whole scene by `-origin`, so `origin` becomes the world's
    /// origin. Rendering relative to the camera keeps f32 precision where
    /// the camera looks: a room 1e5 units from the file's origin, where an
    /// ulp is 8e-3, comes out as the same room near zero (coordinates close
    /// to `origin` subtract exactly, by Sterbenz's lemma).
    pub fn recenter(&mut self, origin: Vec3) {
        for s in &mut self.shapes {
            match &mut s.geometry {
                Geometry::Sphere { center, .. } => *center -= origin,
                Geometry::Cuboid { min, max } => {
                    *min -= origin;
                    *max -= origin;
                }
                Geometry::Cylinder { base, .. } => *base -= origin,
                Geometry::Triangle { p, .. } => {
                    for v in p {
                        *v -= origin;
                    }
                }
            }
        }
        if let Some(c) = &mut self.camera {
            c.eye -= origin;
        }
    }

    /// A camera for files without one: a three-quarter view from the front
    /// right and above (35° round from +Z towards +X, 25° up), 45° vertical
    /// field of view, looking at the bounds' centre from as close as keeps
    /// their bounding sphere in the picture.
    pub fn framing_camera(&self, aspect: f32) -> Camera {
        let (lo, hi) = self.bounds();
        let center = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-6);
        let ry = (22.5f32).to_radians().tan();
        let rx = ry * aspect;
        let dist = radius / ry.min(rx).atan().sin();
        let (az, el) = (35f32.to_radians(), 25f32.to_radians());
        let dir = Vec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
        Camera::look_at(center + dir * dist, center, Vec3::Y, ry)
            .expect("a framing direction 25° above the horizon is never parallel to +Y")
    }
}

impl Camera {
    /// A camera at `from` looking at `to`, `up` as near its +Y as can be,
    /// `ry` the tangent of half the vertical field of view; `None` if `to`
    /// is `from` or `up` is parallel to the view direction.
    pub fn look_at(from: Vec3, to: Vec3, up: Vec3, ry: f32) -> Option<Camera> {
        let forward = (to - from).try_normalize()?;
        let x = forward.cross(up).try_normalize()?;
        let y = x.cross(forward);
        let rotation = Quat::from_mat3(&glam::Mat3::from_cols(x, y, -forward)).normalize();
        Some(Camera {
            eye: from,
            rotation,
            ry,
        })
    }
}

impl Geometry {
    /// Axis-aligned bounds.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match *self {
            Geometry::Sphere { center, radius } => (center - radius, center + radius),
            Geometry::Cuboid { min, max } => (min, max),
            Geometry::Cylinder { base, axis, radius } => {
                crate::geometry::Cylinder::new(base, axis, radius).bounds()
            }
            Geometry::Triangle { p, .. } => (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2])),
        }
    }
}

/// Counts a file's skipped triangles into `scene.degenerate` and says them in one warning.
pub(crate) fn warn_skipped(scene: &mut Scene, file: &Path, skipped: usize) {
    scene.degenerate += skipped;
    if skipped > 0 {
        scene.warnings.push(format!(
            "{}: skipped {skipped} degenerate triangle{}",
            file.display(),
            if skipped == 1 { "" } else { "s" }
        ));
    }
}
