//! `snell bench`: the figures come out, in JSON too, and bad scenes are errors.

mod common;
use common::*;

#[test]
fn bench_reports_every_stage_for_a_generated_mesh() {
    let o = snell()
        .args([
            "bench", "--scene", "gen:2000", "--scene", "room", "--spp", "1",
        ])
        .args([
            "--size",
            "32x24",
            "--rays",
            "4096",
            "--json",
            "--threads",
            "2",
        ])
        .output()
        .unwrap();
    let out = ok_stdout(&o);
    // Standard output is the JSON alone, so it pipes into a parser.
    let figs: serde_json::Value = serde_json::from_str(&out).unwrap();
    let figs = figs.as_array().unwrap();
    assert_eq!(figs.len(), 2);
    let mesh = &figs[0];
    let tris = mesh["triangles"].as_u64().unwrap();
    assert!((1800..=2200).contains(&tris), "{mesh}");
    for key in [
        "build_mprims_s",
        "primary_mrays_s",
        "primary_packet_mrays_s",
        "embree_view_mrays_s",
        "embree_view_packet_mrays_s",
        "incoherent_mrays_s",
        "shadow_mrays_s",
        "msamples_s",
        "bytes_per_prim",
        "incoherent_nodes_per_ray",
        "incoherent_prims_per_ray",
        "render_traversal_mrays_s",
        "traversal_bound_msamples_s",
    ] {
        let v = mesh[key].as_f64().unwrap();
        assert!(v > 0.0 && v.is_finite(), "{key} = {v}");
    }
    // The replayed rays are the render's own: with one pass, as many per
    // sample as the render counted (the log sees each traced ray once).
    for f in figs {
        let (rate, bound, rps) = (
            f["render_traversal_mrays_s"].as_f64().unwrap(),
            f["traversal_bound_msamples_s"].as_f64().unwrap(),
            f["rays_per_sample"].as_f64().unwrap(),
        );
        assert!(rps >= 1.0, "{f}");
        assert!((bound * rps / rate - 1.0).abs() < 1e-9, "{f}");
    }
    // The room: triangles with shading normals and analytic shapes, within
    // the 100-bytes-per-primitive budget.
    assert!(figs[1]["analytic"].as_u64().unwrap() > 0);
    assert!(
        figs[1]["bytes_per_prim"].as_f64().unwrap() <= 100.0,
        "{}",
        figs[1]
    );
}

#[test]
fn bench_rejects_unknown_scenes_and_sizes() {
    let o = snell()
        .args(["bench", "--scene", "nowhere"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown bench scene `nowhere`"));
    let o = snell().args(["bench", "--size", "big"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--size must be WxH"));
    // A path that is not there is named as a file, not as a scene name.
    let o = snell()
        .args(["bench", "--scene", "nowhere.scn"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot read scene `nowhere.scn`"));
    // A plugin the bench cannot load is blamed on `--integrator`, not on
    // the bench's own pipeline file, and that file's directory is removed.
    let tmp = tempdir();
    let o = snell()
        .args([
            "bench",
            "--integrator",
            "nope",
            "--spp",
            "1",
            "--size",
            "8x8",
        ])
        .env("TMPDIR", tmp.path())
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("--integrator nope: no integrator plugin named `nope`"),
        "{e}"
    );
    assert!(!e.contains("bench.toml"), "{e}");
    let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}
