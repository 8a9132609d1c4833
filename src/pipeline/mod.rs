//! Pipeline files: the TOML schema, `--set` overrides, validation with
//! errors that name file, line and key, and the stage runner.

pub mod builder;
pub mod environment;
pub mod memory;
pub mod merge;
pub mod overrides;
pub mod run;
pub mod status;
pub mod watchdog;

use crate::accel::Quality;
use crate::image::export::Format;
use crate::image::tonemap::{Operator, ToneMap};
use serde::Deserialize;
use snell_plugin::SamplerKind;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// Largest image side a pipeline may ask for.
pub const MAX_SIDE: u32 = 16_384;
/// Largest pixel count (the film holds 52 bytes per pixel).
pub const MAX_PIXELS: u64 = 64 * 1024 * 1024;
/// Most passes a pipeline may ask for.
pub const MAX_PASSES: u32 = 1 << 20;

/// A pipeline file or override is wrong: names the file and line, or the
/// `--set` argument, and the key.
#[derive(Debug)]
pub struct PipelineError {
    /// the pipeline file
    pub file: PathBuf,
    /// 1-based line in the file, if the error is in the file
    pub line: Option<usize>,
    /// what is wrong (with the key)
    pub message: String,
    /// the offending line of the file
    pub source_line: Option<String>,
    /// the `--set KEY=VALUE` argument the error is in, if it is in one
    pub set: Option<String>,
}

impl PipelineError {
    /// An error about the file as a whole (no line).
    fn in_file(file: &Path, message: impl Into<String>) -> PipelineError {
        PipelineError {
            file: file.to_path_buf(),
            line: None,
            message: message.into(),
            source_line: None,
            set: None,
        }
    }

    /// An error in the `--set` argument `arg`.
    fn in_set(file: &Path, arg: &str, message: impl Into<String>) -> PipelineError {
        PipelineError {
            set: Some(arg.to_string()),
            ..PipelineError::in_file(file, message)
        }
    }
}

impl std::fmt::Display for PipelineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // A value the user typed on the command line is blamed on the
        // argument, never on a line of the file it overrides.
        if let Some(arg) = &self.set {
            return write!(f, "--set {arg}: {}", self.message);
        }
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        write!(f, ": {}", self.message)?;
        if let Some(s) = &self.source_line {
            write!(f, "\n    | {s}")?;
        }
        Ok(())
    }
}

impl std::error::Error for PipelineError {}

/// Serde's words for the schema, in the user's: `expected struct
/// RenderSection` becomes `expected a table of keys`, and an unknown key or
/// value gets the nearest known one as a suggestion.
fn humane(message: &str) -> String {
    let mut m = message.to_string();
    if let Some(i) = m.find("expected struct ") {
        let name = i + "expected struct ".len();
        let end = m[name..]
            .find(|c: char| !c.is_alphanumeric())
            .map_or(m.len(), |e| name + e);
        m.replace_range(
            i..end,
            "expected a table of keys (set one of its keys, e.g. `section.key=value`)",
        );
    }
    // Rust's type names, in words (whole words only: `u32` not `u32x`).
    for (rust, words) in [
        ("expected u8", "expected a whole number from 0 to 255"),
        ("expected u16", "expected a whole number from 0 to 65535"),
        (
            "expected u32",
            "expected a whole number from 0 to 4294967295",
        ),
        ("expected u64", "expected a whole number, 0 or more"),
        ("expected usize", "expected a whole number, 0 or more"),
        ("expected i32", "expected a whole number"),
        ("expected i64", "expected a whole number"),
        ("expected f32", "expected a number"),
        ("expected f64", "expected a number"),
        (
            "expected a sequence",
            "expected a list: `[a, b]`, or for tables one `[[section]]` per entry",
        ),
    ] {
        if let Some(i) = m.find(rust)
            && !m[i + rust.len()..].starts_with(|c: char| c.is_alphanumeric())
        {
            m.replace_range(i..i + rust.len(), words);
        }
    }
    for what in ["unknown field `", "unknown variant `"] {
        if let Some(i) = m.find(what) {
            let rest = &m[i + what.len()..];
            let Some(end) = rest.find('`') else { continue };
            let word = rest[..end].to_string();
            let known: Vec<String> = rest[end..]
                .split('`')
                .skip(2)
                .step_by(2)
                .map(str::to_string)
                .collect();
            m += &crate::report::did_you_mean(&word, known.iter().map(String::as_str));
        }
    }
    m
}

// ---- the file's schema --------------------------------------------------

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    pipeline: PipelineSection,
    load: LoadSection,
    #[serde(default)]
    bvh: BvhSection,
    render: RenderSection,
    #[serde(default)]
    materials: MaterialsSection,
    environment: Option<EnvironmentSection>,
    camera: Option<CameraSection>,
    light: Option<LightSection>,
    #[serde(default)]
    tonemap: TonemapSection,
    #[serde(default)]
    export: Vec<ExportSection>,
    converge: Option<ConvergeSection>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct ConvergeSection {
    passes: Option<Spanned<u32>>,
    time_budget: Option<Spanned<f64>>,
    reference: Option<Spanned<String>>,
    reference_passes: Option<Spanned<u32>>,
    #[serde(default)]
    variant: Vec<VariantSection>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct VariantSection {
    name: Spanned<String>,
    integrator: Option<String>,
    #[serde(default)]
    set: Vec<String>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct PipelineSection {
    output_dir: Option<Spanned<String>>,
    #[serde(default)]
    plugin_dirs: Vec<Spanned<String>>,
    #[serde(default)]
    checkpoint_every: u32,
    #[serde(default = "default_checkpoint_seconds")]
    checkpoint_seconds: Spanned<f64>,
}

fn default_checkpoint_seconds() -> Spanned<f64> {
    Spanned::new(0..0, 60.0)
}

impl Default for PipelineSection {
    fn default() -> Self {
        PipelineSection {
            output_dir: None,
            plugin_dirs: Vec::new(),
            checkpoint_every: 0,
            checkpoint_seconds: default_checkpoint_seconds(),
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct LoadSection {
    scene: Spanned<String>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct BvhSection {
    #[serde(default)]
    quality: Quality,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RenderSection {
    #[serde(default = "default_integrator")]
    integrator: Spanned<String>,
    passes: Spanned<u32>,
    width: Option<Spanned<u32>>,
    height: Option<Spanned<u32>>,
    #[serde(default = "default_seed")]
    seed: u64,
    #[serde(default)]
    sampler: SamplerName,
    #[serde(default)]
    kernel: KernelChoice,
    #[serde(default = "unwritten")]
    pass_timeout: Spanned<f64>,
    params: Option<Spanned<BTreeMap<String, toml::Value>>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct MaterialsSection {
    #[serde(default = "default_brdf")]
    brdf: Spanned<String>,
    params: Option<Spanned<BTreeMap<String, toml::Value>>>,
    #[serde(default)]
    assign: Vec<AssignSection>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct AssignSection {
    #[serde(rename = "match")]
    pattern: Spanned<String>,
    brdf: Option<String>,
    params: Option<BTreeMap<String, toml::Value>>,
}

impl Default for MaterialsSection {
    fn default() -> Self {
        MaterialsSection {
            brdf: default_brdf(),
            params: None,
            assign: Vec::new(),
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct EnvironmentSection {
    color: Option<Spanned<Vec<f32>>>,
    map: Option<Spanned<String>>,
    scale: Option<Spanned<f32>>,
    rotation: Option<Spanned<f32>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct LightSection {
    two_sided: Option<bool>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct CameraSection {
    from: Option<Spanned<Vec<f32>>>,
    to: Option<Spanned<Vec<f32>>>,
    up: Option<Spanned<Vec<f32>>>,
    fov: Option<Spanned<f32>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct TonemapSection {
    #[serde(default)]
    operator: Operator,
    #[serde(default = "unwritten")]
    exposure: Spanned<f32>,
}

impl Default for TonemapSection {
    fn default() -> Self {
        TonemapSection {
            operator: Operator::default(),
            exposure: unwritten(),
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct ExportSection {
    path: Spanned<String>,
    at_passes: Option<Spanned<Vec<u32>>>,
}

/// `render.sampler`: which random numbers the samples draw.
#[derive(Deserialize, Debug, Clone, Copy, Default)]
#[serde(rename_all = "lowercase")]
enum SamplerName {
    #[default]
    Sobol,
    Independent,
}

/// `render.kernel`: whether the host's own kernels stand in for the
/// shipped plugins whose code they are held to (the same image either way).
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum KernelChoice {
    /// where it was measured to be faster ([`crate::render::kernel::pays`])
    #[default]
    Auto,
    /// wherever it can stand in (to compare, or to time it)
    Kernel,
    /// never: always call the plugins
    Plugins,
}

fn default_integrator() -> Spanned<String> {
    Spanned::new(0..0, "path".into())
}
fn default_brdf() -> Spanned<String> {
    Spanned::new(0..0, "diffuse".into())
}
fn default_seed() -> u64 {
    1
}
/// The default of a number the file does not write (its span points nowhere).
fn unwritten<T: Default>() -> Spanned<T> {
    Spanned::new(0..0, T::default())
}

// ---- the validated pipeline ---------------------------------------------

/// The `[converge]` section: what `snell converge` compares by default.
#[derive(Clone, Debug, Default)]
pub struct ConvergeSpec {
    /// passes per variant
    pub passes: Option<u32>,
    /// render time per variant, seconds
    pub time_budget: Option<f64>,
    /// reference image (EXR)
    pub reference: Option<PathBuf>,
    /// passes of the reference rendered when there is none
    pub reference_passes: Option<u32>,
    /// the variants
    pub variants: Vec<VariantSpec>,
}

/// One variant of a convergence comparison: overrides over the pipeline.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantSpec {
    /// label in tables and plots
    pub name: String,
    /// integrator to use instead (its options start empty, then `sets` apply)
    pub integrator: Option<String>,
    /// `--set` overrides
    pub sets: Vec<String>,
}

/// A plugin chosen by a pipeline, with its options.
#[derive(Clone, Debug)]
pub struct PluginChoice {
    /// name or path
    pub spec: String,
    /// options table
    pub params: BTreeMap<String, toml::Value>,
    /// where the options are, for messages (`file:line [render.params]`)
    pub params_at: String,
    /// where the name is, for messages (`file:line [materials.brdf]`)
    pub spec_at: String,
}

/// `[[materials.assign]]`: materials whose name matches a glob get this
/// plugin (or the default one) with these options over the plugin's own.
#[derive(Clone, Debug)]
pub struct Assign {
    /// the glob, as written
    pub pattern: String,
    /// the compiled glob
    pub glob: glob::Pattern,
    /// plugin name or path (`None`: `materials.brdf`)
    pub brdf: Option<String>,
    /// options over `[materials.params.PLUGIN]`
    pub params: BTreeMap<String, toml::Value>,
    /// where it is, for messages (`file:line [materials.assign]`)
    pub at: String,
}

/// Which BRDF plugin each material gets, and its options.
#[derive(Clone, Debug, Default)]
pub struct MaterialRules {
    /// `[materials.params.PLUGIN]` tables, by plugin name: options that
    /// apply wherever that plugin is used (ignored where it is not)
    pub per_plugin: BTreeMap<String, (BTreeMap<String, toml::Value>, String)>,
    /// the assignments, first match wins
    pub assign: Vec<Assign>,
    /// `materials.brdf` was written (in the file or by `--set`): it then
    /// binds glTF materials too, which otherwise get [`GLTF_BRDF`]
    pub brdf_written: bool,
}

/// The plugin glTF materials get unless the pipeline names another.
pub const GLTF_BRDF: &str = "gltf-pbr";

impl Pipeline {
    /// The plugin and options for the material named `name`: the first
    /// `[[materials.assign]]` whose glob matches, else `materials.brdf`
    /// (for a glTF material, `gltf` true, [`GLTF_BRDF`] unless
    /// `materials.brdf` was written).
    pub fn brdf_for(&self, name: &str, gltf: bool) -> (PluginChoice, Option<usize>) {
        let rule = self
            .materials
            .assign
            .iter()
            .position(|a| a.glob.matches(name));
        let a = rule.map(|i| &self.materials.assign[i]);
        let fallback = if gltf && !self.materials.brdf_written {
            GLTF_BRDF.to_string()
        } else {
            self.brdf.spec.clone()
        };
        let spec_at = match a {
            Some(a) if a.brdf.is_some() => a.at.clone(),
            _ if gltf && !self.materials.brdf_written => {
                format!("the glTF default (`{GLTF_BRDF}`; name another in materials.brdf)")
            }
            _ => self.brdf.spec_at.clone(),
        };
        let spec = a.and_then(|a| a.brdf.clone()).unwrap_or(fallback);
        let mut params = BTreeMap::new();
        let mut at = self.brdf.params_at.clone();
        if spec == self.brdf.spec {
            // Flat `[materials.params]` keys and its own table (already in `brdf`).
            params.extend(self.brdf.params.clone());
        } else if let Some((p, where_)) = self.materials.per_plugin.get(&spec) {
            params.extend(p.clone());
            at = where_.clone();
        }
        if let Some(a) = a {
            params.extend(a.params.clone());
            if !a.params.is_empty() {
                at = a.at.clone();
            }
        }
        (
            PluginChoice {
                spec,
                params,
                params_at: at,
                spec_at,
            },
            rule,
        )
    }
}

/// One output file.
#[derive(Clone, Debug)]
pub struct Export {
    /// absolute or CWD-relative path
    pub path: PathBuf,
    /// format from the extension
    pub format: Format,
    /// write snapshots after these passes (file names get `-pass<N>`), instead of once at the end
    pub at_passes: Vec<u32>,
}

impl Export {
    /// The file for a snapshot after `pass`: `name-pass0064.png`.
    pub fn snapshot_path(&self, pass: u32) -> PathBuf {
        let stem = self
            .path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("image");
        let ext = self.path.extension().and_then(|s| s.to_str()).unwrap_or("");
        self.path
            .with_file_name(format!("{stem}-pass{pass:04}.{ext}"))
    }
}

/// Where an environment's radiance comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvironmentSource {
    /// the same linear RGB radiance from every direction
    Color([f32; 3]),
    /// an equirectangular EXR or Radiance HDR file
    Map(PathBuf),
}

/// The `[environment]` section: light from every direction nothing blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentSpec {
    /// uniform colour or map
    pub source: EnvironmentSource,
    /// multiplies the radiance
    pub scale: f32,
    /// degrees about +Y
    pub rotation: f32,
}

/// The `[camera]` section: overrides of the scene's camera (or of the
/// framing camera of a file without one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSpec {
    /// eye position (default: the scene camera's)
    pub from: Option<[f32; 3]>,
    /// point looked at (default: the centre of the scene's bounds)
    pub to: Option<[f32; 3]>,
    /// the direction that is up in the picture
    pub up: [f32; 3],
    /// vertical field of view, degrees (default: the scene camera's)
    pub fov: Option<f32>,
}

/// A checked pipeline with every path resolved.
#[derive(Clone, Debug)]
pub struct Pipeline {
    /// the pipeline file
    pub file: PathBuf,
    /// where outputs go
    pub output_dir: PathBuf,
    /// write a checkpoint every this many passes (0: only by time)
    pub checkpoint_every: u32,
    /// and at least this often, in seconds (0: only by passes)
    pub checkpoint_seconds: f64,
    /// extra plugin directories
    pub plugin_dirs: Vec<PathBuf>,
    /// the scene file
    pub scene: PathBuf,
    /// where the scene is named, for messages (`file:line [load.scene]`)
    pub scene_at: String,
    /// BVH preset
    pub bvh: Quality,
    /// the integrator
    pub integrator: PluginChoice,
    /// the default BRDF for the scene's materials (`materials.brdf`, its
    /// flat options and its `[materials.params.NAME]` table)
    pub brdf: PluginChoice,
    /// per-plugin options and per-material assignments
    pub materials: MaterialRules,
    /// the environment light, if any
    pub environment: Option<EnvironmentSpec>,
    /// where its map is named, for messages (`file:line [environment.map]`
    /// or the `--set` argument; empty without a map)
    pub environment_at: String,
    /// where `[camera]` places the camera, for messages (its `to` or `from`
    /// line, or the pipeline file; empty without a `[camera]`)
    pub camera_at: String,
    /// where `[camera]` sets `up` (else as `camera_at`)
    pub camera_up_at: String,
    /// camera overrides, if any
    pub camera: Option<CameraSpec>,
    /// `light.two_sided`: every emitter emits from both sides (`true`) or
    /// the front only, whatever its format says
    pub two_sided_lights: Option<bool>,
    /// passes (samples per pixel)
    pub passes: u32,
    /// image size overrides
    pub size: (Option<u32>, Option<u32>),
    /// render seed
    pub seed: u64,
    /// Owen-scrambled Sobol points (default) or independent numbers
    pub sampler: SamplerKind,
    /// `render.kernel`: where the host's path kernel runs in place of the
    /// shipped `path` plugin (and of the shipped `diffuse`'s calls)
    pub kernel: KernelChoice,
    /// seconds one pass may take before the render is declared stuck (0: no limit)
    pub pass_timeout: f64,
    /// display transform
    pub tonemap: ToneMap,
    /// files to write
    pub exports: Vec<Export>,
    /// defaults for `snell converge`
    pub converge: ConvergeSpec,
}

/// Where a span points: a line of the file or an override.
struct Locator<'a> {
    file: &'a Path,
    text: &'a str,
    sets: &'a [overrides::Override],
    offsets: &'a [usize],
    dir: PathBuf,
}

impl Locator<'_> {
    fn is_override(&self, span: &std::ops::Range<usize>) -> bool {
        span.start > self.text.len()
    }

    /// The override a span past the file's end points into.
    fn override_at(&self, span: &std::ops::Range<usize>) -> &overrides::Override {
        // Each override's line starts at `--set KEY=`, before its value offset.
        let i = self
            .offsets
            .iter()
            .zip(self.sets)
            .map(|(&off, set)| off - set.key.len() - "--set =".len())
            .filter(|&line_start| line_start <= span.start)
            .count()
            .saturating_sub(1);
        &self.sets[i]
    }

    fn line_of(&self, span: &std::ops::Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    fn error(
        &self,
        span: Option<std::ops::Range<usize>>,
        message: impl Into<String>,
    ) -> PipelineError {
        let message = humane(&message.into());
        let Some(span) = span.filter(|s| !(s.start == 0 && s.end == 0 && self.text.is_empty()))
        else {
            return PipelineError::in_file(self.file, message);
        };
        if self.is_override(&span) {
            return PipelineError::in_set(self.file, &self.override_at(&span).arg, message);
        }
        let line = self.line_of(&span);
        let source = self
            .text
            .lines()
            .nth(line - 1)
            .map(|s| s.trim_end().to_string());
        PipelineError {
            line: Some(line),
            source_line: source.filter(|s| !s.is_empty()),
            ..PipelineError::in_file(self.file, message)
        }
    }

    /// Resolves a path from the file (relative to it) or an override (relative to the CWD).
    fn path(&self, s: &Spanned<String>) -> PathBuf {
        let p = PathBuf::from(s.get_ref());
        if p.is_absolute() || self.is_override(&s.span()) {
            p
        } else {
            clean(&self.dir.join(p))
        }
    }

    /// Where a table is, for messages: as [`Locator::at`], and the
    /// overrides that wrote keys into it from the command line.
    fn at_table(&self, span: std::ops::Range<usize>, what: &str) -> String {
        let at = self.at(span.clone(), what);
        if self.is_override(&span) {
            return at;
        }
        let prefix = format!("{what}.");
        let sets: Vec<String> = self
            .sets
            .iter()
            .filter(|s| s.key.starts_with(&prefix))
            .map(|s| format!("--set {}", s.arg))
            .collect();
        if sets.is_empty() {
            at
        } else {
            format!("{at} with {}", sets.join(", "))
        }
    }

    /// Where a key is, for messages: `file:line [key]` or `--set KEY=VALUE`.
    fn at(&self, span: std::ops::Range<usize>, what: &str) -> String {
        if self.is_override(&span) {
            format!("--set {}", self.override_at(&span).arg)
        } else {
            format!("{}:{} [{what}]", self.file.display(), self.line_of(&span))
        }
    }
}

/// Removes `.` and `name/..` pairs so paths print the way people write them
/// (`output/cornell`, not `pipelines/../output/cornell`).
pub fn clean(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

/// Checks `[environment]`: exactly one of `color` and `map`, finite
/// non-negative numbers.
fn check_environment(
    e: &EnvironmentSection,
    loc: &Locator,
) -> Result<EnvironmentSpec, PipelineError> {
    let source = match (&e.color, &e.map) {
        (Some(c), None) => {
            let v = c.get_ref();
            if v.len() != 3 || v.iter().any(|x| !(*x >= 0.0 && x.is_finite())) {
                return Err(loc.error(
                    Some(c.span()),
                    "environment.color must be three finite numbers >= 0 (linear RGB radiance)",
                ));
            }
            EnvironmentSource::Color([v[0], v[1], v[2]])
        }
        (None, Some(m)) => EnvironmentSource::Map(loc.path(m)),
        (Some(c), Some(_)) => {
            return Err(loc.error(
                Some(c.span()),
                "[environment] takes `color` or `map`, not both",
            ));
        }
        (None, None) => {
            return Err(loc.error(
                None,
                "[environment] needs `color = [r, g, b]` or `map = \"FILE.exr\"`",
            ));
        }
    };
    let scale = e.scale.as_ref().map_or(Ok(1.0), |s| {
        let x = *s.get_ref();
        if x >= 0.0 && x.is_finite() {
            Ok(x)
        } else {
            Err(loc.error(
                Some(s.span()),
                format!("environment.scale must be a finite number >= 0, got {x}"),
            ))
        }
    })?;
    let rotation = e.rotation.as_ref().map_or(Ok(0.0), |r| {
        let x = *r.get_ref();
        if x.is_finite() {
            Ok(x)
        } else {
            Err(loc.error(
                Some(r.span()),
                "environment.rotation must be a finite number of degrees",
            ))
        }
    })?;
    Ok(EnvironmentSpec {
        source,
        scale,
        rotation,
    })
}

/// Splits `[materials.params]` into the default plugin's flat options and
/// per-plugin tables, and compiles the `[[materials.assign]]` globs.
fn check_materials(
    m: &MaterialsSection,
    loc: &Locator,
    mut brdf: PluginChoice,
) -> Result<(PluginChoice, MaterialRules), PipelineError> {
    let mut rules = MaterialRules {
        brdf_written: m.brdf.span() != (0..0),
        ..MaterialRules::default()
    };
    let table_span = m.params.as_ref().map_or(m.brdf.span(), |p| p.span());
    let flat: BTreeMap<String, toml::Value> = std::mem::take(&mut brdf.params)
        .into_iter()
        .filter_map(|(k, v)| match v {
            toml::Value::Table(t) => {
                let at = loc.at(table_span.clone(), &format!("materials.params.{k}"));
                rules.per_plugin.insert(k, (t.into_iter().collect(), at));
                None
            }
            v => Some((k, v)),
        })
        .collect();
    brdf.params = flat;
    if let Some((own, _)) = rules.per_plugin.get(&brdf.spec) {
        for (k, v) in own {
            brdf.params.entry(k.clone()).or_insert_with(|| v.clone());
        }
    }
    for a in &m.assign {
        let glob = glob::Pattern::new(a.pattern.get_ref()).map_err(|e| {
            loc.error(
                Some(a.pattern.span()),
                format!(
                    "materials.assign: `match = \"{}\"` is not a glob: {e}",
                    a.pattern.get_ref()
                ),
            )
        })?;
        rules.assign.push(Assign {
            pattern: a.pattern.get_ref().clone(),
            glob,
            brdf: a.brdf.clone(),
            params: a.params.clone().unwrap_or_default(),
            at: loc.at(a.pattern.span(), "materials.assign"),
        });
    }
    Ok((brdf, rules))
}

/// Where `[camera]` writes the first of `keys` it has (`camera.KEY`, its
/// line or `--set` argument), else the pipeline file's `[camera]`.
fn camera_at(f: &File, loc: &Locator, keys: &[&str]) -> String {
    let Some(c) = &f.camera else {
        return String::new();
    };
    keys.iter()
        .find_map(|&key| {
            let v = match key {
                "to" => &c.to,
                "from" => &c.from,
                _ => &c.up,
            };
            v.as_ref()
                .map(|v| loc.at(v.span(), &format!("camera.{key}")))
        })
        .unwrap_or_else(|| format!("{} [camera]", loc.file.display()))
}

/// Checks `[camera]`: points of three finite numbers, a field of view in (0°, 180°).
fn check_camera(c: &CameraSection, loc: &Locator) -> Result<CameraSpec, PipelineError> {
    let point = |v: &Option<Spanned<Vec<f32>>>, key: &str| match v {
        None => Ok(None),
        Some(v) => {
            let x = v.get_ref();
            if x.len() == 3 && x.iter().all(|c| c.is_finite()) {
                Ok(Some([x[0], x[1], x[2]]))
            } else {
                Err(loc.error(
                    Some(v.span()),
                    format!("camera.{key} must be three finite numbers [x, y, z]"),
                ))
            }
        }
    };
    let up = point(&c.up, "up")?.unwrap_or([0.0, 1.0, 0.0]);
    if up == [0.0; 3] {
        return Err(loc.error(
            c.up.as_ref().map(|u| u.span()),
            "camera.up must not be zero",
        ));
    }
    let fov = match &c.fov {
        None => None,
        Some(f) => {
            let x = *f.get_ref();
            if !(x > 0.0 && x < 180.0) {
                return Err(loc.error(
                    Some(f.span()),
                    format!(
                        "camera.fov must be a vertical field of view in (0, 180) degrees, got {x}"
                    ),
                ));
            }
            Some(x)
        }
    };
    Ok(CameraSpec {
        from: point(&c.from, "from")?,
        to: point(&c.to, "to")?,
        up,
        fov,
    })
}

impl Pipeline {
    /// Reads, overrides and checks a pipeline file.
    pub fn load(file: &Path, sets: &[String]) -> Result<Pipeline, PipelineError> {
        let text = std::fs::read_to_string(file)
            .map_err(|e| PipelineError::in_file(file, format!("cannot read pipeline: {e}")))?;
        Pipeline::parse(&text, file, sets)
    }

    /// Checks pipeline `text` as if read from `file`.
    pub fn parse(text: &str, file: &Path, sets: &[String]) -> Result<Pipeline, PipelineError> {
        let parsed_sets: Vec<overrides::Override> = sets
            .iter()
            .map(|s| overrides::parse(s).map_err(|m| PipelineError::in_set(file, s, m)))
            .collect::<Result<_, _>>()?;
        let offsets = overrides::value_offsets(text, &parsed_sets);
        let docs = overrides::value_docs(&parsed_sets, &offsets);
        let loc = Locator {
            file,
            text,
            sets: &parsed_sets,
            offsets: &offsets,
            dir: file.parent().map(Path::to_path_buf).unwrap_or_default(),
        };
        let mut root = toml::de::DeTable::parse(text)
            .map_err(|e| loc.error(e.span(), e.message().to_string()))?;
        for ((set, doc), &off) in parsed_sets.iter().zip(&docs).zip(&offsets) {
            let key_at = off - set.key.len() - 1;
            overrides::apply(root.get_mut(), set, doc, key_at)
                .map_err(|m| PipelineError::in_set(file, &set.arg, m))?;
        }
        let de = toml::de::Deserializer::from(root);
        let f = File::deserialize(de).map_err(|e| loc.error(e.span(), e.message().to_string()))?;
        Pipeline::check(f, &loc)
    }

    fn check(f: File, loc: &Locator) -> Result<Pipeline, PipelineError> {
        let err = |s: std::ops::Range<usize>, m: String| loc.error(Some(s), m);
        let passes = *f.render.passes.get_ref();
        if passes == 0 || passes > MAX_PASSES {
            return Err(err(
                f.render.passes.span(),
                format!("render.passes must be 1..={MAX_PASSES}, got {passes}"),
            ));
        }
        for (name, v) in [("width", &f.render.width), ("height", &f.render.height)] {
            if let Some(v) = v {
                let x = *v.get_ref();
                if x == 0 || x > MAX_SIDE {
                    return Err(err(
                        v.span(),
                        format!("render.{name} must be 1..={MAX_SIDE}, got {x}"),
                    ));
                }
            }
        }
        if let (Some(w), Some(h)) = (&f.render.width, &f.render.height)
            && *w.get_ref() as u64 * *h.get_ref() as u64 > MAX_PIXELS
        {
            {
                return Err(err(
                    w.span(),
                    format!("render.width × render.height exceeds {MAX_PIXELS} pixels"),
                ));
            }
        }
        let (pass_timeout, checkpoint_seconds) = (
            *f.render.pass_timeout.get_ref(),
            *f.pipeline.checkpoint_seconds.get_ref(),
        );
        if !(pass_timeout >= 0.0) || !pass_timeout.is_finite() {
            return Err(err(
                f.render.pass_timeout.span(),
                format!(
                    "render.pass_timeout must be a finite number of seconds >= 0, got {pass_timeout}"
                ),
            ));
        }
        if !(checkpoint_seconds >= 0.0) || !checkpoint_seconds.is_finite() {
            return Err(err(
                f.pipeline.checkpoint_seconds.span(),
                format!(
                    "pipeline.checkpoint_seconds must be a finite number >= 0, got {checkpoint_seconds}"
                ),
            ));
        }
        let exposure = *f.tonemap.exposure.get_ref();
        if !exposure.is_finite() {
            return Err(err(
                f.tonemap.exposure.span(),
                format!("tonemap.exposure must be a finite number of stops, got {exposure}"),
            ));
        }
        let output_dir = match &f.pipeline.output_dir {
            Some(d) => loc.path(d),
            None => clean(&loc.dir.join("output")),
        };
        let mut exports = Vec::new();
        for e in &f.export {
            let path = PathBuf::from(e.path.get_ref());
            let Some(format) = Format::from_path(&path) else {
                return Err(err(
                    e.path.span(),
                    format!(
                        "export.path `{}`: unknown format (use .exr or .png)",
                        e.path.get_ref()
                    ),
                ));
            };
            if path.is_absolute()
                || path
                    .components()
                    .any(|c| matches!(c, std::path::Component::ParentDir))
            {
                return Err(err(
                    e.path.span(),
                    format!(
                        "export.path `{}` must be a file name inside the output directory",
                        e.path.get_ref()
                    ),
                ));
            }
            let at_passes = match &e.at_passes {
                None => Vec::new(),
                Some(a) => {
                    let mut v = a.get_ref().clone();
                    v.sort_unstable();
                    v.dedup();
                    if v.is_empty() || v[0] == 0 || *v.last().unwrap() > passes {
                        return Err(err(
                            a.span(),
                            format!("export.at_passes must list passes in 1..={passes}"),
                        ));
                    }
                    v
                }
            };
            if exports.iter().any(|x: &Export| x.path == path) {
                return Err(err(
                    e.path.span(),
                    format!("export.path `{}` is exported twice", e.path.get_ref()),
                ));
            }
            exports.push(Export {
                path,
                format,
                at_passes,
            });
        }
        if exports.is_empty() {
            return Err(loc.error(None, "no [[export]] entries: the render would write nothing (add e.g. [[export]] path = \"image.png\")"));
        }
        let choice = |spec: &Spanned<String>,
                      params: &Option<Spanned<BTreeMap<String, toml::Value>>>,
                      key: &str,
                      what: &str| PluginChoice {
            spec: spec.get_ref().clone(),
            params: params
                .as_ref()
                .map(|p| p.get_ref().clone())
                .unwrap_or_default(),
            params_at: loc.at_table(params.as_ref().map_or(spec.span(), |p| p.span()), what),
            spec_at: if spec.span() == (0..0) {
                format!("{} [{key}, by default]", loc.file.display())
            } else {
                loc.at(spec.span(), key)
            },
        };
        let converge = match &f.converge {
            None => ConvergeSpec::default(),
            Some(c) => {
                if let Some(t) = &c.time_budget
                    && !(*t.get_ref() > 0.0 && t.get_ref().is_finite())
                {
                    return Err(err(
                        t.span(),
                        "converge.time_budget must be a positive number of seconds".into(),
                    ));
                }
                for n in [&c.passes, &c.reference_passes].into_iter().flatten() {
                    if *n.get_ref() == 0 || *n.get_ref() > MAX_PASSES {
                        return Err(err(
                            n.span(),
                            format!("converge passes must be 1..={MAX_PASSES}"),
                        ));
                    }
                }
                let mut names = std::collections::BTreeSet::new();
                for v in &c.variant {
                    if v.name.get_ref().trim().is_empty() || !names.insert(v.name.get_ref().clone())
                    {
                        return Err(err(
                            v.name.span(),
                            format!(
                                "converge.variant names must be unique and non-empty, got `{}`",
                                v.name.get_ref()
                            ),
                        ));
                    }
                }
                ConvergeSpec {
                    passes: c.passes.as_ref().map(|p| *p.get_ref()),
                    time_budget: c.time_budget.as_ref().map(|t| *t.get_ref()),
                    reference: c.reference.as_ref().map(|r| loc.path(r)),
                    reference_passes: c.reference_passes.as_ref().map(|p| *p.get_ref()),
                    variants: c
                        .variant
                        .iter()
                        .map(|v| VariantSpec {
                            name: v.name.get_ref().clone(),
                            integrator: v.integrator.clone(),
                            sets: v.set.clone(),
                        })
                        .collect(),
                }
            }
        };
        let (brdf, materials) = check_materials(
            &f.materials,
            loc,
            choice(
                &f.materials.brdf,
                &f.materials.params,
                "materials.brdf",
                "materials.params",
            ),
        )?;
        let environment = match &f.environment {
            None => None,
            Some(e) => Some(check_environment(e, loc)?),
        };
        let camera = match &f.camera {
            None => None,
            Some(c) => Some(check_camera(c, loc)?),
        };
        Ok(Pipeline {
            file: loc.file.to_path_buf(),
            output_dir,
            checkpoint_every: f.pipeline.checkpoint_every,
            checkpoint_seconds,
            plugin_dirs: f.pipeline.plugin_dirs.iter().map(|d| loc.path(d)).collect(),
            scene: loc.path(&f.load.scene),
            scene_at: loc.at(f.load.scene.span(), "load.scene"),
            bvh: f.bvh.quality,
            integrator: choice(
                &f.render.integrator,
                &f.render.params,
                "render.integrator",
                "render.params",
            ),
            brdf,
            materials,
            environment,
            environment_at: f
                .environment
                .as_ref()
                .and_then(|e| e.map.as_ref())
                .map_or(String::new(), |m| loc.at(m.span(), "environment.map")),
            camera,
            camera_at: camera_at(&f, loc, &["to", "from"]),
            camera_up_at: camera_at(&f, loc, &["up", "to", "from"]),
            two_sided_lights: f.light.as_ref().and_then(|l| l.two_sided),
            passes,
            size: (
                f.render.width.map(|w| *w.get_ref()),
                f.render.height.map(|h| *h.get_ref()),
            ),
            seed: f.render.seed,
            sampler: match f.render.sampler {
                SamplerName::Sobol => SamplerKind::Sobol,
                SamplerName::Independent => SamplerKind::Independent,
            },
            kernel: f.render.kernel,
            pass_timeout,
            tonemap: ToneMap {
                operator: f.tonemap.operator,
                exposure,
            },
            exports,
            converge,
        })
    }
}
