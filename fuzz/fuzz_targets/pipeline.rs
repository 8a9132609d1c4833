//! The pipeline parser and `--set` overrides: the first lines starting with
//! `--set ` are overrides, the rest is the file.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let mut sets = Vec::new();
        let mut rest = text;
        while let Some(line) = rest.strip_prefix("--set ") {
            let (set, tail) = line.split_once('\n').unwrap_or((line, ""));
            sets.push(set.to_string());
            rest = tail;
        }
        let _ = snell::pipeline::Pipeline::parse(rest, std::path::Path::new("fuzz.toml"), &sets);
    }
});
