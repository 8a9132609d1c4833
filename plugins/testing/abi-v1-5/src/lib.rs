//! Test fixture BRDF `test-abi-v1-5`: Lambert exactly as `diffuse` computes
//! it, exported with the header of plugin ABI v1.5, which ends before the
//! batch entries of v1.6. The host must load it, serve its batch calls
//! through its adapter over the scalar entries, and render with it the
//! image `diffuse` renders. Not shipped with snell.

use snell_plugin::abi::{self, BrdfTable, PluginHeader, StaticHeader, StrRef};
use snell_plugin::sampling::cosine_hemisphere;
use snell_plugin::{Brdf, BrdfSample, Lobes, MaterialParams, Params, Rgb, V3};
use std::f32::consts::FRAC_1_PI;

/// Lambertian reflector (the `diffuse` plugin's arithmetic).
pub struct Lambert {
    kd: Rgb,
}

impl Brdf for Lambert {
    const NAME: &'static str = "test-abi-v1-5";
    const DESCRIPTION: &'static str = "test fixture: Lambert built to plugin ABI v1.5";

    fn create(material: &MaterialParams, _options: &mut Params) -> Result<Self, String> {
        Ok(Lambert { kd: material.kd })
    }
    fn lobes(&self) -> Lobes {
        Lobes(Lobes::DIFFUSE | Lobes::REFLECTION)
    }
    fn eval(&self, wo: V3, wi: V3) -> Rgb {
        if wo.z * wi.z > 0.0 {
            self.kd * FRAC_1_PI
        } else {
            Rgb::BLACK
        }
    }
    fn pdf(&self, wo: V3, wi: V3) -> f32 {
        if wo.z * wi.z > 0.0 {
            wi.z.abs() * FRAC_1_PI
        } else {
            0.0
        }
    }
    fn sample(&self, wo: V3, u: [f32; 3]) -> Option<BrdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let mut wi = cosine_hemisphere(u[0], u[1]);
        if wo.z < 0.0 {
            wi.z = -wi.z;
        }
        let pdf = wi.z.abs() * FRAC_1_PI;
        (pdf > 0.0).then_some(BrdfSample {
            wi,
            weight: self.kd,
            pdf,
            lobe: Lobes(Lobes::DIFFUSE | Lobes::REFLECTION),
            eta: 1.0,
        })
    }
}

static TABLE: BrdfTable = snell_plugin::brdf::table::<Lambert>();

/// A v1.5 header: minor version 5, and a size that ends where v1.6 put
/// the batch entries (the host must not read past it).
static HEADER: StaticHeader = StaticHeader(PluginHeader {
    magic: abi::MAGIC,
    abi_major: abi::ABI_MAJOR,
    abi_minor: 5,
    header_size: std::mem::offset_of!(PluginHeader, batch) as u32,
    kind: abi::KIND_BRDF,
    name: StrRef::new(Lambert::NAME),
    version: StrRef::new(env!("CARGO_PKG_VERSION")),
    description: StrRef::new(Lambert::DESCRIPTION),
    table_size: std::mem::size_of::<BrdfTable>() as u32,
    table: &TABLE as *const BrdfTable as *const std::ffi::c_void,
    contract: abi::CONTRACT,
    // Never to be read (the header's size ends before it): not null, so a
    // host that read it would take it for batch entries and fail the test.
    batch: &NOT_A_TABLE as *const u8 as *const std::ffi::c_void,
});

/// What `batch` points to: no table at all.
static NOT_A_TABLE: u8 = 0;

/// The entry point, with a v1.5 header.
#[unsafe(no_mangle)]
pub extern "C" fn snell_plugin_entry_v1() -> *const PluginHeader {
    &HEADER.0
}
