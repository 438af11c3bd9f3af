//! The built-in scenarios, embedded in the binary so users can run them by name.
//!
//! [`BUILTINS`] is the one list: a file added to `scenarios/builtin/` must be added here too
//! (a test checks that the folder and the list agree and that every entry loads).

/// `(name, text)` of every built-in scenario, sorted by name; the text is
/// `scenarios/builtin/<name>.toml`.
const BUILTINS: &[(&str, &str)] = &[
    (
        "contract_example",
        include_str!("../builtin/contract_example.toml"),
    ),
    ("clutter", include_str!("../builtin/clutter.toml")),
    ("corridor", include_str!("../builtin/corridor.toml")),
    ("crossing", include_str!("../builtin/crossing.toml")),
    ("four_agents", include_str!("../builtin/four_agents.toml")),
    (
        "four_agents_swap",
        include_str!("../builtin/four_agents_swap.toml"),
    ),
    (
        "formation_line",
        include_str!("../builtin/formation_line.toml"),
    ),
    (
        "formation_obstacles",
        include_str!("../builtin/formation_obstacles.toml"),
    ),
    (
        "formation_open",
        include_str!("../builtin/formation_open.toml"),
    ),
    ("four_routes", include_str!("../builtin/four_routes.toml")),
    ("intersection", include_str!("../builtin/intersection.toml")),
    (
        "moving_obstacles",
        include_str!("../builtin/moving_obstacles.toml"),
    ),
    (
        "narrow_gap_110",
        include_str!("../builtin/narrow_gap_110.toml"),
    ),
    (
        "narrow_gap_125",
        include_str!("../builtin/narrow_gap_125.toml"),
    ),
    (
        "narrow_gap_150",
        include_str!("../builtin/narrow_gap_150.toml"),
    ),
    (
        "narrow_parking",
        include_str!("../builtin/narrow_parking.toml"),
    ),
    ("narrow_uturn", include_str!("../builtin/narrow_uturn.toml")),
    ("one_route", include_str!("../builtin/one_route.toml")),
    ("slalom", include_str!("../builtin/slalom.toml")),
    ("tracking", include_str!("../builtin/tracking.toml")),
    ("unknown_map", include_str!("../builtin/unknown_map.toml")),
];

/// The names of the built-in scenarios, sorted.
pub fn builtin_names() -> Vec<&'static str> {
    let mut names: Vec<&'static str> = BUILTINS.iter().map(|(n, _)| *n).collect();
    names.sort_unstable();
    names
}

/// The text of a built-in scenario.
pub fn builtin_text(name: &str) -> Option<&'static str> {
    BUILTINS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// What a built-in scenario is, in a line: the first sentence of the comment it opens with
/// (up to the first `: ` or `. `), or `None` for a file without one.
pub fn builtin_summary(name: &str) -> Option<String> {
    let text = builtin_text(name)?;
    let lead: Vec<&str> = text
        .lines()
        .map_while(|l| l.strip_prefix('#'))
        .map(str::trim)
        .collect();
    let joined = lead.join(" ");
    // The first `: ` or `. ` outside parentheses ("Fig. 16" in a reference is not an end).
    let mut depth = 0i32;
    let mut cut = joined.len();
    let bytes = joined.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        match b {
            b'(' => depth += 1,
            b')' => depth -= 1,
            b':' | b'.' if depth <= 0 && bytes.get(i + 1) == Some(&b' ') => {
                cut = i;
                break;
            }
            _ => {}
        }
    }
    let first = joined[..cut].trim_end_matches('.').trim();
    (!first.is_empty()).then(|| first.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_is_the_first_sentence_of_the_leading_comment() {
        assert_eq!(
            builtin_summary("corridor").as_deref(),
            Some("Two cars head-on through a passage only one can use at a time")
        );
        assert_eq!(
            builtin_summary("unknown_map").as_deref(),
            Some("The clutter field, unknown at the start (online planning, SPEC 5 step 1)")
        );
        // A sentence over two comment lines is joined.
        assert_eq!(
            builtin_summary("four_routes").as_deref(),
            Some(
                "Four cars, each tracking its own route in its own lane, with a few static \
                 obstacles beside the lanes"
            )
        );
        // A reference's "Fig. 16" inside parentheses does not end the sentence.
        assert_eq!(
            builtin_summary("four_agents_swap").as_deref(),
            Some(
                "Four planning agents that must trade places (the paper's section 9, Fig. 16, \
                 Tables 5 and 6)"
            )
        );
        assert_eq!(
            builtin_summary("contract_example").as_deref(),
            Some(
                "Every kind of key once (docs/scenarios.md explains each, in the same scenario); \
                 loaded as written"
            )
        );
        assert_eq!(builtin_summary("no_such"), None);
    }

    #[test]
    fn every_toml_file_in_the_builtin_folder_is_listed_and_loads() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("builtin");
        let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
            .expect("the builtin folder exists")
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
            .collect();
        on_disk.sort();
        assert_eq!(on_disk, builtin_names());
        for name in builtin_names() {
            let text = builtin_text(name).expect("listed");
            let on_disk =
                std::fs::read_to_string(dir.join(format!("{name}.toml"))).expect("readable");
            assert_eq!(text, on_disk);
            if let Err(e) = crate::load_str(text, name) {
                panic!("built-in {name} does not load: {e}");
            }
        }
    }

    #[test]
    fn builtin_names_are_sorted_and_unique() {
        let names = builtin_names();
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(names, sorted);
        assert!(builtin_text("no_such_scenario").is_none());
    }
}
