//! What a render needs in memory at its peak, said before it starts: the
//! film and the buffers every pass and export use, the copies a checkpoint
//! save holds while it writes, and the scene. A render that cannot fit in
//! the memory the machine has left is refused with the figures, instead of
//! swapping for hours or being killed after them.

use super::run::{Prepared, RunError};
use crate::render::film::Pixel;
use crate::report::fmt_bytes;

/// Bytes a checkpoint file takes per pixel (sums, squared sums, count).
const CHECKPOINT_PIXEL: u64 = 3 * 8 + 3 * 8 + 4;

/// The peak memory of a render, by what holds it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// the film, one pass's samples and the tone-mapped export buffers
    pub film: u64,
    /// a checkpoint save: the film's copy and its encoded bytes
    pub checkpoint: u64,
    /// geometry, BVH, textures and lights, as loaded and as rendered
    pub scene: u64,
    /// the checkpoint file's size on disk
    pub file: u64,
}

impl Footprint {
    /// The film's share for a `width × height` render.
    pub fn for_size(width: u32, height: u32, scene: u64) -> Footprint {
        let px = width as u64 * height as u64;
        let pixel = std::mem::size_of::<Pixel>() as u64;
        Footprint {
            // film + the pass's RGB samples + linear RGB and 8-bit sRGB for exports
            film: px * (pixel + 12 + 12 + 4),
            checkpoint: px * (pixel + CHECKPOINT_PIXEL),
            scene,
            file: px * CHECKPOINT_PIXEL,
        }
    }

    /// The footprint of a prepared render.
    pub fn of(prep: &Prepared) -> Footprint {
        let scene = std::mem::size_of_val(prep.scene.shapes.as_slice())
            + prep
                .scene
                .textures
                .iter()
                .map(|t| std::mem::size_of_val(t.texels.as_slice()))
                .sum::<usize>()
            + prep.world.bytes();
        Footprint::for_size(prep.width, prep.height, scene as u64)
    }

    /// Everything held at once.
    pub fn total(&self) -> u64 {
        self.film + self.checkpoint + self.scene
    }
}

impl std::fmt::Display for Footprint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} (film {}, checkpoint save {}, scene {}); checkpoint file {}",
            fmt_bytes(self.total()),
            fmt_bytes(self.film),
            fmt_bytes(self.checkpoint),
            fmt_bytes(self.scene),
            fmt_bytes(self.file)
        )
    }
}

/// Memory this process may still take: `SNELL_MEMORY_LIMIT` (bytes) if
/// set, else the least of the kernel's MemAvailable and the cgroup's
/// limit (containers and CI jobs); `None` where neither is known.
pub fn available() -> Option<u64> {
    if let Some(v) = std::env::var("SNELL_MEMORY_LIMIT")
        .ok()
        .and_then(|v| v.trim().parse().ok())
    {
        return Some(v);
    }
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find_map(|l| l.strip_prefix("MemAvailable:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    let cgroup = std::fs::read_to_string("/sys/fs/cgroup/memory.max")
        .ok()
        .and_then(|t| t.trim().parse::<u64>().ok())
        .map(|max| {
            let used = std::fs::read_to_string("/sys/fs/cgroup/memory.current")
                .ok()
                .and_then(|t| t.trim().parse::<u64>().ok())
                .unwrap_or(0);
            max.saturating_sub(used)
        });
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Refuses a render whose footprint exceeds the memory available (exit 2).
pub fn check(fp: &Footprint, width: u32, height: u32) -> Result<(), RunError> {
    match available() {
        Some(have) if fp.total() > have => Err(RunError::TooBig {
            width,
            height,
            need: *fp,
            have,
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_8k_square_film_needs_gigabytes_and_says_so() {
        let fp = Footprint::for_size(8192, 8192, 0);
        // 56-byte pixels, 28 bytes of buffers, a 56 + 52-byte save, a 52-byte file.
        assert_eq!(fp.file, 8192 * 8192 * 52);
        assert_eq!(fp.total(), 8192 * 8192 * (56 + 28 + 56 + 52), "{fp}");
        assert!(fp.to_string().starts_with("12.0 GiB (film 5.2 GiB"), "{fp}");
    }
}
