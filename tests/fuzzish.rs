//! Property tests: any scene or pipeline text, however broken, gives a
//! scene/pipeline or an error that names the file (and a line where the
//! input has lines) — never a panic.

mod common;
use proptest::prelude::*;
use snell::pipeline::Pipeline;
use snell::scene::{Scene, scn};
use std::path::Path;

/// Lines built from the format's own words and numbers, good and bad.
fn scn_line() -> impl Strategy<Value = String> {
    let word = prop_oneof![
        Just("screen"),
        Just("camera"),
        Just("ambient"),
        Just("brdf"),
        Just("light"),
        Just("sphere"),
        Just("box"),
        Just("cylinder"),
        Just("mesh"),
        Just("x"),
        Just("y"),
        Just("q"),
        Just("a"),
        Just("#"),
        Just("nan"),
        Just("inf"),
        Just("-0"),
        Just("1e39"),
        Just("teapot"),
    ];
    let num = prop_oneof![
        (-1e3f32..1e3).prop_map(|v| v.to_string()),
        Just("0".to_string()),
        Just("1".to_string())
    ];
    proptest::collection::vec(prop_oneof![word.prop_map(String::from), num], 0..14)
        .prop_map(|w| w.join(" "))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn scn_parser_never_panics(lines in proptest::collection::vec(scn_line(), 0..12)) {
        let text = lines.join("\n");
        let mut scene = Scene::default();
        if let Err(e) = scn::parse(&text, Path::new("/nonexistent/p.scn"), &mut scene) {
            let msg = e.to_string();
            prop_assert!(msg.starts_with("/nonexistent/p.scn:"), "{}", msg);
            let line: usize = msg["/nonexistent/p.scn:".len()..].split(':').next().unwrap().parse().unwrap();
            prop_assert!(line >= 1 && line <= lines.len().max(1));
        }
    }

    #[test]
    fn scn_parser_survives_arbitrary_bytes(text in "\\PC{0,300}") {
        let mut scene = Scene::default();
        let _ = scn::parse(&text, Path::new("p.scn"), &mut scene);
    }

    #[test]
    fn pipeline_parser_never_panics(text in "(\\[[a-z.\\[\\]]{0,12}\\]\n|[a-z_.]{1,12} = (\"[a-z./]{0,8}\"|-?[0-9]{1,10}|[0-9.e+-]{1,6}|true|\\[[0-9, ]{0,8}\\])\n){0,12}",
                                     sets in proptest::collection::vec("[a-z_.]{1,12}=[a-z0-9\"\\[\\].,-]{0,8}", 0..3)) {
        match Pipeline::parse(&text, Path::new("p.toml"), &sets) {
            Ok(p) => prop_assert!(p.passes >= 1),
            // Blamed on the file, or on one of the `--set` arguments.
            Err(e) => {
                let m = e.to_string();
                prop_assert!(
                    m.starts_with("p.toml")
                        || sets.iter().any(|s| m.starts_with(&format!("--set {s}:"))),
                    "{}",
                    m
                );
            }
        }
    }
}
