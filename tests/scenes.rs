//! Scene loaders: every `.scn` command and its errors, OBJ with MTL, glTF
//! with a node hierarchy — on small files the tests write themselves.

mod common;
use common::*;
use glam::Vec3;
use snell::scene::{Geometry, Scene, Surface};

fn scn(text: &str) -> Result<Scene, String> {
    let dir = tempdir();
    let p = write(dir.path(), "t.scn", text);
    Scene::load(&p).map_err(|e| e.to_string())
}

fn scn_err(text: &str) -> String {
    scn(text).unwrap_err()
}

#[test]
fn every_command_parses() {
    let s = scn("# a comment\nscreen 320 200 # trailing comment\ncamera 1 2 3 0.5 x 10 y 20 z 30 q 1 0 0 0 a 90 0 1 0\nambient 0.1 0.1 0.1\nbrdf 0.5 0.4 0.3  0.1 0.1 0.1  20\nsphere 0 0 0 1\nbrdf 0.5 0.5 0.5 0 0 0 1  0.9 0.8 0.7 1.5\nbox 1 1 1 -2 3 4\ncylinder 0 0 0 0 2 0 0.5\nlight 5 5 5\nsphere 0 5 0 0.5\n").unwrap();
    assert_eq!(s.size, Some((320, 200)));
    let cam = s.camera.unwrap();
    assert_eq!(cam.eye, Vec3::new(1.0, 2.0, 3.0));
    assert_eq!(cam.ry, 0.5);
    // x 10, y 20, z 30, identity quaternion, then 90 degrees about +Y, left to right
    let q = glam::Quat::from_rotation_x(10f32.to_radians())
        * glam::Quat::from_rotation_y(20f32.to_radians())
        * glam::Quat::from_rotation_z(30f32.to_radians())
        * glam::Quat::from_rotation_y(90f32.to_radians());
    assert!(
        cam.rotation.dot(q).abs() > 1.0 - 1e-6,
        "{:?} vs {q:?}",
        cam.rotation
    );
    assert_eq!(s.shapes.len(), 4);
    assert_eq!(s.surfaces.len(), 3);
    match s.surfaces[1] {
        Surface::Brdf(m) => {
            assert_eq!((m.kt.r, m.kt.g, m.ior), (0.9, 0.8, 1.5));
            assert_eq!(m.attenuation, m.kt);
        }
        _ => panic!(),
    }
    assert_eq!(
        s.shapes[1].geometry,
        Geometry::Cuboid {
            min: Vec3::new(-1.0, 1.0, 1.0),
            max: Vec3::new(1.0, 4.0, 5.0)
        }
    );
    assert!(matches!(
        s.shapes[2].geometry,
        Geometry::Cylinder { radius: 0.5, .. }
    ));
    assert_eq!(
        s.surfaces[s.shapes[3].surface as usize],
        Surface::Light {
            le: Vec3::splat(5.0),
            two_sided: true
        }
    );
}

#[test]
fn errors_name_file_line_and_problem() {
    let cases = [
        ("screen 10\n", ":1: `screen` expects 2 values, got 1"),
        ("screen 0 10\n", ":1: `screen`: image sides must be"),
        ("screen 100000 100000\n", "image sides must be"),
        (
            "\nbrdf 1 1 1 0 0 0 abc\n",
            ":2: `brdf`: `abc` is not a number",
        ),
        (
            "brdf 1 1 1 0 0 0 1 1 1\n",
            ":1: `brdf` expects 7 or 11 values, got 9",
        ),
        ("brdf 1 1 1 0 0 0 NaN\n", "`NaN` is not a finite number"),
        ("brdf 1 1 1 0 0 0 inf\n", "is not a finite number"),
        ("brdf 1 1 1 0 0 0 1 1 1 1 0\n", "ior must be > 0"),
        ("teapot 1 2 3\n", ":1: unknown command `teapot`"),
        ("sphere 0 0 0 1\n", "comes before any `brdf` or `light`"),
        (
            "light 1 1 1\nsphere 0 0 0 -1\n",
            ":2: `sphere`: radius must be > 0",
        ),
        ("light 1 1 1\nbox 0 0 0 1 0 1\n", "has a zero side"),
        (
            "light 1 1 1\ncylinder 0 0 0 0 0 0 1\n",
            "axis has zero length",
        ),
        ("camera 0 0 0 0.5 w 3\n", "unknown orientation term `w`"),
        ("camera 0 0 0 0.5 q 0 0 0 0\n", "quaternion has zero length"),
        (
            "camera 0 0 0 0.5 x\n",
            "orientation term `x` needs an angle in degrees",
        ),
        (
            "light 1 1 1\nmesh m.obj 0 0 0 1 y 30 a 90 0 1\n",
            "orientation term `a` needs an angle and an axis",
        ),
        ("camera 0 0 0 -1\n", "ry = tan(fov/2) must be > 0"),
        (
            "light 1 1 1\nmesh nope.obj 0 0 0 1\n",
            ":2: `mesh nope.obj`:",
        ),
        (
            "light 1 1 1\nmesh x.ply 0 0 0 1\n",
            "is not an OBJ or glTF file",
        ),
        ("ambient 1 1 1\n", "the scene has no shapes"),
    ];
    for (text, want) in cases {
        let e = scn_err(text);
        assert!(
            e.contains("t.scn") && e.contains(want),
            "{text:?}: got `{e}`, wanted `{want}`"
        );
    }
    let e = Scene::load(std::path::Path::new("/nonexistent/x.scn"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/nonexistent/x.scn") && e.contains("cannot read"),
        "{e}"
    );
}

const QUAD_OBJ: &str = "mtllib quad.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 2 2
vn 0 0 1
usemtl glass
f 1//1 2//1 3//1
f 1//1 3//1 4//1
usemtl lamp
f 1 2 2
f 1 2 5
";

const QUAD_MTL: &str = "newmtl glass
Kd 0.1 0.2 0.3
Ks 0.5 0.5 0.5
Ns 100
Tf 0.9 0.8 0.7
Ni 1.5
newmtl lamp
Ke 4 4 4
";

#[test]
fn obj_with_mtl_and_placement() {
    let dir = tempdir();
    write(dir.path(), "quad.obj", QUAD_OBJ);
    write(dir.path(), "quad.mtl", QUAD_MTL);
    let s = Scene::load(&dir.path().join("quad.obj")).unwrap();
    // 4 faces, one degenerate (skipped with a warning)
    assert_eq!(s.shapes.len(), 3);
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("skipped 1 degenerate triangle")),
        "{:?}",
        s.warnings
    );
    let glass = match s.surfaces[s.shapes[0].surface as usize] {
        Surface::Brdf(m) => m,
        other => panic!("{other:?}"),
    };
    assert_eq!(
        (glass.kd.g, glass.ks.r, glass.alpha, glass.kt.b, glass.ior),
        (0.2, 0.5, 100.0, 0.7, 1.5)
    );
    assert_eq!(
        s.surfaces[s.shapes[2].surface as usize],
        Surface::Light {
            le: Vec3::splat(4.0),
            two_sided: false
        }
    );
    assert!(matches!(
        s.shapes[0].geometry,
        Geometry::Triangle { n: Some(_), .. }
    ));

    // Through a .scn `mesh` line: placed (translate * scale * rotate) and given the current brdf.
    write(
        dir.path(),
        "m.scn",
        "brdf 0.5 0.5 0.5 0 0 0 0\nmesh quad.obj 10 0 0 2 z 90\n",
    );
    let s = Scene::load(&dir.path().join("m.scn")).unwrap();
    assert!(s.surfaces.len() == 1 && s.shapes.iter().all(|sh| sh.surface == 0));
    let Geometry::Triangle { p, n, .. } = s.shapes[0].geometry else {
        panic!()
    };
    // (1, 0, 0) rotated 90 degrees about z is (0, 1, 0), scaled by 2, moved by 10 in x
    assert!((p[1] - Vec3::new(10.0, 2.0, 0.0)).length() < 1e-5, "{p:?}");
    assert!((n.unwrap()[0] - Vec3::Z).length() < 1e-5);
}

#[test]
fn obj_errors_name_the_line() {
    let dir = tempdir();
    let cases = [
        (
            "v 0 0 0\nv 1 0 x\n",
            "bad.obj:2: `v`: `x` is not a finite number",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
            "bad.obj:4: `f`: vertex index 7 is out of range",
        ),
        (
            "v 0 0 0\nv 1 0 0\nf 1 2\n",
            "bad.obj:3: `f` needs at least 3 corners",
        ),
        ("v 0 0 nan\n", "bad.obj:1:"),
    ];
    for (text, want) in cases {
        let p = write(dir.path(), "bad.obj", text);
        let e = Scene::load(&p).unwrap_err().to_string();
        assert!(e.contains(want), "{text:?}: `{e}`");
    }
}

/// A glTF file with a parent node (translate) and a child (scale), a camera,
/// one triangle, an emissive material and a transmissive one; the binary
/// buffer sits beside it.
fn write_gltf(dir: &std::path::Path) -> std::path::PathBuf {
    let mut bin = Vec::new();
    for v in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in v {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    bin.extend_from_slice(&[0, 0]);
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    let json = r#"{
  "asset": {"version": "2.0"},
  "extensionsUsed": ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume", "KHR_materials_emissive_strength"],
  "scene": 0,
  "scenes": [{"nodes": [0, 3, 4]}],
  "nodes": [
    {"translation": [0, 0, -5], "children": [1, 2]},
    {"mesh": 0, "scale": [2, 2, 2]},
    {"mesh": 1, "translation": [3, 0, 0]},
    {"camera": 0, "translation": [0, 1, 4]},
    {"mesh": 2, "translation": [0, 9, 0]}
  ],
  "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
  "buffers": [{"uri": "tri.bin", "byteLength": 44}],
  "bufferViews": [
    {"buffer": 0, "byteOffset": 0, "byteLength": 36},
    {"buffer": 0, "byteOffset": 36, "byteLength": 6}
  ],
  "accessors": [
    {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
    {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}
  ],
  "materials": [
    {"pbrMetallicRoughness": {"baseColorFactor": [1, 0.5, 0.25, 1], "metallicFactor": 0, "roughnessFactor": 0.5},
     "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.33},
                    "KHR_materials_volume": {"attenuationColor": [0.25, 1, 1], "attenuationDistance": 2.0}}},
    {"emissiveFactor": [1, 1, 1], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 5}},
     "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]}},
    {"emissiveFactor": [1, 1, 1], "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0}}
  ],
  "meshes": [
    {"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]},
    {"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 1}]},
    {"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 2}]}
  ]
}"#;
    write(dir, "t.gltf", json)
}

#[test]
fn gltf_hierarchy_camera_and_materials() {
    let dir = tempdir();
    let p = write_gltf(dir.path());
    let s = Scene::load(&p).unwrap();
    assert_eq!(s.shapes.len(), 3);
    let Geometry::Triangle { p: v, .. } = s.shapes[0].geometry else {
        panic!()
    };
    // parent translate (0,0,-5) then child scale 2
    assert!((v[1] - Vec3::new(2.0, 0.0, -5.0)).length() < 1e-6, "{v:?}");
    let Geometry::Triangle { p: v, .. } = s.shapes[1].geometry else {
        panic!()
    };
    assert!((v[0] - Vec3::new(3.0, 0.0, -5.0)).length() < 1e-6);
    let cam = s.camera.unwrap();
    assert!((cam.eye - Vec3::new(0.0, 1.0, 4.0)).length() < 1e-6);
    assert!((cam.ry - 0.4f32.tan()).abs() < 1e-6);
    let Surface::Brdf(m) = s.surfaces[s.shapes[0].surface as usize] else {
        panic!()
    };
    assert_eq!(m.kd.r, 0.0); // fully transmissive: no diffuse
    assert_eq!((m.kt.r, m.kt.g, m.ior), (1.0, 0.5, 1.33));
    // attenuation per unit distance: 0.25^(1/2) = 0.5
    assert!((m.attenuation.r - 0.5).abs() < 1e-6 && m.attenuation.g == 1.0);
    // roughness 0.5 -> a = 0.25 -> alpha = 2 / a^2 - 2 = 30
    assert!((m.alpha - 30.0).abs() < 1e-3);
    assert_eq!(
        s.surfaces[s.shapes[1].surface as usize],
        Surface::Light {
            le: Vec3::splat(5.0),
            two_sided: false
        }
    );
    // emissive with a base colour: emits and reflects
    match s.surfaces[s.shapes[2].surface as usize] {
        Surface::Emissive { le, material, .. } => {
            assert_eq!((le, material.kd.g), (Vec3::ONE, 0.5));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn gltf_errors_name_the_file() {
    let dir = tempdir();
    let p = write(
        dir.path(),
        "bad.gltf",
        "{\"asset\": {\"version\": \"2.0\"}, \"buffers\": [{\"uri\": \"missing.bin\", \"byteLength\": 4}]}",
    );
    let e = Scene::load(&p).unwrap_err().to_string();
    assert!(e.contains("bad.gltf"), "{e}");
    let p = write(dir.path(), "junk.glb", "not a glb");
    let e = Scene::load(&p).unwrap_err().to_string();
    assert!(e.contains("junk.glb") && e.contains("invalid glTF"), "{e}");
}

#[test]
fn kd_plus_ks_above_one_is_accepted_with_a_warning() {
    let s = scn("light 1 1 1\nsphere 0 0 0 1\nbrdf 0.8 0.8 0.8 0.5 0.5 0.5 10\nsphere 0 3 0 1\n")
        .unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("t.scn:3") && w.contains("Kd + Ks > 1")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn a_second_screen_line_is_a_warning_naming_both_sizes() {
    let s = scn("screen 64 48\nlight 1 1 1\nsphere 0 0 0 1\nscreen 32 24\n").unwrap();
    assert_eq!(s.size, Some((32, 24)));
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("t.scn:4") && w.contains("32 x 24 replaces the earlier 64 x 48")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn absurd_mesh_sizes_fail_early_with_a_clear_error() {
    // A glTF file that declares three billion indices in a few bytes.
    let dir = tempdir();
    let p = write_gltf(dir.path());
    let json = std::fs::read_to_string(&p).unwrap().replace(
        "{\"bufferView\": 1, \"componentType\": 5123, \"count\": 3,",
        "{\"bufferView\": 1, \"componentType\": 5125, \"count\": 3000000000,",
    );
    assert!(json.contains("3000000000"));
    std::fs::write(&p, json).unwrap();
    let t = std::time::Instant::now();
    let e = Scene::load(&p).unwrap_err().to_string();
    assert!(e.contains("t.gltf"), "{e}");
    assert!(
        t.elapsed() < std::time::Duration::from_secs(2),
        "took {:?}",
        t.elapsed()
    );
}

/// An OBJ without normals shades smooth across gentle folds (every corner
/// gets the angle-weighted normal of the faces around it) and keeps a cube's
/// 90° edges flat.
#[test]
fn obj_without_normals_gets_smooth_normals_within_the_crease() {
    let dir = tempdir();
    // A strip folded by 20° along x = 1, and a unit cube sharing its corners.
    let fold = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0.364\nv 2 1 0.364\n\
                f 1 2 3\nf 1 3 4\nf 2 5 6\nf 2 6 3\n";
    let mut cube = String::new();
    for i in 0..8 {
        cube += &format!("v {} {} {}\n", i & 1, (i >> 1) & 1, i >> 2);
    }
    for q in [
        [1, 3, 4, 2],
        [5, 6, 8, 7],
        [1, 2, 6, 5],
        [3, 7, 8, 4],
        [1, 5, 7, 3],
        [2, 4, 8, 6],
    ] {
        cube += &format!(
            "f {} {} {}\nf {} {} {}\n",
            q[0], q[1], q[2], q[0], q[2], q[3]
        );
    }
    for (name, text, smooth) in [("fold.obj", fold, true), ("cube.obj", cube.as_str(), false)] {
        write(dir.path(), name, text);
        let s = Scene::load(&dir.path().join(name)).unwrap();
        for shape in &s.shapes {
            let Geometry::Triangle { p, n, .. } = &shape.geometry else {
                panic!("{name}: not a triangle")
            };
            let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            match (smooth, n) {
                (false, None) => {}
                (true, Some(n)) => {
                    // Corners on the fold line lean 10° (half the fold) from
                    // each face; the others keep their face's normal.
                    for (v, n) in p.iter().zip(n) {
                        let deg = n.angle_between(face).to_degrees();
                        let on_fold = (v.x - 1.0).abs() < 1e-6;
                        let want = if on_fold { 10.0 } else { 0.0 };
                        assert!((deg - want).abs() < 0.01, "{name}: corner {v} at {deg}°");
                    }
                }
                _ => panic!("{name}: shading normals {n:?}, wanted smooth = {smooth}"),
            }
        }
    }
}

/// A mesh whose every triangle is degenerate says so (not "no
/// triangles"); an OBJ whose material library is missing names it.
#[test]
fn degenerate_meshes_and_missing_material_libraries_are_named() {
    let dir = tempdir();
    write(
        dir.path(),
        "flat.obj",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
    );
    let p = write(
        dir.path(),
        "t.scn",
        "light 1 1 1\nsphere 0 0 0 1\nmesh flat.obj 0 0 0 1\n",
    );
    let e = Scene::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("t.scn:3") && e.contains("every triangle of the file is degenerate"),
        "{e}"
    );
    write(
        dir.path(),
        "m.obj",
        "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
    );
    let s = Scene::load(&dir.path().join("m.obj")).unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("materials of `gone.mtl` not loaded")),
        "{:?}",
        s.warnings
    );
}
