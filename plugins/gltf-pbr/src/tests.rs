//! The model's own rules: energy, smooth glass, absent lobes, textures,
//! thin walls. (The conformance battery runs through the ABI, in the
//! host's `tests/brdf.rs`: `snell brdf gltf-pbr check`.)

use super::*;
fn material(
    base: f32,
    metallic: f32,
    roughness: f32,
    transmission: f32,
    ior: f32,
    thin: bool,
) -> GltfMaterial {
    GltfMaterial {
        base_color: Rgb::splat(base),
        metallic,
        roughness,
        ior,
        transmission,
        specular: 1.0,
        specular_color: Rgb::WHITE,
        thin: thin as u32,
    }
}

fn pbr(g: GltfMaterial) -> GltfPbr {
    GltfPbr::from_factors(g, None, &Texel::ONE, CoatAlbedo::for_ior(g.ior))
}

/// Flux albedo from `wo`: (u1, u2) on 128 × 128 strata (fine enough for
/// the coat's steep grazing Fresnel), the lobe choice u3 on a Weyl sequence
/// decorrelated from them (coarse u3 strata would bias the lobe fractions).
fn albedo(b: &GltfPbr, wo: V3) -> f32 {
    let n = 128;
    let mut sum = 0.0f64;
    for s in 0..n * n {
        let (i, j) = (s / n, s % n);
        let u3 = (s as f64 * 0.618_033_988_749_894_9).fract() as f32;
        let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32, u3];
        if let Some(s) = b.sample(wo, u) {
            let w = s.weight;
            let mut x = (w.r + w.g + w.b) / 3.0;
            // Flux form: undo the radiance scaling of refraction.
            if s.wi.z * wo.z < 0.0 && b.volumetric() {
                x *= s.eta * s.eta;
            }
            sum += x as f64;
        }
    }
    (sum / (n * n) as f64) as f32
}

fn dir(c: f32) -> V3 {
    let s = (1.0 - c * c).max(0.0).sqrt();
    V3::new(s * 0.3f32.cos(), s * 0.3f32.sin(), c)
}

#[test]
fn albedo_never_exceeds_one() {
    for base in [0.3, 0.7, 0.8, 1.0] {
        for metallic in [0.0, 0.5, 1.0] {
            for roughness in [0.0, 0.1, 0.5, 1.0] {
                for (transmission, thin) in [(0.0, false), (1.0, false), (1.0, true), (0.5, false)]
                {
                    for ior in [1.0, 1.5, 2.4] {
                        let b = pbr(material(base, metallic, roughness, transmission, ior, thin));
                        for c in [1.0, 0.5, 0.1, -0.5, -0.9] {
                            let a = albedo(&b, dir(c));
                            assert!(
                                a <= 1.005,
                                "base {base} metallic {metallic} roughness {roughness} tr {transmission} thin {thin} ior {ior} cos {c}: albedo {a}"
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn a_white_dielectric_reflects_almost_all_light_and_glass_loses_none_when_smooth() {
    // White plastic: the coat and the diffuse under it lose only what the
    // coat's single scattering loses (under 2% at roughness 0.5).
    for c in [1.0, 0.5, 0.2] {
        let a = albedo(&pbr(material(1.0, 0.0, 0.5, 0.0, 1.5, false)), dir(c));
        assert!(a > 0.98 && a <= 1.002, "cos {c}: {a}");
    }
    // Smooth clear glass, from outside and from inside: every path stays.
    let g = pbr(material(1.0, 0.0, 0.0, 1.0, 1.5, false));
    for c in [0.9, 0.3, -0.6, -0.2] {
        let a = albedo(&g, dir(c));
        assert!((a - 1.0).abs() < 1e-3, "cos {c}: {a}");
    }
}

#[test]
fn absent_lobes_have_probability_zero() {
    let opaque = pbr(material(0.7, 0.0, 0.5, 0.0, 1.5, false));
    assert!(!opaque.lobes().has(Lobes::TRANSMISSION));
    let p = opaque.choice(0.5, false);
    assert_eq!(p.transmit, 0.0);
    let metal = pbr(material(0.7, 1.0, 0.5, 1.0, 1.5, false));
    assert!(!metal.lobes().has(Lobes::TRANSMISSION | Lobes::DIFFUSE));
    let p = metal.choice(0.5, false);
    assert_eq!((p.diffuse, p.transmit), (0.0, 0.0));
}

#[test]
fn textures_multiply_the_factors() {
    let b = pbr(material(0.8, 0.5, 0.6, 1.0, 1.5, false));
    let t = b.bind(&Texel {
        base_color: Rgb::new(0.5, 0.25, 1.0),
        metallic: 0.0,
        roughness: 0.5,
        transmission: 0.5,
    });
    assert_eq!(t.base, Rgb::new(0.4, 0.2, 0.8));
    assert_eq!(t.metallic, 0.0);
    assert!((t.dist.a - 0.09).abs() < 1e-6);
    assert_eq!(t.w_transmit, 0.5);
    // Binding again starts from the file's factors, not the textured copy.
    let again = t.bind(&Texel::ONE);
    assert_eq!(again.base, Rgb::splat(0.8));
}

#[test]
fn thin_walls_pass_light_straight_through() {
    let b = pbr(material(1.0, 0.0, 0.0, 1.0, 1.5, true));
    let wo = dir(0.7);
    let s = (0..64)
        .filter_map(|i| b.sample(wo, [0.3, 0.6, (i as f32 + 0.5) / 64.0]))
        .find(|s| s.lobe.has(Lobes::TRANSMISSION))
        .expect("a transmission sample");
    assert_eq!(s.wi, -wo);
    assert_eq!(s.eta, 1.0);
}
