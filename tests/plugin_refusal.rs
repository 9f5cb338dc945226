//! The loader refuses a library whose compatibility record differs from the
//! host's, printing both records (never a warning followed by a crash), and
//! an unknown plug-in name is an error that lists where the loader looked.
//! The record tells apart a plug-in built against a stride-core with one
//! changed field in a type held in a `Vec`, which the sizes alone do not.

mod common;
#[path = "../core/src/plugin/source_hash.rs"]
mod source_hash;

use common::*;
use std::path::{Path, PathBuf};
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

/// An ABI-1 record of another ABI version: the host reads only the fields
/// every version has, so its `source_hash` shows as 0.
const PLUGIN_RECORD: &str = "abi 999 · stride-core 0.0.0-mismatched · rustc 0.0.0 (mismatched 1970-01-01) · layout 0123456789abcdef · sources 0000000000000000 · features [from-another-world]";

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

/// `ContactPlan` (held in `Plan::contacts`, a `Vec`) with one more field, and
/// the one place stride-core builds it.
const DRIFT: [(&str, &str); 2] = [
    (
        "    pub rolling_acceleration: f64,\n}\n",
        "    pub rolling_acceleration: f64,\n    pub touchdown_height: f64,\n}\n",
    ),
    (
        "            rolling_acceleration: 0.0,\n        }",
        "            rolling_acceleration: 0.0,\n            touchdown_height: 0.0,\n        }",
    ),
];

/// Copies `src` to `dst` (`edit` rewriting each file's contents on the way,
/// by path relative to `src`), writing only the files whose contents differ
/// and removing what `src` does not have: unchanged files keep their
/// modification times, so cargo rebuilds nothing for them.
fn sync_tree(src: &Path, dst: &Path, rel: &Path, edit: &dyn Fn(&Path, Vec<u8>) -> Vec<u8>) {
    std::fs::create_dir_all(dst).unwrap();
    let mut kept = std::collections::HashSet::new();
    for entry in std::fs::read_dir(src).unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name();
        let (from, to, rel) = (entry.path(), dst.join(&name), rel.join(&name));
        if entry.file_type().unwrap().is_dir() {
            sync_tree(&from, &to, &rel, edit);
        } else {
            let contents = edit(&rel, std::fs::read(&from).unwrap());
            if std::fs::read(&to).ok().as_ref() != Some(&contents) {
                std::fs::write(&to, &contents).unwrap();
            }
        }
        kept.insert(name);
    }
    for entry in std::fs::read_dir(dst).unwrap() {
        let entry = entry.unwrap();
        if !kept.contains(&entry.file_name()) {
            let path = entry.path();
            if path.is_dir() { std::fs::remove_dir_all(path).unwrap() } else { std::fs::remove_file(path).unwrap() }
        }
    }
}

fn write_if_changed(path: &Path, contents: &[u8]) {
    if std::fs::read(path).ok().as_deref() != Some(contents) {
        std::fs::write(path, contents).unwrap();
    }
}

/// The workspace manifest the copied core inherits from: the workspace's
/// `[workspace.package]` and `[workspace.dependencies]` (without the path
/// dependencies, which are not copied), with the copied core its only member.
fn workspace_manifest() -> String {
    let text = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    let manifest: toml::Table = text.parse().unwrap();
    let workspace = manifest["workspace"].as_table().unwrap();
    let mut dependencies = workspace["dependencies"].as_table().unwrap().clone();
    dependencies.retain(|_, d| d.get("path").is_none());
    let mut out = toml::Table::new();
    out.insert("members".into(), toml::Value::Array(vec!["core".into()]));
    out.insert("resolver".into(), workspace["resolver"].clone());
    out.insert("package".into(), workspace["package"].clone());
    out.insert("dependencies".into(), toml::Value::Table(dependencies));
    let mut root_table = toml::Table::new();
    root_table.insert("workspace".into(), toml::Value::Table(out));
    format!("# Written by tests/plugin_refusal.rs from stride's Cargo.toml.\n{}", toml::to_string(&root_table).unwrap())
}

/// Where the drifted build lives: a copy of `core/` with [`DRIFT`] applied
/// and of `tests/data/drifted_plugin` next to it, built with the workspace's
/// `Cargo.lock` into a target directory of their own. Both are kept across
/// runs (only changed files are rewritten), so stride-core's dependencies
/// are compiled once. Measured: the first run compiles 70 crates in 680 s
/// (two cores shared with other builds, load ~10; the dependencies cannot
/// be taken from the workspace's build, whose features zenoh unifies); a
/// rerun compiles nothing (0.5 s), a change under `core/` rebuilds only the
/// copied core and the plug-in.
fn drift_dir() -> PathBuf {
    target_dir().join("stride-tests-abi-drift")
}

/// Builds `tests/data/drifted_plugin` against the drifted copy of stride-core
/// and copies its library into a directory of its own.
fn drifted_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let src = drift_dir().join("src");
        sync_tree(&root().join("core"), &src.join("core"), Path::new(""), &|rel, contents| {
            if rel != Path::new("src/control/frame.rs") {
                return contents;
            }
            let mut text = String::from_utf8(contents).unwrap();
            for (from, to) in DRIFT {
                assert_eq!(text.matches(from).count(), 1, "core/src/control/frame.rs no longer has `{from}` once");
                text = text.replace(from, to);
            }
            text.into_bytes()
        });
        write_if_changed(&src.join("Cargo.toml"), workspace_manifest().as_bytes());
        let plugin = src.join("drifted_plugin");
        sync_tree(&root().join("tests/data/drifted_plugin"), &plugin, Path::new(""), &|_, contents| contents);
        write_if_changed(&plugin.join("Cargo.lock"), &std::fs::read(root().join("Cargo.lock")).unwrap());
        let target = drift_dir().join("target");
        let (out, took) = cargo_build(&plugin, &target);
        assert!(out.status.success(), "building the drifted plug-in failed:\n{}", text(&out.stderr));
        let compiled = text(&out.stderr).lines().filter(|l| l.trim_start().starts_with("Compiling")).count();
        eprintln!("drifted plug-in built in {:.1} s ({compiled} crates compiled)", took.as_secs_f64());
        let built = built_library(&target, "drifted_plugin");
        let dir = scratch_dir("drifted_plugin");
        std::fs::copy(&built, dir.join(built.file_name().unwrap())).unwrap();
        dir
    })
}

/// The record after `prefix` in `output`: up to the `]` closing its
/// features (`stride check` prints both records on the error's line).
fn record_after<'a>(output: &'a str, prefix: &str) -> &'a str {
    let start = output.find(prefix).unwrap_or_else(|| panic!("no `{prefix}` in:\n{output}")) + prefix.len();
    let len = output[start..].find(']').unwrap_or_else(|| panic!("no end of the record after `{prefix}`:\n{output}"));
    &output[start..=start + len]
}

/// The hash of a stride-core's sources, as the record prints it.
fn sources_of(core: &Path) -> String {
    format!("sources {:016x}", source_hash::hash(&source_hash::collect(core).unwrap()))
}

/// Both records are printed, they differ only in the source hash, and each
/// hash is that of the sources its side was built from.
fn check_drift_records(output: &str) {
    let plugin = record_after(output, "plug-in: ");
    let host = record_after(output, "host:    ");
    assert_eq!(host, host_record(), "{output}");
    let fields = |r: &str| r.split(" · ").map(str::to_string).collect::<Vec<_>>();
    let (plugin_fields, host_fields) = (fields(plugin), fields(host));
    assert_eq!(plugin_fields.len(), host_fields.len(), "{output}");
    let differing: Vec<_> =
        plugin_fields.iter().zip(&host_fields).filter(|(p, h)| p != h).map(|(p, h)| (p.as_str(), h.as_str())).collect();
    let (plugin_sources, host_sources) = (sources_of(&drift_dir().join("src/core")), sources_of(&root().join("core")));
    assert_eq!(differing, [(plugin_sources.as_str(), host_sources.as_str())], "{output}");
}

#[test]
fn stride_plugins_refuses_a_plugin_built_against_a_core_with_a_changed_field() {
    let dir = drifted_dir();
    let out = stride().arg("plugins").env("STRIDE_PLUGIN_PATH", dir).output().unwrap();
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(stdout.contains("refused: refusing plug-in") && stdout.contains("libdrifted_plugin"), "{stdout}");
    assert!(!stdout.lines().any(|l| l.starts_with("drifted_plugin ")), "listed as usable:\n{stdout}");
    check_drift_records(&stdout);
}

#[test]
fn stride_check_refuses_a_plugin_built_against_a_core_with_a_changed_field() {
    let dir = drifted_dir();
    let out =
        stride().args(["check", "tests/data/drifted_plugin.toml"]).env("STRIDE_PLUGIN_PATH", dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("unknown stage plug-in 'drifted_stage'"), "{stderr}");
    assert!(stderr.contains("libdrifted_plugin") && stderr.contains("built against another stride-core"), "{stderr}");
    check_drift_records(&stderr);
}
