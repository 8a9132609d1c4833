//! `[camera]` overrides the scene's camera; files without one are framed
//! from the front right and above.

mod common;

use common::*;

/// A lone light sphere at +X: the scene's camera looks along −Z past it.
const SCENE: &str = "screen 16 16\ncamera 0 0 0 0.3\nlight 2 2 2\nsphere 5 0 0 0.5\n";

#[test]
fn from_and_to_aim_the_camera() {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", SCENE, 1, 16, 16, "diffuse");
    let centre = |sets: &[&str]| render_film(&p, sets).region_mean(7, 7, 9, 9, 0).0;
    assert_eq!(centre(&[]), 0.0, "the scene's own camera misses the light");
    let aimed = ["camera.from=[0, 0, 0]", "camera.to=[5, 0, 0]"];
    assert_eq!(centre(&aimed), 2.0);
    // `to` defaults to the bounds' centre, the light itself here.
    assert_eq!(centre(&["camera.from=[0, 3, 1]"]), 2.0);
    // A narrow field: the light fills the picture, corners too.
    let film = render_film(&p, &[aimed[0], aimed[1], "camera.fov=4"]);
    assert_eq!(film.region_mean(0, 0, 1, 1, 0).0, 2.0);
}

#[test]
fn bad_cameras_name_the_key() {
    let dir = tempdir();
    let p = scene_pipeline(dir.path(), "s.scn", SCENE, 1, 16, 16, "diffuse");
    let fails = |sets: &[&str], want: &str| {
        let mut args = vec![];
        for s in sets {
            args.extend(["--set", s]);
        }
        let o = run_headless(&p, &dir.path().join("out"), &args);
        let e = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!o.status.success() && e.contains(want), "{sets:?}: {e}");
    };
    fails(&["camera.fov=180"], "camera.fov");
    fails(&["camera.from=[1, 2]"], "camera.from must be three");
    // Each rule of a view says which failed, on the argument that set it.
    fails(
        &["camera.from=[5, 0, 0]", "camera.to=[5, 0, 0]"],
        "--set camera.to=[5, 0, 0]: the camera is at [5, 0, 0] and looks at [5, 0, 0], the same point",
    );
    fails(
        &["camera.from=[0, 0, 0]", "camera.to=[0, 4, 0]"],
        "--set camera.to=[0, 4, 0]: camera.up [0, 1, 0] points along the view from [0, 0, 0] to [0, 4, 0]",
    );
    // The up rule names the `up` that is written.
    fails(
        &[
            "camera.from=[0, 0, 0]",
            "camera.to=[4, 0, 0]",
            "camera.up=[1, 0, 0]",
        ],
        "--set camera.up=[1, 0, 0]: camera.up [1, 0, 0] points along the view",
    );
}

#[test]
fn files_without_a_camera_are_seen_from_the_front_right_above() {
    // A unit cube whose three faces towards +X, +Y, +Z glow red, green,
    // blue: a three-quarter view sees all three, a view from +Z only blue.
    let dir = tempdir();
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
               mtllib c.mtl\nusemtl px\nf 2 3 7\nf 2 7 6\nusemtl py\nf 4 8 7\nf 4 7 3\n\
               usemtl pz\nf 5 6 7\nf 5 7 8\nusemtl rest\nf 1 4 3\nf 1 3 2\nf 1 5 8\nf 1 8 4\nf 1 2 6\nf 1 6 5\n";
    let mtl = "newmtl px\nKe 1 0 0\nnewmtl py\nKe 0 1 0\nnewmtl pz\nKe 0 0 1\nnewmtl rest\nKd 0.5 0.5 0.5\n";
    write(dir.path(), "c.mtl", mtl);
    let p = scene_pipeline(dir.path(), "c.obj", obj, 4, 32, 32, "diffuse");
    let film = render_film(&p, &[]);
    for c in 0..3 {
        let (m, _) = film.region_mean(0, 0, 32, 32, c);
        assert!(
            m > 0.02,
            "channel {c} (the face towards {}) is not seen: {m}",
            ["+X", "+Y", "+Z"][c]
        );
    }
}
