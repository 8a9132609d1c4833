//! Emitters per format: OBJ `Ke` and glTF emissive surfaces emit from the
//! front only (glTF: both sides when `doubleSided`), the seed's `light`
//! from both; `light.two_sided` overrides.

mod common;

use common::*;

/// A 2 × 2 quad at y = 1 facing down (−Y), emitting Ke = 3.
const QUAD_OBJ: &str =
    "mtllib q.mtl\nusemtl lamp\nv -1 1 -1\nv 1 1 -1\nv 1 1 1\nv -1 1 1\nf 1 2 3\nf 1 3 4\n";

fn quad_scene(dir: &std::path::Path, rest: &str) -> std::path::PathBuf {
    write(dir, "q.obj", QUAD_OBJ);
    write(dir, "q.mtl", "newmtl lamp\nKe 3 3 3\n");
    let scene = format!("screen 16 16\ncamera 0 0 5 0.4\nmesh q.obj 0 0 0 1\n{rest}");
    scene_pipeline(dir, "s.scn", &scene, 4, 16, 16, "diffuse")
}

#[test]
fn an_obj_lamp_is_dark_from_behind_unless_two_sided() {
    let dir = tempdir();
    let p = quad_scene(dir.path(), "");
    let centre = |sets: &[&str]| render_film(&p, sets).region_mean(6, 6, 10, 10, 0).0;
    let below = ["camera.from=[0, -2, 0.01]", "camera.to=[0, 1, 0]"];
    let above = ["camera.from=[0, 4, 0.01]", "camera.to=[0, 1, 0]"];
    assert_eq!(centre(&below), 3.0, "the front");
    assert_eq!(centre(&above), 0.0, "the back");
    assert_eq!(centre(&[above[0], above[1], "light.two_sided=true"]), 3.0);
}

#[test]
fn a_one_sided_lamp_lights_nothing_behind_it() {
    // A diffuse sphere above the lamp, seen from the side: lit only when
    // the lamp emits upwards too.
    let dir = tempdir();
    let p = quad_scene(dir.path(), "brdf 0.8 0.8 0.8  0 0 0  0\nsphere 0 2 0 0.5\n");
    let side = ["camera.from=[3, 2, 0]", "camera.to=[0, 2, 0]"];
    let total = |sets: &[&str]| render_film(&p, sets).region_mean(0, 0, 16, 16, 1).0;
    assert_eq!(total(&side), 0.0);
    assert!(total(&[side[0], side[1], "light.two_sided=true"]) > 0.01);
}
