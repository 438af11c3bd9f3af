#!/usr/bin/env python3
"""Tests of the Python robot driver: the message layouts against the contract, the car model,
and real-time runs of one_route, clutter and four_agents through it with --world external.

    python3 examples/python-driver/test_driver.py            # from the repository root

It needs iceoryx2 (requirements.txt) and a build of fleet: target/release/fleet, or the
binary named by $FLEET (CI names the test build's target/debug/fleet). Standard library only
(unittest); exit status 0 when every test passed.
"""

import ctypes
import json
import math
import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import fleet_bus as bus  # noqa: E402
import fleet_driver  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(HERE))
FLEET = os.environ.get("FLEET", os.path.join(ROOT, "target", "release", "fleet"))

# The largest tracking error each run may show (m, the monitor's figure: a car's distance from
# its own published trajectory). Measured on this 2-core machine with the other processes of the
# run: one_route under 0.1 mm, clutter about 40 mm, four_agents 24 to 47 mm over ten runs; the
# driver integrates its cars itself, a little unlike the agents' model. The bounds leave room for
# a loaded machine (load average 6 to 9 took four_agents to about 100 mm). A car model
# that is off fails these runs another way: with Kn's coefficients reversed, one_route's car never
# reached its goal (exit 4).
TRACKING_BOUND = {"one_route": 0.05, "clutter": 0.15, "four_agents": 0.35}


def offsets(struct):
    return {name: getattr(struct, name).offset for name, _ in struct._fields_}


class LayoutTest(unittest.TestCase):
    """The ctypes messages are the contract's layouts (docs/contract.md, ipc-types/src/msg)."""

    def test_sizes_and_alignment(self):
        sizes = {
            bus.Header: 32, bus.RobotState: 80, bus.ObstacleMsg: 336,
            bus.Perception: 48 + 256 * 336, bus.Command: 64, bus.ClockTick: 48,
        }
        for struct, size in sizes.items():
            self.assertEqual(ctypes.sizeof(struct), size, struct.__name__)
            self.assertEqual(ctypes.alignment(struct), 8, struct.__name__)

    def test_offsets(self):
        self.assertEqual(offsets(bus.Header),
                         {"sender": 0, "_pad": 4, "seq": 8, "sim_time": 16, "tick": 24})
        self.assertEqual(offsets(bus.RobotState), {
            "header": 0, "id": 32, "flags": 36, "x": 40, "y": 48, "theta": 56, "v": 64,
            "delta": 72})
        self.assertEqual(offsets(bus.ObstacleMsg), {
            "id": 0, "kind": 4, "n_vertices": 8, "_pad": 12, "center": 16, "velocity": 32,
            "radius": 48, "size": 56, "angle": 72, "vertices": 80})
        self.assertEqual(offsets(bus.Perception),
                         {"header": 0, "robot": 32, "count": 36, "sensing_range": 40,
                          "obstacles": 48})
        self.assertEqual(offsets(bus.Command), {
            "header": 0, "robot": 32, "flags": 36, "steer": 40, "throttle": 48, "v_ref": 56})
        self.assertEqual(offsets(bus.ClockTick),
                         {"header": 0, "phase": 32, "live_agents": 36, "control_dt": 40})

    def test_type_names(self):
        for struct, name in [(bus.RobotState, "fleet::RobotState"),
                             (bus.Perception, "fleet::Perception"),
                             (bus.Command, "fleet::Command"),
                             (bus.ClockTick, "fleet::ClockTick")]:
            self.assertEqual(struct.type_name(), name)

    def test_plan_ticks_and_limits(self):
        ticks = [k for k in range(13) if bus.is_plan_tick(k, 25.0, 10.0)]
        self.assertEqual(ticks, [0, 3, 5, 8, 10])
        q = bus.Qos(4)
        self.assertEqual((q.max_subscribers, q.max_nodes, q.max_notifiers, q.max_listeners),
                         (11, 13, 11, 11))

    def test_bad_messages_are_refused_with_their_field(self):
        cmd = bus.Command(robot=1, steer=float("nan"))
        with self.assertRaisesRegex(bus.InvalidMessage, "steer"):
            bus.validate_command(cmd, [1])
        with self.assertRaisesRegex(bus.InvalidMessage, "robot = 2"):
            bus.validate_command(bus.Command(robot=2), [1])
        with self.assertRaisesRegex(bus.InvalidMessage, "phase = 7"):
            bus.validate_clock(bus.ClockTick(phase=7), [1])
        with self.assertRaises(ValueError):
            bus.check_run_id("a_b")


def car(**overrides):
    params = {**fleet_driver.VEHICLE_DEFAULTS, **overrides}
    return fleet_driver.Car(params, 0.0, 0.0, 0.0, 0.0, 0.01)


class CarTest(unittest.TestCase):
    """The simulated car behaves as fleet's vehicle model (vehicle/src/plant.rs)."""

    def test_acceleration_is_clamped_and_there_is_no_reversing(self):
        c = car()
        for _ in range(50):
            c.step(0.0, 1.0)  # full throttle asks for far more than max_accel
        self.assertAlmostEqual(c.v, 3.0 * 0.5, places=9)
        for _ in range(100):
            c.step(0.0, fleet_driver.FULL_BRAKE_THROTTLE)
        self.assertEqual(c.v, 0.0)
        self.assertAlmostEqual(c.x, 0.5 * 1.5 * 0.5 + 1.5 ** 2 / (2 * 5.0), places=3)

    def test_hold_throttle_holds_the_speed_with_kn_in_its_order(self):
        c = car()
        c.v = 3.0
        u = c.hold_throttle(3.0)
        # Kn(3) = 0.1013 * 9 + 0.5788 * 3 + 49.1208
        self.assertAlmostEqual(u, 3.0 / (0.1013 * 9 + 0.5788 * 3 + 49.1208), places=12)
        for _ in range(300):
            c.step(0.0, u)
        self.assertAlmostEqual(c.v, 3.0, places=9)
        self.assertAlmostEqual(c.x, 9.0, places=6)

    def test_speed_is_not_capped_at_max_speed(self):
        c = car(max_speed=1.0)
        for _ in range(100):
            c.step(0.0, 1.0)
        self.assertGreater(c.v, 2.9)

    def test_steering_slews_then_stops_at_max_steer(self):
        c = car()
        c.step(1.0, 0.0)
        self.assertAlmostEqual(c.delta, 1.2 * 0.01, places=12)
        for _ in range(300):
            c.step(1.0, 0.0)
        self.assertLessEqual(c.delta, 0.6)
        self.assertAlmostEqual(c.delta, 0.6, places=6)

    def test_a_turn_follows_the_bicycle(self):
        c = car()
        c.v, c.delta = 2.0, 0.3
        u = c.hold_throttle(2.0)
        for _ in range(100):
            c.step(0.3, u)
        self.assertAlmostEqual(c.theta, 2.0 / 2.0 * math.tan(0.3) * 1.0, places=9)

    def test_dead_time_delays_the_throttle(self):
        c = car(dead_time=0.2)
        for _ in range(20):
            c.step(0.0, 1.0)
        self.assertEqual(c.v, 0.0)
        c.step(0.0, 1.0)
        self.assertGreater(c.v, 0.0)


class ScenarioTest(unittest.TestCase):
    def test_defaults_overrides_and_obstacle_ids(self):
        s = fleet_driver.Scenario("""
name = "t"
seed = 1
duration = 5.0
[world]
bounds = [0.0, 0.0, 10.0, 10.0]
sensing_range = 2.0
[vehicle]
max_speed = 3.0
[[agent]]
id = 7
start = { x = 1.0, y = 2.0, theta = 0.5 }
goal = { x = 9.0, y = 9.0 }
vehicle = { wheelbase = 2.5 }
[[obstacle]]
shape = "circle"
center = [5.0, 5.0]
radius = 1.0
[[obstacle]]
shape = "polygon"
points = [[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]]
velocity = [1.0, 0.0]
""", "test")
        v = s.agents[0]["vehicle"]
        self.assertEqual((v["max_speed"], v["wheelbase"], v["kn"]),
                         (3.0, 2.5, [0.1013, 0.5788, 49.1208]))
        self.assertEqual((s.control_hz, s.plan_hz, s.substeps, s.on_goal), (25.0, 10.0, 4, "park"))
        self.assertEqual([o.id for o in s.obstacles], [0, 1])
        # A polygon's centre is its area centroid.
        self.assertAlmostEqual(s.obstacles[1].center[0], 4.0 / 3.0, places=12)
        self.assertAlmostEqual(s.obstacles[1].center[1], 1.0, places=12)
        msg = bus.ObstacleMsg()
        s.obstacles[1].message(2.0, msg)
        self.assertEqual((msg.kind, msg.n_vertices, msg.vertices[1][0]), (bus.POLYGON, 3, 6.0))

    def test_a_scenario_without_agents_is_refused(self):
        with self.assertRaisesRegex(fleet_driver.ScenarioError, "agent"):
            fleet_driver.Scenario("duration = 1.0\n[world]\nbounds = [0, 0, 1, 1]\n", "x")


def lines_of(stream, sink):
    """Copies ``stream``'s lines into queue ``sink``, then None at its end."""
    for line in stream:
        sink.put(line)
    sink.put(None)


class ExternalWorldTest(unittest.TestCase):
    """fleet run NAME --world external, the driver in the world's place, in real time."""

    @classmethod
    def setUpClass(cls):
        if not os.access(FLEET, os.X_OK):
            raise AssertionError(f"no fleet binary at {FLEET}: cargo build --release --bin fleet "
                                 "(or set $FLEET)")

    def start(self, name):
        """Starts the launcher on ``name`` and, once it waits for the robots, the driver; the
        run id, the run directory, both processes, the launcher's stderr and stdout (queues of
        lines) with what it said so far, and the driver's stderr (a queue)."""
        run_id = f"py-{name.replace('_', '-')}-{os.getpid()}"
        work = tempfile.mkdtemp(prefix=f"fleet-py-{name}-")
        self.addCleanup(shutil.rmtree, work, True)
        out = os.path.join(work, "run")
        launcher = subprocess.Popen(
            [FLEET, "run", name, "--world", "external", "--run-id", run_id, "--out", out,
             "--progress", "plain"],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.addCleanup(launcher.stderr.close)
        self.addCleanup(launcher.stdout.close)
        self.addCleanup(lambda: launcher.poll() is None and launcher.kill())
        err, summary = queue.Queue(), queue.Queue()
        threading.Thread(target=lines_of, args=(launcher.stderr, err), daemon=True).start()
        threading.Thread(target=lines_of, args=(launcher.stdout, summary), daemon=True).start()
        # The order of docs/contract.md: the launcher first; the driver once it waits for
        # the robots (its agents and monitor are up, the scenario is registered).
        said = []
        self.await_line(err, said, "waiting for the robots", "the launcher")
        driver = subprocess.Popen(
            [sys.executable, os.path.join(HERE, "fleet_driver.py"), "--run-id", run_id],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            text=True)
        self.addCleanup(driver.stderr.close)
        self.addCleanup(lambda: driver.poll() is None and driver.kill())
        driver_err = queue.Queue()
        threading.Thread(target=lines_of, args=(driver.stderr, driver_err), daemon=True).start()
        return run_id, out, launcher, err, summary, said, driver, driver_err

    def await_line(self, lines, seen, needle, who, timeout=120):
        """Reads ``lines`` (a queue) into ``seen`` until a line holds ``needle``."""
        deadline = time.monotonic() + timeout
        while not any(needle in line for line in seen):
            try:
                line = lines.get(timeout=max(deadline - time.monotonic(), 0.01))
            except queue.Empty:
                self.fail(f"{who} did not say {needle!r} within {timeout} s: {''.join(seen)}")
            self.assertIsNotNone(line, f"{who} ended: {''.join(seen)}")
            seen.append(line)

    def finish(self, launcher, driver, timeout, *streams):
        """Waits for both processes (at most ``timeout`` s) and returns the rest of each
        stream (queues of lines, read to their end) as text."""
        try:
            driver.wait(timeout=timeout)
            launcher.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.fail("the run did not end in time")
        texts = []
        for lines, before in streams:
            while (line := lines.get(timeout=60)) is not None:
                before.append(line)
            texts.append("".join(before))
        return texts

    def assert_no_files_left(self, run_id):
        self.assertEqual(
            [f for f in os.listdir("/dev/shm") if f.startswith(bus.run_prefix(run_id))], [],
            "the run left files in /dev/shm")

    def drive(self, name):
        run_id, out, launcher, err, summary, said, driver, driver_err = self.start(name)
        with open(fleet_driver.registered_scenario(run_id), encoding="utf-8") as f:
            duration = fleet_driver.Scenario(f.read(), name).duration
        said, summary, drove = self.finish(launcher, driver, duration + 120, (err, said),
                                           (summary, []), (driver_err, []))
        context = f"\n--- launcher\n{summary}{said}\n--- driver\n{drove}"
        self.assertEqual(launcher.returncode, 0, context)
        self.assertEqual(driver.returncode, 0, context)
        # The driver left before the run's files went: no port lost its files under it.
        self.assertNotIn("static storage was already removed", drove, context)
        self.assertNotIn("still holds ports", said, context)
        with open(os.path.join(out, "report.json"), encoding="utf-8") as f:
            report = json.load(f)
        self.assertEqual(report["world"], "external")
        self.assertEqual(report["summary"]["collisions"], 0, context)
        self.assertEqual(report["dead_agents"], [], context)
        self.assertTrue(all(a["reached_goal"] for a in report["agents"]), context)
        self.assertEqual(report["summary"]["agents_at_goal"], report["summary"]["agents"])
        tracking = report["max_tracking_error"]
        self.assertIsNotNone(tracking, "no tracking error measured")
        print(f"\n{name}: makespan {report['summary']['makespan']} s, largest tracking error "
              f"{1000 * tracking['distance']:.1f} mm (agent {tracking['agent']}); driver: "
              f"{drove.strip().splitlines()[-1]}", file=sys.stderr)
        self.assertLess(tracking["distance"], TRACKING_BOUND[name], context)
        self.assert_no_files_left(run_id)

    def test_an_interrupted_run_stops_the_driver_before_its_files_go(self):
        run_id, _, launcher, err, summary, said, driver, driver_err = self.start("one_route")
        # The monitor's first progress line: the driver's states are arriving.
        self.await_line(err, said, "agents at goal", "the launcher")
        launcher.send_signal(signal.SIGINT)
        said, _, drove = self.finish(launcher, driver, 60, (err, said), (summary, []),
                                     (driver_err, []))
        context = f"\n--- launcher\n{said}\n--- driver\n{drove}"
        self.assertEqual(launcher.returncode, 130, context)
        self.assertEqual(driver.returncode, 1, context)
        self.assertIn("the run interrupted", drove, context)
        self.assertNotIn("static storage was already removed", drove, context)
        self.assertNotIn("still holds ports", said, context)
        self.assert_no_files_left(run_id)

    def test_one_route(self):
        self.drive("one_route")

    def test_clutter(self):
        self.drive("clutter")

    def test_four_agents(self):
        self.drive("four_agents")


if __name__ == "__main__":
    unittest.main(verbosity=2)
