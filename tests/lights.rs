//! Area lights of every shape against closed forms: a diffuse floor under a
//! sphere, a box face and a triangle-mesh quad must have the radiance
//! ρ · L · F (F the point-to-light form factor); for cylinders, whose form
//! factor has no short closed form, every MIS weighting must agree.

mod common;
use common::*;

const RHO: f64 = 0.5;

/// Renders a floor (top face at y = 0, albedo 0.5) lit by `light`, seen
/// from straight above through a narrow lens; returns mean and standard
/// error of the central pixels (green channel).
fn floor_radiance(light: &str, extra_files: &[(&str, &str)], sets: &[&str]) -> (f64, f64) {
    let dir = tempdir();
    for (name, text) in extra_files {
        write(dir.path(), name, text);
    }
    let scene = format!(
        "screen 16 16\ncamera 0 1 0 0.002 x -90\nbrdf 0.5 0.5 0.5 0 0 0 0\nbox -50 -1 -50 100 1 100\n{light}"
    );
    let p = scene_pipeline(dir.path(), "s.scn", &scene, 512, 16, 16, "diffuse");
    let film = render_film(&p, sets);
    film.region_mean(4, 4, 12, 12, 1)
}

fn assert_close(what: &str, (mean, se): (f64, f64), expected: f64) {
    assert!(
        (mean - expected).abs() < 4.0 * se && se < 0.02 * expected,
        "{what}: {mean} ± {se}, expected {expected}"
    );
}

/// Form factor from a point to a parallel rectangle `2x × 2y` centred `h` above it.
fn rectangle_form_factor(x: f64, y: f64, h: f64) -> f64 {
    let (a, b) = (x / h, y / h);
    let corner = (a / (1.0 + a * a).sqrt() * (b / (1.0 + a * a).sqrt()).atan()
        + b / (1.0 + b * b).sqrt() * (a / (1.0 + b * b).sqrt()).atan())
        / (2.0 * std::f64::consts::PI);
    4.0 * corner
}

#[test]
fn sphere_light_matches_the_closed_form() {
    // E = π L sin²α with sin α = r / d, so L_floor = ρ L (r/d)².
    let expected = RHO * 2.0 * (0.5f64 / 2.0).powi(2);
    for mis in ["power", "balance", "half"] {
        let set = format!("render.params.mis=\"{mis}\"");
        assert_close(
            mis,
            floor_radiance("light 2 2 2\nsphere 0 2 0 0.5\n", &[], &[&set]),
            expected,
        );
    }
}

#[test]
fn box_light_matches_the_closed_form() {
    // A slab whose underside is a 1 x 0.6 rectangle 1.5 above the floor (its
    // sides hide behind the underside as seen from the point below).
    let expected = RHO * 3.0 * rectangle_form_factor(0.5, 0.3, 1.5);
    let r = floor_radiance("light 3 3 3\nbox -0.5 1.5 -0.3  1 0.01 0.6\n", &[], &[]);
    assert_close("box", r, expected);
}

#[test]
fn triangle_mesh_light_matches_the_closed_form() {
    // The same rectangle as two triangles from an OBJ file, facing down.
    let quad = "v -0.5 0 -0.3\nv 0.5 0 -0.3\nv 0.5 0 0.3\nv -0.5 0 0.3\nf 1 2 3\nf 1 3 4\n";
    let expected = RHO * 3.0 * rectangle_form_factor(0.5, 0.3, 1.5);
    let r = floor_radiance(
        "light 3 3 3\nmesh quad.obj 0 1.5 0 1\n",
        &[("quad.obj", quad)],
        &[],
    );
    assert_close("triangles", r, expected);
}

#[test]
fn cylinder_light_agrees_across_mis_weightings() {
    let light = "light 2 2 2\ncylinder -0.6 1.2 0  1.2 0 0  0.2\n";
    let power = floor_radiance(light, &[], &["render.seed=1"]);
    for (mis, seed) in [("half", 2), ("balance", 3)] {
        let sets = [
            format!("render.params.mis=\"{mis}\""),
            format!("render.seed={seed}"),
        ];
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        let other = floor_radiance(light, &[], &sets);
        let z = (power.0 - other.0).abs() / (power.1.powi(2) + other.1.powi(2)).sqrt();
        assert!(
            z < 4.0,
            "cylinder: power {power:?} vs {mis} {other:?} (z = {z})"
        );
    }
}
