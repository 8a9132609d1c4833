//! Shadow rays through absorbing media: a light connection is attenuated by
//! the medium its ray travels through. Held by agreement with BRDF sampling
//! alone (the `bsdf` integrator), whose segments were always attenuated by
//! the medium they cross: before the fix, a light inside an absorbing glass
//! sphere was not attenuated when connected from the sphere's outer
//! surface, and an outside light connected from the inner surface was
//! attenuated all the way to the light.

mod common;

use common::*;

/// Rough tinted glass (GGX a ≈ 0.3, Beer 0.3/0.6/0.9 per unit, ior 1.5).
const GLASS: &str = "brdf 0 0 0  0 0 0  20  0.3 0.6 0.9  1.5\n";

fn agree(scene: &str, passes: u32, what: &str) {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", scene, passes, 32, 32, "ggx");
    let p = write(
        dir.path(),
        "p.toml",
        &(std::fs::read_to_string(&p).unwrap() + "[materials.params]\nfresnel = \"dielectric\"\n"),
    );
    let mis = render_film(&p, &[]);
    let bsdf = render_film(&p, &["render.integrator=\"bsdf\""]);
    assert_films_agree(&mis, &bsdf, 8, 5.0, what);
}

#[test]
fn a_light_inside_absorbing_glass_is_attenuated_on_the_way_out() {
    let scene = format!(
        "screen 32 32\ncamera 0 0 3.2 0.4\nlight 30 30 30\nsphere 0 0 0 0.25\n{GLASS}sphere 0 0 0 1\n"
    );
    agree(&scene, 256, "light inside glass");
}

#[test]
fn light_reaching_into_absorbing_glass_is_attenuated_inside_only() {
    // A glass block on a floor, lit from behind it: connections from the
    // inside of its back face leave it at once and cross only air to the
    // light (the old rule attenuated them by the glass all the way, 0.3^2.5
    // in red).
    let scene = format!(
        "screen 32 32\ncamera 0 1 3 0.45\nbrdf 0.6 0.6 0.6  0 0 0  0\nbox -2 -0.1 -2  4 0.1 4\nlight 20 20 20\nsphere 0.3 0.8 -3 0.5\n{GLASS}box -0.6 0 -0.6  1.2 1.2 1.2\n"
    );
    agree(&scene, 256, "glass block");
}
