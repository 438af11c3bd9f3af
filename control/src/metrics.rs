//! Step-response numbers of SPEC 3's comparison: overshoot, rise and settling time,
//! steady-state error, from a uniformly sampled speed trace.

/// How a trace responded to a step from `from` to `to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResponse {
    /// Largest excursion beyond `to`, in the step's direction, as a fraction of `|to - from|`
    /// (0 if none).
    pub overshoot: f64,
    /// Time from the first 10 % crossing to the first 90 % crossing, s; `None` if never reached.
    pub rise_time: Option<f64>,
    /// First time after which the trace stays within `band` of `to` (band as a fraction of the
    /// step), s; `None` if the last sample is outside it.
    pub settling_time: Option<f64>,
    /// `to` minus the last sample.
    pub steady_state_error: f64,
    /// Number of times the error `to - v` changes sign: a settled response has few, a sustained
    /// oscillation many.
    pub error_sign_changes: usize,
}

/// Step-response numbers of `samples` (taken every `dt` seconds, the first at t = 0) for a step
/// from `from` to `to`, settling within `band` (e.g. 0.02) of the step. A zero step gives
/// zero overshoot and no rise time.
pub fn step_response(samples: &[f64], dt: f64, from: f64, to: f64, band: f64) -> StepResponse {
    let step = to - from;
    let size = step.abs();
    let dir = if step < 0.0 { -1.0 } else { 1.0 };
    // Progress toward the target as a fraction of the step: 0 at `from`, 1 at `to`.
    let frac = |v: f64| {
        if size > 0.0 {
            (v - from) * dir / size
        } else {
            0.0
        }
    };
    let first_at = |level: f64| {
        samples
            .iter()
            .position(|&v| frac(v) >= level)
            .map(|k| k as f64 * dt)
    };
    let rise_time = match (first_at(0.1), first_at(0.9)) {
        (Some(a), Some(b)) if size > 0.0 => Some(b - a),
        _ => None,
    };
    let overshoot = samples.iter().map(|&v| frac(v) - 1.0).fold(0.0, f64::max);
    let tol = band * size;
    let settling_time = match samples.iter().rposition(|&v| (v - to).abs() > tol) {
        None => Some(0.0),
        Some(k) if k + 1 < samples.len() => Some((k + 1) as f64 * dt),
        Some(_) => None,
    };
    let mut error_sign_changes = 0;
    let mut last_sign = 0.0;
    for &v in samples {
        let e = to - v;
        if e != 0.0 {
            let sign = e.signum();
            if last_sign != 0.0 && sign != last_sign {
                error_sign_changes += 1;
            }
            last_sign = sign;
        }
    }
    StepResponse {
        overshoot,
        rise_time,
        settling_time,
        steady_state_error: samples.last().map_or(step, |&v| to - v),
        error_sign_changes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_first_order_trace_has_no_overshoot_and_the_textbook_times() {
        let tau = 1.0;
        let dt = 0.001;
        let samples: Vec<f64> = (0..20_000)
            .map(|k| 2.0 * (1.0 - (-(k as f64) * dt / tau).exp()))
            .collect();
        let r = step_response(&samples, dt, 0.0, 2.0, 0.02);
        assert_eq!(r.overshoot, 0.0);
        assert!((r.rise_time.unwrap_or(0.0) - tau * 9f64.ln()).abs() < 2e-3);
        assert!((r.settling_time.unwrap_or(0.0) - tau * 50f64.ln()).abs() < 2e-3);
        assert_eq!(r.error_sign_changes, 0);
    }

    #[test]
    fn a_downward_step_with_undershoot_counts_as_overshoot() {
        let samples = [3.0, 2.0, 0.8, 0.9, 1.0, 1.0];
        let r = step_response(&samples, 1.0, 3.0, 1.0, 0.02);
        assert!((r.overshoot - 0.1).abs() < 1e-12);
        assert_eq!(r.settling_time, Some(4.0));
        assert_eq!(r.steady_state_error, 0.0);
    }

    #[test]
    fn a_trace_that_never_settles_has_no_settling_time() {
        let samples = [0.0, 1.2, 0.8, 1.2, 0.8];
        let r = step_response(&samples, 1.0, 0.0, 1.0, 0.02);
        assert_eq!(r.settling_time, None);
        assert_eq!(r.error_sign_changes, 4);
    }
}
