//! `fleet check SCENARIO --explain`: what each agent's controllers will do, in numbers.
//!
//! For the PI speed controller, the closed-loop poles of tau_v s^2 + (1 + Kn kp) s + Kn ki
//! (SPEC 3, eq. 19) at rest and at the agent's top speed, with their damping; for pure pursuit,
//! the lookahead L_fw(v) and the stability margin L_fw > v tau - l_fw (SPEC 2, eq. 12) at those
//! speeds.

use control::{lookahead_distance, pi_closed_loop_poles};
use scenarios::{ControllerKind, GuidanceKind, Scenario};
use std::fmt::Write;

fn damping(re: f64, im: f64) -> f64 {
    let w = re.hypot(im);
    if w > 0.0 {
        -re / w
    } else {
        1.0
    }
}

/// The explanation, one block per agent.
pub fn render(s: &Scenario) -> String {
    let mut out = String::new();
    let c = &s.control;
    for a in &s.agents {
        let p = &a.vehicle;
        let _ = writeln!(
            out,
            "agent {}: controller {}, guidance {}, {}",
            a.id,
            a.controller.name(),
            a.guidance.name(),
            if a.route.is_some() {
                "tracks its route"
            } else {
                "drives to its goal"
            }
        );
        for v in [0.0, p.max_speed] {
            if a.controller == ControllerKind::Pi {
                let poles = pi_closed_loop_poles(p, c.kp, c.ki, v);
                let text: Vec<String> = poles
                    .iter()
                    .map(|z| {
                        if z.im.abs() < 1e-12 {
                            format!("{:.4}", z.re)
                        } else {
                            format!("{:.4} {:+.4}i", z.re, z.im)
                        }
                    })
                    .collect();
                let zeta = poles
                    .iter()
                    .map(|z| damping(z.re, z.im))
                    .fold(f64::INFINITY, f64::min);
                let _ = writeln!(
                    out,
                    "  v = {v:.2} m/s: Kn = {:.3}; PI poles (kp = {}, ki = {}) {}; damping {:.3}",
                    p.kn_at(v),
                    c.kp,
                    c.ki,
                    text.join(", "),
                    zeta
                );
            }
            if a.guidance == GuidanceKind::PurePursuit {
                let l = lookahead_distance(v);
                let bound = v * p.steer_tau - c.anchor;
                let _ = writeln!(
                    out,
                    "  v = {v:.2} m/s: pure pursuit L_fw = {l:.2} m, margin L_fw - (v tau - l_fw) = {:.2} m ({})",
                    l - bound,
                    if l > bound { "stable" } else { "VIOLATED (eq. 12)" }
                );
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_pi_gains_give_the_specs_well_damped_real_poles() {
        let s = scenarios::load_named("contract_example").expect("built-in");
        let text = render(&s);
        // SPEC 3: kp = 0.2, ki = 0.04 with tau_v = 12 and Kn(0) = 49.12 give poles near -0.25
        // and -0.65.
        assert!(text.contains("-0.25") && text.contains("-0.65"), "{text}");
        assert!(text.contains("stable"), "{text}");
        // The kinds by the names scenario files use.
        assert!(
            text.contains("controller pi, guidance pure_pursuit"),
            "{text}"
        );
    }
}
