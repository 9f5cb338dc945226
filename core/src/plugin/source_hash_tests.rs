//! Unit tests of `source_hash.rs` (kept apart so that the build script and
//! `tests/plugin_refusal.rs` can include that file as it is).

use super::source_hash::*;
use std::path::Path;

fn files(entries: &[(&str, &str)]) -> Vec<(String, Vec<u8>)> {
    entries.iter().map(|(p, c)| (p.to_string(), c.as_bytes().to_vec())).collect()
}

const FRAME: &str = "pub struct ContactPlan {\n    pub stance: bool,\n}\n";

#[test]
fn the_record_carries_the_hash_of_the_sources_it_was_built_from() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sources = collect(dir).unwrap();
    assert!(sources.iter().any(|(p, _)| p == "src/control/frame.rs"), "{:?}", sources.iter().map(|f| &f.0));
    assert!(sources.iter().any(|(p, _)| p == "src/plugin/source_hash.rs"));
    assert!(sources.iter().any(|(p, _)| p == "Cargo.toml"));
    assert!(sources.windows(2).all(|w| w[0].0 < w[1].0), "sorted by path");
    let expected = u64::from_str_radix(env!("STRIDE_SOURCE_HASH"), 16).unwrap();
    assert_eq!(hash(&sources), expected, "the build script hashed other sources than these");
    assert_eq!(crate::plugin::CompatRecord::current().source_hash, expected);
}

#[test]
fn a_field_added_to_a_boundary_type_changes_the_hash() {
    let before = files(&[("src/control/frame.rs", FRAME), ("src/robot.rs", "pub struct Robot;\n")]);
    let after = files(&[
        ("src/control/frame.rs", "pub struct ContactPlan {\n    pub stance: bool,\n    pub extra: f64,\n}\n"),
        ("src/robot.rs", "pub struct Robot;\n"),
    ]);
    assert_ne!(hash(&before), hash(&after));
}

#[test]
fn a_comment_changes_the_hash_too() {
    let before = files(&[("src/control/frame.rs", FRAME)]);
    let after = files(&[("src/control/frame.rs", &format!("// note\n{FRAME}"))]);
    assert_ne!(hash(&before), hash(&after));
}

#[test]
fn moving_bytes_between_files_or_renaming_a_file_changes_the_hash() {
    let a = files(&[("src/a.rs", "ab"), ("src/b.rs", "c")]);
    let b = files(&[("src/a.rs", "a"), ("src/b.rs", "bc")]);
    let c = files(&[("src/a.rs", "ab"), ("src/d.rs", "c")]);
    assert_ne!(hash(&a), hash(&b));
    assert_ne!(hash(&a), hash(&c));
}

#[test]
fn crlf_line_endings_hash_like_lf() {
    let lf = files(&[("src/control/frame.rs", FRAME)]);
    let crlf = files(&[("src/control/frame.rs", &FRAME.replace('\n', "\r\n"))]);
    assert_eq!(hash(&lf), hash(&crlf));
    // A lone CR is content, not a line ending.
    let cr = files(&[("src/control/frame.rs", &FRAME.replace('\n', "\r"))]);
    assert_ne!(hash(&lf), hash(&cr));
}

#[test]
fn fnv1a_matches_the_reference_vectors() {
    // From the FNV reference test suite (64-bit FNV-1a).
    let of = |s: &str| fnv1a(FNV1A_OFFSET, s.as_bytes());
    assert_eq!(of(""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(of("a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(of("foobar"), 0x8594_4171_f739_67e8);
}
