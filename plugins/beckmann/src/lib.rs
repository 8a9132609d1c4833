//! BRDF plugin `beckmann`: the seed's material with the Beckmann
//! distribution — Kd/π + micro-facet reflection + micro-facet transmission
//! (Walter et al. 2007). See `snell_plugin::microfacet` for the model.
//!
//! Options: `fresnel = "schlick" | "dielectric"` (default schlick, the seed),
//! `roughness = a` (default from the Phong exponent: a = sqrt(2/(alpha+2))),
//! `sampling = "seed"` (the only one: no visible-normal sampler for Beckmann here).

use snell_plugin::microfacet::{Beckmann, Sampling};

snell_plugin::export_microfacet!(
    BeckmannBrdf,
    "beckmann",
    "seed material: Kd/pi + Beckmann reflection and transmission (Walter 2007)",
    Beckmann,
    Sampling::Seed,
    |a, _| Beckmann { a }
);
