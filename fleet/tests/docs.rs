//! The documentation keeps its promises: every relative link in README.md, CONTRIBUTING.md and
//! docs/*.md leads to a file that exists (and to a heading that exists, for a `#anchor`), every
//! scenario example in them loads, every command of the README's cheat sheet names a real
//! subcommand with flags its `--help` lists, `fleet --help` gives each subcommand a one-line
//! summary, and no page but the generated benchmarks carries a commit hash (history belongs to
//! git).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace root: the fleet crate's parent.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the fleet crate lives in the workspace")
        .to_path_buf()
}

/// README.md, CONTRIBUTING.md and every `docs/*.md`, as (path, text).
fn pages() -> Vec<(PathBuf, String)> {
    let root = root();
    let mut paths = vec![root.join("README.md"), root.join("CONTRIBUTING.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ exists")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    paths.extend(docs);
    paths
        .into_iter()
        .map(|p| {
            let text =
                std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (p, text)
        })
        .collect()
}

/// The lines outside fenced code blocks, with their line numbers (from 1).
fn unfenced(text: &str) -> Vec<(usize, &str)> {
    let mut fenced = false;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced {
            out.push((n + 1, line));
        }
    }
    out
}

/// The prose of a page: its lines outside fenced code blocks, inline code spans left out.
fn prose(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in unfenced(text) {
        // A code span runs from a run of backticks to the next run of the same length.
        let mut kept = String::new();
        let mut rest = line;
        while let Some(start) = rest.find('`') {
            kept.push_str(&rest[..start]);
            let ticks = rest[start..].chars().take_while(|&c| c == '`').count();
            let fence = "`".repeat(ticks);
            let after = &rest[start + ticks..];
            match after.find(&fence) {
                Some(end) => rest = &after[end + ticks..],
                None => {
                    rest = after;
                    break;
                }
            }
        }
        kept.push_str(rest);
        out.push((n, kept));
    }
    out
}

/// Every `[text](target)` and `![alt](target)` target of a page's prose, with its line number.
fn links(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in prose(text) {
        let mut rest = line.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            out.push((n, after[..end].trim().to_string()));
            rest = &after[end + 1..];
        }
    }
    out
}

/// GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a Markdown page's headings (outside code blocks).
fn anchors(text: &str) -> Vec<String> {
    unfenced(text)
        .into_iter()
        .filter_map(|(_, line)| line.strip_prefix('#'))
        .map(|h| h.trim_start_matches('#'))
        .filter(|h| h.starts_with(' '))
        .map(|h| slug(&h.replace('`', "")))
        .collect()
}

/// What is wrong with the relative links of `page` (whose text is `text`), one line each.
fn broken_links(page: &Path, text: &str) -> Vec<String> {
    let dir = page.parent().expect("a page lives in a directory");
    let mut broken = Vec::new();
    for (line, target) in links(text) {
        if target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let (path, anchor) = match target.split_once('#') {
            Some((p, a)) => (p, Some(a)),
            None => (target.as_str(), None),
        };
        let file = if path.is_empty() {
            page.to_path_buf()
        } else {
            dir.join(path)
        };
        let at = format!("{}:{line}: ({target})", page.display());
        if !file.exists() {
            broken.push(format!("{at}: {} does not exist", file.display()));
            continue;
        }
        if let Some(anchor) = anchor {
            let body = std::fs::read_to_string(&file).unwrap_or_default();
            if file.extension().is_some_and(|x| x == "md")
                && !anchors(&body).iter().any(|a| a == anchor)
            {
                broken.push(format!(
                    "{at}: {} has no heading with the anchor #{anchor}",
                    file.display()
                ));
            }
        }
    }
    broken
}

#[test]
fn every_relative_link_in_the_docs_leads_to_a_file_and_heading_that_exist() {
    let mut broken = Vec::new();
    for (page, text) in pages() {
        broken.extend(broken_links(&page, &text));
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_link_check_finds_a_missing_file_and_a_missing_anchor() {
    let page = root().join("README.md");
    let text = "[ok](CONTRIBUTING.md) [gone](docs/no-such-page.md) [bad](CONTRIBUTING.md#no-such-heading)\n\
                `[in code](not-checked.md)`\n```\n[fenced](not-checked-either.md)\n```\n";
    let broken = broken_links(&page, text);
    assert_eq!(broken.len(), 2, "{broken:?}");
    assert!(
        broken[0].contains("no-such-page.md does not exist"),
        "{broken:?}"
    );
    assert!(broken[1].contains("#no-such-heading"), "{broken:?}");
}

#[test]
fn headings_have_githubs_anchors() {
    assert_eq!(
        slug("5. CL-RRT, one tree per agent"),
        "5-cl-rrt-one-tree-per-agent"
    );
    assert_eq!(
        slug("More seeds: FLEET_E2E_SEEDS"),
        "more-seeds-fleet_e2e_seeds"
    );
    assert_eq!(
        anchors("# A\n```\n# not a heading\n```\n## `[timing]`\n"),
        vec!["a", "timing"]
    );
}

#[test]
fn every_scenario_example_in_the_docs_loads() {
    let mut checked = 0;
    for (page, text) in pages() {
        let mut block: Option<(usize, String)> = None;
        for (n, line) in text.lines().enumerate() {
            match &mut block {
                None if line.trim_start() == "```toml" => block = Some((n + 2, String::new())),
                Some((start, body)) if line.trim_start() == "```" => {
                    if body.lines().any(|l| l.starts_with("name =")) {
                        let origin = format!("{}:{start}", page.display());
                        if let Err(e) = scenarios::load_str(body, &origin) {
                            panic!("the scenario example at {origin} does not load: {e}");
                        }
                        checked += 1;
                    }
                    block = None;
                }
                Some((_, body)) => {
                    body.push_str(line);
                    body.push('\n');
                }
                None => {}
            }
        }
    }
    assert!(
        checked >= 2,
        "the README and docs/scenarios.md each hold a whole scenario"
    );
}

/// `fleet <args> --help`'s output.
fn help(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_fleet"))
        .args(args)
        .arg("--help")
        .output()
        .expect("fleet runs");
    assert!(
        out.status.success(),
        "fleet {} --help failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The subcommand names a help text lists under `Commands:`.
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

/// Whether `help` lists `flag` as a whole flag (`--seed` is not `--seeds`).
fn lists_flag(help: &str, flag: &str) -> bool {
    help.match_indices(flag).any(|(i, _)| {
        let before = help[..i].chars().next_back();
        let after = help[i + flag.len()..].chars().next();
        before.is_none_or(|c| c.is_whitespace() || c == ',' || c == '[')
            && after.is_none_or(|c| !(c.is_alphanumeric() || c == '-' || c == '_'))
    })
}

/// The `fleet ...` lines of the README's command cheat sheet (the first `sh` block under
/// `## Commands`), without their comments.
fn cheat_sheet() -> Vec<String> {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let section = readme
        .split("\n## Commands\n")
        .nth(1)
        .expect("the README has a `## Commands` section");
    let block = section
        .split("```sh\n")
        .nth(1)
        .and_then(|b| b.split("\n```").next())
        .expect("the Commands section opens with a sh block");
    block
        .lines()
        .map(|l| l.split(" #").next().unwrap_or("").trim().to_string())
        .filter(|l| l.starts_with("fleet "))
        .collect()
}

#[test]
fn every_command_in_the_readmes_cheat_sheet_names_a_subcommand_and_flags_that_exist() {
    let lines = cheat_sheet();
    assert!(
        lines.len() >= 10,
        "the cheat sheet lists the commands: {lines:?}"
    );
    let top = subcommands(&help(&[]));
    let mut wrong = Vec::new();
    for line in &lines {
        let words: Vec<&str> = line.split_whitespace().skip(1).collect();
        let Some(&sub) = words.first() else {
            wrong.push(format!("{line}: no subcommand"));
            continue;
        };
        if !top.iter().any(|s| s == sub) {
            wrong.push(format!(
                "{line}: `fleet {sub}` is not a subcommand ({top:?})"
            ));
            continue;
        }
        let mut path = vec![sub];
        let mut text = help(&path);
        let nested = subcommands(&text);
        if !nested.is_empty() {
            match words.get(1) {
                Some(&inner) if nested.iter().any(|s| s == inner) => {
                    path.push(inner);
                    text = help(&path);
                }
                _ => {
                    wrong.push(format!("{line}: `fleet {sub}` needs one of {nested:?}"));
                    continue;
                }
            }
        }
        for flag in words
            .iter()
            .filter(|w| w.starts_with('-') && !w[1..].starts_with(|c: char| c.is_ascii_digit()))
        {
            if !lists_flag(&text, flag) {
                wrong.push(format!(
                    "{line}: `fleet {} --help` has no {flag}",
                    path.join(" ")
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_flag_check_tells_a_flag_from_a_longer_one() {
    let text = "  --seeds <SEEDS>  Seeds\n  -o, --out <OUT>\n";
    assert!(lists_flag(text, "--seeds"));
    assert!(!lists_flag(text, "--seed"));
    assert!(lists_flag(text, "-o"));
    assert!(lists_flag(text, "--out"));
    assert!(!lists_flag(text, "--ou"));
}

#[test]
fn fleet_help_says_what_fleet_is_and_summarises_each_subcommand_in_one_short_line() {
    let text = help(&[]);
    let first = text.lines().next().unwrap_or_default();
    assert!(
        first.starts_with("fleet: ") && first.contains("motion planning"),
        "{first}"
    );
    assert!(text.contains("Examples:"), "{text}");
    for args in [&[][..], &["bench"]] {
        let text = help(args);
        let commands: Vec<&str> = text
            .lines()
            .skip_while(|l| !l.starts_with("Commands:"))
            .skip(1)
            .take_while(|l| l.starts_with("  "))
            .collect();
        assert!(!commands.is_empty(), "{text}");
        for line in commands {
            assert!(
                line.len() <= 100 && !line.contains("Exit status"),
                "a summary longer than a short line: {line}"
            );
        }
    }
}

/// Words of 7 to 12 lower-case hexadecimal digits with a letter and a digit among them: what
/// an abbreviated commit hash looks like.
fn hash_like(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .filter(|w| {
            (7..=12).contains(&w.len())
                && w.chars()
                    .all(|c| c.is_ascii_digit() || ('a'..='f').contains(&c))
                && w.chars().any(|c| c.is_ascii_digit())
                && w.chars().any(|c| c.is_ascii_alphabetic())
        })
        .map(str::to_string)
        .collect()
}

#[test]
fn no_page_but_the_generated_benchmarks_names_a_commit() {
    assert_eq!(
        hash_like("at abc1234, then 0a1b2c3d; not 1234567 or decade"),
        ["abc1234", "0a1b2c3d"]
    );
    let mut found = Vec::new();
    for (page, text) in pages() {
        // benchmarks.md stamps each table with the commit that produced it.
        if page.ends_with("docs/benchmarks.md") {
            continue;
        }
        for word in hash_like(&text) {
            found.push(format!("{}: {word}", page.display()));
        }
    }
    assert!(
        found.is_empty(),
        "commit hashes belong to git:\n{}",
        found.join("\n")
    );
}
