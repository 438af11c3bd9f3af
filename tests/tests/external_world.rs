//! `fleet run --world external`: no simulated world; this test plays the robot's driver,
//! publishing the state and perception topics by the README's contract and applying the agent's
//! commands to its own model of the car, as a real robot's driver would.

use ipc_types::bus::Bus;
use ipc_types::names::RunId;
use ipc_types::{
    is_plan_tick, Command, Header, Inbox, Outbox, Perception, RobotState, StateFlags, WaitOutcome,
};
use std::process::{Command as Process, Stdio};
use std::time::Duration;
use tests::{assert_no_leftovers, fleet_exe, run_id, test_dir};
use vehicle::{Actuation, CarState, Plant};

#[test]
fn a_robot_driver_in_the_worlds_place_drives_the_car_to_its_goal() {
    let scenario = scenarios::load_named("one_route").expect("built-in");
    let spec = scenario.agents[0].clone();
    let id = run_id("external_world");
    let run = RunId::new(&id).unwrap();
    let bus = Bus::open(&run, 1, "robot-driver").unwrap();
    let mut state_out: Outbox<RobotState> = bus.outbox(&run.robot_state(spec.id), 0).unwrap();
    let mut perception_out: Outbox<Perception> =
        bus.outbox(&run.robot_perception(spec.id), 0).unwrap();
    let commands: Inbox<Command> = bus.inbox(&run.robot_command(spec.id), 16).unwrap();
    let waiter = bus.waiter(&[&commands]).unwrap();

    let dir = test_dir("external_world").join("run");
    let mut fleet = Process::new(fleet_exe())
        .args([
            "run",
            "one_route",
            "--world",
            "external",
            "--progress",
            "off",
            "--run-id",
            &id,
            "--out",
        ])
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("fleet starts");

    let start = CarState {
        x: spec.start.x,
        y: spec.start.y,
        theta: spec.start.theta,
        v: spec.start.speed,
        delta: 0.0,
    };
    let mut car = Plant::new(spec.vehicle, start, scenario.timing.physics_dt);
    let steps = scenario.physics_steps_per_control();
    let (dt, ids) = (scenario.control_period(), [spec.id]);
    let mut done = false;
    let mut tick = 0u64;
    while !done && (tick as f64) * dt < scenario.duration {
        let t = tick as f64 * dt;
        let header = Header {
            sim_time: t,
            tick,
            ..Header::default()
        };
        let s = car.state();
        // Resend this tick until the agent answers it (it may still be starting up).
        let command = loop {
            if is_plan_tick(tick, scenario.timing.control_hz, scenario.timing.plan_hz) {
                perception_out
                    .send(&Perception {
                        header,
                        robot: spec.id,
                        ..Perception::default()
                    })
                    .unwrap();
            }
            let state = RobotState {
                header,
                id: spec.id,
                flags: StateFlags::ACTIVE,
                x: s.x,
                y: s.y,
                theta: s.theta,
                v: s.v,
                delta: s.delta,
            };
            state_out.send(&state).unwrap();
            let mut answer = None;
            for _ in 0..50 {
                if let Some(c) = commands
                    .receive(&ids)
                    .unwrap()
                    .filter(|c| c.header.tick == tick || c.flags & Command::DONE != 0)
                {
                    answer = Some(c);
                    break;
                }
                if waiter.wait(Duration::from_millis(100)).unwrap() == WaitOutcome::Terminate {
                    panic!("interrupted");
                }
            }
            if let Some(c) = answer {
                break c;
            }
            assert!(
                fleet.try_wait().unwrap().is_none(),
                "fleet ended before the car arrived"
            );
        };
        if command.flags & Command::DONE != 0 {
            done = true;
            continue;
        }
        for _ in 0..steps {
            car.step(Actuation {
                steer: command.steer,
                throttle: command.throttle,
            });
        }
        tick += 1;
    }
    assert!(done, "the agent never said it reached its goal");
    let status = fleet.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["world"], "external");
    assert_eq!(report["agents"][0]["reached_goal"], true);
    let end = car.state();
    assert!((end.x - spec.goal.x).hypot(end.y - spec.goal.y) <= spec.goal.radius);
    drop(waiter);
    drop((commands, state_out, perception_out, bus));
    ipc_types::bus::remove_run_files(&run);
    assert_no_leftovers(&id);
}
