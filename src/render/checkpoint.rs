//! Checkpoints: the film with its pass count, seed and a hash of everything
//! that determines the image, so a stopped render resumes to the very image
//! an uninterrupted one makes.
//!
//! Layout (little-endian): magic `SNELLCK1`, format version u32, width u32,
//! height u32, passes done u32, shard index u32, shard count u32, seed u64,
//! config hash u64, then per pixel
//! sum[3] f64, sum_sq[3] f64, n u32, and last an xxh3-64 of all the bytes
//! before it. Written to a temporary file and renamed, so a reader (or a
//! `kill -9`) never leaves half a checkpoint; a truncated or altered file
//! fails the length or checksum test and is never half-loaded.

use super::film::{Film, Pixel};
use crate::files::{WriteError, atomic_write};
use std::path::Path;

const MAGIC: &[u8; 8] = b"SNELLCK1";
const VERSION: u32 = 1;
const HEADER: usize = 8 + 6 * 4 + 8 * 2;
const PIXEL: usize = 6 * 8 + 4;

/// What a checkpoint holds besides the film.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Meta {
    /// passes before this index are done (those of the shard)
    pub passes_done: u32,
    /// which share of the passes the film holds
    pub shard: crate::render::Shard,
    /// render seed
    pub seed: u64,
    /// hash of the scene and of every setting that changes the image
    pub config_hash: u64,
}

/// A checkpoint could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// reading failed
    #[error("{0}: cannot read checkpoint: {1}")]
    Io(String, std::io::Error),
    /// not a checkpoint, truncated, or altered
    #[error("{0}: corrupt checkpoint ({1})")]
    Corrupt(String, &'static str),
    /// made by another pipeline, scene, seed or sampling generation
    #[error("{0}: checkpoint is from a different {1}; refusing to mix it in")]
    Mismatch(String, &'static str),
}

/// Passes held by the checkpoint at `path`, read from its header alone
/// (`None` if there is none, or it is not a checkpoint of this format).
pub fn passes_in(path: &Path) -> Option<u32> {
    header(path).map(|h| h.passes_done)
}

/// What the checkpoint at `path` says of itself, from its header alone
/// (`None` if there is none, or it is not a checkpoint of this format).
pub fn header(path: &Path) -> Option<Meta> {
    use std::io::Read;
    let mut header = [0u8; HEADER];
    std::fs::File::open(path)
        .ok()?
        .read_exact(&mut header)
        .ok()?;
    let u32_at = |o: usize| u32::from_le_bytes(header[o..o + 4].try_into().unwrap());
    let u64_at = |o: usize| u64::from_le_bytes(header[o..o + 8].try_into().unwrap());
    (&header[..8] == MAGIC && u32_at(8) == VERSION).then(|| Meta {
        passes_done: u32_at(20),
        // Unchecked here (no checksum is read): a damaged count of 0 must
        // not divide by zero in whoever counts the shard's passes.
        shard: crate::render::Shard {
            index: u32_at(24),
            count: u32_at(28).max(1),
        },
        seed: u64_at(32),
        config_hash: u64_at(40),
    })
}

/// Serialises film and metadata.
pub fn encode(film: &Film, meta: &Meta) -> Vec<u8> {
    let mut b = Vec::with_capacity(HEADER + film.pixels.len() * PIXEL + 8);
    b.extend_from_slice(MAGIC);
    for v in [
        VERSION,
        film.width,
        film.height,
        meta.passes_done,
        meta.shard.index,
        meta.shard.count,
    ] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&meta.seed.to_le_bytes());
    b.extend_from_slice(&meta.config_hash.to_le_bytes());
    for p in &film.pixels {
        for v in p.sum.iter().chain(&p.sum_sq) {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&p.n.to_le_bytes());
    }
    let h = xxhash_rust::xxh3::xxh3_64(&b);
    b.extend_from_slice(&h.to_le_bytes());
    b
}

/// Parses a checkpoint, checking length and checksum before anything else.
pub fn decode(bytes: &[u8], name: &str) -> Result<(Film, Meta), CheckpointError> {
    let corrupt = |why| CheckpointError::Corrupt(name.to_string(), why);
    if bytes.len() < HEADER + 8 || &bytes[..8] != MAGIC {
        return Err(corrupt("not a snell checkpoint"));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    if xxhash_rust::xxh3::xxh3_64(body).to_le_bytes() != tail {
        return Err(corrupt("checksum mismatch: truncated or altered"));
    }
    let u32_at = |o: usize| u32::from_le_bytes(body[o..o + 4].try_into().unwrap());
    let u64_at = |o: usize| u64::from_le_bytes(body[o..o + 8].try_into().unwrap());
    if u32_at(8) != VERSION {
        return Err(corrupt("unknown format version"));
    }
    let (width, height) = (u32_at(12), u32_at(16));
    let meta = Meta {
        passes_done: u32_at(20),
        shard: crate::render::Shard {
            index: u32_at(24),
            count: u32_at(28).max(1),
        },
        seed: u64_at(32),
        config_hash: u64_at(40),
    };
    let n = width as usize * height as usize;
    if body.len() != HEADER + n * PIXEL {
        return Err(corrupt("size does not match its image size"));
    }
    let f64_at = |o: usize| f64::from_le_bytes(body[o..o + 8].try_into().unwrap());
    let pixels = (0..n)
        .map(|i| {
            let o = HEADER + i * PIXEL;
            Pixel {
                sum: [f64_at(o), f64_at(o + 8), f64_at(o + 16)],
                sum_sq: [f64_at(o + 24), f64_at(o + 32), f64_at(o + 40)],
                n: u32_at(o + 48),
            }
        })
        .collect();
    Ok((
        Film {
            width,
            height,
            pixels,
        },
        meta,
    ))
}

/// Reads and checks a checkpoint or film file.
pub fn read(path: &Path) -> Result<(Film, Meta), CheckpointError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| CheckpointError::Io(name.clone(), e))?;
    decode(&bytes, &name)
}

/// Sums shard films of one render; refuses films of another render, a
/// different image size or shard count, and overlapping (repeated) shards.
/// Returns the sum and the shard indices it holds.
pub fn merge(films: Vec<(String, Film, Meta)>) -> Result<(Film, Meta, Vec<u32>), String> {
    let mut it = films.into_iter();
    let (first_name, mut film, mut meta) = it.next().ok_or("no films to merge")?;
    let mut seen = vec![meta.shard.index];
    for (name, f, m) in it {
        let why = if m.config_hash != meta.config_hash {
            Some(
                "are of different pipelines or scenes (or of snell builds that sample other paths)",
            )
        } else if m.seed != meta.seed {
            Some("have different seeds")
        } else if (f.width, f.height) != (film.width, film.height) {
            Some("have different image sizes")
        } else if m.shard.count != meta.shard.count {
            Some("have different shard counts")
        } else if seen.contains(&m.shard.index) {
            Some("are the same shard (their passes overlap)")
        } else {
            None
        };
        if let Some(why) = why {
            return Err(format!("{name} and {first_name} {why}; refusing to merge"));
        }
        seen.push(m.shard.index);
        for (a, b) in film.pixels.iter_mut().zip(&f.pixels) {
            for c in 0..3 {
                a.sum[c] += b.sum[c];
                a.sum_sq[c] += b.sum_sq[c];
            }
            a.n += b.n;
        }
        meta.passes_done = meta.passes_done.max(m.passes_done);
    }
    seen.sort_unstable();
    meta.shard = crate::render::Shard::WHOLE;
    Ok((film, meta, seen))
}

/// Refuses a checkpoint made for another share of the passes.
pub fn check_shard(
    path: &Path,
    meta: &Meta,
    shard: crate::render::Shard,
) -> Result<(), CheckpointError> {
    if meta.shard != shard {
        return Err(CheckpointError::Mismatch(
            path.display().to_string(),
            "shard",
        ));
    }
    Ok(())
}

/// Writes a checkpoint atomically.
pub fn save(path: &Path, film: &Film, meta: &Meta) -> Result<(), WriteError> {
    let bytes = encode(film, meta);
    atomic_write(path, |tmp| {
        std::fs::write(tmp, &bytes).map_err(|e| e.to_string())
    })
}

/// Reads a checkpoint and checks that it belongs to this render.
pub fn load(
    path: &Path,
    width: u32,
    height: u32,
    seed: u64,
    config_hash: u64,
) -> Result<(Film, Meta), CheckpointError> {
    let (film, meta) = read(path)?;
    let name = path.display().to_string();
    if meta.config_hash != config_hash {
        return Err(CheckpointError::Mismatch(
            name,
            "pipeline or scene (or a snell build that samples other paths)",
        ));
    }
    if meta.seed != seed {
        return Err(CheckpointError::Mismatch(name, "seed"));
    }
    if (film.width, film.height) != (width, height) {
        return Err(CheckpointError::Mismatch(name, "image size"));
    }
    Ok((film, meta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_detects_damage() {
        let mut film = Film::new(3, 2);
        film.pixels[4].add(snell_plugin::Rgb::new(0.1, 2.0, 3.5));
        let meta = Meta {
            passes_done: 7,
            shard: crate::render::Shard { index: 1, count: 3 },
            seed: 42,
            config_hash: 0xdead_beef,
        };
        let bytes = encode(&film, &meta);
        let (f2, m2) = decode(&bytes, "x").unwrap();
        assert_eq!((f2, m2), (film, meta));
        // truncation, a flipped bit, and garbage are all refused
        assert!(decode(&bytes[..bytes.len() - 1], "x").is_err());
        let mut bad = bytes.clone();
        bad[HEADER + 3] ^= 1;
        assert!(matches!(
            decode(&bad, "x"),
            Err(CheckpointError::Corrupt(..))
        ));
        assert!(decode(b"hello", "x").is_err());
    }
}
