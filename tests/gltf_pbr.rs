//! glTF files as their authors meant them: the `gltf-pbr` plugin by
//! default, textures read where the UVs say (sRGB decoded, filtered,
//! transformed), alpha cut-outs, and clear errors for images that cannot
//! be decoded. Scenes are generated here: a unit quad facing the camera.

mod common;
use common::*;
use std::path::{Path, PathBuf};

/// sRGB-encoded colours of the texture's quadrants: top-left, top-right,
/// bottom-left, bottom-right (as the image shows them, row 0 at the top).
const QUADRANTS: [[u8; 4]; 4] = [
    [200, 40, 40, 255],
    [40, 200, 40, 255],
    [40, 40, 200, 0],
    [230, 230, 230, 0],
];

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A 16 × 16 PNG of four solid quadrants.
fn write_png(dir: &Path) {
    let img = image::RgbaImage::from_fn(16, 16, |x, y| {
        image::Rgba(QUADRANTS[(y / 8 * 2 + x / 8) as usize])
    });
    img.save(dir.join("quadrants.png")).unwrap();
}

/// A glTF file `name`: a 2 × 2 quad at z = 0 facing +Z, UV (0, 0) at its
/// top-left corner, seen square-on by the file's camera from z = 2 (it
/// fills the picture); `material` is the quad's material JSON.
fn write_quad(dir: &Path, name: &str, material: &str, with_texture: bool) -> PathBuf {
    let mut bin = Vec::new();
    for v in [
        [-1f32, -1.0, 0.0],
        [1.0, -1.0, 0.0],
        [1.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
    ] {
        for c in v {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in [[0f32, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]] {
        for c in t {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
    let images = if with_texture {
        r#""images": [{"uri": "quadrants.png"}], "samplers": [{"wrapS": 33071, "wrapT": 33071}], "textures": [{"source": 0, "sampler": 0}],"#
    } else {
        ""
    };
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 1]}}],
  "nodes": [{{"mesh": 0}}, {{"camera": 0, "translation": [0, 0, 2]}}],
  "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.8, "znear": 0.1}}}}],
  "buffers": [{{"uri": "{name}.bin", "byteLength": 92}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 32}},
    {{"buffer": 0, "byteOffset": 80, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}},
    {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ],
  {images}
  "materials": [{material}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 2, "material": 0}}]}}]
}}"#
    );
    write(dir, &format!("{name}.gltf"), &json)
}

/// A pipeline rendering `scene` at 32 × 32 under a uniform environment,
/// with `brdf` unless it is empty (then the glTF default applies).
fn quad_pipeline(
    dir: &Path,
    scene: &Path,
    integrator: &str,
    passes: u32,
    env: f32,
    brdf: &str,
) -> PathBuf {
    let mut b = Builder::new(scene)
        .set("render.integrator", integrator)
        .set("render.passes", passes)
        .size(32, 32)
        .set("environment.color", vec![env, env, env])
        .export("image.exr");
    if !brdf.is_empty() {
        b = b.set("materials.brdf", brdf);
    }
    b.write(dir.join(format!(
        "{}.toml",
        scene.file_stem().unwrap().to_string_lossy()
    )))
    .unwrap()
}

/// A new directory holding [`write_quad`]'s quad with a texture, the
/// quadrants' PNG beside it.
fn textured_quad(name: &str, material: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempdir();
    write_png(dir.path());
    let quad = write_quad(dir.path(), name, material, true);
    (dir, quad)
}

/// Pixel region of quadrant `q` away from its edges (texels blend across
/// the quadrant boundaries under bilinear filtering).
fn inner(q: usize) -> (u32, u32, u32, u32) {
    let (x0, y0) = ((q as u32 % 2) * 16 + 4, (q as u32 / 2) * 16 + 4);
    (x0, y0, x0 + 8, y0 + 8)
}

#[test]
fn a_base_colour_texture_reads_as_the_factor_it_holds_where_the_uvs_say() {
    let (dir, textured) = textured_quad(
        "textured",
        r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0, "roughnessFactor": 0.5}}"#,
    );
    let film = render_film(
        &quad_pipeline(dir.path(), &textured, "albedo", 32, 1.0, ""),
        &[],
    );
    for (q, c) in QUADRANTS.iter().enumerate() {
        let lin = c.map(srgb_to_linear);
        let factor = write_quad(
            dir.path(),
            &format!("factor{q}"),
            &format!(
                r#"{{"pbrMetallicRoughness": {{"baseColorFactor": [{}, {}, {}, 1], "metallicFactor": 0, "roughnessFactor": 0.5}}}}"#,
                lin[0], lin[1], lin[2]
            ),
            false,
        );
        let reference = render_film(
            &quad_pipeline(dir.path(), &factor, "albedo", 32, 1.0, ""),
            &[],
        );
        let (x0, y0, x1, y1) = inner(q);
        for ch in 0..3 {
            let (a, sa) = film.region_mean(x0, y0, x1, y1, ch);
            let (b, sb) = reference.region_mean(x0, y0, x1, y1, ch);
            assert!(
                (a - b).abs() <= 5.0 * (sa * sa + sb * sb).sqrt() + 2e-3,
                "quadrant {q} channel {ch}: textured {a:.4} ± {sa:.4}, factor {b:.4} ± {sb:.4}"
            );
        }
    }
    // The dominant channel of each coloured quadrant is where the image has it.
    let (x0, y0, x1, y1) = inner(0);
    assert!(film.region_mean(x0, y0, x1, y1, 0).0 > 3.0 * film.region_mean(x0, y0, x1, y1, 1).0);
    let (x0, y0, x1, y1) = inner(3);
    assert!(
        film.region_mean(x0, y0, x1, y1, 1).0
            > 3.0 * film.region_mean(x0, y0, x1, y1, 2).0.min(0.2)
    );
}

/// An emissive texture varies what a surface sends: seen from the camera
/// (under a black sky, so emission is all there is), each quadrant of the
/// quad shows its texel's linear colour times `emissiveFactor`. Light
/// sampling cannot pick such a surface, but a path that meets it counts
/// what it sends there.
#[test]
fn an_emissive_texture_is_seen_where_the_uvs_say() {
    let (dir, glowing) = textured_quad(
        "glowing",
        r#"{"pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}, "emissiveTexture": {"index": 0}, "emissiveFactor": [2, 2, 2]}"#,
    );
    for kernel in ["kernel", "plugins"] {
        let film = render_film(
            &quad_pipeline(dir.path(), &glowing, "path", 4, 0.0, ""),
            &[&format!("render.kernel=\"{kernel}\"")],
        );
        for (q, c) in QUADRANTS.iter().enumerate() {
            let lin = c.map(srgb_to_linear);
            let (x0, y0, x1, y1) = inner(q);
            for (ch, &texel) in lin.iter().take(3).enumerate() {
                let (m, _) = film.region_mean(x0, y0, x1, y1, ch);
                let want = 2.0 * texel as f64;
                assert!(
                    (m - want).abs() <= 1e-3 + 1e-3 * want,
                    "{kernel}: quadrant {q} channel {ch}: {m:.5}, the texture says {want:.5}"
                );
            }
        }
    }
}

#[test]
fn an_alpha_mask_cuts_the_surface_away_and_the_environment_shows_through() {
    let dir = tempdir();
    write_png(dir.path());
    // The bottom half of the texture has alpha 0: that half of the quad is absent.
    let masked = write_quad(
        dir.path(),
        "masked",
        r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0}, "alphaMode": "MASK", "alphaCutoff": 0.5}"#,
        true,
    );
    let film = render_film(
        &quad_pipeline(dir.path(), &masked, "path", 4, 0.25, ""),
        &[],
    );
    for ch in 0..3 {
        // Rays through the cut-out see the environment itself: exactly 0.25.
        let (m, s) = film.region_mean(0, 18, 32, 32, ch);
        assert!(
            (m - 0.25).abs() < 1e-6 && s < 1e-6,
            "channel {ch}: {m} ± {s}"
        );
        // The top half reflects it, coloured by the texture: not 0.25.
        let (top, _) = film.region_mean(0, 0, 32, 14, ch);
        assert!((top - 0.25).abs() > 1e-3, "channel {ch}: top {top}");
    }
}

#[test]
fn gltf_files_get_gltf_pbr_unless_the_pipeline_names_a_plugin() {
    let dir = tempdir();
    let quad = write_quad(
        dir.path(),
        "metal",
        r#"{"name": "gold", "pbrMetallicRoughness": {"baseColorFactor": [1, 0.8, 0.3, 1], "metallicFactor": 1, "roughnessFactor": 0.3}}"#,
        false,
    );
    let p = quad_pipeline(dir.path(), &quad, "path", 1, 1.0, "");
    let out = dir.path().join("out");
    let o = run_headless(&p, &out, &[]);
    let log = String::from_utf8_lossy(&o.stderr).to_string() + &String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{log}");
    assert!(log.contains("gltf-pbr"), "{log}");
    // A metal under a white sky reflects its own colour: more red than blue.
    let film = render_film(&p, &[]);
    assert!(film.region_mean(8, 8, 24, 24, 0).0 > 2.0 * film.region_mean(8, 8, 24, 24, 2).0);
    // Written in the pipeline, `materials.brdf` binds glTF materials too.
    let o = run_headless(&p, &out, &["--set", "materials.brdf=diffuse"]);
    let log = String::from_utf8_lossy(&o.stderr).to_string() + &String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{log}");
    assert!(
        !log.contains("gltf-pbr") && log.contains("diffuse"),
        "{log}"
    );
}

#[test]
fn an_image_that_cannot_be_decoded_names_the_file_and_the_image() {
    let dir = tempdir();
    std::fs::write(dir.path().join("quadrants.png"), b"not a png at all").unwrap();
    let quad = write_quad(
        dir.path(),
        "broken",
        r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}"#,
        true,
    );
    let p = quad_pipeline(dir.path(), &quad, "path", 1, 1.0, "");
    let o = run_headless(&p, &dir.path().join("out"), &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("broken.gltf") && err.contains("image 0") && err.contains("decoded"),
        "{err}"
    );
}

/// Textures bind a BRDF per hit, normal maps bend the shading normal, an
/// emissive texture varies a light, and alpha lets rays through: the host's
/// path kernel renders all of it through the same hit records and shadow
/// rays as the plugins, so its film is theirs bit for bit, with glTF's
/// model through its batch entries and with the shipped `diffuse` (its
/// factors alone) shaded in the diffuse kernel.
#[test]
fn the_path_kernel_renders_textures_and_alpha_as_the_plugins_do() {
    use snell::render::world::Shading;
    let dir = tempdir();
    write_png(dir.path());
    let masked = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0}, "alphaMode": "MASK", "alphaCutoff": 0.5}"#;
    let blended = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.5}, "alphaMode": "BLEND"}"#;
    for (name, material, brdf, shading) in [
        (
            "textured",
            r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicRoughnessTexture": {"index": 0}}, "normalTexture": {"index": 0}}"#,
            "",
            Shading::Plugins,
        ),
        (
            "glowing",
            r#"{"pbrMetallicRoughness": {"metallicFactor": 0}, "emissiveTexture": {"index": 0}, "emissiveFactor": [1, 1, 1]}"#,
            "",
            Shading::Plugins,
        ),
        ("masked", masked, "", Shading::Plugins),
        ("blended", blended, "", Shading::Plugins),
        ("masked-diffuse", masked, "diffuse", Shading::Lambert),
        ("blended-diffuse", blended, "diffuse", Shading::Lambert),
    ] {
        let quad = write_quad(dir.path(), name, material, true);
        let pipeline = quad_pipeline(dir.path(), &quad, "path", 3, 0.5, brdf);
        let sets = ["render.width=24".to_string(), "render.height=24".into()];
        assert_kernel_renders_the_plugins_bits(&pipeline, &sets, |prep| {
            assert!(!prep.world.textured.is_empty(), "{name}: nothing textured");
            assert_eq!(prep.world.shading, shading, "{name}");
        });
    }
    // Without an environment light `"auto"` picks the kernel for textures
    // too (tests/render.rs has the scenes under a sky that it leaves).
    let quad = write_quad(dir.path(), "unlit", masked, true);
    let pipeline = Builder::new(&quad)
        .set("render.passes", 1)
        .size(8, 8)
        .export("image.exr")
        .write(dir.path().join("unlit.toml"))
        .unwrap();
    let p = snell::pipeline::Pipeline::load(&pipeline, &[] as &[String]).unwrap();
    let prep = snell::pipeline::run::prepare(&p, &Default::default(), &mut Quiet).unwrap();
    assert!(!prep.world.textured.is_empty());
    assert!(snell::render::kernel::for_job(&prep.job(&p)).is_some());
}
