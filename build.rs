//! Builds the workspace's plugins together with the host.
//!
//! `cargo run` builds only the package it runs, yet a newcomer's first
//! `cargo run --release -- run pipelines/cornell.toml` must find the `diffuse`
//! and `path` plugins. So this script builds the plugin crates (always with
//! the release profile: they sit in every hot loop) in a target directory of
//! its own under OUT_DIR, and tells the host where they are through
//! `SNELL_BUILTIN_PLUGIN_DIR`. The shipped plugins are also carried inside
//! the binary (`embedded_plugins.rs`, stripped of symbols), so a snell that
//! `cargo install` put elsewhere, or a copy of it, still finds them once its
//! build tree is gone: it writes them into a cache directory on first use.

use std::path::PathBuf;
use std::process::Command;

/// Plugins shipped with snell (found by name at run time).
const SHIPPED: &[&str] = &[
    "snell-diffuse",
    "snell-path",
    "snell-bsdf",
    "snell-direct",
    "snell-normals",
    "snell-albedo",
    "snell-depth",
    "snell-heatmap",
    "snell-phong",
    "snell-ggx",
    "snell-beckmann",
    "snell-gltf-pbr",
];
/// Test fixtures, kept in a directory only the tests put on the search path.
const FIXTURES: &[&str] = &[
    "snell-test-abi-v1-5",
    "snell-test-half-lambert",
    "snell-test-panicky",
    "snell-test-wrong-abi",
    "snell-test-wrong-contract",
    "snell-test-wrong-pdf",
];

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    println!("cargo:rerun-if-changed=plugins");
    println!("cargo:rerun-if-changed=build.rs");

    let target_dir = out.join("plugins-target");
    let mut cmd = Command::new(cargo);
    cmd.current_dir(&manifest)
        .arg("build")
        .arg("--release")
        .arg("--target-dir")
        .arg(&target_dir);
    for p in SHIPPED.iter().chain(FIXTURES) {
        cmd.arg("-p").arg(p);
    }
    // Stripped: the host embeds them, and symbols are 90% of their size.
    cmd.arg("--config").arg("profile.release.strip=\"symbols\"");
    // The outer build's profile settings must not leak into the plugin build.
    for (k, _) in std::env::vars() {
        // `cargo clippy` lints through RUSTC_WORKSPACE_WRAPPER; the plugins
        // are linted as workspace members, not again inside this build.
        if k.starts_with("CARGO_PROFILE_")
            || k == "CARGO_TARGET_DIR"
            || k == "RUSTC_WORKSPACE_WRAPPER"
            || k == "CLIPPY_ARGS"
        {
            cmd.env_remove(k);
        }
    }
    let status = cmd
        .status()
        .expect("build.rs: could not run cargo to build the plugins");
    assert!(status.success(), "build.rs: building the plugins failed");

    let built = target_dir.join("release");
    let shipped = out.join("plugins");
    let fixtures = out.join("test-plugins");
    for (dir, crates) in [(&shipped, SHIPPED), (&fixtures, FIXTURES)] {
        std::fs::create_dir_all(dir).unwrap();
        for c in crates.iter() {
            let file = format!(
                "{}{}{}",
                std::env::consts::DLL_PREFIX,
                c.replace('-', "_"),
                std::env::consts::DLL_SUFFIX
            );
            // Copy, then rename into place: a running snell has the old
            // library mapped, and overwriting it in place would crash it.
            let tmp = dir.join(format!(".{file}.tmp"));
            std::fs::copy(built.join(&file), &tmp)
                .unwrap_or_else(|e| panic!("build.rs: copying {file}: {e}"));
            std::fs::rename(&tmp, dir.join(&file))
                .unwrap_or_else(|e| panic!("build.rs: installing {file}: {e}"));
        }
    }
    let mut embedded = String::from(
        "/// The shipped plugins: file name and bytes.\npub const PLUGINS: &[(&str, &[u8])] = &[\n",
    );
    for c in SHIPPED {
        let file = format!(
            "{}{}{}",
            std::env::consts::DLL_PREFIX,
            c.replace('-', "_"),
            std::env::consts::DLL_SUFFIX
        );
        embedded.push_str(&format!(
            "    ({file:?}, include_bytes!({:?})),\n",
            shipped.join(&file)
        ));
    }
    embedded.push_str("];\n");
    std::fs::write(out.join("embedded_plugins.rs"), embedded).unwrap();
    println!(
        "cargo:rustc-env=SNELL_BUILTIN_PLUGIN_DIR={}",
        shipped.display()
    );
    println!(
        "cargo:rustc-env=SNELL_TEST_PLUGIN_DIR={}",
        fixtures.display()
    );
}
