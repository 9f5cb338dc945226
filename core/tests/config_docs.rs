//! `docs/config.md` documents exactly the keys of the run-config schema
//! (`stride_core::config::run::SCHEMA`), with the same types and defaults:
//! the table between `<!-- schema:begin -->` and `<!-- schema:end -->` is
//! parsed and compared with the schema, so the two cannot drift apart.

use std::collections::BTreeMap;
use std::path::Path;
use stride_core::config::run::SCHEMA;

/// The cells of a Markdown table row: split on `|` not escaped as `\|`,
/// then unescaped, trimmed, and stripped of one pair of enclosing backticks.
fn cells(row: &str) -> Vec<String> {
    let row = row.trim().trim_start_matches('|');
    let row = row.strip_suffix('|').unwrap_or(row);
    let mut cells = vec![String::new()];
    let mut chars = row.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                cells.last_mut().unwrap().push('|');
                chars.next();
            }
            '|' => cells.push(String::new()),
            c => cells.last_mut().unwrap().push(c),
        }
    }
    cells
        .into_iter()
        .map(|c| {
            let c = c.trim();
            c.strip_prefix('`').and_then(|c| c.strip_suffix('`')).filter(|c| !c.contains('`')).unwrap_or(c).to_string()
        })
        .collect()
}

struct Documented {
    ty: String,
    default: String,
    meaning: String,
}

fn documented() -> BTreeMap<String, Documented> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/config.md");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let begin = text.find("<!-- schema:begin -->").expect("docs/config.md has <!-- schema:begin -->");
    let end = text.find("<!-- schema:end -->").expect("docs/config.md has <!-- schema:end -->");
    let mut rows = text[begin..end].lines().skip(1).filter(|l| l.trim_start().starts_with('|'));
    let header = cells(rows.next().expect("a header row"));
    assert_eq!(header, ["key", "type", "default", "meaning"], "the table's columns");
    let rule = rows.next().expect("a |---| row");
    assert!(rule.chars().all(|c| "|-: ".contains(c)), "second row is the rule: {rule}");
    let mut keys = BTreeMap::new();
    for row in rows {
        let c = cells(row);
        assert_eq!(c.len(), 4, "a row with {} cells (escape `|` as `\\|`): {row}", c.len());
        let [key, ty, default, meaning] = <[String; 4]>::try_from(c).unwrap();
        let previous = keys.insert(key.clone(), Documented { ty, default, meaning });
        assert!(previous.is_none(), "`{key}` documented twice");
    }
    keys
}

#[test]
fn docs_list_exactly_the_schema_keys() {
    let docs = documented();
    let schema: Vec<&str> = SCHEMA.iter().map(|k| k.key).collect();
    let missing: Vec<&&str> = schema.iter().filter(|k| !docs.contains_key(**k)).collect();
    let extra: Vec<&String> = docs.keys().filter(|k| !schema.contains(&k.as_str())).collect();
    assert!(
        missing.is_empty() && extra.is_empty(),
        "docs/config.md out of date: missing {missing:?}, not in SCHEMA {extra:?}"
    );
}

#[test]
fn docs_give_the_schema_types_and_defaults() {
    let docs = documented();
    let mut wrong = Vec::new();
    for k in SCHEMA {
        let Some(d) = docs.get(k.key) else { continue };
        if d.ty != k.ty {
            wrong.push(format!("`{}`: type `{}` in the docs, `{}` in SCHEMA", k.key, d.ty, k.ty));
        }
        if d.default != k.default {
            wrong.push(format!("`{}`: default `{}` in the docs, `{}` in SCHEMA", k.key, d.default, k.default));
        }
        if d.meaning.trim().is_empty() {
            wrong.push(format!("`{}`: no meaning given", k.key));
        }
    }
    assert!(wrong.is_empty(), "docs/config.md disagrees with SCHEMA:\n{}", wrong.join("\n"));
}

#[test]
fn cells_split_on_unescaped_bars_only() {
    assert_eq!(cells(r#"| `a.b` | `"x" \| "y"` | `[]` | m |"#), ["a.b", r#""x" | "y""#, "[]", "m"]);
}

/// The schema documents every key the config structs accept: a config that
/// sets every documented key (array-of-tables keys in at least one element) loads.
#[test]
fn every_documented_key_is_accepted() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus/every_key.toml");
    let text = std::fs::read_to_string(&corpus).unwrap();
    stride_core::config::load_run_config(&corpus, &[]).unwrap_or_else(|e| panic!("{e}"));
    let table = toml::Value::Table(text.parse().unwrap());
    for k in SCHEMA {
        let path: Vec<&str> = k.key.split('.').collect();
        assert!(sets(&table, &path), "tests/fuzz_corpus/every_key.toml does not set `{}`", k.key);
    }
}

/// Whether `value` has the dotted `path`; a segment `name[]` is an array of tables, any of whose
/// elements may have the rest.
fn sets(value: &toml::Value, path: &[&str]) -> bool {
    let Some((seg, rest)) = path.split_first() else { return true };
    match seg.strip_suffix("[]") {
        Some(name) => {
            value.get(name).and_then(|v| v.as_array()).is_some_and(|items| items.iter().any(|item| sets(item, rest)))
        }
        None => value.get(*seg).is_some_and(|v| sets(v, rest)),
    }
}
