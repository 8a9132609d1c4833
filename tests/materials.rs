//! Per-material plugins: `[[materials.assign]]` binds materials by name to
//! a plugin and options; `[materials.params.PLUGIN]` tables hold options
//! per plugin, ignored where that plugin is not used.

mod common;

use common::*;

/// Walls, a glass sphere and a metal sphere, named by trailing comments.
const ROOM: &str = "screen 32 24\ncamera 0 1 3.5 0.5\n\
brdf 0.7 0.7 0.7  0 0 0  0      # walls\nbox -2 -0.1 -2  4 0.1 4\n\
light 10 10 10\nsphere 0 2.5 0 0.3\n\
brdf 0 0 0  0 0 0  1e9  1 1 1  1.5   # glass\nsphere -0.5 0.4 0 0.4\n\
brdf 0 0 0  1 1 1  20     # metal\nsphere 0.5 0.4 0 0.4\n";

fn pipeline(dir: &std::path::Path, materials: &str) -> std::path::PathBuf {
    write(dir, "s.scn", ROOM);
    let text = pipeline_text("s.scn", 4, 32, 24, "diffuse")
        .replace("[materials]\nbrdf = \"diffuse\"\n", "");
    write(
        dir,
        "p.toml",
        &format!("{text}[materials]\nbrdf = \"diffuse\"\n{materials}"),
    )
}

const ASSIGN: &str = "[materials.params.ggx]\nfresnel = \"schlick\"\n\
[[materials.assign]]\nmatch = \"glass\"\nbrdf = \"ggx\"\nparams = { fresnel = \"dielectric\" }\n\
[[materials.assign]]\nmatch = \"met*\"\nbrdf = \"ggx\"\n";

#[test]
fn materials_get_the_plugin_their_name_matches() {
    let dir = tempdir();
    // Under `diffuse` alone glass and metal (Kd = 0) are black.
    let plain = render_film(&pipeline(dir.path(), ""), &[]);
    let assigned = render_film(&pipeline(dir.path(), ASSIGN), &[]);
    // The spheres: 4 × 4 pixels at their centres (12.6, 16) and (19.4, 16).
    let (glass0, _) = plain.region_mean(11, 14, 15, 18, 1);
    let (glass1, _) = assigned.region_mean(11, 14, 15, 18, 1);
    let (metal0, _) = plain.region_mean(17, 14, 21, 18, 1);
    let (metal1, _) = assigned.region_mean(17, 14, 21, 18, 1);
    assert!(
        glass0 < 0.002 && metal0 < 0.002 && glass1 > 0.02 && metal1 > 0.02,
        "glass {glass0} -> {glass1}, metal {metal0} -> {metal1}"
    );
    // The log lists each plugin with its options and materials.
    let o = run_headless(&pipeline(dir.path(), ASSIGN), &dir.path().join("out"), &[]);
    let out = ok_stdout(&o);
    assert!(
        out.contains("materials: diffuse (walls), ggx {fresnel = \"dielectric\"} (glass), ggx {fresnel = \"schlick\"} (metal)"),
        "{out}"
    );
}

#[test]
fn options_of_an_unused_plugin_are_ignored_and_a_swap_is_one_line() {
    let dir = tempdir();
    let p = pipeline(
        dir.path(),
        "[materials.params.ggx]\nfresnel = \"dielectric\"\n",
    );
    ok_stdout(&run_headless(&p, &dir.path().join("out"), &[]));
    ok_stdout(&run_headless(
        &p,
        &dir.path().join("out"),
        &["--set", "materials.brdf=\"ggx\""],
    ));
    // Misspelt, in a plugin that is used: an error naming where.
    let p = pipeline(
        dir.path(),
        "[materials.params.ggx]\nfresnell = \"dielectric\"\n",
    );
    let o = run_headless(
        &p,
        &dir.path().join("out"),
        &["--set", "materials.brdf=\"ggx\""],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("fresnell") && e.contains("p.toml:"),
        "{e}"
    );
}

#[test]
fn bad_assignments_are_named() {
    let dir = tempdir();
    // A match for no material: a warning listing the scene's names.
    let p = pipeline(
        dir.path(),
        "[[materials.assign]]\nmatch = \"wood*\"\nbrdf = \"phong\"\n",
    );
    let out = ok_stdout(&run_headless(&p, &dir.path().join("out"), &[]));
    assert!(
        out.contains("`match = \"wood*\"` matches no material")
            && out.contains("walls, glass, metal"),
        "{out}"
    );
    // A plugin that does not exist, and an option the plugin does not know.
    for (assign, want) in [
        ("match = \"glass\"\nbrdf = \"nosuch\"\n", "nosuch"),
        (
            "match = \"glass\"\nbrdf = \"ggx\"\nparams = { frenel = 1 }\n",
            "frenel",
        ),
        ("match = \"[glass\"\nbrdf = \"ggx\"\n", "not a glob"),
    ] {
        let p = pipeline(dir.path(), &format!("[[materials.assign]]\n{assign}"));
        let o = run_headless(&p, &dir.path().join("out"), &[]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && e.contains(want), "{assign}: {e}");
    }
}
