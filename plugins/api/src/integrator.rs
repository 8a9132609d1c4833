//! The safe side of an integrator plugin: the [`Integrator`] trait and its C shims.

use crate::abi::{
    self, ErrorSink, HostApi, IntegratorTable, IntegratorTableBatch, LANES, ParamList,
    STATUS_ERROR, STATUS_OK, STATUS_PANIC, SamplerC, Status,
};
use crate::host::Host;
use crate::math::{Ray, Rgb};
use crate::params::Params;
use crate::sampler::Sampler;
use std::ffi::c_void;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// A light-transport algorithm: radiance along one camera ray.
pub trait Integrator: Send + Sync + Sized + 'static {
    /// The name pipelines use (`[render] integrator = "NAME"`).
    const NAME: &'static str;
    /// One line for `snell plugins`.
    const DESCRIPTION: &'static str;
    /// Option names, for error messages.
    const OPTIONS: &'static [&'static str] = &[];

    /// Builds the integrator from `[render.params]`; read every option.
    fn create(options: &mut Params) -> Result<Self, String>;
    /// Radiance arriving at the camera along `ray`.
    fn li(&self, host: &Host, ray: Ray, sampler: &mut Sampler) -> Rgb;
    /// Radiance along several camera rays at once (ABI v1.6; `rays`,
    /// `samplers` and `out` have one entry per lane, at most
    /// [`LANES`]). The default calls [`Integrator::li`] lane by lane; an
    /// integrator overrides it to carry the lanes together, and must give
    /// each lane what `li` gives it.
    fn li_n(&self, host: &Host, rays: &[Ray], samplers: &mut [Sampler], out: &mut [Rgb]) {
        for ((ray, s), l) in rays.iter().zip(samplers.iter_mut()).zip(out.iter_mut()) {
            *l = self.li(host, *ray, s);
        }
    }
}

/// [`Integrator::li_n`] for an integrator whose estimate starts from the
/// camera ray's first hit (an AOV, say): the lanes' rays traced with one
/// [`Host::trace_n`] call (ABI v1.7), then `at(ray, record, sampler)` lane
/// by lane, where `li` would take the record of `host.trace(ray)`: the
/// same hits, so the same result per lane. The record is lent, not
/// copied out first (a [`crate::host::Hit::of`] builds the hit from it).
pub fn li_n_from_first_hits(
    host: &Host,
    rays: &[Ray],
    samplers: &mut [Sampler],
    out: &mut [Rgb],
    at: impl Fn(&Ray, Option<&crate::abi::HitC>, &mut Sampler) -> Rgb,
) {
    for (c, rays) in rays.chunks(LANES).enumerate() {
        let mut records = [std::mem::MaybeUninit::uninit(); LANES];
        let mask = host.trace_n_records(rays, &mut records);
        let lanes = c * LANES..c * LANES + rays.len();
        for (i, ((ray, s), l)) in rays
            .iter()
            .zip(&mut samplers[lanes.clone()])
            .zip(&mut out[lanes])
            .enumerate()
        {
            // SAFETY: the host filled the records of its mask's lanes.
            let hit = (mask & (1 << i) != 0).then(|| unsafe { records[i].assume_init_ref() });
            *l = at(ray, hit, s);
        }
    }
}

/// The message of a caught panic.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

extern "C" fn create_shim<T: Integrator>(
    options: ParamList,
    err: ErrorSink,
    out: *mut *mut c_void,
) -> Status {
    crate::shim::create(err, out, || {
        // SAFETY: the host passes valid options for the duration of the call.
        let mut params = unsafe { Params::from_abi(options) };
        let i = T::create(&mut params)?;
        params.finish(T::OPTIONS)?;
        Ok::<T, String>(i)
    })
}

/// The error of a sampler kind the plugin does not draw.
fn unknown_kind(err: ErrorSink, kind: u32) -> Status {
    err.report(&format!(
        "the host asked for sampler kind {kind}, which this plugin (contract {}) does not draw; rebuild it against the host's snell-plugin",
        crate::abi::CONTRACT
    ));
    STATUS_ERROR
}

extern "C" fn li_n_shim<T: Integrator>(
    p: *const c_void,
    host: *const HostApi,
    n: u32,
    rays: *const Ray,
    samplers: *mut SamplerC,
    out: *mut Rgb,
    err: ErrorSink,
) -> Status {
    let n = n as usize;
    if !(1..=LANES).contains(&n) {
        err.report(&format!(
            "li_n was called with {n} lanes; it takes 1 to {LANES}"
        ));
        return STATUS_ERROR;
    }
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the host passes `n` valid rays, samplers and outputs for
        // the duration of the call, and `p` came from `create_shim::<T>`.
        let (this, host, rays, sc, out) = unsafe {
            (
                &*(p as *const T),
                &*host,
                std::slice::from_raw_parts(rays, n),
                std::slice::from_raw_parts_mut(samplers, n),
                std::slice::from_raw_parts_mut(out, n),
            )
        };
        // Every slot starts as lane 0's sampler; the first `n` become their own.
        let mut s = [Sampler::from_c(sc[0])?; LANES];
        for (s, c) in s.iter_mut().zip(sc.iter()) {
            *s = Sampler::from_c(*c)?;
        }
        this.li_n(&Host::new(host), rays, &mut s[..n], out);
        for (c, s) in sc.iter_mut().zip(s.iter()) {
            *c = s.to_c();
        }
        Ok(())
    }));
    status_of(r, err)
}

/// The status an `li` or `li_n` call returns: OK, a sampler kind the plugin
/// does not draw, or a caught panic, each reported into `err`.
fn status_of(r: std::thread::Result<Result<(), u32>>, err: ErrorSink) -> Status {
    match r {
        Ok(Ok(())) => STATUS_OK,
        Ok(Err(kind)) => unknown_kind(err, kind),
        Err(p) => {
            err.report(&panic_message(&*p));
            STATUS_PANIC
        }
    }
}

extern "C" fn li_shim<T: Integrator>(
    p: *const c_void,
    host: *const HostApi,
    ray: *const Ray,
    sampler: *mut SamplerC,
    out: *mut Rgb,
    err: ErrorSink,
) -> Status {
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the host passes valid pointers for the duration of the call,
        // and `p` came from `create_shim::<T>`.
        let (this, host, ray, sc) = unsafe { (&*(p as *const T), &*host, *ray, &mut *sampler) };
        let mut s = Sampler::from_c(*sc)?;
        let l = this.li(&Host::new(host), ray, &mut s);
        *sc = s.to_c();
        // SAFETY: `out` is valid for writing.
        unsafe { *out = l };
        Ok(())
    }));
    status_of(r, err)
}

/// The C function table for `T` (used by [`crate::export_integrator!`]).
pub const fn table<T: Integrator>() -> IntegratorTableBatch {
    IntegratorTableBatch {
        base: IntegratorTable {
            create: create_shim::<T>,
            destroy: crate::shim::destroy::<T>,
            li: li_shim::<T>,
        },
        li_n: li_n_shim::<T>,
    }
}

/// The header for `T`'s table (used by [`crate::export_integrator!`]).
pub const fn header<T: Integrator>(
    table: &'static IntegratorTableBatch,
    version: &'static str,
) -> abi::StaticHeader {
    let t = table as *const IntegratorTableBatch as *const c_void;
    abi::StaticHeader::new(
        abi::KIND_INTEGRATOR,
        T::NAME,
        version,
        T::DESCRIPTION,
        t,
        std::mem::size_of::<IntegratorTableBatch>(),
        std::ptr::null(),
    )
}

/// Exports an [`Integrator`] implementation as this library's plugin.
#[macro_export]
macro_rules! export_integrator {
    ($t:ty) => {
        static SNELL_INTEGRATOR_TABLE: $crate::abi::IntegratorTableBatch =
            $crate::integrator::table::<$t>();
        static SNELL_HEADER: $crate::abi::StaticHeader =
            $crate::integrator::header::<$t>(&SNELL_INTEGRATOR_TABLE, env!("CARGO_PKG_VERSION"));
        /// The plugin's entry point (ABI v1).
        #[unsafe(no_mangle)]
        pub extern "C" fn snell_plugin_entry_v1() -> *const $crate::abi::PluginHeader {
            &SNELL_HEADER.0
        }
    };
}
