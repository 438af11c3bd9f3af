//! The one error type of scenario loading, and how a byte span becomes a line, a column and a
//! field path.
//!
//! Every failure (unreadable file, TOML syntax, unknown key, wrong type, unknown name, failed
//! validation) is a [`ScenarioError`] that says where it is. Errors raised by the TOML
//! deserializer only carry a byte span and a message; [`from_toml`] recovers the field path by
//! looking the span up in the document's spanned tree (`toml::de::DeTable`).

use std::ops::Range;

use toml::de::{DeTable, DeValue};

/// A scenario that could not be loaded, with its location.
///
/// Displayed as `<origin>:<line>:<column>: <field>: <message>`, the format compilers use, so
/// editors can jump to it. `line` and `column` count from 1; the column counts characters, not
/// bytes. `field` is the path of the offending key, e.g. `agent[id=2].vehicle.max_speed`,
/// `obstacle[3].radius`, `world.bounds[1]` (array indexes count from 0 in file order; agents are
/// named by their id once it is known). Errors with no place in the text (an unreadable file, a
/// missing required top-level key) point at line 1, column 1; one about the file itself (field
/// `file`: missing, a directory, unreadable) is displayed `<origin>: <message>`, since there is
/// no text to point into.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", self.located())]
pub struct ScenarioError {
    /// Where the text came from: a file path, or `builtin:<name>`, or what the caller passed to
    /// [`crate::load_str`].
    pub origin: String,
    /// Line of the offending text, from 1.
    pub line: usize,
    /// Column of the offending text, from 1, in characters.
    pub column: usize,
    /// Path of the offending key, e.g. `agent[id=2].start.x`.
    pub field: String,
    /// What is wrong, for a human.
    pub message: String,
}

/// The `field` of an error about the file itself rather than its text.
pub(crate) const FILE_FIELD: &str = "file";

impl ScenarioError {
    /// The displayed form (the type's doc).
    fn located(&self) -> String {
        let Self {
            origin,
            line,
            column,
            field,
            message,
        } = self;
        if field == FILE_FIELD {
            format!("{origin}: {message}")
        } else {
            format!("{origin}:{line}:{column}: {field}: {message}")
        }
    }
}

/// The text being loaded and its name: turns spans into located errors.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Source<'a> {
    pub origin: &'a str,
    pub text: &'a str,
}

impl Source<'_> {
    /// A located error at the start of `span`.
    pub fn error(
        &self,
        span: Range<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> ScenarioError {
        let (line, column) = line_column(self.text, span.start);
        ScenarioError {
            origin: self.origin.to_string(),
            line,
            column,
            field: field.into(),
            message: message.into(),
        }
    }
}

/// 1-based line and column (in characters) of a byte offset; offsets past the end or inside a
/// character are clamped to the nearest valid position before them.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// Converts an error of the TOML parser or deserializer into a located [`ScenarioError`].
pub(crate) fn from_toml(src: Source<'_>, err: &toml::de::Error) -> ScenarioError {
    let span = err.span().unwrap_or(0..0);
    let message = err.message().trim().to_string();
    match DeTable::parse(src.text) {
        // The text parses, so this came from deserializing it into the schema.
        Ok(root) => {
            let missing = missing_field(&message);
            let path = if missing.is_some() {
                find_path(root.get_ref(), &span, true)
            } else {
                find_path(root.get_ref(), &span, false)
            };
            let path = path.unwrap_or_default();
            match missing {
                Some(key) => src.error(
                    span,
                    join(&path, key),
                    format!("missing required key `{key}`"),
                ),
                None => src.error(span, path, message),
            }
        }
        // A syntax error: the tree is not available; name the key of the offending line.
        Err(_) => src.error(span.clone(), syntax_field(src.text, span.start), message),
    }
}

/// The key named by serde's "missing field `x`" message.
fn missing_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("missing field `")?;
    rest.split('`').next()
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

fn contains(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end
}

/// The best match so far: the smallest span that contains the error's span.
struct Best {
    len: usize,
    path: String,
}

fn offer(best: &mut Option<Best>, node: &Range<usize>, target: &Range<usize>, path: &str) {
    if !contains(node, target) {
        return;
    }
    let len = node.end - node.start;
    // `<=`: on a tie the deeper node, offered later, wins.
    if best.as_ref().is_none_or(|b| len <= b.len) {
        *best = Some(Best {
            len,
            path: path.to_string(),
        });
    }
}

/// The field path of the smallest key or value whose span contains `target`. With
/// `tables_only`, only tables are candidates (a missing key belongs to the table that lacks it).
fn find_path(root: &DeTable<'_>, target: &Range<usize>, tables_only: bool) -> Option<String> {
    let mut best = None;
    visit_table(root, "", target, tables_only, &mut best);
    best.map(|b| b.path)
}

fn visit_table(
    table: &DeTable<'_>,
    prefix: &str,
    target: &Range<usize>,
    tables_only: bool,
    best: &mut Option<Best>,
) {
    for (key, value) in table.iter() {
        let path = join(prefix, key.get_ref());
        if !tables_only {
            offer(best, &key.span(), target, &path);
        }
        visit_value(value, &path, target, tables_only, best);
    }
}

fn visit_value(
    value: &toml::Spanned<DeValue<'_>>,
    path: &str,
    target: &Range<usize>,
    tables_only: bool,
    best: &mut Option<Best>,
) {
    match value.get_ref() {
        DeValue::Table(table) => {
            offer(best, &value.span(), target, path);
            visit_table(table, path, target, tables_only, best);
        }
        DeValue::Array(items) => {
            if !tables_only {
                offer(best, &value.span(), target, path);
            }
            for (i, item) in items.iter().enumerate() {
                let item_path = format!("{path}{}", element_label(path, item, i));
                visit_value(item, &item_path, target, tables_only, best);
            }
        }
        _ => {
            if !tables_only {
                offer(best, &value.span(), target, path);
            }
        }
    }
}

/// `[id=N]` for an agent table whose id is a valid integer, `[i]` otherwise.
fn element_label(path: &str, item: &toml::Spanned<DeValue<'_>>, index: usize) -> String {
    if path == "agent" {
        let id = item
            .get_ref()
            .as_table()
            .and_then(|t| t.iter().find(|(k, _)| k.get_ref() == "id"))
            .and_then(|(_, v)| v.get_ref().as_integer())
            .and_then(|i| i64::from_str_radix(i.as_str(), i.radix()).ok());
        if let Some(id) = id {
            return format!("[id={id}]");
        }
    }
    format!("[{index}]")
}

/// For a syntax error, a best-effort field path: the table header in force at `offset` and the
/// key that starts the offending line (`agent[1].start`); array-of-tables indexes count the
/// headers seen so far, from 0.
fn syntax_field(text: &str, offset: usize) -> String {
    let (line_no, _) = line_column(text, offset);
    let mut header = String::new();
    let mut counts: Vec<(String, usize)> = Vec::new();
    let mut key = String::new();
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim();
        if i + 1 == line_no {
            if !trimmed.starts_with('[') {
                if let Some((k, _)) = trimmed.split_once('=') {
                    key = k.trim().to_string();
                }
            }
            if key.is_empty() && trimmed.starts_with('[') {
                return trimmed
                    .trim_start_matches('[')
                    .split(']')
                    .next()
                    .unwrap_or("")
                    .trim()
                    .to_string();
            }
            break;
        }
        if let Some(rest) = trimmed.strip_prefix("[[") {
            let name = rest.split("]]").next().unwrap_or("").trim().to_string();
            let n = match counts.iter_mut().find(|(k, _)| *k == name) {
                Some((_, n)) => {
                    *n += 1;
                    *n
                }
                None => {
                    counts.push((name.clone(), 0));
                    0
                }
            };
            header = format!("{name}[{n}]");
        } else if let Some(rest) = trimmed.strip_prefix('[') {
            let name = rest.split(']').next().unwrap_or("").trim();
            // A sub-table of the current array element (`[agent.vehicle]`).
            header = match counts
                .iter()
                .find(|(k, _)| name.starts_with(&format!("{k}.")))
            {
                Some((k, n)) => format!("{k}[{n}]{}", &name[k.len()..]),
                None => name.to_string(),
            };
        }
    }
    match (header.is_empty(), key.is_empty()) {
        (_, true) if header.is_empty() => "toml".to_string(),
        (_, true) => header,
        (true, false) => key,
        (false, false) => format!("{header}.{key}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_from_one_in_characters() {
        let text = "ab\nçd = 1\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 3), (2, 1));
        // 'ç' is two bytes; 'd' is the second character.
        assert_eq!(line_column(text, 5), (2, 2));
        assert_eq!(line_column(text, 4), (2, 1));
        assert_eq!(line_column(text, 1000), (3, 1));
    }

    #[test]
    fn syntax_errors_name_the_key_under_its_table_header() {
        let text = "name = \"a\"\n[[agent]]\nid = 1\n[[agent]]\nid = 2\nx = \n";
        assert_eq!(syntax_field(text, text.len() - 1), "agent[1].x");
        let text = "[[agent]]\nid = 1\n[agent.vehicle]\nmax_speed = \n";
        assert_eq!(
            syntax_field(text, text.len() - 1),
            "agent[0].vehicle.max_speed"
        );
    }

    #[test]
    fn display_is_origin_line_column_field_message() {
        let e = ScenarioError {
            origin: "a.toml".into(),
            line: 3,
            column: 7,
            field: "obstacle[0].radius".into(),
            message: "must be positive".into(),
        };
        assert_eq!(
            e.to_string(),
            "a.toml:3:7: obstacle[0].radius: must be positive"
        );
    }
}
