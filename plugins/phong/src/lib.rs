//! BRDF plugin `phong`: the seed's material with the normalised Phong
//! distribution — Kd/π + micro-facet reflection + micro-facet transmission
//! (Walter et al. 2007). See `snell_plugin::microfacet` for the model.
//!
//! Options: `fresnel = "schlick" | "dielectric"` (default schlick, the seed),
//! `roughness = a` (sets the exponent alpha = 2/a² − 2; default: the material's alpha),
//! `sampling = "seed"` (cos θm = u^(1/(alpha+2)), the density D(m) cos θm).

use snell_plugin::microfacet::{Phong, Sampling};

snell_plugin::export_microfacet!(
    PhongBrdf,
    "phong",
    "seed material: Kd/pi + Phong reflection and transmission (Walter 2007)",
    Phong,
    Sampling::Seed,
    |_, alpha| Phong { alpha }
);
