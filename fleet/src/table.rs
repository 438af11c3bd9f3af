//! How the launcher's tables write what they print: a figure or `-` where there is none, a
//! count with its noun, and stdout that a reader may close early.

/// `x` with `digits` decimals, or `-` when there is no figure.
pub fn fixed_or_dash(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".to_string(), |x| format!("{x:.digits$}"))
}

/// `1 seed`, `3 seeds`: `n` and `noun`, plural but for one.
pub fn count_of(n: u64, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// Writes `text` to stdout. A reader that has gone away (`fleet bench planner | head`) ends
/// the output quietly, as it does any Unix tool's, where `println!` panicked.
pub fn emit(text: &str) -> anyhow::Result<()> {
    use anyhow::Context as _;
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r.context("writing to stdout"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_and_counts_read_as_words() {
        assert_eq!(fixed_or_dash(Some(1.234), 2), "1.23");
        assert_eq!(fixed_or_dash(None, 2), "-");
        assert_eq!(count_of(1, "seed"), "1 seed");
        assert_eq!(count_of(0, "seed"), "0 seeds");
        assert_eq!(count_of(20, "seed"), "20 seeds");
    }
}
