//! The safe side of a BRDF plugin: the [`Brdf`] trait and its C shims.

use crate::abi::{
    self, ALL_LANES, BrdfBatchTable, BrdfLanes, BrdfSampleC, BrdfSampleLanes, BrdfTable,
    BrdfTableGltf, ErrorSink, F32Lanes, LANES, ParamList, RgbLanes, STATUS_OK, STATUS_PANIC,
    Status, U3, U3Lanes, V3Lanes,
};
use crate::math::{Rgb, V3};
use crate::params::Params;
use std::ffi::c_void;
use std::panic::{AssertUnwindSafe, catch_unwind};

pub use crate::abi::MaterialParams;

/// Lobe flags: what kinds of scattering a BRDF has or a sample took.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Lobes(pub u32);

impl Lobes {
    /// Scatters to the same side as `wo`.
    pub const REFLECTION: u32 = 1;
    /// Scatters to the other side.
    pub const TRANSMISSION: u32 = 2;
    /// Cosine-like, wide.
    pub const DIFFUSE: u32 = 4;
    /// Micro-facet, finite pdf.
    pub const GLOSSY: u32 = 8;
    /// Dirac delta: eval and pdf are zero, only sampling finds it.
    pub const SPECULAR: u32 = 16;

    /// True if every bit of `flags` is set.
    pub fn has(self, flags: u32) -> bool {
        self.0 & flags == flags
    }
    /// True if some lobe has a finite pdf, so light sampling can help.
    pub fn has_non_delta(self) -> bool {
        self.0 & (Self::DIFFUSE | Self::GLOSSY) != 0
    }
}

/// A sampled direction and its weight.
#[derive(Clone, Copy, Debug)]
pub struct BrdfSample {
    /// direction towards the light, local frame
    pub wi: V3,
    /// `f |cos θi| / pdf`
    pub weight: Rgb,
    /// solid-angle pdf of `wi`
    pub pdf: f32,
    /// the lobe sampled
    pub lobe: Lobes,
    /// relative index of refraction along `wi` (1 when reflected)
    pub eta: f32,
}

/// A material model. All directions are in the local frame, `N = +Z`.
pub trait Brdf: Send + Sync + Sized + 'static {
    /// The name pipelines use (`[materials] brdf = "NAME"`).
    const NAME: &'static str;
    /// One line for `snell plugins`.
    const DESCRIPTION: &'static str;
    /// Option names, for error messages.
    const OPTIONS: &'static [&'static str] = &[];

    /// Builds the BRDF of one material; read every option from `options`.
    fn create(material: &MaterialParams, options: &mut Params) -> Result<Self, String>;
    /// Which lobes this instance has.
    fn lobes(&self) -> Lobes;
    /// `f(wo, wi)`, without the cosine factor.
    fn eval(&self, wo: V3, wi: V3) -> Rgb;
    /// Solid-angle pdf of [`Brdf::sample`] returning `wi`.
    fn pdf(&self, wo: V3, wi: V3) -> f32;
    /// Samples `wi` from three uniforms; `None` if no direction is produced.
    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample>;

    /// [`Brdf::eval`] over the active lanes of `batch` (ABI v1.6). The
    /// default calls `eval` lane by lane; a plugin overrides it to compute
    /// the lanes together, and `snell brdf check` holds the two to agree.
    fn eval_n(batch: &Batch<Self>, wo: &V3Lanes, wi: &V3Lanes, out: &mut RgbLanes) {
        for (i, b) in batch.lanes() {
            out.set(i, b.eval(wo.get(i), wi.get(i)));
        }
    }
    /// [`Brdf::pdf`] over the active lanes of `batch` (ABI v1.6).
    fn pdf_n(batch: &Batch<Self>, wo: &V3Lanes, wi: &V3Lanes, out: &mut F32Lanes) {
        for (i, b) in batch.lanes() {
            out.0[i] = b.pdf(wo.get(i), wi.get(i));
        }
    }
    /// [`Brdf::sample`] over the active lanes of `batch` (ABI v1.6).
    fn sample_n(batch: &Batch<Self>, wo: &V3Lanes, u: &U3Lanes, out: &mut BrdfSampleLanes) {
        out.valid = 0;
        for (i, b) in batch.lanes() {
            if let Some(s) = b.sample(wo.get(i), u.get(i)) {
                out.set(i, &s);
            }
        }
    }
}

/// The lanes of a batch call as a plugin sees them: which are active, and
/// each one's instance (one plugin's type, any of its materials).
pub struct Batch<'a, T> {
    lanes: &'a BrdfLanes,
    _t: std::marker::PhantomData<&'a T>,
}

impl<'a, T> Batch<'a, T> {
    /// Bit `i` set: lane `i` is to be computed.
    #[inline]
    pub fn active(&self) -> u32 {
        self.lanes.active & ALL_LANES
    }
    /// The instance of lane `i`, if it is active.
    #[inline]
    pub fn get(&self, i: usize) -> Option<&'a T> {
        (i < LANES && self.active() & (1 << i) != 0).then(|| inst::<T>(self.lanes.inst[i]))
    }
    /// The active lanes in increasing order, with their instances.
    #[inline]
    pub fn lanes(&self) -> impl Iterator<Item = (usize, &'a T)> + use<'a, T> {
        let ptrs = &self.lanes.inst;
        set_bits(self.active()).map(move |i| (i, inst::<T>(ptrs[i])))
    }
}

/// The indices of the bits set in `mask`, in increasing order.
#[inline]
pub fn set_bits(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            i
        })
    })
}

impl V3Lanes {
    /// Lane `i`'s vector.
    #[inline]
    pub fn get(&self, i: usize) -> V3 {
        V3::new(self.x.0[i], self.y.0[i], self.z.0[i])
    }
    /// Sets lane `i`.
    #[inline]
    pub fn set(&mut self, i: usize, v: V3) {
        (self.x.0[i], self.y.0[i], self.z.0[i]) = (v.x, v.y, v.z);
    }
}

impl RgbLanes {
    /// Lane `i`'s colour.
    #[inline]
    pub fn get(&self, i: usize) -> Rgb {
        Rgb::new(self.r.0[i], self.g.0[i], self.b.0[i])
    }
    /// Sets lane `i`.
    #[inline]
    pub fn set(&mut self, i: usize, c: Rgb) {
        (self.r.0[i], self.g.0[i], self.b.0[i]) = (c.r, c.g, c.b);
    }
}

impl U3Lanes {
    /// Lane `i`'s three uniforms.
    #[inline]
    pub fn get(&self, i: usize) -> [f32; 3] {
        [self.u1.0[i], self.u2.0[i], self.u3.0[i]]
    }
    /// Sets lane `i`.
    #[inline]
    pub fn set(&mut self, i: usize, u: U3) {
        (self.u1.0[i], self.u2.0[i], self.u3.0[i]) = (u.u1, u.u2, u.u3);
    }
}

impl BrdfSampleLanes {
    /// Lane `i`'s sample, `None` where it produced no direction.
    #[inline]
    pub fn get(&self, i: usize) -> Option<BrdfSample> {
        (i < LANES && self.valid & (1 << i) != 0).then(|| BrdfSample {
            wi: self.wi.get(i),
            weight: self.weight.get(i),
            pdf: self.pdf.0[i],
            lobe: Lobes(self.lobe[i]),
            eta: self.eta.0[i],
        })
    }
    /// Sets lane `i` to the sample `s` (and marks it valid).
    #[inline]
    pub fn set(&mut self, i: usize, s: &BrdfSample) {
        self.wi.set(i, s.wi);
        self.weight.set(i, s.weight);
        self.pdf.0[i] = s.pdf;
        self.eta.0[i] = s.eta;
        self.lobe[i] = s.lobe.0;
        self.valid |= 1 << i;
    }
}

/// A BRDF that also takes glTF's own material model and per-hit texture
/// values (ABI v1.4); exported with [`crate::export_gltf_brdf!`]. Its
/// instances are plain data (`Copy`): the host keeps textured copies of them
/// in its own memory, one per hit, never destroyed.
pub trait GltfBrdf: Brdf + Copy {
    /// Builds the BRDF of a glTF material (`material` is the seed's mapping
    /// of it, for reference); read every option from `options`.
    fn create_gltf(
        material: &MaterialParams,
        gltf: &GltfMaterial,
        options: &mut Params,
    ) -> Result<Self, String>;
    /// This material at a hit whose textures read `texel`.
    fn bind(&self, texel: &Texel) -> Self;
}

pub use crate::abi::{GltfMaterialC as GltfMaterial, TexelC as Texel};

extern "C" fn create_gltf_shim<T: GltfBrdf>(
    material: *const MaterialParams,
    gltf: *const GltfMaterial,
    options: ParamList,
    err: ErrorSink,
    out: *mut *mut c_void,
) -> Status {
    crate::shim::create(err, out, || {
        // SAFETY: the host passes valid materials and options for this call.
        let mut params = unsafe { Params::from_abi(options) };
        let (material, gltf) = unsafe { (&*material, &*gltf) };
        let b = T::create_gltf(material, gltf, &mut params)?;
        params.finish(T::OPTIONS)?;
        Ok::<T, String>(b)
    })
}

extern "C" fn bind_shim<T: GltfBrdf>(
    p: *const c_void,
    texel: *const Texel,
    out: *mut c_void,
) -> Status {
    guard(|| {
        // SAFETY: `texel` is valid for the call and `out` holds
        // `size_of::<T>()` bytes aligned for `T` (host contract).
        unsafe {
            let b = inst::<T>(p).bind(&*texel);
            std::ptr::write(out as *mut T, b);
        }
        STATUS_OK
    })
}

/// The C function table for a glTF-speaking `T` (used by [`crate::export_gltf_brdf!`]).
pub const fn table_gltf<T: GltfBrdf>() -> BrdfTableGltf {
    BrdfTableGltf {
        base: table::<T>(),
        create_gltf: create_gltf_shim::<T>,
        bind: bind_shim::<T>,
        instance_size: std::mem::size_of::<T>() as u32,
        instance_align: std::mem::align_of::<T>() as u32,
    }
}

/// Runs `f`, turning a panic into [`STATUS_PANIC`].
fn guard(f: impl FnOnce() -> Status) -> Status {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(STATUS_PANIC)
}

fn inst<'a, T>(p: *const c_void) -> &'a T {
    // SAFETY: the host only passes pointers returned by `create_shim::<T>`.
    unsafe { &*(p as *const T) }
}

extern "C" fn create_shim<T: Brdf>(
    material: *const MaterialParams,
    options: ParamList,
    err: ErrorSink,
    out: *mut *mut c_void,
) -> Status {
    crate::shim::create(err, out, || {
        // SAFETY: the host passes a valid material and options for this call.
        let mut params = unsafe { Params::from_abi(options) };
        let material = unsafe { &*material };
        let b = T::create(material, &mut params)?;
        params.finish(T::OPTIONS)?;
        Ok::<T, String>(b)
    })
}

extern "C" fn lobes_shim<T: Brdf>(p: *const c_void) -> u32 {
    catch_unwind(|| inst::<T>(p).lobes().0).unwrap_or(0)
}

extern "C" fn eval_shim<T: Brdf>(p: *const c_void, wo: V3, wi: V3, out: *mut Rgb) -> Status {
    guard(|| {
        // SAFETY: `out` is valid for writing (host contract).
        unsafe { *out = inst::<T>(p).eval(wo, wi) };
        STATUS_OK
    })
}

extern "C" fn pdf_shim<T: Brdf>(p: *const c_void, wo: V3, wi: V3, out: *mut f32) -> Status {
    guard(|| {
        // SAFETY: `out` is valid for writing (host contract).
        unsafe { *out = inst::<T>(p).pdf(wo, wi) };
        STATUS_OK
    })
}

extern "C" fn sample_shim<T: Brdf>(
    p: *const c_void,
    wo: V3,
    u: U3,
    out: *mut BrdfSampleC,
) -> Status {
    guard(|| {
        let s = inst::<T>(p).sample(wo, [u.u1, u.u2, u.u3]);
        let c = match s {
            Some(s) => BrdfSampleC {
                wi: s.wi,
                weight: s.weight,
                pdf: s.pdf,
                lobe: s.lobe.0,
                eta: s.eta,
                valid: 1,
            },
            None => BrdfSampleC::default(),
        };
        // SAFETY: `out` is valid for writing (host contract).
        unsafe { *out = c };
        STATUS_OK
    })
}

fn batch<'a, T>(lanes: *const BrdfLanes) -> Batch<'a, T> {
    Batch {
        // SAFETY: valid for the call (host contract).
        lanes: unsafe { &*lanes },
        _t: std::marker::PhantomData,
    }
}

extern "C" fn eval_n_shim<T: Brdf>(
    _table: *const BrdfTable,
    lanes: *const BrdfLanes,
    wo: *const V3Lanes,
    wi: *const V3Lanes,
    out: *mut RgbLanes,
) -> Status {
    guard(|| {
        // SAFETY: the pointers are valid for the call (host contract).
        unsafe { T::eval_n(&batch(lanes), &*wo, &*wi, &mut *out) };
        STATUS_OK
    })
}

extern "C" fn pdf_n_shim<T: Brdf>(
    _table: *const BrdfTable,
    lanes: *const BrdfLanes,
    wo: *const V3Lanes,
    wi: *const V3Lanes,
    out: *mut F32Lanes,
) -> Status {
    guard(|| {
        // SAFETY: the pointers are valid for the call (host contract).
        unsafe { T::pdf_n(&batch(lanes), &*wo, &*wi, &mut *out) };
        STATUS_OK
    })
}

extern "C" fn sample_n_shim<T: Brdf>(
    _table: *const BrdfTable,
    lanes: *const BrdfLanes,
    wo: *const V3Lanes,
    u: *const U3Lanes,
    out: *mut BrdfSampleLanes,
) -> Status {
    guard(|| {
        // SAFETY: the pointers are valid for the call (host contract).
        unsafe { T::sample_n(&batch(lanes), &*wo, &*u, &mut *out) };
        STATUS_OK
    })
}

/// The batch entries for `T` (used by the export macros).
pub const fn batch_table<T: Brdf>() -> BrdfBatchTable {
    BrdfBatchTable {
        eval_n: eval_n_shim::<T>,
        pdf_n: pdf_n_shim::<T>,
        sample_n: sample_n_shim::<T>,
    }
}

/// Runs `call` for each active lane of `lanes` in increasing order, and
/// stops at the first status that is not [`STATUS_OK`], which it returns.
fn each_active(lanes: &BrdfLanes, mut call: impl FnMut(usize) -> Status) -> Status {
    set_bits(lanes.active & ALL_LANES)
        .map(&mut call)
        .find(|&s| s != STATUS_OK)
        .unwrap_or(STATUS_OK)
}

extern "C" fn eval_n_adapter(
    table: *const BrdfTable,
    lanes: *const BrdfLanes,
    wo: *const V3Lanes,
    wi: *const V3Lanes,
    out: *mut RgbLanes,
) -> Status {
    // SAFETY: the pointers are valid for the call, `table` is a loaded
    // plugin's and the instances its own (host contract).
    let (t, lanes, wo, wi, out) = unsafe { (&*table, &*lanes, &*wo, &*wi, &mut *out) };
    each_active(lanes, |i| {
        let mut f = Rgb::BLACK;
        let status = (t.eval)(lanes.inst[i], wo.get(i), wi.get(i), &mut f);
        out.set(i, f);
        status
    })
}

extern "C" fn pdf_n_adapter(
    table: *const BrdfTable,
    lanes: *const BrdfLanes,
    wo: *const V3Lanes,
    wi: *const V3Lanes,
    out: *mut F32Lanes,
) -> Status {
    // SAFETY: as for `eval_n_adapter`.
    let (t, lanes, wo, wi, out) = unsafe { (&*table, &*lanes, &*wo, &*wi, &mut *out) };
    each_active(lanes, |i| {
        (t.pdf)(lanes.inst[i], wo.get(i), wi.get(i), &mut out.0[i])
    })
}

extern "C" fn sample_n_adapter(
    table: *const BrdfTable,
    lanes: *const BrdfLanes,
    wo: *const V3Lanes,
    u: *const U3Lanes,
    out: *mut BrdfSampleLanes,
) -> Status {
    // SAFETY: as for `eval_n_adapter`.
    let (t, lanes, wo, u, out) = unsafe { (&*table, &*lanes, &*wo, &*u, &mut *out) };
    out.valid = 0;
    each_active(lanes, |i| {
        let [u1, u2, u3] = u.get(i);
        let mut s = BrdfSampleC::default();
        let status = (t.sample)(lanes.inst[i], wo.get(i), U3 { u1, u2, u3 }, &mut s);
        if status == STATUS_OK && s.valid != 0 {
            out.set(i, &sample_from_c(&s));
        }
        status
    })
}

/// The host's batch entries for a plugin older than ABI v1.6: each call
/// loops over the active lanes through the plugin's scalar table, so the
/// results are the scalar calls' own, bit for bit.
pub static ADAPTER: BrdfBatchTable = BrdfBatchTable {
    eval_n: eval_n_adapter,
    pdf_n: pdf_n_adapter,
    sample_n: sample_n_adapter,
};

fn sample_from_c(s: &BrdfSampleC) -> BrdfSample {
    BrdfSample {
        wi: s.wi,
        weight: s.weight,
        pdf: s.pdf,
        lobe: Lobes(s.lobe),
        eta: s.eta,
    }
}

/// The C function table for `T` (used by [`crate::export_brdf!`]).
pub const fn table<T: Brdf>() -> BrdfTable {
    BrdfTable {
        create: create_shim::<T>,
        destroy: crate::shim::destroy::<T>,
        lobes: lobes_shim::<T>,
        eval: eval_shim::<T>,
        pdf: pdf_shim::<T>,
        sample: sample_shim::<T>,
    }
}

/// The header for `T`'s table (used by [`crate::export_brdf!`]).
pub const fn header<T: Brdf>(
    table: &'static BrdfTable,
    batch: &'static BrdfBatchTable,
    version: &'static str,
) -> abi::StaticHeader {
    brdf_header::<T>(
        table as *const BrdfTable as *const c_void,
        std::mem::size_of::<BrdfTable>(),
        batch,
        version,
    )
}

/// The header for a glTF-speaking `T`'s table (used by [`crate::export_gltf_brdf!`]).
pub const fn header_gltf<T: GltfBrdf>(
    table: &'static BrdfTableGltf,
    batch: &'static BrdfBatchTable,
    version: &'static str,
) -> abi::StaticHeader {
    brdf_header::<T>(
        table as *const BrdfTableGltf as *const c_void,
        std::mem::size_of::<BrdfTableGltf>(),
        batch,
        version,
    )
}

/// A BRDF plugin's header for a table of `size` bytes at `table`.
const fn brdf_header<T: Brdf>(
    table: *const c_void,
    size: usize,
    batch: &'static BrdfBatchTable,
    version: &'static str,
) -> abi::StaticHeader {
    abi::StaticHeader::new(
        abi::KIND_BRDF,
        T::NAME,
        version,
        T::DESCRIPTION,
        table,
        size,
        batch as *const BrdfBatchTable as *const c_void,
    )
}

/// Exports a [`GltfBrdf`] implementation as this library's plugin.
#[macro_export]
macro_rules! export_gltf_brdf {
    ($t:ty) => {
        static SNELL_BRDF_TABLE: $crate::abi::BrdfTableGltf = $crate::brdf::table_gltf::<$t>();
        static SNELL_BRDF_BATCH: $crate::abi::BrdfBatchTable = $crate::brdf::batch_table::<$t>();
        static SNELL_HEADER: $crate::abi::StaticHeader = $crate::brdf::header_gltf::<$t>(
            &SNELL_BRDF_TABLE,
            &SNELL_BRDF_BATCH,
            env!("CARGO_PKG_VERSION"),
        );
        /// The plugin's entry point (ABI v1).
        #[unsafe(no_mangle)]
        pub extern "C" fn snell_plugin_entry_v1() -> *const $crate::abi::PluginHeader {
            &SNELL_HEADER.0
        }
    };
}

/// Exports a [`Brdf`] implementation as this library's plugin.
///
/// ```ignore
/// snell_plugin::export_brdf!(MyBrdf);
/// ```
#[macro_export]
macro_rules! export_brdf {
    ($t:ty) => {
        static SNELL_BRDF_TABLE: $crate::abi::BrdfTable = $crate::brdf::table::<$t>();
        static SNELL_BRDF_BATCH: $crate::abi::BrdfBatchTable = $crate::brdf::batch_table::<$t>();
        static SNELL_HEADER: $crate::abi::StaticHeader = $crate::brdf::header::<$t>(
            &SNELL_BRDF_TABLE,
            &SNELL_BRDF_BATCH,
            env!("CARGO_PKG_VERSION"),
        );
        /// The plugin's entry point (ABI v1).
        #[unsafe(no_mangle)]
        pub extern "C" fn snell_plugin_entry_v1() -> *const $crate::abi::PluginHeader {
            &SNELL_HEADER.0
        }
    };
}

/// Calls a BRDF plugin through its C table (the host side, and the
/// conformance tests). Panics inside the plugin come back as `Err`.
#[derive(Clone, Copy, Debug)]
pub struct BrdfHandle {
    /// the table
    pub table: *const BrdfTable,
    /// the instance
    pub inst: *const c_void,
}

/// A plugin call failed (it panicked inside the plugin).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PluginPanicked;

impl BrdfHandle {
    fn t(&self) -> &BrdfTable {
        // SAFETY: handles are only built from tables of loaded libraries,
        // which are never unloaded.
        unsafe { &*self.table }
    }
    /// `f(wo, wi)` without the cosine.
    #[inline]
    pub fn eval(&self, wo: V3, wi: V3) -> Result<Rgb, PluginPanicked> {
        let mut out = Rgb::BLACK;
        match (self.t().eval)(self.inst, wo, wi, &mut out) {
            STATUS_OK => Ok(out),
            _ => Err(PluginPanicked),
        }
    }
    /// Solid-angle pdf.
    #[inline]
    pub fn pdf(&self, wo: V3, wi: V3) -> Result<f32, PluginPanicked> {
        let mut out = 0.0;
        match (self.t().pdf)(self.inst, wo, wi, &mut out) {
            STATUS_OK => Ok(out),
            _ => Err(PluginPanicked),
        }
    }
    /// Samples a direction.
    #[inline]
    pub fn sample(&self, wo: V3, u: U3) -> Result<Option<BrdfSample>, PluginPanicked> {
        let mut out = BrdfSampleC::default();
        match (self.t().sample)(self.inst, wo, u, &mut out) {
            STATUS_OK if out.valid != 0 => Ok(Some(sample_from_c(&out))),
            STATUS_OK => Ok(None),
            _ => Err(PluginPanicked),
        }
    }
}

/// Calls a BRDF plugin's batch entries (its own, or [`ADAPTER`]) for
/// lanes whose instances all come from the plugin of `table`. The calls
/// are `unsafe`: the lanes' instance pointers are the caller's word.
#[derive(Clone, Copy, Debug)]
pub struct BrdfBatchHandle {
    /// the plugin's scalar table
    pub table: *const BrdfTable,
    /// its batch entries
    pub batch: *const BrdfBatchTable,
}

impl BrdfBatchHandle {
    fn b(&self) -> &BrdfBatchTable {
        // SAFETY: built from a loaded library's table or the host's adapter,
        // both of which live as long as the process.
        unsafe { &*self.batch }
    }
    /// `f(wo, wi)` per active lane, without the cosine.
    ///
    /// # Safety
    /// Every active lane's instance must be a live instance of the plugin
    /// whose tables `self` holds.
    #[inline]
    pub unsafe fn eval_n(
        &self,
        lanes: &BrdfLanes,
        wo: &V3Lanes,
        wi: &V3Lanes,
        out: &mut RgbLanes,
    ) -> Result<(), PluginPanicked> {
        checked((self.b().eval_n)(self.table, lanes, wo, wi, out))
    }
    /// Solid-angle pdf per active lane.
    ///
    /// # Safety
    /// As for [`BrdfBatchHandle::eval_n`].
    #[inline]
    pub unsafe fn pdf_n(
        &self,
        lanes: &BrdfLanes,
        wo: &V3Lanes,
        wi: &V3Lanes,
        out: &mut F32Lanes,
    ) -> Result<(), PluginPanicked> {
        checked((self.b().pdf_n)(self.table, lanes, wo, wi, out))
    }
    /// Samples a direction per active lane; `out.valid` holds active lanes only.
    ///
    /// # Safety
    /// As for [`BrdfBatchHandle::eval_n`].
    #[inline]
    pub unsafe fn sample_n(
        &self,
        lanes: &BrdfLanes,
        wo: &V3Lanes,
        u: &U3Lanes,
        out: &mut BrdfSampleLanes,
    ) -> Result<(), PluginPanicked> {
        out.valid = 0;
        let status = (self.b().sample_n)(self.table, lanes, wo, u, out);
        out.valid &= lanes.active & ALL_LANES;
        checked(status)
    }
}

/// A batch call's status as a result: anything but [`STATUS_OK`] is a panic.
#[inline]
fn checked(status: Status) -> Result<(), PluginPanicked> {
    match status {
        STATUS_OK => Ok(()),
        _ => Err(PluginPanicked),
    }
}
