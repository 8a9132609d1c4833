//! Wavefront OBJ meshes (with MTL materials) through `tobj`.
//!
//! MTL mapping: `Kd` → Kd, `Ks` → Ks, `Ns` → alpha (the Phong exponent),
//! `Tf` → Kt, `Ni` → ior, and a non-black `Ke` makes the material an area
//! light of that radiance.

use super::{Placement, Scene, SceneError, Surface};
use glam::Vec3;
use rayon::prelude::*;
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
            .map(|m| scene.add_surface(surface_of(m), &m.name))
            .collect(),
        (None, Err(e)) => {
            // tobj's error names no file: the `mtllib` lines do.
            let libs: Vec<&str> = text
                .lines()
                .filter_map(|l| l.trim().strip_prefix("mtllib "))
                .map(str::trim)
                .collect();
            let which = if libs.is_empty() {
                String::new()
            } else {
                format!(" of `{}`", libs.join("`, `"))
            };
            scene.warnings.push(format!(
                "{}: materials{which} not loaded ({e}); using grey diffuse",
                path.display()
            ));
            Vec::new()
        }
    };
    let fallback = match surface {
        Some(s) => s,
        None => scene.add_surface(Surface::Brdf(DEFAULT_MATERIAL), "default"),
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
        let points: Vec<Vec3> = (0..(mesh.positions.len() / 3) as u32).map(pos).collect();
        let smooth = if has_n {
            Vec::new()
        } else {
            smooth_normals(&points, &mesh.indices)
        };
        for (k, f) in mesh.indices.chunks_exact(3).enumerate() {
            let p = [0, 1, 2].map(|c| points[f[c] as usize]);
            let n = if has_n {
                Some([nor(f[0]), nor(f[1]), nor(f[2])])
            } else {
                smooth[k]
            };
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

/// Faces meeting at a sharper angle than this keep their edge (a box's
/// faces meet at 90°, neighbouring faces of a scanned surface at a few degrees).
const CREASE_DEG: f32 = 60.0;

/// Shading normals for a mesh whose file has none: at each corner, the
/// angle-weighted mean (Thürmer and Wüthrich 1998) of the unit normals of
/// the faces around that vertex that meet the corner's face within
/// [`CREASE_DEG`]. Mitsuba 3 smooths such OBJ meshes with the same weights
/// (over all faces, without a crease), so smooth scans render alike in both;
/// the crease keeps boxes and other hard edges flat. `None` for a face whose
/// corners all come out at its own normal (no need to store them).
fn smooth_normals(points: &[Vec3], indices: &[u32]) -> Vec<Option<[Vec3; 3]>> {
    // Unit normal and corner angles of each face (zero for degenerate ones).
    let geometry: Vec<(Vec3, [f32; 3])> = indices
        .par_chunks_exact(3)
        .map(|f| {
            let p = [0, 1, 2].map(|c| points[f[c] as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            let angle = |c: usize| {
                let e1 = (p[(c + 1) % 3] - p[c]).normalize_or_zero();
                let e2 = (p[(c + 2) % 3] - p[c]).normalize_or_zero();
                e1.dot(e2).clamp(-1.0, 1.0).acos()
            };
            (n, [angle(0), angle(1), angle(2)])
        })
        .collect();
    // The corners (face, corner) at each vertex, in compressed rows.
    let mut start = vec![0u32; points.len() + 1];
    for &i in indices {
        start[i as usize + 1] += 1;
    }
    for v in 0..points.len() {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut corners = vec![(0u32, 0u8); indices.len()];
    for (f, face) in indices.chunks_exact(3).enumerate() {
        for (c, &v) in face.iter().enumerate() {
            corners[fill[v as usize] as usize] = (f as u32, c as u8);
            fill[v as usize] += 1;
        }
    }
    let cos_crease = CREASE_DEG.to_radians().cos();
    indices
        .par_chunks_exact(3)
        .zip(&geometry)
        .map(|(face, &(nf, _))| {
            if nf == Vec3::ZERO {
                return None;
            }
            let corner = |v: u32| {
                let around = &corners[start[v as usize] as usize..start[v as usize + 1] as usize];
                around
                    .iter()
                    .map(|&(g, c)| (geometry[g as usize].0, geometry[g as usize].1[c as usize]))
                    .filter(|(ng, _)| ng.dot(nf) >= cos_crease)
                    .map(|(ng, angle)| ng * angle)
                    .sum::<Vec3>()
                    .normalize_or_zero()
            };
            let n = [0, 1, 2].map(|c| corner(face[c]));
            let flat = n.iter().all(|c| c.dot(nf) > 1.0 - 1e-7);
            (!flat).then_some(n)
        })
        .collect()
}

fn rgb(v: Option<[f32; 3]>, default: Rgb) -> Rgb {
    v.map(|c| Rgb::new(c[0], c[1], c[2])).unwrap_or(default)
}

/// The snell surface of an MTL material.
fn surface_of(m: &tobj::Material) -> Surface {
    let ke = rgb(m.emissive, Rgb::BLACK);
    if ke.max_channel() > 0.0 {
        // One-sided along the face normal, as OBJ renderers emit `Ke`.
        return Surface::Light {
            le: Vec3::new(ke.r, ke.g, ke.b),
            two_sided: false,
        };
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Two faces at 35°: the shared corners get Mitsuba 3.9's normals for
    /// the same OBJ (printed by its `obj` loader), the others their face's.
    #[test]
    fn smooth_normals_match_mitsuba_on_a_fold() {
        let p = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.5),
        ];
        let n = smooth_normals(&p, &[0, 1, 2, 2, 1, 3]);
        let mitsuba = [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(-0.227046, -0.227046, 0.947048),
            Vec3::new(-0.227046, -0.227046, 0.947048),
            Vec3::new(-0.408248, -0.408248, 0.816497),
        ];
        let (a, b) = (n[0].unwrap(), n[1].unwrap());
        for (got, want) in [
            (a[0], mitsuba[0]),
            (a[1], mitsuba[1]),
            (a[2], mitsuba[2]),
            (b[0], mitsuba[2]),
            (b[1], mitsuba[1]),
            (b[2], mitsuba[3]),
        ] {
            assert!((got - want).length() < 2e-6, "{got} vs {want}");
        }
    }

    /// On a tessellated sphere the corner normals are the sphere's normals
    /// to well within the facets' own error.
    #[test]
    fn smooth_normals_of_a_sphere_are_radial() {
        let (rings, segs) = (24u32, 48u32);
        let mut p = vec![Vec3::Y, -Vec3::Y];
        for r in 1..rings {
            let th = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..segs {
                let ph = std::f32::consts::TAU * s as f32 / segs as f32;
                p.push(Vec3::new(
                    th.sin() * ph.cos(),
                    th.cos(),
                    th.sin() * ph.sin(),
                ));
            }
        }
        let at = |r: u32, s: u32| 2 + (r - 1) * segs + s % segs;
        let mut tris = Vec::new();
        for s in 0..segs {
            tris.extend([0, at(1, s + 1), at(1, s)]);
            tris.extend([1, at(rings - 1, s), at(rings - 1, s + 1)]);
            for r in 1..rings - 1 {
                let (a, b, c, d) = (at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s));
                tris.extend([a, b, c, a, c, d]);
            }
        }
        let n = smooth_normals(&p, &tris);
        let (mut worst, mut worst_flat) = (0f32, 0f32);
        for (f, n) in tris.chunks_exact(3).zip(&n) {
            let n = n.expect("a curved face has smooth normals");
            let q = [0, 1, 2].map(|c| p[f[c] as usize]);
            let flat = (q[1] - q[0]).cross(q[2] - q[0]).normalize();
            for c in 0..3 {
                worst = worst.max(n[c].angle_between(q[c]));
                worst_flat = worst_flat.max(flat.angle_between(q[c]));
            }
        }
        assert!(
            worst < 0.15 * worst_flat && worst.to_degrees() < 0.5,
            "corner normals {}° off radial, facets {}°",
            worst.to_degrees(),
            worst_flat.to_degrees()
        );
    }
}
