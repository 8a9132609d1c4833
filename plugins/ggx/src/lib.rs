//! BRDF plugin `ggx`: the seed's material with the GGX (Trowbridge–Reitz)
//! distribution — Kd/π + micro-facet reflection + micro-facet transmission
//! (Walter et al. 2007). See `snell_plugin::microfacet` for the model.
//!
//! Options: `fresnel = "schlick" | "dielectric"` (default schlick, the seed),
//! `roughness = a` (default from the Phong exponent: a = sqrt(2/(alpha+2))),
//! `sampling = "vndf" | "seed"` (default vndf: visible normals, Heitz 2018;
//! 2.8× lower variance per sample on the seed scene).

use snell_plugin::microfacet::{Ggx, Sampling};

snell_plugin::export_microfacet!(
    GgxBrdf,
    "ggx",
    "seed material: Kd/pi + GGX reflection and transmission (Walter 2007)",
    Ggx,
    Sampling::Vndf,
    |a, _| Ggx { a }
);
