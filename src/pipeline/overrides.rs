//! `--set KEY=VALUE` overrides, applied to the parsed document before it is
//! typed, so an override is checked exactly like the file and its errors
//! point at the override rather than at a line of the file.
//!
//! Every override is given a place in a "virtual" text that follows the file
//! (`--set KEY=VALUE` lines after it); spans at or past the file's end name
//! an override, spans before it a line of the file.

use std::borrow::Cow;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// One parsed `--set`.
#[derive(Clone, Debug)]
pub struct Override {
    /// dotted key path
    pub key: String,
    /// the TOML value text (a bare word is taken as a string)
    pub value: String,
    /// the whole argument, for messages
    pub arg: String,
}

/// Splits `KEY=VALUE`.
pub fn parse(arg: &str) -> Result<Override, String> {
    let Some((key, value)) = arg.split_once('=') else {
        return Err("expected KEY=VALUE (e.g. render.passes=16)".into());
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(format!("`{key}` is not a dotted key path"));
    }
    Ok(Override {
        key: key.to_string(),
        value: value.trim().to_string(),
        arg: arg.to_string(),
    })
}

/// The keys whose values are strings alone: files and plugin names.
const STRING_KEYS: [&str; 6] = [
    "load.scene",
    "environment.map",
    "pipeline.output_dir",
    "render.integrator",
    "materials.brdf",
    "render.kernel",
];

/// Byte offset of each override's value in the virtual text: the file,
/// a newline, then one `--set KEY=VALUE` line per override.
pub fn value_offsets(file_text: &str, sets: &[Override]) -> Vec<usize> {
    let mut at = file_text.len() + 1;
    sets.iter()
        .map(|s| {
            let value_at = at + "--set ".len() + s.key.len() + 1;
            at = value_at + s.value.len() + 1;
            value_at
        })
        .collect()
}

/// Documents holding just each override's value, padded so its spans are
/// offsets into the virtual text: `\n…\nv = VALUE`.
pub fn value_docs(sets: &[Override], offsets: &[usize]) -> Vec<String> {
    sets.iter()
        .zip(offsets)
        .map(|(s, &off)| {
            // Keys that only take a string (a file or a plugin's name) take
            // `123` or `true` as one too, as they take any bare word.
            let text_only = STRING_KEYS.contains(&s.key.as_str())
                && !s.value.starts_with(['"', '\'', '[', '{']);
            let value = if DeValue::parse(&s.value).is_ok() && !text_only {
                s.value.clone()
            } else {
                // A bare word, as shells leave `load.scene="x.scn"`: a string.
                toml::Value::String(s.value.clone()).to_string()
            };
            let pad = off.saturating_sub(4);
            format!("{}v = {value}", "\n".repeat(pad))
        })
        .collect()
}

/// Inserts the value parsed from `doc` at `key` in `root`.
pub fn apply<'i>(
    root: &mut DeTable<'i>,
    set: &'i Override,
    doc: &'i str,
    key_span: usize,
) -> Result<(), String> {
    let parsed = DeTable::parse(doc).map_err(|e| format!("invalid value: {}", e.message()))?;
    let mut parsed = parsed.into_inner();
    let value = parsed
        .remove("v")
        .ok_or_else(|| "missing value".to_string())?;
    let parts: Vec<&'i str> = set.key.split('.').map(str::trim).collect();
    let span = key_span..key_span + set.key.len();
    let mut table = root;
    for (i, part) in parts.iter().enumerate() {
        let k = Spanned::new(span.clone(), Cow::Borrowed(*part));
        if i + 1 == parts.len() {
            table.insert(k, value);
            return Ok(());
        }
        let entry = table
            .entry(k)
            .or_insert_with(|| Spanned::new(span.clone(), DeValue::Table(DeTable::new())));
        match entry.get_mut() {
            DeValue::Table(t) => table = t,
            DeValue::Array(a) if !a.is_empty() => {
                return Err(format!(
                    "`{}` is an array of tables; overrides reach only tables",
                    parts[..=i].join(".")
                ));
            }
            _ => {
                return Err(format!(
                    "`{}` is not a table, so `{}` cannot be set",
                    parts[..=i].join("."),
                    set.key
                ));
            }
        }
    }
    Ok(())
}
