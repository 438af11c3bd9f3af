//! `paths.svg`'s event layers: emergency stops and collision warnings, who gave way to whom,
//! collisions, and the formation's shape every few seconds.

use super::super::*;
use super::*;

/// Collision warnings and emergency stops, triangles where they happened.
pub(super) fn stops_and_warnings(layers: &mut Layers, rec: &Recording) {
    let Layers { shapes, legend } = layers;
    let marked = [
        (
            EventKind::CollisionWarning,
            Rgba(230, 120, 0, 1.0),
            "collision warning",
        ),
        (
            EventKind::EmergencyStop,
            Rgba(20, 20, 20, 1.0),
            "emergency stop",
        ),
    ];
    for (kind, colour, name) in marked {
        let at: Vec<[f64; 2]> = rec
            .events
            .iter()
            .filter(|e| e.kind == kind as u32)
            .map(|e| [e.pose[0], e.pose[1]])
            .collect();
        shapes.extend(at.iter().map(|&at| Shape::Marker {
            at,
            kind: MarkerKind::Triangle,
            size: 7,
            colour,
        }));
        if !at.is_empty() {
            legend.push(LegendEntry {
                label: format!("{name} ({})", at.len()),
                swatch: Swatch::Marker {
                    kind: MarkerKind::Triangle,
                    colour,
                },
            });
        }
    }
}

/// Who gave way to whom (module doc).
pub(super) fn who_gave_way(layers: &mut Layers, rec: &Recording, scenario: &Scenario) {
    let Layers { shapes, legend } = layers;
    // Who gave way to whom: for each pair that a yield names, the place where the car that
    // gave way passed closest to where the other had been before it, in its colour and
    // labelled with how much later it came there (the yield's own pose, at the time it was
    // decided, when their paths never meet).
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    let mut yields = 0;
    for e in rec
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Yield as u32)
    {
        yields += 1;
        if !pairs.contains(&(e.agent, e.other)) {
            pairs.push((e.agent, e.other));
        }
    }
    for (k, &(by, to)) in pairs.iter().enumerate() {
        let colour = scenario
            .agents
            .iter()
            .position(|a| a.id == by)
            .map_or(Rgba::DARK, series_colour);
        let (at, text) =
            match passing_point(rec, by, to) {
                Some((at, later)) => (at, format!("{by} → {to} +{later:.1} s")),
                None => {
                    let Some(e) = rec.events.iter().find(|e| {
                        e.kind == EventKind::Yield as u32 && e.agent == by && e.other == to
                    }) else {
                        continue;
                    };
                    (
                        [e.pose[0], e.pose[1]],
                        format!("{by} → {to} (from {})", time_mark(e.time)),
                    )
                }
            };
        shapes.push(Shape::Marker {
            at,
            kind: MarkerKind::Dot,
            size: 5,
            colour,
        });
        // Alternately below and above the mark, as crossings crowd together.
        let dy = if k % 2 == 0 { -0.7 } else { 0.7 };
        shapes.push(Shape::Label {
            at: [at[0] + 0.5, at[1] + dy],
            text,
            colour,
            size: 11,
        });
    }
    if !pairs.is_empty() {
        legend.push(LegendEntry {
            label: format!("A → B: A gave way to B ({yields})"),
            swatch: Swatch::Marker {
                kind: MarkerKind::Dot,
                colour: Rgba::DARK,
            },
        });
    }
}

/// Collisions, crosses where they began.
pub(super) fn collisions(layers: &mut Layers, rec: &Recording, scenario: &Scenario) {
    let Layers { shapes, legend } = layers;
    let collisions = collision_points(rec, scenario);
    let collision_colour = Rgba(220, 0, 0, 1.0);
    for at in &collisions {
        shapes.push(Shape::Marker {
            at: *at,
            kind: MarkerKind::Cross,
            size: 8,
            colour: collision_colour,
        });
    }
    if !collisions.is_empty() {
        legend.push(LegendEntry {
            label: format!("collision ({})", collisions.len()),
            swatch: Swatch::Marker {
                kind: MarkerKind::Cross,
                colour: collision_colour,
            },
        });
    }
}

/// The formation's shape every [`FORMATION_MARK_EVERY`] seconds, dashed.
pub(super) fn formation(layers: &mut Layers, rec: &Recording, scenario: &Scenario) {
    let Layers { shapes, legend } = layers;
    if let Some(f) = &scenario.formation {
        let style = LineStyle::dashed(Rgba(40, 40, 40, 0.8), 1);
        let shapes_before = shapes.len();
        for pts in formation_marks(rec, f) {
            shapes.push(Shape::Line { points: pts, style });
        }
        if shapes.len() > shapes_before {
            legend.push(LegendEntry::line(
                format!("formation every {FORMATION_MARK_EVERY} s"),
                style,
            ));
        }
    }
}

/// Where collisions began: the monitor's own checks ([`crate::check::Checker`]) replayed over
/// the recorded frames, one point per contact at its first tick (as `report.json` lists them).
pub fn collision_points(rec: &Recording, scenario: &Scenario) -> Vec<[f64; 2]> {
    let checker = Checker::new(scenario);
    let mut touching: BTreeSet<(u32, Other)> = BTreeSet::new();
    let mut out = Vec::new();
    for f in &rec.frames {
        let cars: Vec<CarPose> = f
            .cars
            .iter()
            .map(|c| CarPose {
                id: c.id,
                x: c.state[0],
                y: c.state[1],
                theta: c.state[2],
                v: c.state[3],
                active: c.flags & StateFlags::ACTIVE != 0,
            })
            .collect();
        let check = checker.check(&cars, f.time);
        let now: BTreeSet<(u32, Other)> =
            check.contacts.iter().map(|c| (c.agent, c.other)).collect();
        out.extend(
            check
                .contacts
                .iter()
                .filter(|c| !touching.contains(&(c.agent, c.other)))
                .map(|c| c.at),
        );
        touching = now;
    }
    out
}

/// Seconds between the samples of two driven paths that [`passing_point`] compares.
const PASSING_SAMPLE: f64 = 0.2;

/// Paths farther apart than this everywhere do not meet, m.
const PASSING_RANGE: f64 = 3.0;

/// Where car `by` came closest to a place car `to` had been at earlier, if within
/// [`PASSING_RANGE`]: that place on `by`'s path, and how many seconds later `by` came.
pub(super) fn passing_point(rec: &Recording, by: u32, to: u32) -> Option<([f64; 2], f64)> {
    let sampled = |id: u32| {
        let mut out: Vec<(f64, [f64; 2])> = Vec::new();
        for f in &rec.frames {
            if out.last().is_some_and(|(t, _)| f.time - t < PASSING_SAMPLE) {
                continue;
            }
            if let Some(c) = active_car(f, id) {
                out.push((f.time, [c.state[0], c.state[1]]));
            }
        }
        out
    };
    let (mine, theirs) = (sampled(by), sampled(to));
    let mut best: Option<(f64, [f64; 2], f64)> = None;
    for &(t, p) in &mine {
        for &(u, q) in theirs.iter().take_while(|(u, _)| *u < t) {
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            if d < PASSING_RANGE && best.is_none_or(|b| d < b.0) {
                best = Some((d, p, t - u));
            }
        }
    }
    best.map(|(_, at, later)| (at, later))
}
