//! Pipelines made in code (benchmarks, tests, tools): a TOML table built key
//! by key and written by the toml crate, so paths and strings are quoted as
//! TOML requires rather than as `format!` happens to quote them.

use std::path::{Path, PathBuf};

/// A pipeline under construction; [`Builder::text`] is its TOML.
#[derive(Clone, Debug)]
pub struct Builder {
    table: toml::Table,
}

impl Builder {
    /// A pipeline that renders `scene` with every default (no exports yet).
    pub fn new(scene: impl AsRef<Path>) -> Builder {
        Builder {
            table: toml::Table::new(),
        }
        .set("load.scene", scene.as_ref().to_string_lossy().as_ref())
    }

    /// Sets the dotted `key` (`render.passes`, `materials.params.fresnel`) to `value`.
    pub fn set(mut self, key: &str, value: impl Into<toml::Value>) -> Builder {
        let mut keys: Vec<&str> = key.split('.').collect();
        let last = keys.pop().expect("split gives at least one key");
        let mut t = &mut self.table;
        for k in keys {
            t = t
                .entry(k)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .unwrap_or_else(|| panic!("pipeline builder: `{k}` in `{key}` is not a table"));
        }
        t.insert(last.to_string(), value.into());
        self
    }

    /// The image size.
    pub fn size(self, width: u32, height: u32) -> Builder {
        self.set("render.width", width).set("render.height", height)
    }

    /// Appends an `[[export]]` of `path` (the format from its extension).
    pub fn export(mut self, path: &str) -> Builder {
        let mut e = toml::Table::new();
        e.insert("path".into(), path.into());
        let list = self
            .table
            .entry("export")
            .or_insert_with(|| toml::Value::Array(Vec::new()));
        if let toml::Value::Array(a) = list {
            a.push(toml::Value::Table(e));
        }
        self
    }

    /// The pipeline as TOML text.
    pub fn text(&self) -> String {
        toml::to_string(&self.table).expect("a table of plain values serialises")
    }

    /// Writes the pipeline to `path` and returns it.
    pub fn write(&self, path: impl AsRef<Path>) -> std::io::Result<PathBuf> {
        std::fs::write(path.as_ref(), self.text())?;
        Ok(path.as_ref().to_path_buf())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A built pipeline loads as the one written by hand, paths with quotes included.
    #[test]
    fn a_built_pipeline_loads_with_every_key_in_place() {
        let dir = std::env::temp_dir().join(format!("snell-builder-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scene = dir.join("a \"quoted\" scene.scn");
        std::fs::write(&scene, "light 1 1 1\nsphere 0 0 0 1\n").unwrap();
        let text = Builder::new(&scene)
            .size(16, 12)
            .set("render.passes", 3u32)
            .set("render.integrator", "path")
            .set("render.params.max_depth", 4u32)
            .set("materials.brdf", "ggx")
            .export("image.exr")
            .export("image.png")
            .text();
        let file = dir.join("p.toml");
        std::fs::write(&file, &text).unwrap();
        let p = super::super::Pipeline::load(&file, &[]).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(p.scene, scene);
        assert_eq!((p.size, p.passes), ((Some(16), Some(12)), 3));
        assert_eq!(
            (p.integrator.spec.as_str(), p.brdf.spec.as_str()),
            ("path", "ggx")
        );
        assert_eq!(p.integrator.params["max_depth"].as_integer(), Some(4));
        assert_eq!(p.exports.len(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
