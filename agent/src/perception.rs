//! What the agent senses, from the bus form to the planner's: obstacles as seen at the
//! perception's time, with their velocities.

use ipc_types::{ObstacleKind, Perception};
use scenarios::{Obstacle, ObstacleShape};

/// The obstacles of a (validated) perception message, positioned as at `header.sim_time`.
pub fn obstacles(p: &Perception) -> Vec<Obstacle> {
    p.valid_obstacles()
        .iter()
        .filter_map(|o| {
            let shape = match o.kind()? {
                ObstacleKind::Circle => ObstacleShape::Circle {
                    center: o.center,
                    radius: o.radius,
                },
                ObstacleKind::Rect => ObstacleShape::Rect {
                    center: o.center,
                    size: o.size,
                    angle: o.angle,
                },
                ObstacleKind::Polygon => {
                    let n = (o.n_vertices as usize).min(o.vertices.len());
                    ObstacleShape::Polygon {
                        points: o.vertices[..n].to_vec(),
                    }
                }
            };
            Some(Obstacle {
                id: o.id,
                shape,
                velocity: o.velocity,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::ObstacleMsg;

    #[test]
    fn every_shape_comes_back_as_sent() {
        let mut p = Perception {
            count: 3,
            ..Perception::default()
        };
        p.obstacles[0] = ObstacleMsg {
            id: 4,
            kind: 1,
            center: [1.0, 2.0],
            radius: 0.5,
            velocity: [1.0, 0.0],
            ..Default::default()
        };
        p.obstacles[1] = ObstacleMsg {
            id: 5,
            kind: 2,
            center: [3.0, 4.0],
            size: [2.0, 1.0],
            angle: 0.3,
            ..Default::default()
        };
        let mut poly = ObstacleMsg {
            id: 6,
            kind: 3,
            n_vertices: 3,
            ..Default::default()
        };
        poly.vertices[..3].copy_from_slice(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        p.obstacles[2] = poly;
        let o = obstacles(&p);
        assert_eq!(o.len(), 3);
        assert_eq!(
            o[0].shape,
            ObstacleShape::Circle {
                center: [1.0, 2.0],
                radius: 0.5
            }
        );
        assert_eq!(o[0].velocity, [1.0, 0.0]);
        assert_eq!(
            o[1].shape,
            ObstacleShape::Rect {
                center: [3.0, 4.0],
                size: [2.0, 1.0],
                angle: 0.3
            }
        );
        assert_eq!(
            o[2].shape,
            ObstacleShape::Polygon {
                points: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
            }
        );
    }
}
