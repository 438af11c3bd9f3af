//! [`CommandLine`]: a child process's arguments, written from its parsed-arguments struct.
//!
//! The launcher starts every child (world, agent, monitor, bridge) by building that process's
//! own clap struct and turning it into arguments with its `to_args`, written next to the clap
//! definition with this builder. A renamed field then fails to compile in the launcher, and each
//! struct's round-trip test (parse what `to_args` wrote, compare) fails if a flag's spelling and
//! its writer part.

use std::fmt::Display;

/// Arguments in the order they are added.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CommandLine(Vec<String>);

impl CommandLine {
    /// No arguments yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// `flag value`.
    pub fn value(mut self, flag: &str, value: impl Display) -> Self {
        self.0.push(flag.to_string());
        self.0.push(value.to_string());
        self
    }

    /// `flag value` when there is a value.
    pub fn option(self, flag: &str, value: Option<impl Display>) -> Self {
        match value {
            Some(v) => self.value(flag, v),
            None => self,
        }
    }

    /// `flag value` once per value (a repeatable flag).
    pub fn each<T: Display>(self, flag: &str, values: impl IntoIterator<Item = T>) -> Self {
        values.into_iter().fold(self, |c, v| c.value(flag, v))
    }

    /// `flag value,value,...` when there are values (a comma-delimited flag).
    pub fn joined<T: Display>(self, flag: &str, values: impl IntoIterator<Item = T>) -> Self {
        let joined: Vec<String> = values.into_iter().map(|v| v.to_string()).collect();
        if joined.is_empty() {
            self
        } else {
            self.value(flag, joined.join(","))
        }
    }

    /// `flag` when `on`.
    pub fn switch(mut self, flag: &str, on: bool) -> Self {
        if on {
            self.0.push(flag.to_string());
        }
        self
    }

    /// The arguments.
    pub fn into_vec(self) -> Vec<String> {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments_come_out_in_the_order_given_and_absent_ones_not_at_all() {
        let args = CommandLine::new()
            .value("--run-id", "r1")
            .option("--out", None::<&str>)
            .option("--scenario", Some("clutter"))
            .each("--listen", ["tcp/a:1", "udp/b:2"])
            .joined("--topics", ["trajectory", "event"])
            .joined("--none", Vec::<String>::new())
            .switch("--sync", true)
            .switch("--quiet", false)
            .value("--timeout", 0.1 + 0.2)
            .into_vec();
        assert_eq!(
            args,
            [
                "--run-id",
                "r1",
                "--scenario",
                "clutter",
                "--listen",
                "tcp/a:1",
                "--listen",
                "udp/b:2",
                "--topics",
                "trajectory,event",
                "--sync",
                "--timeout",
                "0.30000000000000004",
            ]
        );
    }
}
