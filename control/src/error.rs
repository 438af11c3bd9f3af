//! The one error type of this crate's constructors: a tuning value that cannot work.

/// A controller or guidance setting that was refused, with the field as named in the config.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// NaN or infinite.
    #[error("{field} must be a finite number, got {value}")]
    NotFinite {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// Zero or negative where a positive number is needed.
    #[error("{field} must be positive, got {value}")]
    NotPositive {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// Negative where zero or more is needed.
    #[error("{field} must not be negative, got {value}")]
    Negative {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// Outside its documented range.
    #[error("{field} must lie in {range}, got {value}")]
    OutOfRange {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, as text.
        range: &'static str,
    },
    /// The LOS circle `n L_pp` is smaller than the acceptance radius `R_k` (eq. 4).
    #[error("LOS circle radius {circle} m is below the acceptance radius {acceptance} m (eq. 4 needs n L_pp >= R_k)")]
    LosCircleTooSmall {
        /// `n L_pp`, m.
        circle: f64,
        /// `R_k`, m.
        acceptance: f64,
    },
    /// A fuzzy rule names an output set outside -2..=2.
    #[error("fuzzy rule [{row}][{col}] = {value} is outside -2..=2")]
    RuleOutOfRange {
        /// Error set index, 0 = NL .. 4 = PL.
        row: usize,
        /// Error-change set index.
        col: usize,
        /// The entry.
        value: i8,
    },
}

impl ConfigError {
    /// `Ok` if `value` is finite and positive.
    pub(crate) fn check_positive(field: &'static str, value: f64) -> Result<(), Self> {
        if !value.is_finite() {
            Err(Self::NotFinite { field, value })
        } else if value <= 0.0 {
            Err(Self::NotPositive { field, value })
        } else {
            Ok(())
        }
    }

    /// `Ok` if `value` is finite and not negative.
    pub(crate) fn check_non_negative(field: &'static str, value: f64) -> Result<(), Self> {
        if !value.is_finite() {
            Err(Self::NotFinite { field, value })
        } else if value < 0.0 {
            Err(Self::Negative { field, value })
        } else {
            Ok(())
        }
    }
}
