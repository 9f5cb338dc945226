//! The example third-party plug-in (`examples/third_party_plugin`, not a
//! workspace member) builds with cargo against stride-core, is found through
//! `STRIDE_PLUGIN_PATH`, is listed by `stride plugins`, and a config using
//! it passes `stride check`.
//!
//! The build shares the workspace's target directory and a copy of its
//! `Cargo.lock`, so stride-core and its dependencies are reused, not rebuilt.

mod common;

use common::*;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Builds the example once per test binary and copies its library into a
/// directory of its own (removing it from the shared profile directory, so
/// that only `STRIDE_PLUGIN_PATH` can find it).
fn plugin_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let example = root().join("examples/third_party_plugin");
        std::fs::copy(root().join("Cargo.lock"), example.join("Cargo.lock")).expect("copy the workspace's Cargo.lock");
        let target = target_dir();
        let (out, took) = cargo_build(&example, &target);
        assert!(out.status.success(), "building examples/third_party_plugin failed:\n{}", text(&out.stderr));
        let compiled = text(&out.stderr).lines().filter(|l| l.trim_start().starts_with("Compiling")).count();
        eprintln!("examples/third_party_plugin built in {:.1} s ({compiled} crates compiled)", took.as_secs_f64());
        let built = built_library(&target, "posture_hold");
        let dir = scratch_dir("third_party_plugin");
        let copy = dir.join(built.file_name().unwrap());
        std::fs::copy(&built, &copy).unwrap();
        let uplifted = profile_dir().join(built.file_name().unwrap());
        let _ = std::fs::remove_file(uplifted);
        dir
    })
}

#[test]
fn the_build_reuses_the_workspace_dependencies() {
    // Only the example crate itself (and nothing of stride-core's tree) may
    // need compiling: a second build is a no-op.
    plugin_dir();
    let (out, took) = cargo_build(&root().join("examples/third_party_plugin"), &target_dir());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    assert!(!stderr.contains("Compiling"), "a second build recompiled something:\n{stderr}");
    eprintln!("rebuild (no-op) took {:.1} s", took.as_secs_f64());
}

#[test]
fn its_unit_tests_pass() {
    plugin_dir();
    let example = root().join("examples/third_party_plugin");
    let mut cmd = cargo_command(&example, &target_dir(), "test");
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "cargo test in examples/third_party_plugin failed:\n{}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    assert!(text(&out.stdout).contains("test result: ok. 6 passed"), "{}", text(&out.stdout));
}

#[test]
fn stride_plugins_lists_it_from_stride_plugin_path() {
    let dir = plugin_dir();
    let out = stride().arg("plugins").env("STRIDE_PLUGIN_PATH", dir).output().unwrap();
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let line = stdout
        .lines()
        .find(|l| l.starts_with("posture_hold "))
        .unwrap_or_else(|| panic!("posture_hold not listed:\n{stdout}"));
    assert!(line.contains(&dir.display().to_string()), "listed from elsewhere: {line}");
    assert!(
        stdout.lines().any(|l| l.trim_start().starts_with("stage posture_hold") && l.contains("kind joint_controller")),
        "{stdout}"
    );
    assert!(!stdout.contains("refused"), "{stdout}");

    // Without the variable it is nowhere on the search path.
    let out = stride().arg("plugins").output().unwrap();
    assert!(!text(&out.stdout).contains("posture_hold"), "found without STRIDE_PLUGIN_PATH:\n{}", text(&out.stdout));
}

#[test]
fn a_config_using_it_passes_check() {
    let dir = plugin_dir();
    let config = "tests/data/third_party_plugin.toml";
    let out = stride().args(["check", config]).env("STRIDE_PLUGIN_PATH", dir).output().unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("ok (point_foot, 1 stages)"), "{}", text(&out.stdout));

    // Its parameter errors are located like the framework's own.
    let out = stride()
        .args(["check", config, "--set", "stages[0].params.kp=[1.0, 2.0]"])
        .env("STRIDE_PLUGIN_PATH", dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("key `stages[0].params.kp`") && stderr.contains("got 2"), "{stderr}");
    let out = stride()
        .args(["check", config, "--set", "stages[0].params.ramp=1.0"])
        .env("STRIDE_PLUGIN_PATH", dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("did you mean `ramp_s`"), "{}", text(&out.stderr));

    // Without the search path the plug-in is unknown, and the error says where the loader looked.
    let out = stride().args(["check", config]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("unknown stage plug-in 'posture_hold'") && stderr.contains("looked in"), "{stderr}");
}
