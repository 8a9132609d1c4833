//! `snell-plugin`: the plugin interface of the snell path tracer.
//!
//! The host and its plugins meet at a small C ABI ([`abi`]): plain `#[repr(C)]`
//! data and `extern "C"` function tables behind one versioned entry symbol.
//! Nothing Rust-specific crosses it, so a plugin built with another compiler
//! version (or in another language) still works, and a panic never unwinds
//! across it.
//!
//! Plugin authors do not touch the ABI: they implement [`Brdf`] or
//! [`Integrator`] and call [`export_brdf!`] or [`export_integrator!`], which
//! generate the panic-safe shims. No `unsafe` is needed in a plugin.
//!
//! Conventions (shared by host, plugins and tests):
//! - BRDFs work in a local shading frame with the surface normal `N = +Z`.
//!   `N` is the *outward* normal of the object, so `wo.z < 0` means the
//!   viewer is inside it. `wo` points to the viewer, `wi` to the light, both
//!   away from the surface.
//! - [`Brdf::eval`] returns `f(wo, wi)` **without** the cosine factor.
//! - [`BrdfSample::weight`] is `f(wo, wi) |cos θi| / pdf`; delta lobes return
//!   zero from `eval`/`pdf` and flag the sample with [`Lobes::SPECULAR`].

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

pub mod abi;
pub mod brdf;
pub mod host;
pub mod integrator;
pub mod math;
pub mod params;
pub mod sampler;
pub mod sampling;
mod shim;

pub use abi::{ABI_MAJOR, ABI_MINOR};
pub use brdf::{Brdf, BrdfSample, Lobes, MaterialParams};
pub use host::{Bsdf, Hit, Host, LightSample};
pub use integrator::Integrator;
pub use math::{Frame, Ray, Rgb, V3};
pub use params::Params;
pub use sampler::{Sampler, SamplerKind};
