//! The integrator's view of the host: tracing, lights, and the BRDF at a hit.

use crate::abi::{EnvironmentC, HitC, HostApi, LANES, LightSampleC, TraceCost, U3};
use crate::brdf::{BrdfBatchHandle, BrdfHandle, BrdfSample, Lobes};
use crate::math::{Frame, Ray, Rgb, V3};

/// The host's callbacks for one camera sample.
pub struct Host<'a> {
    api: &'a HostApi,
}

/// A surface point found by [`Host::trace`].
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// the raw record
    pub c: HitC,
    /// shading frame around the outward shading normal
    pub frame: Frame,
}

/// A light point sampled from a shading point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// unit direction from the shading point to the light (world)
    pub wi: V3,
    /// radiance arriving from the light
    pub le: Rgb,
    /// solid-angle pdf, including the choice of light
    pub pdf: f32,
    /// shadow-ray length
    pub tmax: f32,
}

/// The BRDF at a hit, called through its plugin's table (one indirect call).
#[derive(Clone, Copy, Debug)]
pub struct Bsdf {
    handle: BrdfHandle,
    lobes: Lobes,
}

impl<'a> Host<'a> {
    /// Wraps the callback table the host passed in.
    pub fn new(api: &'a HostApi) -> Host<'a> {
        Host { api }
    }

    /// Closest surface along `ray`.
    #[inline]
    pub fn trace(&self, ray: &Ray) -> Option<Hit> {
        let mut c = std::mem::MaybeUninit::<HitC>::uninit();
        if (self.api.trace)(self.api.ctx, ray, c.as_mut_ptr()) == 0 {
            return None;
        }
        // SAFETY: the host filled `c` when it returned non-zero.
        Some(Hit::of(unsafe { c.assume_init() }))
    }

    /// Closest surfaces along several rays (ABI v1.7): `hits[i]` is what
    /// [`Host::trace`] finds along `rays[i]`, bit for bit, for one host
    /// call per [`LANES`] rays. The host traces rays from one point (camera
    /// rays) together and overlaps the records' cache misses, so an
    /// integrator's `li_n` gains by handing it its lanes at once.
    ///
    /// # Panics
    /// If `hits` is not as long as `rays`.
    #[inline]
    pub fn trace_n(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len(), "trace_n: one hit slot per ray");
        for (rays, hits) in rays.chunks(LANES).zip(hits.chunks_mut(LANES)) {
            let mut c = [std::mem::MaybeUninit::<HitC>::uninit(); LANES];
            let mask = self.trace_n_records(rays, &mut c);
            for (i, (h, c)) in hits.iter_mut().zip(&c).enumerate() {
                // SAFETY: the host filled the lanes of its mask.
                *h = (mask & (1 << i) != 0).then(|| Hit::of(unsafe { c.assume_init() }));
            }
        }
    }

    /// The host's `trace_n` for up to [`LANES`] rays: fills the records of
    /// the lanes that hit and returns their mask. Callers read the records
    /// in place (a hit record is large, and copying sixteen of them
    /// through an array of `Option<Hit>` measured in a render's profile).
    #[inline]
    pub(crate) fn trace_n_records(
        &self,
        rays: &[Ray],
        records: &mut [std::mem::MaybeUninit<HitC>; LANES],
    ) -> u32 {
        assert!(rays.len() <= LANES, "trace_n: at most {LANES} rays a call");
        if rays.is_empty() {
            return 0;
        }
        (self.api.trace_n)(
            self.api.ctx,
            rays.len() as u32,
            rays.as_ptr(),
            records.as_mut_ptr() as *mut HitC,
        )
    }

    /// Which of the segments `rays` (from `o` along `d` up to `tmax`)
    /// something blocks (ABI v1.7): bit `i` for `rays[i]`, what
    /// [`Host::occluded`] answers for it, in one host call.
    ///
    /// # Panics
    /// If there are more than [`LANES`] rays.
    #[inline]
    pub fn occluded_n(&self, rays: &[Ray]) -> u32 {
        assert!(
            rays.len() <= LANES,
            "occluded_n: at most {LANES} rays a call"
        );
        if rays.is_empty() {
            return 0;
        }
        (self.api.occluded_n)(self.api.ctx, rays.len() as u32, rays.as_ptr())
    }

    /// The BVH work of a closest-hit query along `ray`, and whether it hit
    /// (for traversal heat maps; as costly as [`Host::trace`]).
    #[inline]
    pub fn trace_cost(&self, ray: &Ray) -> (TraceCost, bool) {
        let mut c = TraceCost::default();
        let hit = (self.api.trace_cost)(self.api.ctx, ray, &mut c) != 0;
        (c, hit)
    }

    /// True if anything blocks the segment from `o` along `d` up to `tmax`.
    #[inline]
    pub fn occluded(&self, o: V3, d: V3, tmax: f32) -> bool {
        (self.api.occluded)(self.api.ctx, o, d, tmax) != 0
    }

    /// Samples a point on a light as seen from `hit`.
    #[inline]
    pub fn sample_light(&self, hit: &Hit, u: U3) -> Option<LightSample> {
        let mut out = LightSampleC::default();
        if (self.api.sample_light)(self.api.ctx, &hit.c, u, &mut out) == 0 || out.pdf <= 0.0 {
            return None;
        }
        Some(LightSample {
            wi: out.wi,
            le: out.le,
            pdf: out.pdf,
            tmax: out.tmax,
        })
    }

    /// What a ray escaping the scene along `d` sees: the environment's
    /// radiance and the solid-angle pdf that [`Host::sample_light`] picks
    /// `d`; `None` if the scene has no environment.
    #[inline]
    pub fn environment(&self, d: V3) -> Option<(Rgb, f32)> {
        let mut out = EnvironmentC::default();
        ((self.api.environment)(self.api.ctx, d, &mut out) != 0).then_some((out.le, out.pdf))
    }

    /// The batch entries (ABI v1.6) of `bsdf`'s plugin, for lanes whose
    /// BRDFs all come from it: the plugin's own, or the host's adapter over
    /// its scalar entries; `None` only if the host does not know the table.
    #[inline]
    pub fn brdf_batch(&self, bsdf: &Bsdf) -> Option<BrdfBatchHandle> {
        let batch = (self.api.brdf_batch)(self.api.ctx, bsdf.handle.table);
        (!batch.is_null()).then_some(BrdfBatchHandle {
            table: bsdf.handle.table,
            batch,
        })
    }

    /// Solid-angle pdf that [`Host::sample_light`] from `from` would pick the
    /// point of `on_light`, reached along `wi`: pass the same hit as to
    /// `sample_light`, whose point and shading normal choose the light.
    #[inline]
    pub fn light_pdf(&self, from: &Hit, on_light: &Hit, wi: V3) -> f32 {
        (self.api.light_pdf)(self.api.ctx, &from.c, &on_light.c, wi)
    }
}

impl Hit {
    /// The hit of the host's record `c`, with its shading frame.
    #[inline]
    pub fn of(c: HitC) -> Hit {
        Hit {
            c,
            frame: Frame::from_normal(c.ns),
        }
    }
    /// The hit point.
    #[inline]
    pub fn p(&self) -> V3 {
        self.c.p
    }
    /// Radiance emitted by the surface: a light's, or that of an emitter
    /// light sampling cannot pick (its texture varies what it sends, and
    /// [`Hit::is_light`] is false), which only paths find.
    #[inline]
    pub fn le(&self) -> Rgb {
        self.c.le
    }
    /// Transmittance over a unit distance inside the object (Beer's law).
    #[inline]
    pub fn attenuation(&self) -> Rgb {
        self.c.attenuation
    }
    /// True if the surface is a light.
    #[inline]
    pub fn is_light(&self) -> bool {
        self.c.light != u32::MAX
    }
    /// The BRDF, or `None` for surfaces that only emit.
    #[inline]
    pub fn bsdf(&self) -> Option<Bsdf> {
        if self.c.bsdf.table.is_null() {
            return None;
        }
        Some(Bsdf {
            handle: BrdfHandle {
                table: self.c.bsdf.table,
                inst: self.c.bsdf.inst,
            },
            lobes: Lobes(self.c.bsdf.lobes),
        })
    }
    /// The hit with its shading frame made consistent with the viewer at
    /// `wo` (world): where the interpolated shading normal puts `wo` on the
    /// other side than the geometric normal does, shade with the geometric
    /// normal, so a BRDF never mistakes outside for inside.
    #[inline]
    pub fn facing(mut self, wo: V3) -> Hit {
        if wo.dot(self.c.ns) * wo.dot(self.c.ng) <= 0.0 {
            self.c.ns = self.c.ng;
            self.frame = Frame::from_normal(self.c.ng);
        }
        self
    }
    /// World direction to the local shading frame.
    #[inline]
    pub fn to_local(&self, w: V3) -> V3 {
        self.frame.to_local(w)
    }
    /// Local direction to world.
    #[inline]
    pub fn to_world(&self, w: V3) -> V3 {
        self.frame.to_world(w)
    }
    /// Origin for a ray leaving the surface along `d`: moved off the surface
    /// by the host's scale-aware offset, to the side `d` points to.
    #[inline]
    pub fn spawn_origin(&self, d: V3) -> V3 {
        spawn_origin(&self.c, d)
    }
    /// A ray leaving the surface along `d`.
    #[inline]
    pub fn spawn_ray(&self, d: V3) -> Ray {
        Ray {
            o: self.spawn_origin(d),
            d,
            tmax: f32::INFINITY,
        }
    }
}

/// Origin of a ray leaving `hit` along `d`: the hit point moved off the
/// surface by the host's offset, to the side `d` points to. The host uses
/// the same function to aim shadow rays, so both agree to the bit.
#[inline]
pub fn spawn_origin(hit: &HitC, d: V3) -> V3 {
    let side = if d.dot(hit.ng) >= 0.0 { 1.0 } else { -1.0 };
    hit.p + hit.ng * (hit.offset * side)
}

impl Bsdf {
    /// The lobes of this material.
    #[inline]
    pub fn lobes(&self) -> Lobes {
        self.lobes
    }
    /// The plugin's table: lanes of one batch call share it.
    #[inline]
    pub fn table(&self) -> *const crate::abi::BrdfTable {
        self.handle.table
    }
    /// The plugin's instance, for a lane of a batch call ([`crate::abi::BrdfLanes`]).
    #[inline]
    pub fn instance(&self) -> *const std::ffi::c_void {
        self.handle.inst
    }
    /// `f(wo, wi)` in the local frame, without the cosine.
    #[inline]
    pub fn eval(&self, wo: V3, wi: V3) -> Rgb {
        self.handle
            .eval(wo, wi)
            .unwrap_or_else(|_| brdf_panicked("eval"))
    }
    /// Solid-angle pdf in the local frame.
    #[inline]
    pub fn pdf(&self, wo: V3, wi: V3) -> f32 {
        self.handle
            .pdf(wo, wi)
            .unwrap_or_else(|_| brdf_panicked("pdf"))
    }
    /// Samples a local direction.
    #[inline]
    pub fn sample(&self, wo: V3, u: U3) -> Option<BrdfSample> {
        self.handle
            .sample(wo, u)
            .unwrap_or_else(|_| brdf_panicked("sample"))
    }
}

/// A BRDF plugin panicked under us: unwind this integrator call, whose shim
/// turns it into an error status the host reports.
#[cold]
fn brdf_panicked(what: &str) -> ! {
    panic!("the BRDF plugin panicked in `{what}`")
}
