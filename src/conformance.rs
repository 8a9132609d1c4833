//! `snell brdf`: the conformance battery of `snell-brdf-test`, run
//! on a BRDF plugin through its C ABI, plus one-off `eval` and `sample`
//! queries that print JSON.

use crate::plugin::{BrdfInstance, OwnedParams, Plugin, PluginError};
use crate::report::Failure;
use snell_brdf_test::{self as conformance, Config, Row, Subject};
use snell_plugin::abi::{
    ALL_LANES, BrdfLanes, BrdfSampleLanes, F32Lanes, GltfMaterialC, LANES, MaterialParams,
    RgbLanes, U3, U3Lanes, V3Lanes,
};
use snell_plugin::brdf::{self, BrdfBatchHandle, BrdfHandle, BrdfSample, Lobes};
use snell_plugin::{Rgb, V3};

/// Material keys of `--param`; every other key is a plugin option.
pub const MATERIAL_KEYS: [&str; 5] = ["kd", "ks", "alpha", "kt", "ior"];

/// A BRDF instance seen through the ABI; a panic inside the plugin becomes
/// NaN, which the battery's finiteness test reports.
struct ViaAbi(BrdfHandle);

impl Subject for ViaAbi {
    fn eval(&self, wo: V3, wi: V3) -> Rgb {
        self.0.eval(wo, wi).unwrap_or(Rgb::splat(f32::NAN))
    }
    fn pdf(&self, wo: V3, wi: V3) -> f32 {
        self.0.pdf(wo, wi).unwrap_or(f32::NAN)
    }
    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
        match self.0.sample(
            wo,
            U3 {
                u1: u[0],
                u2: u[1],
                u3: u[2],
            },
        ) {
            Ok(s) => s,
            Err(_) => Some(BrdfSample {
                wi: V3::ZERO,
                weight: Rgb::splat(f32::NAN),
                pdf: f32::NAN,
                lobe: Lobes(0),
                eta: 1.0,
            }),
        }
    }
}

/// A parameter set of the battery.
#[derive(Clone, Debug)]
pub struct ParamSet {
    /// label for the report
    pub name: String,
    /// material
    pub material: MaterialParams,
    /// whether the albedo bound applies
    pub energy_conserving: bool,
    /// glTF's model of the material, for plugins with a glTF entry
    pub gltf: Option<GltfMaterialC>,
}

fn mat(kd: f32, ks: f32, alpha: f32, kt: f32, ior: f32) -> MaterialParams {
    let kt = Rgb::splat(kt);
    MaterialParams {
        kd: Rgb::splat(kd),
        ks: Rgb::splat(ks),
        alpha,
        kt,
        ior,
        attenuation: kt,
    }
}

/// The default parameter sets, hard cases included: diffuse, plastic,
/// glass, rough glass, glass with ior < 1 (total internal reflection from
/// outside), and glTF's opaque plastic. The seed adds Kd/π to the specular
/// terms unweighted, so a set with both is not bounded by albedo 1.
pub fn default_sets() -> Vec<ParamSet> {
    let s = |name: &str, material, energy_conserving| ParamSet {
        name: name.into(),
        material,
        energy_conserving,
        gltf: None,
    };
    vec![
        s("diffuse kd 0.8", mat(0.8, 0.0, 0.0, 0.0, 1.5), true),
        s(
            "plastic kd 0.4 ks 0.3 alpha 50",
            mat(0.4, 0.3, 50.0, 0.0, 1.5),
            false,
        ),
        s(
            "glass ks 0.04 kt 0.96 alpha 50 ior 1.5",
            mat(0.0, 0.04, 50.0, 0.96, 1.5),
            true,
        ),
        s(
            "rough glass alpha 5 ior 1.33",
            mat(0.0, 0.04, 5.0, 0.96, 1.33),
            true,
        ),
        s("glass ior 0.7", mat(0.0, 0.04, 50.0, 0.96, 0.7), true),
        // A glTF base colour with its 4% specular: no transmission lobe
        // (in f32, 1 − p_d − p_s is 5e-8 here, not 0; the rare-lobe test).
        s(
            "gltf plastic kd 0.3 ks 0.04 alpha 8",
            mat(0.3, 0.04, 8.0, 0.0, 1.5),
            false,
        ),
    ]
}

/// glTF materials for plugins with a glTF entry (ABI v1.4): plastic,
/// metals, rough volumes, a thin wall, a coloured half-strength specular;
/// glTF's model conserves energy in all. (Smooth ones are delta lobes
/// alone, which the chi-square test cannot see; the plugin's own tests
/// hold them.)
pub fn gltf_sets() -> Vec<ParamSet> {
    let g =
        |name: &str, base: f32, metallic: f32, roughness: f32, tr: f32, ior: f32, thin: bool| {
            ParamSet {
                name: format!("gltf {name}"),
                material: mat(base, 0.04, 8.0, 0.0, ior),
                energy_conserving: true,
                gltf: Some(GltfMaterialC {
                    base_color: Rgb::splat(base),
                    metallic,
                    roughness,
                    ior,
                    transmission: tr,
                    specular: 1.0,
                    specular_color: Rgb::WHITE,
                    thin: thin as u32,
                }),
            }
        };
    let mut coloured = g(
        "specular 0.5 tinted, base 0.6 rough 0.5",
        0.6,
        0.0,
        0.5,
        0.0,
        1.5,
        false,
    );
    if let Some(m) = &mut coloured.gltf {
        m.specular = 0.5;
        m.specular_color = Rgb::new(1.0, 0.5, 0.25);
    }
    vec![
        g("plastic base 0.7 rough 0.5", 0.7, 0.0, 0.5, 0.0, 1.5, false),
        g("metal base 0.9 rough 0.3", 0.9, 1.0, 0.3, 0.0, 1.5, false),
        g(
            "half metal base 0.6 rough 0.8",
            0.6,
            0.5,
            0.8,
            0.0,
            1.5,
            false,
        ),
        g(
            "rough glass volume rough 0.3 ior 1.5",
            1.0,
            0.0,
            0.3,
            1.0,
            1.5,
            false,
        ),
        g(
            "half-transmissive rough 0.6 ior 2.4",
            0.7,
            0.0,
            0.6,
            0.5,
            2.4,
            false,
        ),
        g("thin rough wall rough 0.4", 0.9, 0.0, 0.4, 1.0, 1.5, true),
        coloured,
    ]
}

/// The battery's sets for `plugin`: [`default_sets`], and [`gltf_sets`]
/// where the plugin takes glTF's model.
pub fn sets_for(plugin: &Plugin) -> Vec<ParamSet> {
    let mut sets = default_sets();
    if plugin.gltf_table().is_some() {
        sets.extend(gltf_sets());
    }
    sets
}

fn parse_rgb(key: &str, v: &str) -> Result<Rgb, String> {
    let xs: Vec<f32> = v
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("--param {key}={v}: expected a number or r,g,b"))?;
    let c = match xs[..] {
        [x] => Rgb::splat(x),
        [r, g, b] => Rgb::new(r, g, b),
        _ => return Err(format!("--param {key}={v}: expected a number or r,g,b")),
    };
    if !c.is_finite() || c.r < 0.0 || c.g < 0.0 || c.b < 0.0 {
        return Err(format!(
            "--param {key}={v}: a reflectance must be finite and >= 0 in every channel"
        ));
    }
    Ok(c)
}

/// Splits `--param KEY=VALUE` into material overrides and plugin options.
pub fn parse_params(params: &[String]) -> Result<(Option<MaterialParams>, OwnedParams), BrdfError> {
    split_params(params).map_err(BrdfError::Argument)
}

fn split_params(params: &[String]) -> Result<(Option<MaterialParams>, OwnedParams), String> {
    let mut m = mat(0.5, 0.0, 0.0, 0.0, 1.5);
    let mut any_material = false;
    let mut options = toml::Table::new();
    for p in params {
        let (k, v) = p
            .split_once('=')
            .ok_or_else(|| format!("--param {p}: expected KEY=VALUE"))?;
        let (k, v) = (k.trim(), v.trim());
        if MATERIAL_KEYS.contains(&k) {
            any_material = true;
            match k {
                "kd" => m.kd = parse_rgb(k, v)?,
                "ks" => m.ks = parse_rgb(k, v)?,
                "kt" => {
                    m.kt = parse_rgb(k, v)?;
                    m.attenuation = m.kt;
                }
                "alpha" => {
                    m.alpha = v
                        .parse()
                        .ok()
                        .filter(|a: &f32| *a >= 0.0)
                        .ok_or_else(|| format!("--param alpha={v}: expected a number >= 0"))?
                }
                _ => {
                    m.ior = v
                        .parse()
                        .ok()
                        .filter(|n: &f32| *n > 0.0 && n.is_finite())
                        .ok_or_else(|| format!("--param ior={v}: expected a finite number > 0"))?
                }
            }
        } else {
            let value = toml::from_str::<toml::Table>(&format!("v = {v}"))
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(v.to_string()));
            options.insert(k.to_string(), value);
        }
    }
    let options = OwnedParams::from_table(&options)?;
    Ok((any_material.then_some(m), options))
}

/// Why a query or check could not run.
#[derive(Debug, thiserror::Error)]
pub enum BrdfError {
    /// a `--param`, `--wo`, `--wi` or `--u` the plugin cannot take
    #[error("{0}")]
    Argument(String),
    /// the plugin rejected the material or its options
    #[error(transparent)]
    Plugin(#[from] PluginError),
    /// the plugin panicked (caught at the boundary)
    #[error("the plugin panicked in {0}")]
    Panicked(&'static str),
    /// a sample's weight is NaN or infinite
    #[error("a sample at wo {wo:?}, u {u:?} has weight {weight}")]
    NotFinite {
        /// outgoing direction
        wo: V3,
        /// the uniforms
        u: [f32; 3],
        /// its largest channel
        weight: f32,
    },
}

impl BrdfError {
    /// A bad argument or a rejected material is input; a panic or a NaN is the plugin failing.
    pub fn failure(&self) -> Failure {
        match self {
            BrdfError::Argument(_) | BrdfError::Plugin(_) => Failure::Input,
            BrdfError::Panicked(_) | BrdfError::NotFinite { .. } => Failure::Running,
        }
    }
}

fn instance(
    plugin: &Plugin,
    m: &MaterialParams,
    options: &OwnedParams,
) -> Result<BrdfInstance, BrdfError> {
    Ok(plugin.create_brdf(m, options)?)
}

/// The instance a parameter set describes (glTF's entry where it has one).
fn set_instance(
    plugin: &Plugin,
    set: &ParamSet,
    options: &OwnedParams,
) -> Result<BrdfInstance, BrdfError> {
    match set
        .gltf
        .as_ref()
        .and_then(|g| plugin.create_brdf_gltf(&set.material, g, options))
    {
        Some(r) => Ok(r?),
        None => instance(plugin, &set.material, options),
    }
}

fn handle(i: &BrdfInstance) -> BrdfHandle {
    BrdfHandle {
        table: i.table,
        inst: i.inst,
    }
}

/// Runs the battery; returns the rows (all sets × directions × tests).
pub fn check(
    plugin: &Plugin,
    sets: &[ParamSet],
    options: &OwnedParams,
    samples: usize,
) -> Result<Vec<Row>, BrdfError> {
    let wos = conformance::wo_grid();
    let mut rows = Vec::new();
    // Batches mix each set's material with this one, lane by lane.
    let other = instance(plugin, &default_sets()[0].material, options).ok();
    for set in sets {
        let inst = set_instance(plugin, set, options)?;
        let mix = other.as_ref().unwrap_or(&inst);
        let own = plugin.brdf_batch();
        if plugin.has_own_batch() {
            rows.push(batch_row(
                &inst,
                mix,
                own,
                "batch (plugin's own)",
                &set.name,
            ));
        }
        let adapter = BrdfBatchHandle {
            batch: &brdf::ADAPTER,
            ..own
        };
        rows.push(batch_row(
            &inst,
            mix,
            adapter,
            "batch (host adapter)",
            &set.name,
        ));
        let subject = ViaAbi(handle(&inst));
        // A thin wall does not bend light: its flux needs no (η_i/η_o)².
        let ior = match set.gltf {
            Some(g) if g.thin != 0 => 1.0,
            Some(g) => g.ior,
            None => set.material.ior,
        };
        let cfg = Config {
            samples,
            chi2_tests: sets.len() * wos.len(),
            ior,
            energy_conserving: set.energy_conserving,
        };
        for (label, wo) in &wos {
            rows.extend(conformance::run(
                &subject,
                &format!("{} | {label}", set.name),
                *wo,
                &cfg,
            ));
        }
    }
    Ok(rows)
}

/// Largest difference between two values, relative to the larger (0 where both are 0; ∞ where one is NaN).
fn rel_diff(a: f32, b: f32) -> f32 {
    if a.to_bits() == b.to_bits() || a == b {
        return 0.0;
    }
    let d = (a - b).abs() / a.abs().max(b.abs());
    if d.is_nan() { f32::INFINITY } else { d }
}

/// Batches agree with the scalar entries within this relative difference
/// (the adapter and the trait's default batch entries agree exactly; a
/// plugin's own vector code may round differently).
const BATCH_TOLERANCE: f32 = 1e-5;

/// One row of the batch test: `batch` (a plugin's own entries or the host's
/// adapter) against the scalar entries, over 64 batches of random
/// directions on both sides, lanes alternating between `a` and `b` (two
/// materials of the plugin), with all lanes active, every other lane, and
/// random masks.
fn batch_row(
    a: &BrdfInstance,
    b: &BrdfInstance,
    batch: BrdfBatchHandle,
    test: &'static str,
    setting: &str,
) -> Row {
    let mut rng = snell_plugin::Sampler::for_pixel(11, 0, 0);
    // Uniform on the sphere (`geometry` is a room above this one).
    let dir = |r: &mut snell_plugin::Sampler| {
        let z = 2.0 * r.next_f32() - 1.0;
        let phi = 2.0 * std::f32::consts::PI * r.next_f32();
        let s = (1.0 - z * z).max(0.0).sqrt();
        V3::new(s * phi.cos(), s * phi.sin(), z)
    };
    let (mut worst, mut lanes, mut failure) = (0.0f32, 0usize, None::<String>);
    let scalar: Vec<BrdfHandle> = (0..LANES)
        .map(|i| handle(if i % 2 == 0 { a } else { b }))
        .collect();
    for k in 0..64 {
        let active = match k % 3 {
            0 => ALL_LANES,
            1 => 0x5555 & ALL_LANES,
            _ => (rng.next_f32() * (ALL_LANES as f32 + 1.0)) as u32 | 1,
        };
        let mut l = BrdfLanes {
            active,
            inst: [std::ptr::null(); LANES],
        };
        let (mut wo, mut wi, mut u) = (V3Lanes::default(), V3Lanes::default(), U3Lanes::default());
        for (i, h) in scalar.iter().enumerate() {
            if active & (1 << i) != 0 {
                l.inst[i] = h.inst;
            }
            wo.set(i, dir(&mut rng));
            wi.set(i, dir(&mut rng));
            u.set(i, rng.next_u3());
        }
        let (mut f, mut pdf, mut smp) = (
            RgbLanes::default(),
            F32Lanes::default(),
            BrdfSampleLanes::default(),
        );
        // SAFETY: every active lane holds `a` or `b`, live instances of the plugin.
        let failed = unsafe {
            batch.eval_n(&l, &wo, &wi, &mut f).is_err()
                || batch.pdf_n(&l, &wo, &wi, &mut pdf).is_err()
                || batch.sample_n(&l, &wo, &u, &mut smp).is_err()
        };
        if failed {
            failure = Some("a batch call panicked".into());
            break;
        }
        for i in brdf::set_bits(active) {
            lanes += 1;
            let h = scalar[i];
            let [u1, u2, u3] = u.get(i);
            let (Ok(f1), Ok(p1), Ok(s1)) = (
                h.eval(wo.get(i), wi.get(i)),
                h.pdf(wo.get(i), wi.get(i)),
                h.sample(wo.get(i), U3 { u1, u2, u3 }),
            ) else {
                failure = Some("a scalar call panicked".into());
                break;
            };
            let fb = f.get(i);
            let sampled = match (smp.get(i), s1) {
                (None, None) => [0.0; 8],
                (Some(x), Some(y)) if x.lobe == y.lobe => [
                    rel_diff(x.wi.x, y.wi.x),
                    rel_diff(x.wi.y, y.wi.y),
                    rel_diff(x.wi.z, y.wi.z),
                    rel_diff(x.weight.r, y.weight.r),
                    rel_diff(x.weight.g, y.weight.g),
                    rel_diff(x.weight.b, y.weight.b),
                    rel_diff(x.pdf, y.pdf),
                    rel_diff(x.eta, y.eta),
                ],
                _ => [f32::INFINITY; 8],
            };
            let lane_worst = [
                rel_diff(fb.r, f1.r),
                rel_diff(fb.g, f1.g),
                rel_diff(fb.b, f1.b),
                rel_diff(pdf.0[i], p1),
            ]
            .into_iter()
            .chain(sampled)
            .fold(0.0, f32::max);
            if lane_worst > worst {
                worst = lane_worst;
                if worst > BATCH_TOLERANCE {
                    failure = Some(format!(
                        "lane {i}: wo {:?} wi {:?} u {:?}: batch f {fb:?} pdf {} sample {:?}, scalar f {f1:?} pdf {p1} sample {s1:?}",
                        wo.get(i),
                        wi.get(i),
                        u.get(i),
                        pdf.0[i],
                        smp.get(i),
                    ));
                }
            }
        }
        if failure.is_some() {
            break;
        }
    }
    Row {
        test,
        setting: setting.to_string(),
        statistic: match &failure {
            Some(f) => f.clone(),
            None => format!("largest relative difference {worst:.1e} over {lanes} lanes"),
        },
        threshold: format!(
            "eval, pdf and sample agree with the scalar entries within {BATCH_TOLERANCE:.0e}"
        ),
        pass: failure.is_none(),
        skipped: false,
    }
}

/// What a BRDF's samples weigh: the figures the stability sweep
/// (`tests/stability.rs`) bounds a render's samples by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeightProfile {
    /// the largest `f |cos| / pdf` of any sample, in flux form (a
    /// transmitted weight times `(η_i/η_o)²`, undoing the radiance scaling
    /// that a path's exit from the object undoes too), largest channel
    pub largest_weight: f32,
    /// the largest flux albedo over the outgoing directions probed
    pub largest_albedo: f32,
}

/// Probes a BRDF plugin's samples for material `m`: 2 × 14 outgoing
/// directions, from normal to cos θ = 1e-3 on both sides, and each with 14³
/// stratified uniforms (midpoints, for the albedo) and the edges u = 0 and
/// 1 − 2⁻²⁴ of each dimension (for the weights).
pub fn weight_profile(
    plugin: &Plugin,
    m: &MaterialParams,
    options: &OwnedParams,
) -> Result<WeightProfile, BrdfError> {
    let inst = instance(plugin, m, options)?;
    let s = ViaAbi(handle(&inst));
    let (mut largest_weight, mut largest_albedo) = (0.0f32, 0.0f32);
    let n = 16usize;
    let u_at = |i: usize| match i {
        0 => 0.0,
        i if i == n - 1 => 1.0 - f32::EPSILON / 2.0,
        i => (i as f32 - 0.5) / (n - 2) as f32,
    };
    for side in [1.0f32, -1.0] {
        for c in [
            1.0f32, 0.9, 0.75, 0.6, 0.45, 0.3, 0.2, 0.12, 0.07, 0.04, 0.02, 0.01, 0.003, 0.001,
        ] {
            let wo = V3::new((1.0 - c * c).sqrt(), 0.0, side * c);
            let (mut sum, mut inner) = (0.0f64, 0usize);
            for k in 0..n * n * n {
                let i = [k % n, k / n % n, k / (n * n)];
                let u = i.map(u_at);
                // The albedo is the mean over the cell midpoints alone; the
                // edges are probed for their weights.
                let midpoint = i.iter().all(|&i| i > 0 && i < n - 1);
                inner += midpoint as usize;
                let Some(smp) = s.sample(wo, u) else { continue };
                let w = smp.weight.max_channel() * conformance::flux_factor(wo, smp.wi, m.ior);
                if !w.is_finite() {
                    return Err(BrdfError::NotFinite { wo, u, weight: w });
                }
                largest_weight = largest_weight.max(w);
                if midpoint {
                    sum += w as f64;
                }
            }
            largest_albedo = largest_albedo.max((sum / inner as f64) as f32);
        }
    }
    Ok(WeightProfile {
        largest_weight,
        largest_albedo,
    })
}

/// Directional albedo `∫ f |cos θi| dωi` per channel for the outgoing
/// direction at `cos_o` (radiance form), estimated from the plugin's own
/// samples at the midpoints of an `n³` grid of uniforms: what a convex
/// object of this material returns of a uniform environment.
pub fn directional_albedo(
    plugin: &Plugin,
    m: &MaterialParams,
    options: &OwnedParams,
    cos_o: f32,
    n: usize,
) -> Result<[f64; 3], BrdfError> {
    let inst = instance(plugin, m, options)?;
    let s = ViaAbi(handle(&inst));
    let wo = V3::new((1.0 - cos_o * cos_o).max(0.0).sqrt(), 0.0, cos_o);
    let mut sum = [0.0f64; 3];
    for k in 0..n * n * n {
        let u = [k % n, k / n % n, k / (n * n)].map(|i| (i as f32 + 0.5) / n as f32);
        if let Some(smp) = s.sample(wo, u) {
            for (acc, w) in sum
                .iter_mut()
                .zip([smp.weight.r, smp.weight.g, smp.weight.b])
            {
                *acc += w as f64;
            }
        }
    }
    Ok(sum.map(|x| x / (n * n * n) as f64))
}

/// The report as an aligned table.
pub fn table(rows: &[Row]) -> String {
    let w = |f: &dyn Fn(&Row) -> usize| rows.iter().map(f).max().unwrap_or(0);
    let (wt, ws, wst) = (
        w(&|r| r.test.len()).max(4),
        w(&|r| r.setting.chars().count()).max(7),
        w(&|r| r.statistic.chars().count()).max(9),
    );
    let mut out = format!(
        "{:<wt$}  {:<ws$}  {:<wst$}  {}  {}\n",
        "test", "setting", "statistic", "result", "threshold"
    );
    for r in rows {
        out += &format!(
            "{:<wt$}  {:<ws$}  {:<wst$}  {}  {}\n",
            r.test,
            r.setting,
            r.statistic,
            if r.skipped {
                "skip  "
            } else if r.pass {
                "pass  "
            } else {
                "FAIL  "
            },
            r.threshold
        );
    }
    out
}

/// A direction argument, normalised: zero has no direction to normalise.
fn direction(s: &str, what: &str) -> Result<V3, BrdfError> {
    let v = v3(s, what)?;
    if v.x == 0.0 && v.y == 0.0 && v.z == 0.0 {
        return Err(BrdfError::Argument(format!(
            "{what} {s}: a direction cannot be zero"
        )));
    }
    Ok(v.normalize())
}

fn v3(s: &str, what: &str) -> Result<V3, BrdfError> {
    // `--u` takes three uniform numbers, the directions a vector.
    let form = if what == "--u" { "U1,U2,U3" } else { "X,Y,Z" };
    let xs: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| BrdfError::Argument(format!("{what} {s}: expected {form}")))?;
    match xs[..] {
        [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => Ok(V3::new(x, y, z)),
        _ => Err(BrdfError::Argument(format!(
            "{what} {s}: expected three finite numbers {form}"
        ))),
    }
}

fn json_num(x: f32) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        "null".into()
    }
}

fn json_rgb(c: Rgb) -> String {
    format!("[{},{},{}]", json_num(c.r), json_num(c.g), json_num(c.b))
}

/// `eval --wo --wi`: one JSON line `{"f":[r,g,b],"pdf":p}` (f without the cosine).
pub fn eval(
    plugin: &Plugin,
    m: &MaterialParams,
    options: &OwnedParams,
    wo: &str,
    wi: &str,
) -> Result<String, BrdfError> {
    let (wo, wi) = (direction(wo, "--wo")?, direction(wi, "--wi")?);
    let inst = instance(plugin, m, options)?;
    let h = handle(&inst);
    let f = h.eval(wo, wi).map_err(|_| BrdfError::Panicked("eval"))?;
    let pdf = h.pdf(wo, wi).map_err(|_| BrdfError::Panicked("pdf"))?;
    Ok(format!(
        "{{\"f\":{},\"pdf\":{}}}",
        json_rgb(f),
        json_num(pdf)
    ))
}

/// Names of the bits of a lobe, e.g. `glossy transmission`.
pub fn lobe_name(l: Lobes) -> String {
    let mut parts = Vec::new();
    for (bit, name) in [
        (Lobes::DIFFUSE, "diffuse"),
        (Lobes::GLOSSY, "glossy"),
        (Lobes::SPECULAR, "specular"),
        (Lobes::REFLECTION, "reflection"),
        (Lobes::TRANSMISSION, "transmission"),
    ] {
        if l.0 & bit != 0 {
            parts.push(name);
        }
    }
    parts.join(" ")
}

/// `sample --wo --u`: one JSON line `{"wi":[…],"weight":[…],"pdf":p,"lobe":"…"}`.
pub fn sample(
    plugin: &Plugin,
    m: &MaterialParams,
    options: &OwnedParams,
    wo: &str,
    u: &str,
) -> Result<String, BrdfError> {
    let wo = direction(wo, "--wo")?;
    let u = v3(u, "--u")?;
    if [u.x, u.y, u.z].iter().any(|x| !(0.0..1.0).contains(x)) {
        return Err(BrdfError::Argument(
            "--u: each of U1,U2,U3 must be in [0, 1)".into(),
        ));
    }
    let inst = instance(plugin, m, options)?;
    match handle(&inst)
        .sample(
            wo,
            U3 {
                u1: u.x,
                u2: u.y,
                u3: u.z,
            },
        )
        .map_err(|_| BrdfError::Panicked("sample"))?
    {
        Some(s) => Ok(format!(
            "{{\"wi\":[{},{},{}],\"weight\":{},\"pdf\":{},\"lobe\":\"{}\"}}",
            json_num(s.wi.x),
            json_num(s.wi.y),
            json_num(s.wi.z),
            json_rgb(s.weight),
            json_num(s.pdf),
            lobe_name(s.lobe)
        )),
        None => Ok("{\"wi\":null,\"weight\":[0,0,0],\"pdf\":0,\"lobe\":\"none\"}".into()),
    }
}
