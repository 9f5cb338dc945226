//! Reading a TOML file into a typed struct, with errors a person can act on:
//! `robots/x/robot.toml:12:1: key `joints.left_knee.kpp`: unknown field `kpp`,
//! expected one of `torque_limit`, `velocity_limit`, `kp`, `kd` (did you mean `kp`?)`.

use serde::de::DeserializeOwned;
use std::fmt;
use std::path::{Path, PathBuf};

/// A configuration error located in its file.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub file: PathBuf,
    /// 1-based line and column of the offending text (0 when unknown, e.g. a missing key).
    pub line: usize,
    pub column: usize,
    /// Dotted path of the key (`stages.balance.mu`), empty for the whole file.
    pub key: String,
    pub message: String,
    /// The nearest valid key when the key looks like a typo.
    pub suggestion: Option<String>,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if self.line > 0 {
            write!(f, ":{}:{}", self.line, self.column)?;
        }
        if !self.key.is_empty() {
            write!(f, ": key `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)?;
        if let Some(s) = &self.suggestion {
            write!(f, " (did you mean `{s}`?)")?;
        }
        Ok(())
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    /// An error about `key` in `file` that has no position of its own (found
    /// by a cross-check after parsing).
    pub fn at_key(file: &Path, key: impl Into<String>, message: impl Into<String>) -> Self {
        ConfigError {
            file: file.to_path_buf(),
            line: 0,
            column: 0,
            key: key.into(),
            message: message.into(),
            suggestion: None,
        }
    }

    /// Locates `key` in the file's text (best effort) so cross-check errors
    /// also point at a line.
    pub fn located(self, text: &str) -> Self {
        self.located_in(text, 0..text.len())
    }

    /// Like [`located_in`](Self::located_in); when the key is not written
    /// in `span` (a missing key), points at the start of `span` instead.
    pub fn located_in_or_at_start(self, text: &str, span: std::ops::Range<usize>) -> Self {
        let start = span.start;
        let mut e = self.located_in(text, span);
        if e.line == 0 && start < text.len() {
            (e.line, e.column) = line_column(text, start);
        }
        e
    }

    /// Like [`located`](Self::located), searching only the byte range `span`
    /// (a table of the file); also adds a typo suggestion from the message.
    pub fn located_in(mut self, text: &str, span: std::ops::Range<usize>) -> Self {
        if self.line == 0 {
            let start = span.start.min(text.len());
            let end = span.end.clamp(start, text.len());
            if let Some(offset) = find_key(&text[start..end], &self.key) {
                (self.line, self.column) = line_column(text, start + offset);
            }
        }
        if self.suggestion.is_none() {
            self.suggestion = typo_suggestion(&self.message);
        }
        self
    }
}

/// Reads `path` and deserialises it as `T`.
pub fn load_toml_file<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::at_key(path, "", format!("cannot read: {e}")))?;
    parse_toml_str(&text, path)
}

/// Deserialises TOML `text` (from `path`, for messages) as `T`.
pub fn parse_toml_str<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, ConfigError> {
    let de = toml::de::Deserializer::parse(text).map_err(|e| from_toml(&e, text, path, String::new()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        // `toml::Spanned` shows up in the path as a private field: drop it.
        let key = e.path().to_string().replace(".$__serde_spanned_private_value", "");
        let key = if key == "." { String::new() } else { key };
        from_toml(e.inner(), text, path, key)
    })
}

fn from_toml(e: &toml::de::Error, text: &str, path: &Path, key: String) -> ConfigError {
    let (line, column) = e.span().map(|s| line_column(text, s.start)).unwrap_or((0, 0));
    let message = e.message().trim().to_string();
    let suggestion = typo_suggestion(&message);
    ConfigError { file: path.to_path_buf(), line, column, key, message, suggestion }
}

/// 1-based (line, column) of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// For serde's "unknown field `x`, expected one of `a`, `b`" (or "unknown
/// variant"), the expected name closest to `x`, if it is close enough.
fn typo_suggestion(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `").or_else(|| message.strip_prefix("unknown variant `"))?;
    let (got, rest) = rest.split_once('`')?;
    let candidates = rest.split('`').skip(1).step_by(2);
    candidates
        .map(|c| (strsim::damerau_levenshtein(got, c), c))
        .filter(|(d, c)| *d <= 2.max(c.len() / 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c.to_string())
}

/// Byte offset of the last segment of a dotted key in TOML text: a `name =`
/// assignment (also inside an inline table) or a `[table.name]` header, never
/// in a comment (best effort, for cross-checks).
fn find_key(text: &str, key: &str) -> Option<usize> {
    let last = key.rsplit('.').next().filter(|s| !s.is_empty())?;
    let is_key_char = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let code = without_comment(line);
        let trimmed = code.trim_start();
        let indent = code.len() - trimmed.len();
        let is_header = trimmed.starts_with('[')
            && trimmed.trim_end().trim_end_matches(']').rsplit(['.', '[']).next() == Some(last);
        if is_header {
            return Some(offset + indent);
        }
        // `last` as a whole key name followed by `=`.
        let assignment = code.match_indices(last).find(|&(pos, _)| {
            let before_ok = !code[..pos].ends_with(is_key_char);
            let after = &code[pos + last.len()..];
            before_ok && after.trim_start().starts_with('=') && !after.starts_with(is_key_char)
        });
        if let Some((pos, _)) = assignment {
            return Some(offset + pos);
        }
        offset += line.len();
    }
    None
}

/// `line` up to its comment: the first `#` outside a quoted string.
fn without_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for (i, c) in line.char_indices() {
        match quote {
            Some('"') if escaped => escaped = false,
            Some('"') if c == '\\' => escaped = true,
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' => return &line[..i],
            None => {}
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Gains {
        kp: f64,
        kd: f64,
    }

    #[derive(Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct File {
        name: String,
        gains: Gains,
    }

    fn err(text: &str) -> ConfigError {
        parse_toml_str::<File>(text, Path::new("x.toml")).unwrap_err()
    }

    #[test]
    fn unknown_key_names_line_key_and_suggestion() {
        let e = err("name = \"a\"\n[gains]\nkp = 1.0\nkpp = 2.0\n");
        assert_eq!((e.line, e.key.as_str(), e.suggestion.as_deref()), (4, "gains.kpp", Some("kp")));
        let e = err("name = \"a\"\n[gains]\nkp = 1.0\nkdd = 2.0\n");
        assert_eq!(e.suggestion.as_deref(), Some("kd"));
        assert!(e.to_string().starts_with("x.toml:4:1: key `gains.kdd`: unknown field `kdd`"), "{e}");
    }

    #[test]
    fn wrong_type_names_the_key_and_expectation() {
        let e = err("name = \"a\"\n[gains]\nkp = \"high\"\nkd = 2.0\n");
        assert_eq!((e.line, e.key.as_str()), (3, "gains.kp"));
        assert!(e.message.contains("expected f64") || e.message.contains("invalid type"), "{}", e.message);
    }

    #[test]
    fn keys_are_found_as_whole_names_outside_comments() {
        let text = "# kp = 5 would be too stiff\n[gains]\nakp = 1.0 # kp = 3 here too\nkp = 2.0\n";
        let e = ConfigError::at_key(Path::new("x.toml"), "gains.kp", "too stiff").located(text);
        assert_eq!((e.line, e.column), (4, 1), "{e}");
        let e = ConfigError::at_key(Path::new("x.toml"), "push.at_s", "late").located("push = [{ at_s = 9.0 }]\n");
        assert_eq!((e.line, e.column), (1, 11), "{e}");
        let e = ConfigError::at_key(Path::new("x.toml"), "gains", "x").located("name = \"a # b\"\n[gains]\n");
        assert_eq!(e.line, 2, "{e}");
        assert_eq!(without_comment("s = \"a#b\" # c"), "s = \"a#b\" ");
    }

    #[test]
    fn syntax_error_has_position() {
        let e = err("name = \"a\"\n[gains\n");
        assert_eq!(e.line, 2);
    }

    #[test]
    fn spanned_wrapper_is_not_part_of_the_key() {
        #[derive(Deserialize, Debug)]
        #[allow(dead_code)]
        struct Stage {
            kind: String,
        }
        #[derive(Deserialize, Debug)]
        #[allow(dead_code)]
        struct Stages {
            stages: Vec<toml::Spanned<Stage>>,
        }
        let e = parse_toml_str::<Stages>("[[stages]]\nkind = 1\n", Path::new("x.toml")).unwrap_err();
        assert_eq!(e.key, "stages[0].kind", "{e}");
    }

    #[test]
    fn missing_key_is_named() {
        let e = err("name = \"a\"\n[gains]\nkp = 1.0\n");
        assert!(e.message.contains("missing field `kd`"), "{}", e.message);
    }
}
