//! The run's clock mode, one type for every process that keeps it: the world ticks by it, the
//! agents answer by it, the monitor and the launcher record it (`lockstep` or `realtime` in
//! `report.json`, the recording and the run's registration).

use std::fmt;
use std::str::FromStr;

/// How the run's clock advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum ClockMode {
    /// Tick k+1 only after every live agent commanded tick k: reproducible, as fast as possible.
    Lockstep,
    /// Wall-clock rates, as a real robot needs.
    Realtime,
}

impl ClockMode {
    /// Both, in the order command lines list them.
    pub const ALL: [ClockMode; 2] = [ClockMode::Lockstep, ClockMode::Realtime];

    /// The name files and command lines use: `lockstep` or `realtime`.
    pub fn as_str(self) -> &'static str {
        match self {
            ClockMode::Lockstep => "lockstep",
            ClockMode::Realtime => "realtime",
        }
    }
}

impl fmt::Display for ClockMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A name that is neither `lockstep` nor `realtime`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown clock mode {0:?} (lockstep or realtime)")]
pub struct UnknownClockMode(pub String);

impl FromStr for ClockMode {
    type Err = UnknownClockMode;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ClockMode::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| UnknownClockMode(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_mode_reads_back_from_its_name_and_nothing_else_reads() {
        for m in ClockMode::ALL {
            assert_eq!(m.as_str().parse::<ClockMode>(), Ok(m));
            assert_eq!(m.to_string(), m.as_str());
        }
        assert_eq!(
            "Lockstep".parse::<ClockMode>(),
            Err(UnknownClockMode("Lockstep".into()))
        );
    }
}
