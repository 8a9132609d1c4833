//! snell: a physically based path tracer driven by TOML pipelines, with
//! integrators and BRDFs as dynamically loaded plugins.
//!
//! The stages and the modules that hold them:
//! [`pipeline`] (schema, overrides, runner) → [`scene`] (loaders) →
//! [`accel`] (BVH over [`geometry`]) → [`render`] (film, camera, lights, pass
//! loop, host callbacks) with [`plugin`] (loading, ABI checks) → [`image`]
//! (tone mapping, export). See docs/ARCHITECTURE.md.

// Negated comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

pub mod accel;
pub mod bench;
pub mod cli;
pub mod conformance;
pub mod converge;
pub mod files;
pub mod geometry;
pub mod image;
pub mod pipeline;
pub mod plugin;
pub mod render;
pub mod report;
pub mod scene;
pub mod tui;
