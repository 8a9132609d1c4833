//! Helpers shared by the end-to-end tests: temporary scenes and pipelines,
//! and rendering to a film through the library.
#![allow(dead_code)]

use snell::pipeline::Pipeline;
pub use snell::pipeline::builder::Builder;
use snell::pipeline::run::{self, RunOptions};
use snell::render::film::{Census, Film};
use snell::render::{self, Control};
use std::path::{Path, PathBuf};

pub use snell::pipeline::run::Quiet;

/// A temporary directory holding files written by a test.
pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Writes `scene` into `dir` as `name`, and beside it `p.toml`, a
/// [`pipeline_text`] rendering it; returns the pipeline's path.
pub fn scene_pipeline(
    dir: &Path,
    name: &str,
    scene: &str,
    passes: u32,
    w: u32,
    h: u32,
    brdf: &str,
) -> PathBuf {
    write(dir, name, scene);
    write(dir, "p.toml", &pipeline_text(name, passes, w, h, brdf))
}

/// The test fixture plugins (`plugins/testing`), built by build.rs beside
/// the shipped ones but never on snell's own search path.
pub fn test_plugin_dir() -> PathBuf {
    PathBuf::from(env!("SNELL_TEST_PLUGIN_DIR"))
}

/// A pipeline for `scene` with the test fixtures on the plugin path.
pub fn pipeline_text(scene: &str, passes: u32, w: u32, h: u32, brdf: &str) -> String {
    pipeline(scene, passes, w, h, brdf).text()
}

/// [`pipeline_text`] as a builder, for tests that set more keys.
pub fn pipeline(scene: &str, passes: u32, w: u32, h: u32, brdf: &str) -> Builder {
    let fixtures = test_plugin_dir().to_string_lossy().into_owned();
    Builder::new(scene)
        .set("pipeline.output_dir", "out")
        .set("pipeline.plugin_dirs", vec![fixtures])
        .set("render.passes", passes)
        .size(w, h)
        .set("materials.brdf", brdf)
        .export("image.exr")
}

/// Loads the pipeline at `path` and renders it to a film in this process.
pub fn render_film(path: &Path, sets: &[&str]) -> Film {
    render_counted(path, sets).0
}

/// [`render_film`], also returning the samples dropped as NaN/Inf.
pub fn render_counted(path: &Path, sets: &[&str]) -> (Film, u64) {
    let (film, dropped, _) = render_census(path, sets);
    (film, dropped)
}

/// [`render_counted`], also returning the run's firefly census.
pub fn render_census(path: &Path, sets: &[&str]) -> (Film, u64, Census) {
    let (_, film, dropped, census) = render_prepared(path, sets);
    (film, dropped, census)
}

/// [`render_census`], also returning the prepared scene (camera, shapes).
pub fn render_prepared(path: &Path, sets: &[&str]) -> (run::Prepared, Film, u64, Census) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let p = Pipeline::load(path, &sets).unwrap_or_else(|e| panic!("{e}"));
    let prep =
        run::prepare(&p, &RunOptions::default(), &mut Quiet).unwrap_or_else(|e| panic!("{e}"));
    let mut film = Film::new(prep.width, prep.height);
    let job = prep.job(&p);
    let (mut dropped, mut census) = (0, Census::default());
    render::render(&job, &mut film, 0, &mut |s, _| {
        dropped = s.dropped_total;
        census = s.census_run;
        Control::Continue
    })
    .unwrap_or_else(|e| panic!("{e}"));
    (prep, film, dropped, census)
}

/// The film of pipeline `room` with `sets`, rendered by the host's path
/// kernel (`render.kernel = "kernel"`: it must be the one to run), equals
/// the plugins' film, sample counts and all; `check` looks at the
/// prepared scene first.
pub fn assert_kernel_renders_the_plugins_bits(
    room: &Path,
    sets: &[String],
    check: impl Fn(&run::Prepared),
) {
    use snell::render::kernel;
    let refs: Vec<&str> = sets.iter().map(String::as_str).collect();
    // The kernel wherever it can run, also where `"auto"` would not pick it.
    let kernel_sets: Vec<String> = sets
        .iter()
        .cloned()
        .chain(["render.kernel=\"kernel\"".to_string()])
        .collect();
    let kernel_refs: Vec<&str> = kernel_sets.iter().map(String::as_str).collect();
    let p = Pipeline::load(room, &kernel_sets).unwrap_or_else(|e| panic!("{e}"));
    let prep = run::prepare(&p, &RunOptions::default(), &mut Quiet).unwrap();
    check(&prep);
    assert!(
        kernel::for_job(&prep.job(&p)).is_some(),
        "{sets:?}: the kernel does not run"
    );
    drop(prep);
    let (with, dropped) = render_counted(room, &kernel_refs);
    let plugins: Vec<&str> = refs
        .iter()
        .copied()
        .chain(["render.kernel=\"plugins\""])
        .collect();
    let (without, dropped_plugins) = render_counted(room, &plugins);
    assert!(with.pixels.iter().any(|p| p.n > 0), "{sets:?}: empty film");
    assert!(
        with == without,
        "{sets:?}: the kernel's film differs from the plugins'"
    );
    assert_eq!(dropped, dropped_plugins, "{sets:?}");
}

/// The error of pipeline `text`, read as `dir/p.toml`, with overrides `sets`.
pub fn parse_error(text: &str, sets: &[&str]) -> String {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Pipeline::parse(text, Path::new("dir/p.toml"), &sets)
        .unwrap_err()
        .to_string()
}

/// The `snell` binary built for these tests.
pub fn snell() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_snell"))
}

/// Asserts that a command succeeded and returns its stdout (stderr in the message).
pub fn ok_stdout(o: &std::process::Output) -> String {
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

/// A closed diffuse room with a sphere light and a blue sphere, seen from
/// inside, `w × h` pixels.
pub fn room_scene(w: u32, h: u32) -> String {
    format!(
        "screen {w} {h}\ncamera 0 1 0.95 0.6\nbrdf 0.7 0.7 0.7 0 0 0 0\nbox -1 0 -1 2 2 2\nlight 5 5 5\nsphere 0 1.7 0 0.15\nbrdf 0.2 0.5 0.8 0 0 0 0\nsphere 0.3 0.3 0 0.3\n"
    )
}

/// `snell run PIPELINE --headless --out OUT EXTRA...`.
pub fn run_headless(p: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    snell()
        .arg("run")
        .arg(p)
        .arg("--headless")
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// The project root (for the shipped pipelines and scenes).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The probe of `conformance::weight_profile` sees 16³ uniforms per
/// direction; a render's samples may land between them: allow this much more.
pub const PROBE_MARGIN: f64 = 1.25;
/// Russian roulette's largest continuation factor, 1/0.95.
const RR_FACTOR: f64 = 1.0 / 0.95;

/// The bound on one sample of a path with at most `vertices` scattering
/// vertices, each of largest sample weight `w`, in a closed emitter of
/// Le = 1 (derived in tests/stability.rs; (3/2) w for one vertex).
pub fn sample_bound(w: f64, vertices: u32) -> f64 {
    let w = w * PROBE_MARGIN;
    let (mut b, mut s) = (1.0f64, 0.0f64);
    for k in 0..vertices {
        let next = w * if k >= 1 {
            (b * RR_FACTOR).max(1.0)
        } else {
            1.0
        };
        s += b * w / 2.0 + next;
        b = next;
    }
    s
}

/// The largest sample weight and albedo of BRDF plugin `brdf` for material
/// `m` with plugin `options`.
pub fn brdf_profile(
    brdf: &str,
    m: &snell_plugin::MaterialParams,
    options: &toml::Table,
) -> snell::conformance::WeightProfile {
    use snell::plugin::{self, Kind, OwnedParams};
    let plugin = plugin::find(brdf, Kind::Brdf, &plugin::search_dirs(&[]), false).unwrap();
    let owned = OwnedParams::from_table(options).unwrap();
    snell::conformance::weight_profile(&plugin, m, &owned)
        .unwrap_or_else(|e| panic!("{brdf} {m:?} {options}: {e}"))
}

/// Asserts two renders of the same scene agree in every `cell × cell`
/// block: differences within `z` combined standard errors per channel, the
/// errors floored at 1e-3 of the image mean (a cell one estimator never
/// reached has an estimated error of 0). Returns the largest z seen.
pub fn assert_films_agree(a: &Film, b: &Film, cell: u32, z: f64, what: &str) -> f64 {
    let mut worst = 0.0f64;
    let floor = 1e-3
        * (0..3)
            .map(|c| a.region_mean(0, 0, a.width, a.height, c).0)
            .sum::<f64>()
        / 3.0;
    for y0 in (0..a.height).step_by(cell as usize) {
        for x0 in (0..a.width).step_by(cell as usize) {
            let (x1, y1) = ((x0 + cell).min(a.width), (y0 + cell).min(a.height));
            for c in 0..3 {
                let (ma, sa) = a.region_mean(x0, y0, x1, y1, c);
                let (mb, sb) = b.region_mean(x0, y0, x1, y1, c);
                let d = (ma - mb).abs() / (sa * sa + sb * sb + floor * floor).sqrt().max(1e-12);
                worst = worst.max(d);
                assert!(
                    d < z,
                    "{what}: cell at ({x0}, {y0}) channel {c}: {ma:.4} ± {sa:.4} vs {mb:.4} ± {sb:.4}"
                );
            }
        }
    }
    worst
}
