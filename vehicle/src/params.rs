//! Vehicle parameters with the defaults of a car like the paper's.

use serde::{Deserialize, Serialize};

/// Everything that describes one car. Units: metres, seconds, radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleParams {
    /// Wheelbase `L`, rear axle to front axle.
    pub wheelbase: f64,
    /// Footprint length (bumper to bumper).
    pub length: f64,
    /// Footprint width.
    pub width: f64,
    /// Distance from the rear bumper to the rear axle; the footprint is placed from it.
    pub rear_overhang: f64,
    /// Steering limit `delta_max`, |delta| <= max_steer.
    pub max_steer: f64,
    /// Steering actuator time constant `tau_delta`.
    pub steer_tau: f64,
    /// Steering slew-rate limit, rad/s.
    pub steer_rate: f64,
    /// Speed limit, m/s (also the planner's v_max).
    pub max_speed: f64,
    /// Largest forward acceleration, m/s^2.
    pub max_accel: f64,
    /// Largest braking deceleration (positive number), m/s^2.
    pub max_decel: f64,
    /// Longitudinal time constant `tau_v` of V(s)/U(s) = Kn(v) / (tau_v s + 1).
    pub speed_tau: f64,
    /// Coefficients `[c2, c1, c0]` of Kn(v) = c2 v^2 + c1 v + c0 (eq. 15, 29).
    pub kn: [f64; 3],
    /// Dead time `T` of the longitudinal channel (eq. 23), seconds; 0 for none.
    pub dead_time: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            wheelbase: 2.0,
            length: 3.0,
            width: 1.6,
            rear_overhang: 0.5,
            max_steer: 0.6,
            steer_tau: 0.1,
            steer_rate: 1.2,
            max_speed: 4.0,
            max_accel: 3.0,
            max_decel: 5.0,
            speed_tau: 12.0,
            kn: [0.1013, 0.5788, 49.1208],
            dead_time: 0.0,
        }
    }
}

/// Why a set of vehicle parameters cannot describe a car.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleParamsError {
    /// The offending field, as named in the scenario file.
    pub field: &'static str,
    /// What is wrong with it.
    pub message: String,
}

impl std::fmt::Display for VehicleParamsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for VehicleParamsError {}

impl VehicleParams {
    /// Kn(v), the speed-dependent gain of the longitudinal channel.
    pub fn kn_at(&self, v: f64) -> f64 {
        let [c2, c1, c0] = self.kn;
        c2 * v * v + c1 * v + c0
    }

    /// Distance from the rear axle to the footprint's centre, along the heading.
    pub fn footprint_offset(&self) -> f64 {
        self.length / 2.0 - self.rear_overhang
    }

    /// Half the footprint's diagonal: a disc of this radius about the footprint centre covers it.
    pub fn bounding_radius(&self) -> f64 {
        0.5 * self.length.hypot(self.width)
    }

    /// Checks that every number is finite and every size, limit and time constant is positive
    /// (dead time and overhang may be zero).
    pub fn validate(&self) -> Result<(), VehicleParamsError> {
        let positive = [
            ("wheelbase", self.wheelbase),
            ("length", self.length),
            ("width", self.width),
            ("max_steer", self.max_steer),
            ("steer_tau", self.steer_tau),
            ("steer_rate", self.steer_rate),
            ("max_speed", self.max_speed),
            ("max_accel", self.max_accel),
            ("max_decel", self.max_decel),
            ("speed_tau", self.speed_tau),
        ];
        for (field, value) in positive {
            if !value.is_finite() {
                return Err(VehicleParamsError {
                    field,
                    message: format!("must be a finite number, got {value}"),
                });
            }
            if value <= 0.0 {
                return Err(VehicleParamsError {
                    field,
                    message: format!("must be positive, got {value}"),
                });
            }
        }
        for (field, value) in [
            ("rear_overhang", self.rear_overhang),
            ("dead_time", self.dead_time),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(VehicleParamsError {
                    field,
                    message: format!("must be a finite number >= 0, got {value}"),
                });
            }
        }
        if self.kn.iter().any(|c| !c.is_finite()) {
            return Err(VehicleParamsError {
                field: "kn",
                message: "coefficients must be finite".into(),
            });
        }
        if self.rear_overhang >= self.length {
            return Err(VehicleParamsError {
                field: "rear_overhang",
                message: format!("must be shorter than the length {}", self.length),
            });
        }
        if self.max_steer >= std::f64::consts::FRAC_PI_2 {
            return Err(VehicleParamsError {
                field: "max_steer",
                message: "must be below pi/2".into(),
            });
        }
        // Kn(v) is the throttle's gain: where it is not positive, gas slows the car and the
        // speed loop turns unstable. A quadratic is least at an end or at its vertex.
        let [c2, c1, _] = self.kn;
        let vertex = if c2 != 0.0 { -c1 / (2.0 * c2) } else { 0.0 };
        let worst = [0.0, self.max_speed, vertex.clamp(0.0, self.max_speed)]
            .into_iter()
            .map(|v| (v, self.kn_at(v)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((v, kn)) = worst.filter(|&(_, kn)| kn <= 0.0) {
            return Err(VehicleParamsError {
                field: "kn",
                message: format!(
                    "Kn(v) must be positive at every speed from 0 to max_speed ({}); Kn({v}) = {kn}",
                    self.max_speed
                ),
            });
        }
        Ok(())
    }
}
