//! `fleet check SCENARIO --explain`: what each agent's controllers will do, in numbers.
//!
//! For the PI speed controller, the closed-loop poles of tau_v s^2 + (1 + Kn kp) s + Kn ki
//! (SPEC 3, eq. 19) at rest and at the agent's top speed, with their damping; for pure pursuit,
//! the lookahead L_fw(v) and the stability margin L_fw > v tau - l_fw (SPEC 2, eq. 12) at those
//! speeds.

use control::{lookahead_distance, pi_closed_loop_poles};
use scenarios::{ControllerKind, GuidanceKind, Scenario};
use std::fmt::Write;

/// The damping ratio of the second-order loop with poles `p`, each as (real part, modulus)
/// (a complex pair or two real poles): `-(p1 + p2) / (2 sqrt(p1 p2))`, above 1 for distinct
/// real poles (overdamped); `None` with a pole at 0 (no integral action: no second-order loop).
fn damping(p: [(f64, f64); 2]) -> Option<f64> {
    let product = p[0].1 * p[1].1;
    (product > 0.0).then(|| -(p[0].0 + p[1].0) / (2.0 * product.sqrt()))
}

/// [`damping`] in words.
fn damping_text(p: [(f64, f64); 2]) -> String {
    match damping(p) {
        Some(z) if z > 1.0 + 1e-9 => format!("damping {z:.3} (overdamped: real poles)"),
        Some(z) => format!("damping {z:.3}"),
        None => "no damping ratio (a pole at 0: no integral action)".to_string(),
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
                let _ = writeln!(
                    out,
                    "  v = {v:.2} m/s: Kn = {:.3}; PI poles (kp = {}, ki = {}) {}; {}",
                    p.kn_at(v),
                    c.kp,
                    c.ki,
                    text.join(", "),
                    damping_text(poles.map(|z| (z.re, z.norm())))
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
        // Say what has no figures rather than print nothing.
        if a.controller != ControllerKind::Pi {
            let _ = writeln!(
                out,
                "  {} speed control: a rule table, no linear poles to show",
                a.controller.name()
            );
        }
        if a.guidance != GuidanceKind::PurePursuit {
            let _ = writeln!(
                out,
                "  {} guidance: no lookahead margin to show (eq. 12 is pure pursuit's)",
                a.guidance.name()
            );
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
        // Two real poles: overdamped, and the ratio says so (-(p1 + p2) / 2 sqrt(p1 p2)).
        assert!(
            text.contains("damping 1.1") && text.contains("(overdamped: real poles)"),
            "{text}"
        );
        // The kinds by the names scenario files use.
        assert!(
            text.contains("controller pi, guidance pure_pursuit"),
            "{text}"
        );
    }

    #[test]
    fn the_damping_ratio_holds_for_complex_and_real_poles() {
        // s^2 + 2 s + 4: a complex pair, zeta 0.5.
        let z = damping([(-1.0, 2.0), (-1.0, 2.0)]).expect("a ratio");
        assert!((z - 0.5).abs() < 1e-12, "{z}");
        // (s + 1)(s + 4): zeta 5 / 4.
        let z = damping([(-1.0, 1.0), (-4.0, 4.0)]).expect("a ratio");
        assert!((z - 1.25).abs() < 1e-12, "{z}");
        assert_eq!(damping([(0.0, 0.0), (-4.0, 4.0)]), None);
    }

    #[test]
    fn fuzzy_and_los_agents_are_told_there_is_nothing_to_show() {
        let mut s = scenarios::load_named("contract_example").expect("built-in");
        for a in &mut s.agents {
            a.controller = ControllerKind::Fuzzy;
            a.guidance = GuidanceKind::Los;
        }
        let text = render(&s);
        assert!(text.contains("fuzzy speed control: a rule table"), "{text}");
        assert!(text.contains("los guidance: no lookahead margin"), "{text}");
        assert!(!text.contains("PI poles"), "{text}");
    }
}
