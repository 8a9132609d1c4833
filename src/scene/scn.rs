//! The seed's `.scn` scene format (docs/scenes.md; the seed is the course
//! project snell grew from, docs/model.md): one command a line.

use super::{Camera, Geometry, Placement, Scene, SceneError, Shape, Surface};
use glam::{Quat, Vec3};
use snell_plugin::{MaterialParams, Rgb};
use std::path::Path;

/// Largest image side a `screen` line may ask for.
pub const MAX_SIDE: u32 = 16_384;

/// Reads `path` and adds its contents to `scene`.
pub fn load(path: &Path, scene: &mut Scene) -> Result<(), SceneError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| SceneError::file(path, format!("cannot read scene: {e}")))?;
    parse(&text, path, scene)
}

/// Parses `.scn` text; `path` names the file in errors and anchors `mesh` paths.
pub fn parse(text: &str, path: &Path, scene: &mut Scene) -> Result<(), SceneError> {
    let mut current: Option<u32> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let (content, comment) = raw.split_once('#').unwrap_or((raw, ""));
        // A material's name: its trailing comment, else its number.
        let name = match comment.trim() {
            "" => scene.surfaces.len().to_string(),
            n => n.to_string(),
        };
        let mut words = content.split_whitespace();
        let Some(cmd) = words.next() else { continue };
        let args: Vec<&str> = words.collect();
        let mut a = Args {
            cmd,
            args: &args,
            pos: 0,
            path,
            line,
        };
        let at = |m: String| SceneError::at(path, line, m);
        match cmd {
            "screen" => {
                a.arity(&[2])?;
                let (w, h) = (a.int()?, a.int()?);
                for v in [w, h] {
                    if v == 0 || v > MAX_SIDE {
                        return Err(at(format!(
                            "`screen`: image sides must be 1..={MAX_SIDE}, got {w} x {h}"
                        )));
                    }
                }
                if let Some((pw, ph)) = scene.size {
                    scene.warnings.push(format!(
                        "{}:{line}: `screen` again: {w} x {h} replaces the earlier {pw} x {ph}",
                        path.display()
                    ));
                }
                scene.size = Some((w, h));
            }
            "camera" => {
                if args.len() < 4 {
                    return Err(at(format!(
                        "`camera` expects `x y z ry` then an orientation, got {} values",
                        args.len()
                    )));
                }
                let eye = a.vec3()?;
                let ry = a.num()?;
                if !(ry > 0.0) {
                    return Err(at(format!(
                        "`camera`: ry = tan(fov/2) must be > 0, got {ry}"
                    )));
                }
                let rotation = a.orientation()?;
                scene.camera = Some(Camera { eye, rotation, ry });
            }
            "ambient" => {
                a.arity(&[3])?;
                a.vec3()?; // a preview term in the seed; a path tracer has no use for it
            }
            "brdf" => {
                a.arity(&[7, 11])?;
                let kd = a.rgb()?;
                let ks = a.rgb()?;
                let alpha = a.num()?;
                let (kt, ior) = if args.len() == 11 {
                    (a.rgb()?, a.num()?)
                } else {
                    (Rgb::BLACK, 1.0)
                };
                if alpha < 0.0 {
                    return Err(at(format!("`brdf`: alpha must be >= 0, got {alpha}")));
                }
                if !(ior > 0.0) {
                    return Err(at(format!("`brdf`: ior must be > 0, got {ior}")));
                }
                for (name, k) in [("Kd", kd), ("Ks", ks), ("Kt", kt)] {
                    if k.r < 0.0 || k.g < 0.0 || k.b < 0.0 {
                        return Err(at(format!("`brdf`: {name} must be >= 0, got {k}")));
                    }
                }
                let over = |c: usize| [kd.r, kd.g, kd.b][c] + [ks.r, ks.g, ks.b][c] > 1.0;
                if (0..3).any(over) {
                    scene.warnings.push(format!(
                        "{}:{line}: `brdf`: Kd + Ks > 1 in some channel; the seed's model adds them, so this material can reflect more light than it receives",
                        path.display()
                    ));
                }
                let m = MaterialParams {
                    kd,
                    ks,
                    alpha,
                    kt,
                    ior,
                    attenuation: kt,
                };
                current = Some(scene.add_surface(Surface::Brdf(m), &name));
            }
            "light" => {
                a.arity(&[3])?;
                let le = a.vec3()?;
                if le.min_element() < 0.0 {
                    return Err(at(format!("`light`: radiance must be >= 0, got {le}")));
                }
                current = Some(scene.add_surface(
                    Surface::Light {
                        le,
                        two_sided: true,
                    },
                    &name,
                ));
            }
            "sphere" | "box" | "cylinder" => {
                let geometry = match cmd {
                    "sphere" => {
                        a.arity(&[4])?;
                        let center = a.vec3()?;
                        let radius = a.num()?;
                        if !(radius > 0.0) {
                            return Err(at(format!("`sphere`: radius must be > 0, got {radius}")));
                        }
                        Geometry::Sphere { center, radius }
                    }
                    "box" => {
                        a.arity(&[6])?;
                        let corner = a.vec3()?;
                        let diag = a.vec3()?;
                        if diag.x == 0.0 || diag.y == 0.0 || diag.z == 0.0 {
                            return Err(at(format!("`box`: the diagonal {diag} has a zero side")));
                        }
                        let other = corner + diag;
                        Geometry::Cuboid {
                            min: corner.min(other),
                            max: corner.max(other),
                        }
                    }
                    _ => {
                        a.arity(&[7])?;
                        let base = a.vec3()?;
                        let axis = a.vec3()?;
                        let radius = a.num()?;
                        if !(axis.length() > 0.0) {
                            return Err(at("`cylinder`: the axis has zero length".into()));
                        }
                        if !(radius > 0.0) {
                            return Err(at(format!(
                                "`cylinder`: radius must be > 0, got {radius}"
                            )));
                        }
                        Geometry::Cylinder { base, axis, radius }
                    }
                };
                let surface = current.ok_or_else(|| {
                    at(format!(
                        "`{cmd}` comes before any `brdf` or `light` line: give it a material first"
                    ))
                })?;
                scene.shapes.push(Shape { geometry, surface });
            }
            "mesh" => {
                if args.len() < 5 {
                    return Err(at(format!(
                        "`mesh` expects `FILE tx ty tz s` then an orientation, got {} values",
                        args.len()
                    )));
                }
                let file = a.word()?;
                let translate = a.vec3()?;
                let scale = a.num()?;
                if scale == 0.0 {
                    return Err(at("`mesh`: scale must not be zero".into()));
                }
                let rotation = a.orientation()?;
                let placement = Placement {
                    translate,
                    scale,
                    rotation,
                };
                let mesh_path = path.parent().unwrap_or(Path::new(".")).join(file);
                let ext = crate::files::extension(&mesh_path);
                let (before, degenerate) = (scene.shapes.len(), scene.degenerate);
                let loaded = match ext.as_str() {
                    "obj" => super::obj::load(&mesh_path, &placement, current, scene),
                    "gltf" | "glb" => super::gltf::load(&mesh_path, &placement, current, scene),
                    _ => {
                        return Err(at(format!(
                            "`mesh`: `{file}` is not an OBJ or glTF file (.obj, .gltf, .glb)"
                        )));
                    }
                };
                loaded.map_err(|e| at(format!("`mesh {file}`: {e}")))?;
                // An empty mesh is a wrong path or a failed export, never intent.
                if scene.shapes.len() == before {
                    // Whether it had triangles at all, all of them skipped.
                    return Err(at(if scene.degenerate > degenerate {
                        format!(
                            "`mesh {file}`: every triangle of the file is degenerate (zero area, or not finite): nothing to render"
                        )
                    } else {
                        format!("`mesh {file}`: the file has no triangles")
                    }));
                }
            }
            _ => {
                return Err(at(format!(
                    "unknown command `{cmd}` (expected screen, camera, ambient, brdf, light, sphere, box, cylinder or mesh)"
                )));
            }
        }
        if scene.shapes.len() > super::MAX_PRIMITIVES {
            return Err(at(format!(
                "the scene has more than {} primitives",
                super::MAX_PRIMITIVES
            )));
        }
    }
    Ok(())
}

/// The arguments of one command, read left to right.
struct Args<'a> {
    cmd: &'a str,
    args: &'a [&'a str],
    pos: usize,
    path: &'a Path,
    line: usize,
}

impl<'a> Args<'a> {
    fn err(&self, m: String) -> SceneError {
        SceneError::at(self.path, self.line, m)
    }

    fn arity(&self, allowed: &[usize]) -> Result<(), SceneError> {
        if allowed.contains(&self.args.len()) {
            return Ok(());
        }
        let expected = allowed
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(" or ");
        Err(self.err(format!(
            "`{}` expects {expected} values, got {}",
            self.cmd,
            self.args.len()
        )))
    }

    fn word(&mut self) -> Result<&'a str, SceneError> {
        let w: &'a str =
            self.args.get(self.pos).copied().ok_or_else(|| {
                self.err(format!("`{}`: missing value #{}", self.cmd, self.pos + 1))
            })?;
        self.pos += 1;
        Ok(w)
    }

    fn num(&mut self) -> Result<f32, SceneError> {
        let w = self.word()?;
        match w.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(self.err(format!("`{}`: `{w}` is not a finite number", self.cmd))),
            Err(_) => Err(self.err(format!("`{}`: `{w}` is not a number", self.cmd))),
        }
    }

    fn int(&mut self) -> Result<u32, SceneError> {
        let w = self.word()?;
        w.parse::<u32>()
            .map_err(|_| self.err(format!("`{}`: `{w}` is not a whole number", self.cmd)))
    }

    fn vec3(&mut self) -> Result<Vec3, SceneError> {
        Ok(Vec3::new(self.num()?, self.num()?, self.num()?))
    }

    fn rgb(&mut self) -> Result<Rgb, SceneError> {
        let v = self.vec3()?;
        Ok(Rgb::new(v.x, v.y, v.z))
    }

    /// The rest of the line as an orientation: `x|y|z deg`, `q w x y z`,
    /// `a deg ax ay az`, multiplied left to right.
    fn orientation(&mut self) -> Result<Quat, SceneError> {
        let mut q = Quat::IDENTITY;
        while self.pos < self.args.len() {
            let term = self.word()?.to_string();
            // A term cut short says what it takes, not which value is missing.
            let takes = match term.as_str() {
                "x" | "y" | "z" => Some((1, "an angle in degrees")),
                "q" => Some((4, "a quaternion: q w x y z")),
                "a" => Some((4, "an angle and an axis: a deg ax ay az")),
                _ => None,
            };
            if let Some((n, what)) = takes
                && self.args.len() - self.pos < n
            {
                return Err(self.err(format!(
                    "`{}`: orientation term `{term}` needs {what}",
                    self.cmd
                )));
            }
            let r = match term.as_str() {
                "x" => Quat::from_rotation_x(self.num()?.to_radians()),
                "y" => Quat::from_rotation_y(self.num()?.to_radians()),
                "z" => Quat::from_rotation_z(self.num()?.to_radians()),
                "q" => {
                    let (w, x, y, z) = (self.num()?, self.num()?, self.num()?, self.num()?);
                    let r = Quat::from_xyzw(x, y, z, w);
                    if !(r.length() > 1e-6) {
                        return Err(self.err(format!("`{}`: quaternion has zero length", self.cmd)));
                    }
                    r.normalize()
                }
                "a" => {
                    let deg = self.num()?;
                    let axis = self.vec3()?;
                    if !(axis.length() > 0.0) {
                        return Err(
                            self.err(format!("`{}`: rotation axis has zero length", self.cmd))
                        );
                    }
                    Quat::from_axis_angle(axis.normalize(), deg.to_radians())
                }
                other => {
                    return Err(self.err(format!(
                        "`{}`: unknown orientation term `{other}` (expected x, y, z, q or a)",
                        self.cmd
                    )));
                }
            };
            q *= r;
        }
        Ok(q.normalize())
    }
}
