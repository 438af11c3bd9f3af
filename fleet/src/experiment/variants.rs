//! The four variants of the tracking experiment, and how each is made from the scenario's text
//! (its agent's `controller` and `guidance` keys set, nothing else touched).

use super::*;

/// One run of the comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Variant {
    /// Directory name, e.g. `pi_pure_pursuit`.
    pub name: &'static str,
    /// Run id suffix, short (run ids have at most 32 characters).
    pub id_suffix: &'static str,
    /// Speed controller.
    pub controller: ControllerKind,
    /// Guidance law.
    pub guidance: GuidanceKind,
}

impl Variant {
    /// `pi + pure pursuit`, as tables and legends name it.
    pub fn label(&self) -> String {
        format!(
            "{} + {}",
            controller_name(self.controller),
            guidance_name(self.guidance).replace('_', " ")
        )
    }
}

/// The four runs, in the order of the table.
pub const VARIANTS: [Variant; 4] = [
    Variant {
        name: "pi_pure_pursuit",
        id_suffix: "pi-pp",
        controller: ControllerKind::Pi,
        guidance: GuidanceKind::PurePursuit,
    },
    Variant {
        name: "fuzzy_pure_pursuit",
        id_suffix: "fz-pp",
        controller: ControllerKind::Fuzzy,
        guidance: GuidanceKind::PurePursuit,
    },
    Variant {
        name: "pi_los",
        id_suffix: "pi-los",
        controller: ControllerKind::Pi,
        guidance: GuidanceKind::Los,
    },
    Variant {
        name: "fuzzy_los",
        id_suffix: "fz-los",
        controller: ControllerKind::Fuzzy,
        guidance: GuidanceKind::Los,
    },
];

/// The scenario-file value of a controller.
pub fn controller_name(c: ControllerKind) -> &'static str {
    match c {
        ControllerKind::Pi => "pi",
        ControllerKind::Fuzzy => "fuzzy",
    }
}

/// The scenario-file value of a guidance law.
pub fn guidance_name(g: GuidanceKind) -> &'static str {
    match g {
        GuidanceKind::PurePursuit => "pure_pursuit",
        GuidanceKind::Los => "los",
    }
}

/// Why a scenario's text could not be edited into a variant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VariantEditError {
    /// The experiment drives one car; the text has this many `[[agent]]` tables.
    AgentCount(usize),
}

impl std::fmt::Display for VariantEditError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::AgentCount(n) => write!(
                f,
                "the experiment needs exactly one [[agent]] table, found {n}"
            ),
        }
    }
}

impl std::error::Error for VariantEditError {}

/// The text before a `#` comment that is not inside a string (TOML basic or literal strings on
/// one line).
pub(super) fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '#') => return &line[..i],
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            _ => {}
        }
    }
    line
}

/// Whether a line is a table header (`[x]`, `[[x]]`, `[a.b]`), not the continuation of a
/// multi-line array (`[0, 1],`, `[[12.0, 5.0], ...]`).
pub(super) fn is_header(line: &str) -> bool {
    let t = strip_comment(line).trim();
    let inner = t.trim_start_matches('[').trim_end_matches(']');
    t.starts_with('[')
        && t.ends_with(']')
        && inner
            .trim()
            .starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && inner
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | ' ' | '"'))
}

/// `text` with `key = value` set in its only `[[agent]]` table: an existing `key = ...` line of
/// that table is replaced (its comment kept), otherwise the line is added after the header.
/// `value` is TOML (e.g. `"\"fuzzy\""`).
pub fn set_agent_key(text: &str, key: &str, value: &str) -> Result<String, VariantEditError> {
    let lines: Vec<&str> = text.lines().collect();
    let headers: Vec<usize> = (0..lines.len()).filter(|&i| is_header(lines[i])).collect();
    let agents: Vec<usize> = headers
        .iter()
        .copied()
        .filter(|&i| strip_comment(lines[i]).trim() == "[[agent]]")
        .collect();
    let [start] = agents[..] else {
        return Err(VariantEditError::AgentCount(agents.len()));
    };
    let end = headers
        .iter()
        .copied()
        .find(|&i| i > start)
        .unwrap_or(lines.len());
    let is_key = |line: &str| {
        let code = strip_comment(line);
        code.split_once('=').is_some_and(|(k, _)| k.trim() == key)
    };
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    match (start + 1..end).find(|&i| is_key(lines[i])) {
        Some(i) => {
            let comment = &lines[i][strip_comment(lines[i]).len()..];
            out[i] = if comment.is_empty() {
                format!("{key} = {value}")
            } else {
                format!("{key} = {value}  {comment}")
            };
        }
        None => out.insert(start + 1, format!("{key} = {value}")),
    }
    let mut s = out.join("\n");
    if text.ends_with('\n') {
        s.push('\n');
    }
    Ok(s)
}

/// The base scenario's text with the variant's `controller` and `guidance`.
pub fn variant_text(base: &str, v: &Variant) -> Result<String, VariantEditError> {
    let text = set_agent_key(
        base,
        "controller",
        &format!("\"{}\"", controller_name(v.controller)),
    )?;
    set_agent_key(
        &text,
        "guidance",
        &format!("\"{}\"", guidance_name(v.guidance)),
    )
}
