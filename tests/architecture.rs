//! The arrows of docs/ARCHITECTURE.md, checked: each room of `src/` may use
//! only the rooms below it, so a helper that a lower room needs moves down
//! instead of the lower room reaching up. Plugins depend on the plugin API
//! alone, never on the host.

mod common;
use std::collections::BTreeSet;
use std::path::Path;

/// The rooms from the bottom up, each with the rooms it may use.
const RULES: &[(&str, &[&str])] = &[
    ("report", &[]),
    ("files", &[]),
    ("geometry", &[]),
    ("image", &["files"]),
    ("accel", &["geometry"]),
    ("scene", &["geometry", "files"]),
    ("plugin", &["report"]),
    (
        "render",
        &[
            "accel", "geometry", "scene", "plugin", "image", "files", "report",
        ],
    ),
    (
        "pipeline",
        &[
            "accel", "geometry", "scene", "plugin", "image", "files", "report", "render",
        ],
    ),
    ("tui", &["image", "pipeline", "render", "report"]),
    (
        "converge",
        &["image", "pipeline", "render", "report", "files"],
    ),
    ("conformance", &["plugin", "report"]),
    (
        "bench",
        &[
            "accel", "converge", "geometry", "image", "pipeline", "render", "scene", "report",
            "files",
        ],
    ),
];

/// The rooms `crate::ROOM` paths in the room's sources name (its own excluded).
fn used_by(src: &Path, room: &str) -> BTreeSet<String> {
    let dir = src.join(room);
    let files: Vec<std::path::PathBuf> = if dir.is_dir() {
        std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "rs"))
            .collect()
    } else {
        vec![src.join(format!("{room}.rs"))]
    };
    let mut used = BTreeSet::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(
            !text.contains("crate::{"),
            "{}: grouped `crate::{{…}}` imports hide their rooms from this test; name each",
            f.display()
        );
        for (i, _) in text.match_indices("crate::") {
            let name: String = text[i + "crate::".len()..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() && name != room {
                used.insert(name);
            }
        }
    }
    used
}

#[test]
fn every_room_uses_only_the_rooms_below_it() {
    let src = common::root().join("src");
    let mut wrong = Vec::new();
    for (room, allowed) in RULES {
        for used in used_by(&src, room) {
            if !allowed.contains(&used.as_str()) {
                wrong.push(format!("{room} uses {used}"));
            }
        }
    }
    assert!(wrong.is_empty(), "arrows pointing up: {wrong:?}");
    // Every room of src/ is in the table (a new one must be placed).
    for e in std::fs::read_dir(&src).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        let room = name.trim_end_matches(".rs");
        if ["lib", "main", "cli"].contains(&room) {
            continue;
        }
        assert!(
            RULES.iter().any(|(r, _)| *r == room),
            "src/{name} is not placed in RULES (and docs/ARCHITECTURE.md)"
        );
    }
}

#[test]
fn nothing_but_the_command_line_uses_the_command_line_or_the_dashboard() {
    let src = common::root().join("src");
    for (room, _) in RULES {
        let used = used_by(&src, room);
        assert!(!used.contains("cli"), "{room} uses cli");
        assert!(!used.contains("tui") || *room == "tui", "{room} uses tui");
    }
}

/// Every manifest under `plugins/`, fixtures and the template included.
fn plugin_manifests() -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let mut dirs = vec![common::root().join("plugins")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let path = e.unwrap().path();
            if path.is_dir()
                && path
                    .file_name()
                    .is_some_and(|n| n != "target" && n != "src")
            {
                dirs.push(path);
            } else if path.file_name().is_some_and(|n| n == "Cargo.toml") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn plugins_depend_on_the_plugin_api_alone() {
    let manifests = plugin_manifests();
    assert!(manifests.len() > 20, "found only {manifests:?}");
    for manifest in manifests {
        let text = std::fs::read_to_string(&manifest).unwrap();
        let deps: toml::Table = toml::from_str(&text).unwrap();
        for section in ["dependencies", "dev-dependencies", "build-dependencies"] {
            let Some(t) = deps.get(section).and_then(|d| d.as_table()) else {
                continue;
            };
            for (name, spec) in t {
                // A path dependency must stay among the plugin crates
                // (however it is renamed): the host is the directory above.
                let path = spec.get("path").and_then(|p| p.as_str());
                let inside = path.is_none_or(|p| {
                    let to = manifest.parent().unwrap().join(p);
                    to.canonicalize()
                        .is_ok_and(|to| to.starts_with(common::root().join("plugins")))
                });
                assert!(
                    name != "snell" && inside,
                    "{}: `{name}` reaches outside the plugin crates; a plugin must not depend on the host",
                    manifest.display()
                );
            }
        }
    }
}

/// The names of the entries of `dir`, sorted.
fn sorted_names(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// `snell-plugin` is the ABI, its safe layer, shared math and the sampler
/// contract: no material model or test kit grows back into it, and shipped
/// plugins carry the test kit only into their tests.
#[test]
fn the_plugin_api_stays_lean() {
    let plugins = common::root().join("plugins");
    let api: toml::Table =
        toml::from_str(&std::fs::read_to_string(plugins.join("api/Cargo.toml")).unwrap()).unwrap();
    let deps: Vec<&String> = api["dependencies"].as_table().unwrap().keys().collect();
    assert_eq!(
        deps,
        ["sobol_burley"],
        "snell-plugin depends on the sampler's crate alone"
    );
    let sources = sorted_names(&plugins.join("api/src"));
    // A new module here is a new part of the ABI crate: decide it, then list it.
    assert_eq!(
        sources,
        [
            "abi.rs",
            "brdf.rs",
            "host.rs",
            "integrator.rs",
            "lib.rs",
            "math.rs",
            "params.rs",
            // the sampler's submodules (its requests drawn in lanes)
            "sampler",
            "sampler.rs",
            "sampling.rs",
            "shim.rs"
        ],
        "plugins/api/src holds the ABI, its safe layer, shared math and the sampler; a model or a test kit is a crate of its own"
    );
    assert_eq!(
        sorted_names(&plugins.join("api/src/sampler")),
        ["lanes.rs"],
        "plugins/api/src/sampler holds the sampler's own parts"
    );
    for manifest in plugin_manifests() {
        let text = std::fs::read_to_string(&manifest).unwrap();
        let t: toml::Table = toml::from_str(&text).unwrap();
        if let Some(d) = t.get("dependencies").and_then(|d| d.as_table()) {
            assert!(
                !d.contains_key("snell-brdf-test"),
                "{}: the test kit is a dev-dependency",
                manifest.display()
            );
        }
    }
}
