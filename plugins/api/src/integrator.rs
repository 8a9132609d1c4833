//! The safe side of an integrator plugin: the [`Integrator`] trait and its C shims.

use crate::abi::{
    self, ErrorSink, HostApi, IntegratorTable, ParamList, STATUS_ERROR, STATUS_OK, STATUS_PANIC,
    SamplerC, Status,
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
        Ok::<Rgb, u32>(l)
    }));
    match r {
        Ok(Ok(l)) => {
            // SAFETY: `out` is valid for writing.
            unsafe { *out = l };
            STATUS_OK
        }
        Ok(Err(kind)) => {
            err.report(&format!(
                "the host asked for sampler kind {kind}, which this plugin (contract {}) does not draw; rebuild it against the host's snell-plugin",
                crate::abi::CONTRACT
            ));
            STATUS_ERROR
        }
        Err(p) => {
            err.report(&panic_message(&*p));
            STATUS_PANIC
        }
    }
}

/// The C function table for `T` (used by [`crate::export_integrator!`]).
pub const fn table<T: Integrator>() -> IntegratorTable {
    IntegratorTable {
        create: create_shim::<T>,
        destroy: crate::shim::destroy::<T>,
        li: li_shim::<T>,
    }
}

/// The header for `T`'s table (used by [`crate::export_integrator!`]).
pub const fn header<T: Integrator>(
    table: &'static IntegratorTable,
    version: &'static str,
) -> abi::StaticHeader {
    let t = table as *const IntegratorTable as *const c_void;
    abi::StaticHeader::new(
        abi::KIND_INTEGRATOR,
        T::NAME,
        version,
        T::DESCRIPTION,
        t,
        std::mem::size_of::<IntegratorTable>(),
        std::ptr::null(),
    )
}

/// Exports an [`Integrator`] implementation as this library's plugin.
#[macro_export]
macro_rules! export_integrator {
    ($t:ty) => {
        static SNELL_INTEGRATOR_TABLE: $crate::abi::IntegratorTable =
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
