//! Fuzzing the config loader: valid configs from `tests/fuzz_corpus/`
//! mutated (byte flips, truncation, key/value swaps, line shuffles, random
//! TOML values at random keys through `apply_override`) must never make
//! `parse_toml_str`, `load_run_config` or the controller's cross-checks
//! panic. Errors are fine; an error must still render (Display) and, where it
//! has a position, point inside the text.

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use stride_core::config::{
    ConfigError, LoadedConfig, RunConfig, apply_override, load_run_config, parse_toml_str, run::SCHEMA,
};
use stride_core::scheduler::build_controller;

fn corpus() -> &'static [(PathBuf, String)] {
    static CORPUS: std::sync::OnceLock<Vec<(PathBuf, String)>> = std::sync::OnceLock::new();
    CORPUS.get_or_init(|| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        files.into_iter().map(|p| (p.clone(), std::fs::read_to_string(&p).unwrap())).collect()
    })
}

/// Writes `bytes` to a fresh file (for `load_run_config`, which reads a path).
fn temp_file(bytes: &[u8]) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!("stride-config-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("case{}.toml", N.fetch_add(1, Ordering::Relaxed)));
    std::fs::write(&path, bytes).unwrap();
    path
}

/// An error is fine, but it must be printable and its position real.
fn check_error(e: &ConfigError, text: &str) {
    let shown = e.to_string();
    assert!(!shown.is_empty());
    let lines = text.split('\n').count();
    assert!(e.line <= lines.max(1), "line {} beyond the text's {lines} lines: {shown}", e.line);
}

/// Parses `text` as a run config and, when that succeeds, runs the
/// controller's cross-checks (robot resolved to the workspace's robots/).
fn exercise_text(text: &str) {
    match parse_toml_str::<RunConfig>(text, Path::new("fuzz.toml")) {
        Err(e) => check_error(&e, text),
        Ok(mut config) => {
            // Point the robot at the real folder so the cross-checks run past it.
            if config.robot == "point_foot" {
                config.robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/point_foot").display().to_string();
            }
            let loaded = LoadedConfig { path: PathBuf::from("fuzz.toml"), text: text.to_string(), config };
            if let Err(e) = build_controller(&loaded) {
                assert!(!e.to_string().is_empty());
            }
        }
    }
    let _ = parse_toml_str::<toml::Table>(text, Path::new("fuzz.toml"));
}

fn exercise_bytes(bytes: &[u8]) {
    exercise_text(&String::from_utf8_lossy(bytes));
    let path = temp_file(bytes);
    if let Err(e) = load_run_config(&path, &[]) {
        assert!(!e.to_string().is_empty());
    }
    let _ = std::fs::remove_file(path);
}

/// Random TOML values, as `--set` text, including the awkward ones.
fn toml_value() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        any::<i64>().prop_map(|i| i.to_string()),
        any::<f64>().prop_map(|f| if f.is_nan() {
            "nan".into()
        } else if f.is_infinite() {
            if f > 0.0 { "inf".into() } else { "-inf".into() }
        } else {
            format!("{f:?}")
        }),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("nan".to_string()),
        Just("1e309".to_string()),
        any::<bool>().prop_map(|b| b.to_string()),
        "[a-z_]{0,12}".prop_map(|s| format!("{s:?}")),
        Just("\"point_foot\"".to_string()),
        Just("\"joint_pd\"".to_string()),
        Just("\"joint_controller\"".to_string()),
        Just("1979-05-27T07:32:00Z".to_string()),
        Just("{}".to_string()),
        Just("[]".to_string()),
    ];
    leaf.prop_recursive(3, 16, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..7).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec(("[a-z_]{1,8}", inner), 0..4).prop_map(|kv| format!(
                "{{ {} }}",
                kv.into_iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ")
            )),
        ]
    })
}

/// Keys to override: every documented key (`[]` → an index), keys the
/// plug-ins read, and random ones.
fn override_key() -> impl Strategy<Value = String> {
    let documented: Vec<String> = SCHEMA.iter().map(|k| k.key.replace("[]", "[0]")).collect();
    prop_oneof![
        3 => prop::sample::select(documented),
        2 => prop::sample::select(vec![
            "stages[0].params.amplitude".to_string(),
            "stages[0].params.kp".to_string(),
            "stages[0].params.frequency_hz".to_string(),
            "stages[0].tasks[0].kind".to_string(),
            "stages[0].tasks".to_string(),
            "stages[1].rate_hz".to_string(),
            "stages[0].params".to_string(),
            "stages[5].plugin".to_string(),
            "robot".to_string(),
            "rate_hz".to_string(),
        ]),
        1 => "[a-z_]{1,6}(\\[[0-9]\\])?(\\.[a-z_]{1,6}){0,2}",
        1 => ".{0,12}",
    ]
}

fn config_index() -> impl Strategy<Value = usize> {
    0..corpus().len()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn byte_flips_never_panic(i in config_index(), flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8)) {
        let mut bytes = corpus()[i].1.clone().into_bytes();
        for (at, x) in flips {
            let k = at.index(bytes.len());
            bytes[k] ^= x;
        }
        exercise_bytes(&bytes);
    }

    #[test]
    fn truncation_never_panics(i in config_index(), at in any::<prop::sample::Index>()) {
        let bytes = corpus()[i].1.as_bytes();
        exercise_bytes(&bytes[..at.index(bytes.len() + 1)]);
    }

    #[test]
    fn key_value_swaps_and_line_shuffles_never_panic(i in config_index(), swaps in prop::collection::vec(any::<prop::sample::Index>(), 1..4), moves in prop::collection::vec((any::<prop::sample::Index>(), any::<prop::sample::Index>()), 0..3)) {
        let mut lines: Vec<String> = corpus()[i].1.lines().map(str::to_string).collect();
        for s in swaps {
            let k = s.index(lines.len());
            if let Some((key, value)) = lines[k].split_once('=') {
                lines[k] = format!("{} = {}", value.trim(), key.trim());
            }
        }
        for (from, to) in moves {
            let line = lines.remove(from.index(lines.len()));
            let to = to.index(lines.len() + 1);
            lines.insert(to, line);
        }
        exercise_text(&lines.join("\n"));
    }

    #[test]
    fn random_values_at_random_keys_never_panic(i in config_index(), sets in prop::collection::vec((override_key(), toml_value()), 1..4)) {
        let (path, text) = &corpus()[i];
        let overrides: Vec<String> = sets.iter().map(|(k, v)| format!("{k}={v}")).collect();
        // Through the table, as `--set` does …
        let mut table: toml::Table = parse_toml_str(text, path).expect("corpus files are valid");
        let mut applied = 0;
        for o in &overrides {
            if apply_override(&mut table, o).is_ok() {
                applied += 1;
            }
        }
        if let Ok(effective) = toml::to_string(&table) {
            exercise_text(&effective);
        }
        let _ = applied;
        // … and through the loader itself.
        match load_run_config(path, &overrides) {
            Ok(loaded) => assert!(!loaded.text.is_empty()),
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
}

#[test]
fn the_corpus_is_valid() {
    assert!(corpus().len() >= 3);
    for (path, _) in corpus() {
        load_run_config(path, &[]).unwrap_or_else(|e| panic!("{e}"));
    }
}
