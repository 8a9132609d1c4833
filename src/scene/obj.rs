//! Wavefront OBJ meshes (with MTL materials) through `tobj`.
//!
//! MTL mapping: `Kd` → Kd, `Ks` → Ks, `Ns` → alpha (the Phong exponent),
//! `Tf` → Kt, `Ni` → ior, and a non-black `Ke` makes the material an area
//! light of that radiance.

use super::{Placement, Scene, SceneError, Surface};
use glam::Vec3;
use snell_plugin::{MaterialParams, Rgb};
use std::path::Path;

/// The material of OBJ faces that name none (and of files without an MTL).
pub const DEFAULT_MATERIAL: MaterialParams = MaterialParams {
    kd: Rgb::new(0.8, 0.8, 0.8),
    ks: Rgb::BLACK,
    alpha: 0.0,
    kt: Rgb::BLACK,
    ior: 1.0,
    attenuation: Rgb::BLACK,
};

/// Loads `path` into `scene`, placed by `placement`; `surface` overrides the
/// file's materials (a `.scn` `mesh` line uses the current `brdf`).
pub fn load(
    path: &Path,
    placement: &Placement,
    surface: Option<u32>,
    scene: &mut Scene,
) -> Result<(), SceneError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| SceneError::file(path, format!("cannot read OBJ: {e}")))?;
    precheck(&text, path)?;
    let (models, materials) = tobj::load_obj(path, &tobj::GPU_LOAD_OPTIONS)
        .map_err(|e| SceneError::file(path, format!("invalid OBJ: {e}")))?;
    let surfaces: Vec<u32> = match (surface, materials) {
        (Some(_), _) => Vec::new(),
        (None, Ok(ms)) => ms
            .iter()
            .map(|m| scene.add_surface(surface_of(m)))
            .collect(),
        (None, Err(e)) => {
            scene.warnings.push(format!(
                "{}: materials not loaded ({e}); using grey diffuse",
                path.display()
            ));
            Vec::new()
        }
    };
    let fallback = match surface {
        Some(s) => s,
        None => scene.add_surface(Surface::Brdf(DEFAULT_MATERIAL)),
    };
    let mut skipped = 0;
    let flip = placement.scale.signum();
    for m in &models {
        let mesh = &m.mesh;
        let s = mesh
            .material_id
            .and_then(|i| surfaces.get(i).copied())
            .unwrap_or(fallback);
        let pos = |i: u32| {
            let i = i as usize * 3;
            placement.point(Vec3::new(
                mesh.positions[i],
                mesh.positions[i + 1],
                mesh.positions[i + 2],
            ))
        };
        let has_n = mesh.normals.len() == mesh.positions.len();
        let nor = |i: u32| {
            let i = i as usize * 3;
            placement.rotation
                * Vec3::new(mesh.normals[i], mesh.normals[i + 1], mesh.normals[i + 2])
                * flip
        };
        for f in mesh.indices.chunks_exact(3) {
            let p = [pos(f[0]), pos(f[1]), pos(f[2])];
            let n = has_n.then(|| [nor(f[0]), nor(f[1]), nor(f[2])]);
            if !scene.add_triangle(p, n, s) {
                skipped += 1;
            }
        }
        if scene.shapes.len() > super::MAX_PRIMITIVES {
            return Err(SceneError::file(
                path,
                format!("more than {} primitives", super::MAX_PRIMITIVES),
            ));
        }
    }
    super::warn_skipped(scene, path, skipped);
    Ok(())
}

fn rgb(v: Option<[f32; 3]>, default: Rgb) -> Rgb {
    v.map(|c| Rgb::new(c[0], c[1], c[2])).unwrap_or(default)
}

/// The snell surface of an MTL material.
fn surface_of(m: &tobj::Material) -> Surface {
    let ke = rgb(m.emissive, Rgb::BLACK);
    if ke.max_channel() > 0.0 {
        return Surface::Light(Vec3::new(ke.r, ke.g, ke.b));
    }
    let kt = m
        .unknown_param
        .get("Tf")
        .and_then(|s| {
            let v: Vec<f32> = s
                .split_whitespace()
                .filter_map(|w| w.parse().ok())
                .collect();
            match v[..] {
                [t] => Some(Rgb::splat(t)),
                [r, g, b] => Some(Rgb::new(r, g, b)),
                _ => None,
            }
        })
        .unwrap_or(Rgb::BLACK);
    let clean = |c: Rgb| {
        let f = |x: f32| if x.is_finite() { x.max(0.0) } else { 0.0 };
        Rgb::new(f(c.r), f(c.g), f(c.b))
    };
    let kt = clean(kt);
    Surface::Brdf(MaterialParams {
        kd: clean(rgb(m.diffuse, DEFAULT_MATERIAL.kd)),
        ks: clean(rgb(m.specular, Rgb::BLACK)),
        alpha: m
            .shininess
            .filter(|s| s.is_finite())
            .unwrap_or(0.0)
            .max(0.0),
        kt,
        ior: m
            .optical_density
            .filter(|n| n.is_finite() && *n > 0.0)
            .unwrap_or(1.0),
        attenuation: kt,
    })
}

/// Checks vertex and face lines before `tobj` sees them, because its errors
/// do not say where: every number finite, every index in range, and no more
/// triangles than snell will hold (checked before anything is allocated).
fn precheck(text: &str, path: &Path) -> Result<(), SceneError> {
    let (mut v, mut vt, mut vn) = (0i64, 0i64, 0i64);
    let mut triangles = 0usize;
    for (i, line) in text.lines().enumerate() {
        let at = |m: String| SceneError::at(path, i + 1, m);
        let mut w = line.split_whitespace();
        let Some(tag) = w.next() else { continue };
        match tag {
            "v" | "vt" | "vn" => {
                let need = if tag == "vt" { 1 } else { 3 };
                let mut count = 0;
                for x in w {
                    match x.parse::<f32>() {
                        Ok(f) if f.is_finite() => count += 1,
                        _ => return Err(at(format!("`{tag}`: `{x}` is not a finite number"))),
                    }
                }
                if count < need {
                    return Err(at(format!(
                        "`{tag}` needs at least {need} numbers, got {count}"
                    )));
                }
                match tag {
                    "v" => v += 1,
                    "vt" => vt += 1,
                    _ => vn += 1,
                }
            }
            "f" => {
                let mut corners = 0;
                for corner in w {
                    corners += 1;
                    for (k, idx) in corner.split('/').enumerate() {
                        if idx.is_empty() && k > 0 {
                            continue;
                        }
                        let count = [v, vt, vn][k.min(2)];
                        let n: i64 = idx.parse().map_err(|_| {
                            at(format!("`f`: `{corner}` is not a vertex reference"))
                        })?;
                        let ok = (n > 0 && n <= count) || (n < 0 && -n <= count);
                        if !ok {
                            let what = ["vertex", "texture coordinate", "normal"][k.min(2)];
                            return Err(at(format!(
                                "`f`: {what} index {n} is out of range (1..={count} defined so far)"
                            )));
                        }
                    }
                }
                if corners < 3 {
                    return Err(at(format!("`f` needs at least 3 corners, got {corners}")));
                }
                triangles += corners - 2;
                if triangles > super::MAX_PRIMITIVES {
                    return Err(at(format!(
                        "the mesh has more than {} triangles",
                        super::MAX_PRIMITIVES
                    )));
                }
            }
            _ => {}
        }
    }
    Ok(())
}
