//! The loader refuses a library whose compatibility record differs from the
//! host's, printing both records (never a warning followed by a crash), and
//! an unknown plug-in name is an error that lists where the loader looked.

mod common;

use common::*;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Builds `tests/data/mismatched_plugin` (no dependencies: a second or so)
/// into a target directory of its own, and copies its library into a
/// directory of its own.
fn mismatched_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let target = target_dir().join("stride-tests-mismatched");
        let (out, _) = cargo_build(&root().join("tests/data/mismatched_plugin"), &target);
        assert!(out.status.success(), "building tests/data/mismatched_plugin failed:\n{}", text(&out.stderr));
        let built = built_library(&target, "mismatched_plugin");
        let dir = scratch_dir("mismatched_plugin");
        std::fs::copy(&built, dir.join(built.file_name().unwrap())).unwrap();
        dir
    })
}

/// The host's own record, as `stride plugins` prints it for a workspace plug-in.
fn host_record() -> String {
    let out = stride().arg("plugins").output().unwrap();
    let stdout = text(&out.stdout);
    let line = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("built with "))
        .unwrap_or_else(|| panic!("no workspace plug-in listed:\n{stdout}"));
    line.trim_start().trim_start_matches("built with ").to_string()
}

const PLUGIN_RECORD: &str = "abi 999 · stride-core 0.0.0-mismatched · rustc 0.0.0 (mismatched 1970-01-01) · layout 0123456789abcdef · features [from-another-world]";

#[test]
fn stride_plugins_prints_the_refusal_with_both_records() {
    let dir = mismatched_dir();
    let host = host_record();
    let out = stride().arg("plugins").env("STRIDE_PLUGIN_PATH", dir).output().unwrap();
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(stdout.contains("refused: refusing plug-in") && stdout.contains("libmismatched_plugin"), "{stdout}");
    assert!(stdout.contains(&format!("plug-in: {PLUGIN_RECORD}")), "plug-in record missing:\n{stdout}");
    assert!(stdout.contains(&format!("host:    {host}")), "host record missing:\n{stdout}");
    // The workspace plug-ins are still listed: one bad library refuses only itself.
    assert!(stdout.lines().any(|l| l.starts_with("joint_pd ")), "{stdout}");
}

#[test]
fn stride_check_of_a_config_naming_its_stage_fails_with_both_records() {
    let dir = mismatched_dir();
    let host = host_record();
    let out =
        stride().args(["check", "tests/data/mismatched_plugin.toml"]).env("STRIDE_PLUGIN_PATH", dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    assert!(stderr.starts_with("error: tests/data/mismatched_plugin.toml:8:"), "{stderr}");
    assert!(stderr.contains("unknown stage plug-in 'mismatched_stage'"), "{stderr}");
    assert!(
        stderr.contains("libmismatched_plugin") && stderr.contains("built against another stride-core"),
        "{stderr}"
    );
    assert!(stderr.contains(&format!("plug-in: {PLUGIN_RECORD}")), "plug-in record missing:\n{stderr}");
    assert!(stderr.contains(&format!("host:    {host}")), "host record missing:\n{stderr}");
}

#[test]
fn an_unknown_plugin_name_lists_where_the_loader_looked() {
    let out = stride()
        .args(["check", "tests/data/unknown_plugin_search_path.toml"])
        .env("STRIDE_PLUGIN_PATH", "/nonexistent/stride-a:/nonexistent/stride-b")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("unknown stage plug-in 'no_such_plugin'"), "{stderr}");
    assert!(stderr.contains("key `stages[0].plugin`"), "{stderr}");
    assert!(stderr.contains("known: ") && stderr.contains("joint_pd"), "known plug-ins are listed: {stderr}");
    let looked = stderr.split("looked in:").nth(1).unwrap_or_else(|| panic!("no `looked in:` in {stderr}"));
    // In search order: the config's directory, STRIDE_PLUGIN_PATH, the binary's directory.
    let order = [
        "tests/data/no_plugins_here",
        "/nonexistent/stride-a",
        "/nonexistent/stride-b",
        &profile_dir().display().to_string(),
    ]
    .map(|d| looked.find(d).unwrap_or_else(|| panic!("`{d}` not listed in: {looked}")));
    assert!(order.windows(2).all(|w| w[0] < w[1]), "not in search order: {looked}");
}
