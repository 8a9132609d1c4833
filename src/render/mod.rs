//! Progressive rendering: one jittered sample per pixel per pass, rows in
//! parallel bands, each (pixel, pass) with its own random stream.

pub mod camera;
pub mod checkpoint;
pub mod distribution;
pub mod environment;
pub mod film;
pub mod host;
pub mod kernel;
pub mod light_tree;
pub mod lights;
pub mod textured;
pub mod world;

use crate::plugin::{IntegratorInstance, Messages};
use camera::PixelCamera;
use film::{Census, Film};
use rayon::prelude::*;
use snell_plugin::abi::{LANES, STATUS_OK};
use snell_plugin::{Ray, Rgb, Sampler, SamplerKind, V3};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use world::World;

/// Rows per parallel work item: small enough to balance two to many cores.
const BAND_ROWS: usize = 2;

/// Statistics of one finished pass.
#[derive(Clone, Copy, Debug)]
pub struct PassStats {
    /// 1-based index of the pass just finished
    pub pass: u32,
    /// passes in the render
    pub passes: u32,
    /// wall time of this pass
    pub pass_time: Duration,
    /// wall time since the render started
    pub elapsed: Duration,
    /// camera samples in this pass
    pub samples: u64,
    /// rays traced in this pass (camera, bounce and shadow rays)
    pub rays: u64,
    /// samples dropped in this pass for being NaN or infinite
    pub dropped: u64,
    /// samples dropped so far
    pub dropped_total: u64,
    /// passes already in the film when this run started (a resumed render)
    pub resumed_from: u32,
    /// the brightest samples of this pass
    pub census: Census,
    /// the brightest samples of this run so far
    pub census_run: Census,
    /// the share of the passes this run renders
    pub shard: Shard,
}

impl PassStats {
    /// Passes done and passes to do, counting only this shard's: a shard
    /// of two that finished pass 31 of 32 has done 16 of its 16.
    pub fn progress(&self) -> (u32, u32) {
        (self.shard.owned(self.pass), self.shard.owned(self.passes))
    }
    /// Camera samples per second in this pass.
    pub fn samples_per_sec(&self) -> f64 {
        self.samples as f64 / self.pass_time.as_secs_f64().max(1e-9)
    }
    /// Rays per second in this pass.
    pub fn rays_per_sec(&self) -> f64 {
        self.rays as f64 / self.pass_time.as_secs_f64().max(1e-9)
    }
    /// Estimated time to finish, from the mean pass time so far.
    pub fn eta(&self) -> Duration {
        let (done, total) = self.progress();
        let this_run = done.saturating_sub(self.shard.owned(self.resumed_from));
        let per = self.elapsed.as_secs_f64() / this_run.max(1) as f64;
        Duration::from_secs_f64(per * total.saturating_sub(done) as f64)
    }
}

/// Whether to go on after a pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// render the next pass
    Continue,
    /// stop; the film keeps the passes done
    Stop,
}

/// The render stopped because a plugin failed; the film holds the passes before it.
#[derive(Debug, thiserror::Error)]
#[error("pass {pass}: integrator `{plugin}` failed: {message}")]
pub struct RenderError {
    /// the pass that failed (discarded)
    pub pass: u32,
    /// the integrator
    pub plugin: String,
    /// the plugin's message
    pub message: String,
}

/// What to render.
pub struct Job<'a> {
    /// the world
    pub world: &'a World,
    /// the camera for the film's size
    pub camera: PixelCamera,
    /// the integrator instance
    pub integrator: &'a IntegratorInstance,
    /// render seed
    pub seed: u64,
    /// which random numbers the samples draw
    pub sampler: SamplerKind,
    /// total passes
    pub passes: u32,
    /// this process renders passes with `pass % count == index`
    pub shard: Shard,
    /// camera samples per integrator call (1 to [`LANES`]; an integrator
    /// without a batch entry takes one at a time): the image is the same
    /// for any
    pub lanes: usize,
}

/// A share of the passes: those with `pass % count == index`. Each pass's
/// random streams do not depend on the share, so shards sum to the whole.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 0-based index
    pub index: u32,
    /// number of shards
    pub count: u32,
}

impl Default for Shard {
    fn default() -> Self {
        Shard::WHOLE
    }
}

impl Shard {
    /// The whole render.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N` (0-based I < N).
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s}: expected I/N, e.g. 0/4"))?;
        let (index, count): (u32, u32) = (
            i.trim()
                .parse()
                .map_err(|_| format!("--shard {s}: `{i}` is not a whole number"))?,
            n.trim()
                .parse()
                .map_err(|_| format!("--shard {s}: `{n}` is not a whole number"))?,
        );
        if count == 0 || index >= count {
            return Err(format!("--shard {s}: need 0 <= I < N"));
        }
        Ok(Shard { index, count })
    }

    /// True if this shard renders `pass` (0-based).
    pub fn owns(&self, pass: u32) -> bool {
        pass % self.count == self.index
    }

    /// How many of passes `0..n` this shard renders.
    pub fn owned(&self, n: u32) -> u32 {
        n.saturating_sub(self.index).div_ceil(self.count)
    }

    /// `I/N` for a shard, empty for the whole render.
    pub fn label(&self) -> String {
        if *self == Shard::WHOLE {
            String::new()
        } else {
            format!("{}/{}", self.index, self.count)
        }
    }

    /// ` (shard I/N)` for a shard, nothing for the whole render.
    pub fn suffix(&self) -> String {
        match self.label() {
            l if l.is_empty() => l,
            l => format!(" (shard {l})"),
        }
    }
}

/// Renders passes `film.passes_done..job.passes` into `film`, calling
/// `on_pass` after each; a pass is added to the film only once it completed.
pub fn render(
    job: &Job,
    film: &mut Film,
    first_pass: u32,
    on_pass: &mut dyn FnMut(&PassStats, &Film) -> Control,
) -> Result<u32, RenderError> {
    let shared = Mutex::new(std::mem::replace(film, Film::new(0, 0)));
    let done = render_shared(job, &shared, first_pass, on_pass);
    *film = shared.into_inner().unwrap_or_else(|e| e.into_inner());
    done
}

/// [`render`] into a film another thread may read between passes: the lock
/// is held only while a finished pass is added and `on_pass` runs, so a
/// watcher that finds a pass stuck in a plugin can still save the passes
/// before it.
pub fn render_shared(
    job: &Job,
    film: &Mutex<Film>,
    first_pass: u32,
    on_pass: &mut dyn FnMut(&PassStats, &Film) -> Control,
) -> Result<u32, RenderError> {
    let lock = || film.lock().unwrap_or_else(|e| e.into_inner());
    let (w, h, mut totals) = {
        let f = lock();
        (f.width as usize, f.height as usize, f.totals())
    };
    let api = SharedApi(host::host_api(job.world));
    let mut scratch = vec![Rgb::BLACK; w * h];
    let start = Instant::now();
    let mut dropped_total = 0;
    let mut census_run = Census::default();
    let mut done = first_pass;
    let kernel = kernel::for_job(job);
    for pass in (first_pass..job.passes).filter(|&p| job.shard.owns(p)) {
        let t0 = Instant::now();
        let result = scratch
            .par_chunks_mut(w * BAND_ROWS)
            .enumerate()
            .map(|(band, out)| match kernel {
                Some(pt) => kernel_band(job, pt, band * BAND_ROWS, w, pass, out),
                None => render_band(job, &api, band * BAND_ROWS, w, pass, out),
            })
            .try_reduce(|| (0, 0), |a, b| Ok((a.0 + b.0, a.1 + b.1)));
        let (dropped, rays) = result.map_err(|message| RenderError {
            pass: pass + 1,
            plugin: job.integrator.name.clone(),
            message,
        })?;
        let mut film = lock();
        let census = film.add_pass(&scratch, pass + 1, &mut totals);
        census_run = census_run.merge(census);
        dropped_total += dropped;
        done = pass + 1;
        let stats = PassStats {
            pass: done,
            passes: job.passes,
            pass_time: t0.elapsed(),
            elapsed: start.elapsed(),
            samples: (w * h) as u64,
            rays,
            dropped,
            dropped_total,
            resumed_from: first_pass,
            census,
            census_run,
            shard: job.shard,
        };
        if on_pass(&stats, &film) == Control::Stop {
            break;
        }
    }
    Ok(done)
}

/// The rays pass `pass` of `job` traces, in order, from one thread: the
/// camera, bounce and shadow rays of every pixel (for `snell bench`, which
/// times tracing them without the rest of the render).
pub fn trace_log(
    job: &Job,
    width: usize,
    height: usize,
    pass: u32,
) -> Result<Vec<host::Traced>, RenderError> {
    let api = SharedApi(host::logging_host_api(job.world));
    let mut out = vec![Rgb::BLACK; width * height];
    host::take_log();
    render_band(job, &api, 0, width, pass, &mut out).map_err(|message| RenderError {
        pass: pass + 1,
        plugin: job.integrator.name.clone(),
        message,
    })?;
    Ok(host::take_log())
}

/// The callback table, shared by the worker threads.
struct SharedApi(snell_plugin::abi::HostApi);
// SAFETY: its context is a `&World`, which is Sync; the callbacks are plain functions.
unsafe impl Sync for SharedApi {}

/// One band of rows for one pass through the path kernel, the same
/// samples as [`render_band`]'s; returns (dropped samples, rays traced).
fn kernel_band(
    job: &Job,
    pt: &snell_transport::PathTracer,
    y0: usize,
    w: usize,
    pass: u32,
    out: &mut [Rgb],
) -> Result<(u64, u64), String> {
    host::take_ray_count();
    let dropped = kernel::band(job.world, pt, out, |i| camera_sample(job, y0, w, pass, i))?;
    Ok((dropped, host::take_ray_count()))
}

/// The camera sample of pass `pass` at pixel `i` of the band starting at
/// row `y0` (`w` wide): the pixel's sampler after its jitter, and the ray.
/// Both render paths start every sample here, so they draw the same numbers.
#[inline]
fn camera_sample(job: &Job, y0: usize, w: usize, pass: u32, i: usize) -> (Sampler, Ray) {
    let (x, y) = (i % w, y0 + i / w);
    let pixel = (y * w + x) as u64;
    let mut s = Sampler::new(job.sampler, job.seed, pixel, pass as u64);
    let (jx, jy) = s.next_2d();
    (s, job.camera.ray(x as f32 + jx, y as f32 + jy))
}

/// One band of rows for one pass; returns (dropped samples, rays traced).
fn render_band(
    job: &Job,
    api: &SharedApi,
    y0: usize,
    w: usize,
    pass: u32,
    out: &mut [Rgb],
) -> Result<(u64, u64), String> {
    let table = job.integrator.table;
    // `li_n` where the integrator has it and the job asks for more than one lane.
    let li_n = job.integrator.li_n.filter(|_| job.lanes > 1);
    let lanes = li_n.map_or(1, |_| job.lanes.min(LANES));
    let mut dropped = 0;
    host::take_ray_count();
    let idle = Ray {
        o: V3::ZERO,
        d: V3::Z,
        tmax: 0.0,
    };
    let (mut rays, mut samplers) = ([idle; LANES], [Sampler::for_pixel(0, 0, 0).to_c(); LANES]);
    let mut ls = [Rgb::BLACK; LANES];
    for (c, chunk) in out.chunks_mut(lanes).enumerate() {
        let n = chunk.len();
        for k in 0..n {
            let (s, ray) = camera_sample(job, y0, w, pass, c * lanes + k);
            rays[k] = ray;
            samplers[k] = s.to_c();
        }
        // A plugin that fails to write a lane must not leave another pixel's radiance there.
        ls[..n].fill(Rgb::BLACK);
        let mut msgs = Messages::default();
        let status = match li_n {
            Some(li_n) => li_n(
                job.integrator.inst,
                &api.0,
                n as u32,
                rays.as_ptr(),
                samplers.as_mut_ptr(),
                ls.as_mut_ptr(),
                msgs.sink(),
            ),
            _ => (table.li)(
                job.integrator.inst,
                &api.0,
                &rays[0],
                &mut samplers[0],
                &mut ls[0],
                msgs.sink(),
            ),
        };
        if status != STATUS_OK {
            return Err(if msgs.0.is_empty() {
                format!("status {status}")
            } else {
                msgs.0
            });
        }
        for (px, l) in chunk.iter_mut().zip(&ls) {
            if !l.is_finite() {
                dropped += 1;
            }
            *px = *l;
        }
    }
    Ok((dropped, host::take_ray_count()))
}
