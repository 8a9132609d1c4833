//! `snell merge`: sums the films of a sharded render and exports the result.
//!
//! The sum equals the single-machine film to within 1e-12 relative, not bit
//! for bit: a single process adds passes 0, 1, 2, … in order, the merge adds
//! each shard's partial sums, and floating-point addition is not
//! associative. (The f32 images agree except for rare 1-ulp roundings.)

use super::run::{self, CHECKPOINT_FILE};
use super::{Pipeline, PipelineError};
use crate::files::WriteError;
use crate::image::export::{self, Format};
use crate::image::tonemap::{Operator, ToneMap};
use crate::render::checkpoint;
use crate::report::Failure;
use crate::scene::SceneError;
use std::path::{Path, PathBuf};

/// Why shard films could not be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// a film cannot be read
    #[error(transparent)]
    Film(#[from] checkpoint::CheckpointError),
    /// the films are not shards of one render
    #[error("{0}")]
    Mismatch(String),
    /// the pipeline given cannot be loaded
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// its scene cannot be loaded
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// the films were rendered from another pipeline
    #[error("the films were not rendered from {} (its scene, plugins or seed differ)", .0.display())]
    NotFrom(PathBuf),
    /// `--out` cannot hold the outputs (found before any film is read)
    #[error("{}: {what}", dir.display())]
    OutDir {
        /// the output directory
        dir: PathBuf,
        /// what is wrong with it
        what: String,
    },
    /// an output cannot be written
    #[error(transparent)]
    Write(#[from] WriteError),
}

impl MergeError {
    /// Films or a pipeline that do not fit are input; a write that fails is a failure.
    pub fn failure(&self) -> Failure {
        match self {
            MergeError::Write(_) => Failure::Running,
            _ => Failure::Input,
        }
    }
}

/// What a merge wrote.
#[derive(Debug)]
pub struct Merged {
    /// the files written
    pub files: Vec<PathBuf>,
    /// the shard indices the films hold
    pub shards: Vec<u32>,
    /// shards the render was split into
    pub count: u32,
}

/// Merges `films` into `out`; with `pipeline`, checks the films belong to it
/// and uses its exports, else writes `merged.exr` and an ACES `merged.png`.
/// Returns the files written and the shards merged.
pub fn merge(films: &[PathBuf], out: &Path, pipeline: Option<&Path>) -> Result<Merged, MergeError> {
    // Before the films are read and summed: a path that cannot be a
    // directory is the user's to change, as `snell run` says of its --out.
    run::make_out_dir(out, true).map_err(|what| MergeError::OutDir {
        dir: out.to_path_buf(),
        what,
    })?;
    let loaded = films
        .iter()
        .map(|f| checkpoint::read(f).map(|(film, meta)| (f.display().to_string(), film, meta)))
        .collect::<Result<Vec<_>, _>>()?;
    let count = loaded.first().map(|(_, _, m)| m.shard.count).unwrap_or(1);
    let (film, meta, shards) = checkpoint::merge(loaded).map_err(MergeError::Mismatch)?;
    let mut files = Vec::new();
    let (exports, tonemap): (Vec<(PathBuf, Format)>, ToneMap) = match pipeline {
        Some(pf) => {
            let p = Pipeline::load(pf, &[])?;
            // As the run hashed it: with the pipeline's `[light] two_sided`.
            let scene = run::pipeline_scene(&p)?;
            if run::config_hash(&scene, &p) != meta.config_hash || p.seed != meta.seed {
                return Err(MergeError::NotFrom(pf.to_path_buf()));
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
        export::write(format, &path, film.width, film.height, &rgb, &tonemap)?;
        files.push(path);
    }
    // With every shard present the sum is the whole render: save it as a
    // checkpoint, so `snell run … --resume` can extend it.
    if shards.len() as u32 == count {
        let path = out.join(CHECKPOINT_FILE);
        checkpoint::save(&path, &film, &meta)?;
        files.push(path);
    }
    Ok(Merged {
        files,
        shards,
        count,
    })
}
