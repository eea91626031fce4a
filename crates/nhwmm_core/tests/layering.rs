//! Imports point down: `math` <- `signals` <- `model` <- `control`, and `plant` beside `control`.
//! The controllers never import the plant, the plant never imports the controllers, and the
//! model and the sensor types import neither. Checked on the source text (comments skipped).

use std::fs;
use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Every `file:line` under `src/<part>` (a folder or a file) that uses one of `forbidden`
/// (`crate::<module>` followed by `::`, `;` or `}`), or writes a grouped `crate::{..}` path.
fn uses(part: &str, forbidden: &[&str]) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(part);
    let mut files = Vec::new();
    if root.is_dir() {
        sources(&root, &mut files);
    } else {
        files.push(root);
    }
    assert!(!files.is_empty(), "no sources under {part}");
    let mut found = Vec::new();
    for file in files {
        let text = fs::read_to_string(&file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.trim_start();
            if code.starts_with("//") {
                continue;
            }
            for m in forbidden {
                let path = format!("crate::{m}");
                let hit = code.match_indices(&path).any(|(i, _)| {
                    let rest = &code[i + path.len()..];
                    rest.starts_with("::") || rest.starts_with(';') || rest.starts_with('}')
                });
                // a grouped `use crate::{..}` would hide the module from this check: none is written
                let grouped = code.contains("crate::{");
                if hit || grouped || code.contains(&format!("super::super::{m}")) {
                    found.push(format!("{}:{}: {}", file.display(), n + 1, line.trim()));
                }
            }
        }
    }
    found
}

#[test]
fn control_does_not_import_the_plant_or_the_runs() {
    let found = uses("control", &["plant", "sim", "scenario"]);
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn plant_does_not_import_the_controllers_or_the_runs() {
    // plant/tests.rs builds its collectives from the scenario presets: a test, above the plant
    let found: Vec<_> = uses("plant", &["control", "sim", "scenario"])
        .into_iter()
        .filter(|l| !l.contains("plant/tests.rs"))
        .collect();
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn model_and_signals_import_only_below_them() {
    for part in ["model", "signals.rs", "math.rs"] {
        let found = uses(
            part,
            &[
                "control",
                "plant",
                "sim",
                "scenario",
                "payload",
                "reference",
                "signals",
            ],
        );
        assert!(found.is_empty(), "{part}: {found:#?}");
    }
    let found = uses("signals.rs", &["model", "error"]);
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn scenarios_take_only_the_run_settings_from_the_runs() {
    // the runs (sim/) turn scenarios into plants and controllers; scenario/ reads the one leaf
    // of sim/ that defines the settings both scenario kinds share
    let found: Vec<_> = uses("scenario", &["sim"])
        .into_iter()
        .filter(|l| !l.contains("use crate::sim::settings::"))
        .collect();
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn obstacles_are_a_leaf_that_imports_only_math_and_errors() {
    // the scenario reads obstacles, the runs' proximity sensors and the planner measure them
    let found = uses(
        "obstacles.rs",
        &[
            "control",
            "plant",
            "sim",
            "scenario",
            "payload",
            "reference",
            "model",
            "signals",
        ],
    );
    assert!(found.is_empty(), "{found:#?}");
}
