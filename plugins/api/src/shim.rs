//! Panic-safe pieces shared by the BRDF and integrator shims.

use crate::abi::{ErrorSink, STATUS_ERROR, STATUS_OK, STATUS_PANIC, Status};
use crate::integrator::panic_message;
use std::ffi::c_void;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Runs a plugin's constructor behind `catch_unwind`: boxes the instance
/// into `out`, or reports its error (or panic) to `err`.
pub(crate) fn create<T>(
    err: ErrorSink,
    out: *mut *mut c_void,
    make: impl FnOnce() -> Result<T, String>,
) -> Status {
    match catch_unwind(AssertUnwindSafe(make)) {
        Ok(Ok(v)) => {
            // SAFETY: `out` is a valid slot provided by the host.
            unsafe { *out = Box::into_raw(Box::new(v)) as *mut c_void };
            STATUS_OK
        }
        Ok(Err(msg)) => {
            err.report(&msg);
            STATUS_ERROR
        }
        Err(p) => {
            err.report(&format!("panicked in create: {}", panic_message(&*p)));
            STATUS_PANIC
        }
    }
}

/// Drops an instance made by [`create`] (a panic in `Drop` is swallowed).
pub(crate) extern "C" fn destroy<T>(p: *mut c_void) {
    if !p.is_null() {
        // SAFETY: `p` came from `Box::into_raw` in `create::<T>`.
        let _ = catch_unwind(|| drop(unsafe { Box::from_raw(p as *mut T) }));
    }
}
