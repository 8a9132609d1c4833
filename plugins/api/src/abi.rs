//! The C ABI, version 1: the only thing the host and a plugin share.
//!
//! A plugin library exports one symbol, [`ENTRY_SYMBOL`], an
//! `extern "C" fn() -> *const PluginHeader`. The header comes first and is
//! checked before anything else is read: [`MAGIC`], the ABI major/minor
//! version, and the sizes of the header and of the function table, so a host
//! never calls through a table laid out for another version.
//!
//! Rules: data is `#[repr(C)]`; strings are [`StrRef`] (pointer + length,
//! UTF-8, not NUL-terminated) borrowed for the duration of a call; every
//! function returns a [`Status`] code and writes errors into an [`ErrorSink`]
//! the caller owns; whoever allocates an object destroys it through the same
//! library.

use crate::math::{Ray, Rgb, V3};
use std::ffi::c_void;

/// Major version: a host refuses a plugin whose major version differs.
pub const ABI_MAJOR: u32 = 1;
/// Minor version: additions that keep older plugins working. A host
/// refuses plugins built for a newer minor version (v1.1 added
/// [`HostApi::trace_cost`]; v1.2 appended the Sobol fields to [`SamplerC`];
/// v1.3 added [`HostApi::environment`] and environment light samples, whose
/// `tmax` is infinite; v1.4 let a BRDF table end in a [`BrdfTableGltf`]:
/// glTF's own material model and per-hit texture values; v1.5 appended
/// [`PluginHeader::contract`]; v1.6 added batch BRDF calls: a BRDF plugin's
/// [`PluginHeader::batch`] points to a [`BrdfBatchTable`], and
/// [`HostApi::brdf_batch`] finds it, or the host's adapter over the scalar
/// entries for older plugins, from a hit's table; v1.7 added the host's
/// batch queries [`HostApi::trace_n`] and [`HostApi::occluded_n`], so an
/// integrator's `li_n` can hand the host its lanes' rays in one call).
pub const ABI_MINOR: u32 = 7;
/// The version of what both sides of the ABI compute and must agree on to
/// the bit, beyond the layouts above: the sampler's streams (the kinds
/// [`SAMPLER_INDEPENDENT`] and [`SAMPLER_SOBOL`]: PCG32, and Owen-scrambled
/// Sobol with Burley's padding, continued per block of 2¹⁶ points, as
/// `sampler.rs` defines them) and [`crate::host::spawn_origin`], by which
/// the host aims the shadow rays a plugin asks for. Changing either bumps
/// this and [`ABI_MINOR`]; a host refuses a plugin of another contract,
/// since its images would silently differ. Plugins older than v1.5 carry
/// none and were built to contract 1.
pub const CONTRACT: u32 = 1;
/// [`SamplerC::kind`] of independent numbers (PCG32).
pub const SAMPLER_INDEPENDENT: u32 = 0;
/// [`SamplerC::kind`] of Owen-scrambled Sobol points.
pub const SAMPLER_SOBOL: u32 = 1;
/// First field of every header: "SNELLPLG" in little-endian bytes.
pub const MAGIC: u64 = u64::from_le_bytes(*b"SNELLPLG");
/// Name of the exported entry function (NUL-terminated for `dlsym`).
pub const ENTRY_SYMBOL: &[u8] = b"snell_plugin_entry_v1\0";

/// Signature of the exported entry function.
pub type EntryFn = unsafe extern "C" fn() -> *const PluginHeader;

/// Status code returned by every plugin function.
pub type Status = i32;
/// The call succeeded.
pub const STATUS_OK: Status = 0;
/// The call failed; a message was written to the error sink.
pub const STATUS_ERROR: Status = 1;
/// The plugin panicked; the panic was caught at the boundary.
pub const STATUS_PANIC: Status = 2;

/// Plugin kind: a BRDF (material model); the table is a [`BrdfTable`].
pub const KIND_BRDF: u32 = 1;
/// Plugin kind: an integrator (light transport); the table is an [`IntegratorTable`].
pub const KIND_INTEGRATOR: u32 = 2;

/// A borrowed UTF-8 string.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct StrRef {
    /// first byte
    pub ptr: *const u8,
    /// length in bytes
    pub len: usize,
}

impl StrRef {
    /// Borrows a Rust string (usable in `const` contexts for static names).
    pub const fn new(s: &str) -> StrRef {
        StrRef {
            ptr: s.as_ptr(),
            len: s.len(),
        }
    }
    /// Reads the string back.
    ///
    /// # Safety
    /// `ptr` must point to `len` valid UTF-8 bytes that outlive `'a`.
    pub unsafe fn as_str<'a>(self) -> &'a str {
        if self.len == 0 {
            return "";
        }
        // SAFETY: upheld by the caller.
        unsafe { std::str::from_utf8_unchecked(std::slice::from_raw_parts(self.ptr, self.len)) }
    }

    /// The bytes, for strings from the other side of the ABI, which may be
    /// written in a language that does not promise UTF-8: check them with
    /// [`std::str::from_utf8`] (or read them lossily) before use.
    ///
    /// # Safety
    /// `ptr` must point to `len` readable bytes that outlive `'a` (or be
    /// anything when `len` is 0).
    pub unsafe fn as_bytes<'a>(self) -> &'a [u8] {
        if self.len == 0 || self.ptr.is_null() {
            return &[];
        }
        // SAFETY: upheld by the caller.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// Where a plugin writes an error message; owned by the caller.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct ErrorSink {
    /// the caller's context
    pub ctx: *mut c_void,
    /// appends a message
    pub write: extern "C" fn(ctx: *mut c_void, msg: StrRef),
}

impl ErrorSink {
    /// Writes `msg` to the sink.
    pub fn report(&self, msg: &str) {
        (self.write)(self.ctx, StrRef::new(msg));
    }
}

/// The header every plugin returns from its entry function.
#[repr(C)]
pub struct PluginHeader {
    /// must equal [`MAGIC`]
    pub magic: u64,
    /// the plugin's [`ABI_MAJOR`]
    pub abi_major: u32,
    /// the plugin's [`ABI_MINOR`]
    pub abi_minor: u32,
    /// `size_of::<PluginHeader>()` as the plugin saw it
    pub header_size: u32,
    /// [`KIND_BRDF`] or [`KIND_INTEGRATOR`]
    pub kind: u32,
    /// the name pipelines use to select the plugin
    pub name: StrRef,
    /// the plugin's own version
    pub version: StrRef,
    /// one line saying what it is
    pub description: StrRef,
    /// size of the table `table` points to
    pub table_size: u32,
    /// a [`BrdfTable`] (or a [`BrdfTableGltf`]) or an [`IntegratorTable`]
    /// (or an [`IntegratorTableBatch`]), as `table_size` says
    pub table: *const c_void,
    /// (v1.5) the [`CONTRACT`] the plugin was built to
    pub contract: u32,
    /// (v1.6) a BRDF plugin's [`BrdfBatchTable`]; null for integrators
    pub batch: *const c_void,
}

/// A header in a `static`: raw pointers to other statics are safe to share.
#[repr(transparent)]
pub struct StaticHeader(pub PluginHeader);
// SAFETY: every pointer in a StaticHeader points to immutable 'static data.
unsafe impl Sync for StaticHeader {}

impl StaticHeader {
    /// A header of this ABI version for a plugin of `kind` whose table is
    /// `table` (`table_size` bytes).
    pub const fn new(
        kind: u32,
        name: &'static str,
        version: &'static str,
        description: &'static str,
        table: *const c_void,
        table_size: usize,
        batch: *const c_void,
    ) -> StaticHeader {
        StaticHeader(PluginHeader {
            magic: MAGIC,
            abi_major: ABI_MAJOR,
            abi_minor: ABI_MINOR,
            header_size: std::mem::size_of::<PluginHeader>() as u32,
            kind,
            name: StrRef::new(name),
            version: StrRef::new(version),
            description: StrRef::new(description),
            table_size: table_size as u32,
            table,
            contract: CONTRACT,
            batch,
        })
    }
}

/// The kind of a parameter value.
pub type ParamKind = u32;
/// `number` holds the value.
pub const PARAM_NUMBER: ParamKind = 0;
/// `number` is 0 or 1.
pub const PARAM_BOOL: ParamKind = 1;
/// `text` holds the value.
pub const PARAM_STRING: ParamKind = 2;
/// `numbers`/`count` hold an array of numbers.
pub const PARAM_NUMBERS: ParamKind = 3;

/// One `key = value` option from the pipeline, for a plugin to read.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct Param {
    /// option name
    pub key: StrRef,
    /// one of the `PARAM_*` kinds
    pub kind: ParamKind,
    /// number or boolean value
    pub number: f64,
    /// string value
    pub text: StrRef,
    /// array values
    pub numbers: *const f64,
    /// array length
    pub count: usize,
}

/// A borrowed list of parameters.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct ParamList {
    /// first parameter
    pub ptr: *const Param,
    /// number of parameters
    pub len: usize,
}

/// Three uniform random numbers in `[0, 1)`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct U3 {
    /// first
    pub u1: f32,
    /// second
    pub u2: f32,
    /// third (lobe choice)
    pub u3: f32,
}

/// The seed's material parameters (`brdf` line of a `.scn` file).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialParams {
    /// diffuse reflectance
    pub kd: Rgb,
    /// specular reflectance (Schlick's F0 in the seed)
    pub ks: Rgb,
    /// Phong exponent; other models derive roughness from it
    pub alpha: f32,
    /// transmission weight
    pub kt: Rgb,
    /// index of refraction of the inside
    pub ior: f32,
    /// transmittance over a unit distance inside (Beer's law); the seed uses `kt`
    pub attenuation: Rgb,
}

/// Result of sampling a BRDF.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct BrdfSampleC {
    /// sampled direction towards the light, local frame
    pub wi: V3,
    /// `f |cos θi| / pdf`
    pub weight: Rgb,
    /// solid-angle pdf of `wi` (the lobe's own value for delta lobes)
    pub pdf: f32,
    /// the lobe sampled: `Lobes` bits
    pub lobe: u32,
    /// relative index of refraction across the surface along `wi` (1 if reflected)
    pub eta: f32,
    /// 1 if a direction was produced
    pub valid: u32,
}

/// Function table of a BRDF plugin. Instances are opaque `*mut c_void`.
#[repr(C)]
pub struct BrdfTable {
    /// builds an instance for one material; writes it to `out`
    pub create: extern "C" fn(
        material: *const MaterialParams,
        options: ParamList,
        err: ErrorSink,
        out: *mut *mut c_void,
    ) -> Status,
    /// frees an instance made by `create`
    pub destroy: extern "C" fn(inst: *mut c_void),
    /// lobe flags of an instance
    pub lobes: extern "C" fn(inst: *const c_void) -> u32,
    /// `f(wo, wi)` without the cosine
    pub eval: extern "C" fn(inst: *const c_void, wo: V3, wi: V3, out: *mut Rgb) -> Status,
    /// solid-angle pdf of sampling `wi` given `wo`
    pub pdf: extern "C" fn(inst: *const c_void, wo: V3, wi: V3, out: *mut f32) -> Status,
    /// samples `wi` given `wo`
    pub sample: extern "C" fn(inst: *const c_void, wo: V3, u: U3, out: *mut BrdfSampleC) -> Status,
}

/// Most lanes one batch call carries (v1.6): sixteen, AVX-512's width in `f32`.
pub const LANES: usize = 16;

/// [`BrdfLanes::active`] of a full batch: one bit per lane.
pub const ALL_LANES: u32 = if LANES >= 32 {
    u32::MAX
} else {
    (1 << LANES) - 1
};

/// One `f32` per lane (v1.6), aligned for the widest vector loads.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct F32Lanes(pub [f32; LANES]);

/// A vector per lane, component by component (v1.6).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V3Lanes {
    /// x of each lane
    pub x: F32Lanes,
    /// y of each lane
    pub y: F32Lanes,
    /// z of each lane
    pub z: F32Lanes,
}

/// A colour per lane, channel by channel (v1.6).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RgbLanes {
    /// red of each lane
    pub r: F32Lanes,
    /// green of each lane
    pub g: F32Lanes,
    /// blue of each lane
    pub b: F32Lanes,
}

/// Three uniforms per lane (v1.6), as [`U3`] holds them for one.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct U3Lanes {
    /// first of each lane
    pub u1: F32Lanes,
    /// second of each lane
    pub u2: F32Lanes,
    /// third (lobe choice) of each lane
    pub u3: F32Lanes,
}

/// Which lanes a batch BRDF call works on, and each lane's material (v1.6).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct BrdfLanes {
    /// bit `i` set: lane `i` is computed. The outputs of the other lanes
    /// are unspecified (a vector implementation may write them).
    pub active: u32,
    /// each active lane's instance: all made by one plugin, any of its materials
    pub inst: [*const c_void; LANES],
}

/// What sampling a batch gives (v1.6): [`BrdfSampleC`] lane by lane.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BrdfSampleLanes {
    /// sampled directions, local frame
    pub wi: V3Lanes,
    /// `f |cos θi| / pdf`
    pub weight: RgbLanes,
    /// solid-angle pdfs
    pub pdf: F32Lanes,
    /// relative indices of refraction along `wi` (1 if reflected)
    pub eta: F32Lanes,
    /// the lobes sampled: `Lobes` bits
    pub lobe: [u32; LANES],
    /// bit `i` set: lane `i` produced a direction (active lanes only; a
    /// caller masks it with the active lanes)
    pub valid: u32,
}

/// Batch entries of a BRDF plugin (v1.6): [`BrdfTable`]'s `eval`, `pdf`
/// and `sample` over up to [`LANES`] lanes in one call. `table` is the
/// plugin's scalar table: a plugin's own entries may ignore it, and the
/// host's adapter for older plugins calls through it. A panic anywhere in
/// the batch fails the whole call with [`STATUS_PANIC`].
#[repr(C)]
pub struct BrdfBatchTable {
    /// `f(wo, wi)` per active lane, without the cosine
    pub eval_n: extern "C" fn(
        table: *const BrdfTable,
        lanes: *const BrdfLanes,
        wo: *const V3Lanes,
        wi: *const V3Lanes,
        out: *mut RgbLanes,
    ) -> Status,
    /// solid-angle pdf per active lane
    pub pdf_n: extern "C" fn(
        table: *const BrdfTable,
        lanes: *const BrdfLanes,
        wo: *const V3Lanes,
        wi: *const V3Lanes,
        out: *mut F32Lanes,
    ) -> Status,
    /// samples `wi` per active lane
    pub sample_n: extern "C" fn(
        table: *const BrdfTable,
        lanes: *const BrdfLanes,
        wo: *const V3Lanes,
        u: *const U3Lanes,
        out: *mut BrdfSampleLanes,
    ) -> Status,
}

/// glTF 2.0's metallic-roughness material as the file gives it (v1.4), with
/// the extensions snell reads: `KHR_materials_transmission`, `_ior`,
/// `_specular`, `_volume` (`thin` when it is absent or its thickness is 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GltfMaterialC {
    /// `baseColorFactor` (linear RGB)
    pub base_color: Rgb,
    /// `metallicFactor`
    pub metallic: f32,
    /// `roughnessFactor` (GGX `a = roughness²`)
    pub roughness: f32,
    /// `KHR_materials_ior` (1.5 when absent)
    pub ior: f32,
    /// `KHR_materials_transmission` `transmissionFactor`
    pub transmission: f32,
    /// `KHR_materials_specular` `specularFactor` (1 when absent)
    pub specular: f32,
    /// `KHR_materials_specular` `specularColorFactor` (white when absent)
    pub specular_color: Rgb,
    /// 1: thin-walled (transmission passes straight through, no refraction)
    pub thin: u32,
}

/// The textures' values at one hit (v1.4), linear, each 1 where the
/// material has no such texture: the BRDF multiplies them into the
/// material's factors, as glTF defines.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelC {
    /// `baseColorTexture` RGB (sRGB decoded)
    pub base_color: Rgb,
    /// `metallicRoughnessTexture` blue channel
    pub metallic: f32,
    /// `metallicRoughnessTexture` green channel
    pub roughness: f32,
    /// `KHR_materials_transmission` `transmissionTexture` red channel
    pub transmission: f32,
}

impl TexelC {
    /// No texture: every factor unchanged.
    pub const ONE: TexelC = TexelC {
        base_color: Rgb::WHITE,
        metallic: 1.0,
        roughness: 1.0,
        transmission: 1.0,
    };
}

/// A BRDF table that also speaks glTF (v1.4): the plugin's header points to
/// one of these (its first field is the v1 table, so older hosts read that)
/// and gives its size as `table_size`.
#[repr(C)]
pub struct BrdfTableGltf {
    /// the v1 table
    pub base: BrdfTable,
    /// builds an instance for a glTF material: `material` is the seed's
    /// mapping of it, `gltf` the file's own model
    pub create_gltf: extern "C" fn(
        material: *const MaterialParams,
        gltf: *const GltfMaterialC,
        options: ParamList,
        err: ErrorSink,
        out: *mut *mut c_void,
    ) -> Status,
    /// writes into `out` (`instance_size` bytes, aligned to
    /// `instance_align`) the instance `inst` with the texture values `texel`
    /// applied: plain data, never destroyed, owned by the host, which calls
    /// this at every textured hit and keeps the result for the next 63 `trace`
    /// calls of that thread
    pub bind: extern "C" fn(inst: *const c_void, texel: *const TexelC, out: *mut c_void) -> Status,
    /// bytes a bound instance takes
    pub instance_size: u32,
    /// alignment of a bound instance
    pub instance_align: u32,
}

/// A BRDF instance at a hit: its table and its instance pointer.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct BsdfRef {
    /// the plugin's table (null for emitters, which do not reflect)
    pub table: *const BrdfTable,
    /// the instance
    pub inst: *const c_void,
    /// cached lobe flags
    pub lobes: u32,
}

impl BsdfRef {
    /// No BRDF: the surface only emits.
    pub const NONE: BsdfRef = BsdfRef {
        table: std::ptr::null(),
        inst: std::ptr::null(),
        lobes: 0,
    };
}

/// A ray–surface intersection as the host reports it.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct HitC {
    /// distance along the ray
    pub t: f32,
    /// hit point
    pub p: V3,
    /// outward geometric normal (unit)
    pub ng: V3,
    /// outward shading normal (unit)
    pub ns: V3,
    /// distance to move spawned rays off the surface (scales with the scene)
    pub offset: f32,
    /// emitted radiance if the surface is a light, or an emitter that light
    /// sampling cannot pick (its texture varies what it sends; `light` is
    /// `u32::MAX`), which only paths find
    pub le: Rgb,
    /// transmittance over a unit distance inside the object (Beer's law; white: clear)
    pub attenuation: Rgb,
    /// light index or `u32::MAX`
    pub light: u32,
    /// primitive index
    pub prim: u32,
    /// the surface's BRDF
    pub bsdf: BsdfRef,
}

/// A point sampled on a light, seen from a shading point.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct LightSampleC {
    /// unit direction from the shading point to the light point
    pub wi: V3,
    /// emitted radiance towards the shading point
    pub le: Rgb,
    /// solid-angle pdf, including the choice of light
    pub pdf: f32,
    /// distance for the shadow ray: up to, not including, the light's own
    /// surface; infinite for the environment
    pub tmax: f32,
}

/// What a ray that escapes the scene sees (ABI v1.3).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct EnvironmentC {
    /// radiance arriving from the escape direction
    pub le: Rgb,
    /// solid-angle pdf that `sample_light` picks that direction, including
    /// the choice of the environment among the lights
    pub pdf: f32,
}

/// Callbacks the host offers an integrator, valid for one `li` or `li_n` call.
#[repr(C)]
pub struct HostApi {
    /// the host's context
    pub ctx: *const c_void,
    /// closest hit along `ray`; returns 1 and fills `hit`, or 0 on a miss
    pub trace: extern "C" fn(ctx: *const c_void, ray: *const Ray, hit: *mut HitC) -> u32,
    /// 1 if anything blocks `(o, o + d tmax)`
    pub occluded: extern "C" fn(ctx: *const c_void, o: V3, d: V3, tmax: f32) -> u32,
    /// samples a light as seen from `hit`; returns 0 where it gives no
    /// sample (no lights, none that can reach `hit`, or a sample rejected)
    pub sample_light:
        extern "C" fn(ctx: *const c_void, hit: *const HitC, u: U3, out: *mut LightSampleC) -> u32,
    /// solid-angle pdf that `sample_light` from `from` picks the point
    /// `on_light`; `from` must be the very hit passed to `sample_light`
    /// (its point and shading normal choose among several lights)
    pub light_pdf:
        extern "C" fn(ctx: *const c_void, from: *const HitC, on_light: *const HitC, wi: V3) -> f32,
    /// work of a closest-hit query for `ray` (ABI v1.1): fills `out`, returns 1 on a hit
    pub trace_cost: extern "C" fn(ctx: *const c_void, ray: *const Ray, out: *mut TraceCost) -> u32,
    /// (v1.3) what a ray escaping along the unit direction `d` sees: fills
    /// `out` and returns 1, or returns 0 if the scene has no environment
    pub environment: extern "C" fn(ctx: *const c_void, d: V3, out: *mut EnvironmentC) -> u32,
    /// (v1.6) the batch entries for the BRDF table of a hit (its
    /// [`BsdfRef::table`]): the plugin's own, or the host's adapter over its
    /// scalar entries for a plugin older than v1.6; null for any other pointer
    pub brdf_batch:
        extern "C" fn(ctx: *const c_void, table: *const BrdfTable) -> *const BrdfBatchTable,
    /// (v1.7) closest hits of `n` rays at once (1 to [`LANES`]; the host
    /// reads none for any other `n`): fills `hits[i]` for each ray `rays[i]`
    /// that hits and returns the mask of those lanes. Each lane's record is
    /// what [`HostApi::trace`] gives for its ray, bit for bit, and the
    /// slots of the other lanes are left as they were; `hits` must not
    /// overlap `rays`. The host traces rays from one point (camera rays)
    /// together, and reads the records after all the traces, so their
    /// cache misses overlap
    pub trace_n:
        extern "C" fn(ctx: *const c_void, n: u32, rays: *const Ray, hits: *mut HitC) -> u32,
    /// (v1.7) the mask of the `n` segments (1 to [`LANES`]) `rays[i]`, from
    /// `o` along `d` up to `tmax`, that something blocks: lane by lane what
    /// [`HostApi::occluded`] answers
    pub occluded_n: extern "C" fn(ctx: *const c_void, n: u32, rays: *const Ray) -> u32,
}

/// The work one closest-hit query did in the BVH.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraceCost {
    /// BVH nodes whose children were tested against the ray
    pub nodes: u32,
    /// primitives tested against the ray
    pub prims: u32,
}

/// The sampler state handed to an integrator (see [`crate::Sampler`]).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct SamplerC {
    /// PCG32 state
    pub state: u64,
    /// PCG32 stream (odd)
    pub inc: u64,
    /// (v1.2) the pixel's Sobol scramble seed; plugins built for v1.1 read
    /// only the fields above, a valid independent stream
    pub seed: u32,
    /// (v1.2) the point of the pixel's Sobol sequence (the pass)
    pub index: u32,
    /// (v1.2) requests drawn so far
    pub set: u32,
    /// (v1.2) [`SAMPLER_SOBOL`] or [`SAMPLER_INDEPENDENT`]; a plugin
    /// refuses any other kind rather than draw other numbers than the host
    pub kind: u32,
}

/// Function table of an integrator plugin.
#[repr(C)]
pub struct IntegratorTable {
    /// builds an instance from options
    pub create: extern "C" fn(options: ParamList, err: ErrorSink, out: *mut *mut c_void) -> Status,
    /// frees an instance
    pub destroy: extern "C" fn(inst: *mut c_void),
    /// radiance arriving along the camera ray `ray`
    pub li: extern "C" fn(
        inst: *const c_void,
        host: *const HostApi,
        ray: *const Ray,
        sampler: *mut SamplerC,
        out: *mut Rgb,
        err: ErrorSink,
    ) -> Status,
}

/// Function table of an integrator with a batch entry (v1.6): the v1 table
/// first (the host reads `create`, `destroy` and `li` from it whatever the
/// size), and the header gives this table's size as `table_size`. `li_n`
/// takes arrays of [`Ray`], [`SamplerC`] and [`Rgb`], stepped through by
/// their sizes, so from v1.6 on those three layouts are frozen: a later
/// minor version may not append to them as v1.2 did to `SamplerC`.
#[repr(C)]
pub struct IntegratorTableBatch {
    /// the v1 table
    pub base: IntegratorTable,
    /// radiance along `n` (1 to [`LANES`]; any other `n` is an error) camera rays at once: lane `i`
    /// traces `rays[i]`, draws from `samplers[i]` (handed back advanced) and
    /// writes `out[i]`; each lane's result must be what `li` gives for it,
    /// so the image does not depend on how many lanes a call carries
    pub li_n: LiN,
}

/// [`IntegratorTableBatch::li_n`]: instance, host, lanes, rays, samplers, results, error sink.
pub type LiN = extern "C" fn(
    inst: *const c_void,
    host: *const HostApi,
    n: u32,
    rays: *const Ray,
    samplers: *mut SamplerC,
    out: *mut Rgb,
    err: ErrorSink,
) -> Status;

/// What [`CONTRACT`] 1 computes, pinned: a change to the sampler's streams
/// or to `spawn_origin` fails here, and is a new contract (bump
/// [`CONTRACT`] and [`ABI_MINOR`]), never a silent change both sides must
/// happen to share.
#[cfg(test)]
mod contract {
    use super::*;
    use crate::sampler::{Sampler, SamplerKind};

    /// The first numbers of one stream of each kind, to the bit.
    const SOBOL: [u32; 4] = [1052657464, 1038495312, 1061388130, 1063263376];
    const INDEPENDENT: [u32; 4] = [1063676599, 1049450870, 1045656200, 1058517448];

    #[test]
    fn contract_1_draws_these_numbers() {
        assert_eq!(CONTRACT, 1, "a new contract pins its own numbers here");
        for (kind, want) in [
            (SamplerKind::Sobol, SOBOL),
            (SamplerKind::Independent, INDEPENDENT),
        ] {
            let mut s = Sampler::new(kind, 7, 1234, 5);
            let (a, b) = s.next_2d();
            let got = [a, b, s.next_f32(), s.next_f32()].map(f32::to_bits);
            assert_eq!(got, want, "{kind:?}: {:?}", got.map(f32::from_bits));
        }
    }

    #[test]
    fn contract_1_spawns_rays_off_the_geometric_normal() {
        let hit = HitC {
            t: 1.0,
            p: V3::new(1.0, 2.0, 3.0),
            ng: V3::new(0.0, 0.6, 0.8),
            ns: V3::new(0.0, 0.0, 1.0),
            offset: 1e-3,
            le: Rgb::BLACK,
            attenuation: Rgb::WHITE,
            light: u32::MAX,
            prim: 0,
            bsdf: BsdfRef::NONE,
        };
        // Out along +ng for a direction on its side, in along −ng otherwise
        // (the shading normal plays no part), by `offset` exactly.
        let out = crate::host::spawn_origin(&hit, V3::new(0.0, 0.0, 1.0));
        let inside = crate::host::spawn_origin(&hit, V3::new(0.0, -1.0, 0.0));
        assert_eq!(out, hit.p + hit.ng * 1e-3);
        assert_eq!(inside, hit.p + hit.ng * -1e-3);
    }
}
