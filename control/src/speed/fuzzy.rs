//! The fuzzy speed controller (SPEC 3, the paper's section 4.4).
//!
//! Inputs: the error `e = v_cmd - v` and its change per second `de`. Output: a desired
//! acceleration, m/s^2, which [`vehicle::throttle_for_accel`] turns into the plant's `u`
//! (inverting `v' = (Kn(v) u - v) / tau_v`), clamped to `[-max_decel, max_accel]`. Reading the
//! output as an acceleration makes the rule base independent of `Kn` and `tau_v` and lets the
//! acceleration clamp apply directly; with the inverse model the loop is close to `v' = a(e)`.
//!
//! Tracking a profile ([`SpeedController::throttle_with_feedforward`]) adds the reference's
//! acceleration to the rule base's before the clamp; the rules then only correct the error.
//!
//! Scaling, so one rule base serves every initial condition (the paper multiplies the output
//! centres by the initial error): the scale `S`, m/s, is `max(|e|, scale_floor)` taken whenever
//! the command changes and held while it is constant; for a step it is the step's size. The
//! universes are normalised by it, `en = e / S` and `dn = de / (de_scale S)`, both clipped to
//! [-1, 1], and the output is `S` times the defuzzified value, so without the clamp a step of
//! any size has the same shape. Near zero error the law is about `a = 4 e + (4 / de_scale) de`
//! whatever `S` is; `S` sets only how hard large errors push (up to 2.5 S m/s^2).
//!
//! Fuzzy sets: five triangles NL, NS, Z, PS, PL peaking at -1, -0.5, 0, 0.5, 1 on each input,
//! the outer two saturating beyond the universe; any input belongs to at most two adjacent sets
//! with memberships summing to one. Rules are combined with the product t-norm and the output
//! singletons (NL -2.5, NS -2, Z 0, PS 2, PL 2.5) by centre-of-sets defuzzification; since the
//! rule weights sum to one this is the weighted sum of at most four singletons.
//!
//! `de` is taken from the measured speed, `-(v - v_prev) / dt`, not from the error, so a step in
//! the command does not kick it (the usual derivative-on-measurement choice). That makes `de`
//! about minus the acceleration of the last period, fed back with weight `4 / de_scale`. That
//! weight must stay below one (`de_scale > 4` per second) or the output would alternate in
//! sign every period with growing amplitude; the default `de_scale` of 20 per second keeps the
//! alternating mode small (it decays by a factor of about 0.23 per period).
//!
//! Steady-state error: zero with an exact model. If the true `Kn` differs from the model's by a
//! fraction `k`, holding `v` needs `a = -k v / tau_v` from the law, so the car settles about
//! `k v / (4 tau_v)` off: 0.006 m/s at 3 m/s for a 10 % error.

use super::{preamble, top_accel, usable_accel, usable_dt, SpeedController};
use crate::ConfigError;
use vehicle::{throttle_for_accel, VehicleParams};

/// The rule table: row = error set, column = error-change set (0 = NL .. 4 = PL), entry = output
/// set as -2 (NL) ..= 2 (PL). Data, not code (SPEC 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FuzzyRules(pub [[i8; 5]; 5]);

impl FuzzyRules {
    /// The symmetric table `out = clamp(i + j, -2, 2)` over indices -2..=2 (SPEC 3; the paper's
    /// Table 1 did not survive).
    pub fn symmetric() -> Self {
        let mut table = [[0i8; 5]; 5];
        for (i, row) in table.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = (i as i8 + j as i8 - 4).clamp(-2, 2);
            }
        }
        Self(table)
    }

    /// `Ok` if every entry names an output set, -2..=2.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (row, cells) in self.0.iter().enumerate() {
            for (col, &value) in cells.iter().enumerate() {
                if !(-2..=2).contains(&value) {
                    return Err(ConfigError::RuleOutOfRange { row, col, value });
                }
            }
        }
        Ok(())
    }

    /// The output set index, 0..=4, of rule (`e_set`, `de_set`); out-of-range entries are
    /// clamped, so even an unvalidated table cannot index out of bounds.
    fn output(&self, e_set: usize, de_set: usize) -> usize {
        (self.0[e_set][de_set].clamp(-2, 2) + 2) as usize
    }
}

impl Default for FuzzyRules {
    fn default() -> Self {
        Self::symmetric()
    }
}

/// Fuzzy controller settings (module doc).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FuzzyConfig {
    /// The rule table.
    pub rules: FuzzyRules,
    /// Output singletons NL, NS, Z, PS, PL, in units of the scale per second.
    pub centres: [f64; 5],
    /// Smallest scale `S`, m/s: keeps small commanded changes from shrinking the authority and
    /// the universes to nothing.
    pub scale_floor: f64,
    /// The error change, in scales per second, at the edge of the `de` universe.
    pub de_scale: f64,
}

impl Default for FuzzyConfig {
    /// Symmetric rules, centres -2.5, -2, 0, 2, 2.5, a 1 m/s floor (authority of at least
    /// 2.5 m/s^2, near the car's 3 m/s^2) and `de_scale` 20 per second.
    fn default() -> Self {
        Self {
            rules: FuzzyRules::symmetric(),
            centres: [-2.5, -2.0, 0.0, 2.0, 2.5],
            scale_floor: 1.0,
            de_scale: 20.0,
        }
    }
}

/// The fuzzy controller of the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct Fuzzy {
    config: FuzzyConfig,
    params: VehicleParams,
    /// Scale `S`, m/s.
    scale: f64,
    last_v_cmd: f64,
    last_v: f64,
    /// False until the first call after a reset.
    primed: bool,
}

impl Fuzzy {
    /// A fuzzy controller for a car with `params`; refuses an invalid rule table, non-finite
    /// centres and a non-positive floor or `de_scale`.
    pub fn new(params: &VehicleParams, config: FuzzyConfig) -> Result<Self, ConfigError> {
        config.rules.validate()?;
        for c in config.centres {
            if !c.is_finite() {
                return Err(ConfigError::NotFinite {
                    field: "centres",
                    value: c,
                });
            }
        }
        ConfigError::check_positive("scale_floor", config.scale_floor)?;
        ConfigError::check_positive("de_scale", config.de_scale)?;
        Ok(Self::unchecked(params, config))
    }

    /// The controller with [`FuzzyConfig::default`].
    pub fn with_default_config(params: &VehicleParams) -> Self {
        Self::unchecked(params, FuzzyConfig::default())
    }

    fn unchecked(params: &VehicleParams, config: FuzzyConfig) -> Self {
        Self {
            config,
            params: *params,
            scale: config.scale_floor,
            last_v_cmd: 0.0,
            last_v: 0.0,
            primed: false,
        }
    }

    /// The settings in use.
    pub fn config(&self) -> &FuzzyConfig {
        &self.config
    }

    /// What changes as it runs (see [`super::SpeedMemory`]).
    pub fn memory(&self) -> FuzzyMemory {
        FuzzyMemory {
            scale: self.scale,
            last_v_cmd: self.last_v_cmd,
            last_v: self.last_v,
            primed: self.primed,
        }
    }

    /// Takes up the state `memory` holds; the settings and parameters stay.
    pub fn resume(&mut self, memory: &FuzzyMemory) {
        self.scale = memory.scale;
        self.last_v_cmd = memory.last_v_cmd;
        self.last_v = memory.last_v;
        self.primed = memory.primed;
    }

    /// The current scale `S`, m/s.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The desired acceleration, m/s^2, before the clamp, for error `e` and change `de` at the
    /// current scale.
    pub fn desired_accel(&self, e: f64, de: f64) -> f64 {
        let s = self.scale;
        s * fuzzy_inference(
            &self.config.rules,
            &self.config.centres,
            e / s,
            de / (self.config.de_scale * s),
        )
    }
}

impl SpeedController for Fuzzy {
    fn throttle(&mut self, v_cmd: f64, v: f64, dt: f64) -> f64 {
        self.throttle_with_feedforward(v_cmd, 0.0, v, dt)
    }

    fn throttle_with_feedforward(&mut self, v_cmd: f64, a_cmd: f64, v: f64, dt: f64) -> f64 {
        let v_cmd = match preamble(&self.params, v_cmd, v) {
            Ok(v_cmd) => v_cmd,
            Err(u) => {
                self.primed = false;
                return u;
            }
        };
        let e = v_cmd - v;
        let dt = usable_dt(dt);
        let de = if self.primed && dt > 0.0 {
            -(v - self.last_v) / dt
        } else {
            0.0
        };
        if !self.primed || (v_cmd - self.last_v_cmd).abs() > 1e-9 {
            self.scale = e.abs().max(self.config.scale_floor);
        }
        self.primed = true;
        self.last_v_cmd = v_cmd;
        self.last_v = v;
        let accel = usable_accel(a_cmd) + self.desired_accel(e, de);
        let accel = accel.clamp(-self.params.max_decel, top_accel(&self.params, v));
        throttle_for_accel(&self.params, v, accel)
    }

    fn reset(&mut self) {
        self.primed = false;
        self.scale = self.config.scale_floor;
    }
}

/// The defuzzified output for normalised inputs `en`, `dn` (clipped to [-1, 1]; NaN reads as 0):
/// product inference over the two active sets of each input, centre-of-sets defuzzification.
pub fn fuzzy_inference(rules: &FuzzyRules, centres: &[f64; 5], en: f64, dn: f64) -> f64 {
    let (ie, we) = active_sets(en);
    let (id, wd) = active_sets(dn);
    let mut out = 0.0;
    for (a, wa) in [(ie, 1.0 - we), (ie + 1, we)] {
        for (b, wb) in [(id, 1.0 - wd), (id + 1, wd)] {
            out += wa * wb * centres[rules.output(a, b)];
        }
    }
    out
}

/// The lower of the two active sets of `x` (0 = NL .. 3 = PS) and the membership of the upper
/// one; memberships of the pair sum to one.
fn active_sets(x: f64) -> (usize, f64) {
    let x = if x.is_nan() { 0.0 } else { x.clamp(-1.0, 1.0) };
    // Peaks every 0.5 from -1: position 0..=4 in units of the spacing.
    let pos = (x + 1.0) * 2.0;
    let lower = (pos.floor() as usize).min(3);
    (lower, pos - lower as f64)
}

/// The state of a [`Fuzzy`] controller without its settings and parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuzzyMemory {
    scale: f64,
    last_v_cmd: f64,
    last_v: f64,
    primed: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const CENTRES: [f64; 5] = [-2.5, -2.0, 0.0, 2.0, 2.5];

    #[test]
    fn the_default_table_is_symmetric_and_antisymmetric_about_its_centre() {
        let FuzzyRules(t) = FuzzyRules::default();
        assert_eq!(t[2][2], 0);
        assert_eq!(t[4][4], 2);
        assert_eq!(t[0][0], -2);
        assert_eq!(t[3][2], 1);
        for i in 0..5 {
            for j in 0..5 {
                assert_eq!(t[i][j], t[j][i], "not symmetric at ({i}, {j})");
                assert_eq!(t[4 - i][4 - j], -t[i][j], "not odd at ({i}, {j})");
            }
        }
        assert_eq!(FuzzyRules::default().validate(), Ok(()));
    }

    #[test]
    fn memberships_peak_at_the_set_centres() {
        let rules = FuzzyRules::default();
        assert_eq!(fuzzy_inference(&rules, &CENTRES, 0.0, 0.0), 0.0);
        assert_eq!(fuzzy_inference(&rules, &CENTRES, 0.5, 0.0), 2.0);
        assert_eq!(fuzzy_inference(&rules, &CENTRES, 1.0, 0.0), 2.5);
        assert_eq!(fuzzy_inference(&rules, &CENTRES, 7.0, 0.0), 2.5);
        assert_eq!(fuzzy_inference(&rules, &CENTRES, 1.0, -1.0), 0.0);
        // Halfway between Z and PS: half of PS.
        assert_eq!(fuzzy_inference(&rules, &CENTRES, 0.25, 0.0), 1.0);
    }

    #[test]
    fn a_rule_entry_outside_the_output_sets_is_refused() {
        let mut bad = FuzzyRules::default();
        bad.0[1][3] = 3;
        assert_eq!(
            bad.validate(),
            Err(ConfigError::RuleOutOfRange {
                row: 1,
                col: 3,
                value: 3
            })
        );
        let config = FuzzyConfig {
            rules: bad,
            ..FuzzyConfig::default()
        };
        assert!(Fuzzy::new(&VehicleParams::default(), config).is_err());
    }

    #[test]
    fn the_scale_is_the_size_of_the_commanded_change_with_a_floor() {
        let p = VehicleParams::default();
        let mut f = Fuzzy::with_default_config(&p);
        f.throttle(3.0, 0.0, 0.04);
        assert_eq!(f.scale(), 3.0);
        f.throttle(3.0, 1.0, 0.04);
        assert_eq!(f.scale(), 3.0, "held while the command is constant");
        f.throttle(3.2, 3.0, 0.04);
        assert_eq!(f.scale(), 1.0, "a 0.2 m/s change gets the floor");
    }

    #[test]
    fn a_matching_command_holds_the_speed() {
        let p = VehicleParams::default();
        let mut f = Fuzzy::with_default_config(&p);
        let u = f.throttle(2.0, 2.0, 0.04);
        assert!((u - throttle_for_accel(&p, 2.0, 0.0)).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn the_output_is_odd_in_error_and_error_change(en in -1.5f64..1.5, dn in -1.5f64..1.5) {
            let rules = FuzzyRules::default();
            let out = fuzzy_inference(&rules, &CENTRES, en, dn);
            let mirrored = fuzzy_inference(&rules, &CENTRES, -en, -dn);
            prop_assert!((out + mirrored).abs() < 1e-12, "out({en}, {dn}) = {out}, mirrored {mirrored}");
        }

        #[test]
        fn the_output_rises_with_the_error(en in -1.0f64..0.99, dn in -1.0f64..1.0) {
            let rules = FuzzyRules::default();
            let lo = fuzzy_inference(&rules, &CENTRES, en, dn);
            let hi = fuzzy_inference(&rules, &CENTRES, en + 0.01, dn);
            prop_assert!(hi >= lo - 1e-12);
        }
    }
}
