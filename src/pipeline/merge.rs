//! `snell merge`: sums the films of a sharded render and exports the result.
//!
//! The sum equals the single-machine film to within 1e-12 relative, not bit
//! for bit: a single process adds passes 0, 1, 2, … in order, the merge adds
//! each shard's partial sums, and floating-point addition is not
//! associative. (The f32 images agree except for rare 1-ulp roundings.)

use super::Pipeline;
use super::run::{self, CHECKPOINT_FILE};
use crate::image::export::{self, Format};
use crate::image::tonemap::{Operator, ToneMap};
use crate::render::checkpoint;
use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// Merges `films` into `out`; with `pipeline`, checks the films belong to it
/// and uses its exports, else writes `merged.exr` and an ACES `merged.png`.
/// Returns the files written.
pub fn merge(
    films: &[PathBuf],
    out: &Path,
    pipeline: Option<&Path>,
) -> Result<Vec<PathBuf>, String> {
    let loaded = films
        .iter()
        .map(|f| {
            checkpoint::read(f)
                .map(|(film, meta)| (f.display().to_string(), film, meta))
                .map_err(|e| e.to_string())
        })
        .collect::<Result<Vec<_>, _>>()?;
    let count = loaded.first().map(|(_, _, m)| m.shard.count).unwrap_or(1);
    let (film, meta, shards) = checkpoint::merge(loaded)?;
    let mut files = Vec::new();
    let (exports, tonemap): (Vec<(PathBuf, Format)>, ToneMap) = match pipeline {
        Some(pf) => {
            let p = Pipeline::load(pf, &[]).map_err(|e| e.to_string())?;
            let scene = Scene::load(&p.scene).map_err(|e| e.to_string())?;
            if run::config_hash(&scene, &p) != meta.config_hash || p.seed != meta.seed {
                return Err(format!(
                    "the films were not rendered from {} (its scene, plugins or seed differ)",
                    pf.display()
                ));
            }
            let ex = p
                .exports
                .iter()
                .filter(|e| e.at_passes.is_empty())
                .map(|e| (e.path.clone(), e.format))
                .collect();
            (ex, p.tonemap)
        }
        None => (
            vec![
                (PathBuf::from("merged.exr"), Format::Exr),
                (PathBuf::from("merged.png"), Format::Png),
            ],
            ToneMap {
                operator: Operator::Aces,
                exposure: 0.0,
            },
        ),
    };
    let rgb = film.mean_rgb();
    for (name, format) in exports {
        let path = out.join(name);
        match format {
            Format::Exr => export::write_exr(&path, film.width, film.height, &rgb),
            Format::Png => export::write_png(&path, film.width, film.height, &rgb, &tonemap),
        }
        .map_err(|e| e.to_string())?;
        files.push(path);
    }
    // With every shard present the sum is the whole render: save it as a
    // checkpoint, so `snell run … --resume` can extend it.
    if shards.len() as u32 == count {
        let path = out.join(CHECKPOINT_FILE);
        checkpoint::save(&path, &film, &meta).map_err(|e| e.to_string())?;
        files.push(path);
    } else {
        eprintln!(
            "warning: merged {} of {count} shards ({:?}); the image holds only their passes",
            shards.len(),
            shards
        );
    }
    Ok(files)
}
