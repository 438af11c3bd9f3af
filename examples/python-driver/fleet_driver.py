#!/usr/bin/env python3
"""A robot driver for fleet in Python: it simulates the cars of a scenario itself and speaks
only the topic contract (docs/contract.md), in real time.

    fleet run four_agents --world external --run-id demo       # terminal 1, first
    python3 fleet_driver.py --run-id demo                       # terminal 2

What a real robot's driver does, with a simulated car in the robot's place: every control
period it publishes each robot's ``robot/<id>/state`` (and, on planning ticks, its
``robot/<id>/perception`` first), then applies the newest ``robot/<id>/command`` for the next
period, braking a car whose commands are older than the 0.2 s watchdog. A car whose agent says
DONE parks (braked to rest) or, with ``on_goal = "leave"``, leaves: its last states carry flags
0. It stops when the run's clock says the run is over.

The cars are the kinematic bicycle of fleet's vehicle model (SPEC 1): a first-order steering
lag with a slew-rate limit, the longitudinal channel ``v' = (Kn(v) u - v) / tau_v`` clamped to
``[-max_decel, max_accel]`` with an optional dead time, no reversing. Standard library and
iceoryx2 only; Python 3.11 or newer (``tomllib``).
"""

import argparse
import math
import os
import signal
import sys
import time

import fleet_bus as bus

try:
    import tomllib
except ImportError:  # pragma: no cover - Python < 3.11
    sys.exit("fleet_driver.py needs Python 3.11 or newer (for tomllib)")

# fleet's defaults (scenarios/src/model.rs, vehicle/src/params.rs): what a scenario that leaves
# a key out gets.
VEHICLE_DEFAULTS = {
    "wheelbase": 2.0,
    "length": 3.0,
    "width": 1.6,
    "rear_overhang": 0.5,
    "max_steer": 0.6,
    "steer_tau": 0.1,
    "steer_rate": 1.2,
    "max_speed": 4.0,
    "max_accel": 3.0,
    "max_decel": 5.0,
    "speed_tau": 12.0,
    "kn": [0.1013, 0.5788, 49.1208],  # [c2, c1, c0]: Kn(v) = c2 v^2 + c1 v + c0
    "dead_time": 0.0,
}
TIMING_DEFAULTS = {"plan_hz": 10.0, "control_hz": 25.0, "physics_dt": 0.01}

# So negative that the acceleration clamp gives exactly -max_decel (vehicle::FULL_BRAKE_THROTTLE).
FULL_BRAKE_THROTTLE = -1.0e12

# With no end on the clock this long (robots' time) after the scenario's duration, the driver
# gives up: the launcher is gone without saying so (kill -9).
END_GRACE = 10.0


class ScenarioError(ValueError):
    """A scenario this driver cannot simulate; the message says where."""


def wrap_angle(a):
    """An angle in (-pi, pi]."""
    if -math.pi < a <= math.pi:
        return a
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


class Car:
    """One simulated car: the state is the rear-axle centre (x, y), heading theta, speed v and
    steering angle delta; ``step`` integrates one physics step as fleet's plant does."""

    def __init__(self, params, x, y, theta, v, dt):
        self.p = params
        self.x, self.y, self.theta, self.v, self.delta = x, y, theta, v, 0.0
        self.dt = dt
        steps = round(params["dead_time"] / dt)
        self.delay = [self.hold_throttle(v)] * steps if steps > 0 else []
        self.head = 0

    def kn(self, v):
        c2, c1, c0 = self.p["kn"]
        return c2 * v * v + c1 * v + c0

    def hold_throttle(self, v):
        """The throttle that holds speed ``v``: u = v / Kn(v)."""
        return max(v, 0.0) / max(self.kn(max(v, 0.0)), 1e-9)

    def accel(self, v, u):
        a = (self.kn(v) * u - v) / self.p["speed_tau"]
        a = min(max(a, -self.p["max_decel"]), self.p["max_accel"])
        # No reversing: brakes hold a stopped car.
        return 0.0 if v <= 0.0 and a < 0.0 else a

    def steer_lag(self, delta, target):
        """delta' = clamp((target - delta) / tau, -rate, rate), solved exactly over a step."""
        p, dt = self.p, self.dt
        gap = target - delta
        slew_gap = p["steer_rate"] * p["steer_tau"]
        if abs(gap) <= slew_gap:
            return target - gap * math.exp(-dt / p["steer_tau"])
        sign = 1.0 if gap > 0 else -1.0
        if abs(gap) - slew_gap >= p["steer_rate"] * dt:
            return delta + sign * p["steer_rate"] * dt
        slewing = (abs(gap) - slew_gap) / p["steer_rate"]
        return target - sign * slew_gap * math.exp(-(dt - slewing) / p["steer_tau"])

    def step(self, steer, throttle):
        p, dt = self.p, self.dt
        if self.delay:
            throttle, self.delay[self.head] = self.delay[self.head], throttle
            self.head = (self.head + 1) % len(self.delay)
        if math.isnan(throttle):
            throttle = FULL_BRAKE_THROTTLE
        v = max(self.v, 0.0)
        delta = min(max(self.delta, -p["max_steer"]), p["max_steer"])
        target = delta if math.isnan(steer) else min(max(steer, -p["max_steer"]), p["max_steer"])
        delta_next = min(max(self.steer_lag(delta, target), -p["max_steer"]), p["max_steer"])
        # Speed: Heun's method; a saturated acceleration is integrated exactly.
        a0 = self.accel(v, throttle)
        a1 = self.accel(max(v + dt * a0, 0.0), throttle)
        v_next = max(v + 0.5 * dt * (a0 + a1), 0.0)
        # Pose: the trapezoidal rule over both ends of the step, the heading first.
        theta_next = self.theta + 0.5 * dt / p["wheelbase"] * (
            v * math.tan(delta) + v_next * math.tan(delta_next))
        self.x += 0.5 * dt * (v * math.cos(self.theta) + v_next * math.cos(theta_next))
        self.y += 0.5 * dt * (v * math.sin(self.theta) + v_next * math.sin(theta_next))
        self.theta = wrap_angle(theta_next)
        self.v = v_next
        self.delta = delta_next


def polygon_centroid(points):
    """The area centroid (the vertex mean for a degenerate polygon), as fleet computes it."""
    ox, oy = points[0]
    rel = [(x - ox, y - oy) for x, y in points]
    a2 = sum(rel[i][0] * rel[(i + 1) % len(rel)][1] - rel[(i + 1) % len(rel)][0] * rel[i][1]
             for i in range(len(rel)))
    scale = max(max(abs(x), abs(y)) for x, y in rel)
    if len(rel) >= 3 and abs(a2) > 1e-12 * scale * scale:
        cx = cy = 0.0
        for i in range(len(rel)):
            (ax, ay), (bx, by) = rel[i], rel[(i + 1) % len(rel)]
            cross = ax * by - bx * ay
            cx += (ax + bx) * cross
            cy += (ay + by) * cross
        return [ox + cx / (3.0 * a2), oy + cy / (3.0 * a2)]
    return [sum(p[0] for p in points) / len(points), sum(p[1] for p in points) / len(points)]


class Obstacle:
    """A scenario obstacle: its id is its index in the file, from 0."""

    def __init__(self, index, raw):
        where = f"obstacle[{index}]"
        self.id = index
        self.shape = raw.get("shape")
        self.velocity = list(raw.get("velocity", [0.0, 0.0]))
        try:
            if self.shape in ("circle", "rect"):
                self.center = list(raw["center"])
                if self.shape == "circle":
                    self.radius = float(raw["radius"])
                    self.bounding = self.radius
                else:
                    self.size = list(raw["size"])
                    self.angle = float(raw.get("angle", 0.0))
                    self.bounding = 0.5 * math.hypot(*self.size)
            elif self.shape == "polygon":
                self.points = [list(p) for p in raw["points"]]
                if not 3 <= len(self.points) <= bus.MAX_POLYGON_VERTICES:
                    raise ScenarioError(f"{where}.points: 3 to 16 points, got {len(self.points)}")
                self.center = polygon_centroid(self.points)
                self.bounding = max(math.hypot(x - self.center[0], y - self.center[1])
                                    for x, y in self.points)
            else:
                raise ScenarioError(f"{where}.shape: circle, rect or polygon, got {self.shape!r}")
        except KeyError as e:
            raise ScenarioError(f"{where}: {e.args[0]} is missing") from None

    def message(self, t, out):
        """Fills ``out`` (an ObstacleMsg) with this obstacle as at time ``t``."""
        dx, dy = self.velocity[0] * t, self.velocity[1] * t
        out.id = self.id
        out.center[0], out.center[1] = self.center[0] + dx, self.center[1] + dy
        out.velocity[0], out.velocity[1] = self.velocity
        if self.shape == "circle":
            out.kind = bus.CIRCLE
            out.radius = self.radius
        elif self.shape == "rect":
            out.kind = bus.RECT
            out.size[0], out.size[1] = self.size
            out.angle = self.angle
        else:
            out.kind = bus.POLYGON
            out.n_vertices = len(self.points)
            for slot, (x, y) in zip(out.vertices, self.points):
                slot[0], slot[1] = x + dx, y + dy


class Scenario:
    """What the driver needs of a fleet scenario file: timing, duration, what a car does at its
    goal, the sensing range, every agent's start and vehicle, the obstacles."""

    def __init__(self, text, origin):
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ScenarioError(f"{origin}: not TOML: {e}") from None
        try:
            self.duration = float(raw["duration"])
            timing = {**TIMING_DEFAULTS, **raw.get("timing", {})}
            self.control_hz = float(timing["control_hz"])
            self.plan_hz = float(timing["plan_hz"])
            self.physics_dt = float(timing["physics_dt"])
            self.on_goal = raw.get("on_goal", "park")
            self.sensing_range = raw["world"].get("sensing_range")
            fleet_vehicle = {**VEHICLE_DEFAULTS, **raw.get("vehicle", {})}
            self.agents = []
            for i, a in enumerate(raw.get("agent", [])):
                start = a["start"]
                self.agents.append({
                    "id": int(a["id"]),
                    "start": (float(start["x"]), float(start["y"]), float(start["theta"]),
                              float(start.get("speed", 0.0))),
                    "vehicle": {**fleet_vehicle, **a.get("vehicle", {})},
                })
        except KeyError as e:
            raise ScenarioError(f"{origin}: {e.args[0]} is missing") from None
        if not self.agents:
            raise ScenarioError(f"{origin}: no [[agent]]")
        if self.on_goal not in ("park", "leave"):
            raise ScenarioError(f"{origin}: on_goal must be \"park\" or \"leave\"")
        self.obstacles = [Obstacle(i, o) for i, o in enumerate(raw.get("obstacle", []))]
        self.control_dt = 1.0 / self.control_hz
        self.substeps = max(1, round(self.control_dt / self.physics_dt))


def registered_scenario(run_id):
    """Where the launcher leaves the scenario of a running run: <temp dir>/fleet-runs/<run-id>/
    scenario.toml (the temp dir is $TMPDIR, else /tmp, as Rust's std::env::temp_dir)."""
    return os.path.join(os.environ.get("TMPDIR") or "/tmp", "fleet-runs", run_id, "scenario.toml")


class Robot:
    """One robot: its car, its ports, and what its agent has told it."""

    def __init__(self, spec, scenario, node):
        self.id = spec["id"]
        x, y, theta, v = spec["start"]
        self.car = Car(spec["vehicle"], x, y, theta, v, scenario.physics_dt)
        # Before its first command a car holds its start speed, straight ahead (as fleet's world).
        self.steer, self.throttle = 0.0, self.car.hold_throttle(v)
        self.command_time = None  # robots' time of the tick the newest command was applied at
        self.status = "driven"  # "parked" or "left" once its agent said DONE
        self.watchdog = False
        rid = self.id
        self.state_out = bus.Outbox(node, f"robot/{rid}/state", bus.RobotState)
        self.perception_out = bus.Outbox(node, f"robot/{rid}/perception", bus.Perception)
        self.commands = bus.Inbox(node, f"robot/{rid}/command", bus.Command,
                                  bus.COMMAND_BUFFER, bus.validate_command)
        self.driven_states = 0  # states published while its agent drives it
        self.answered = set()  # ticks whose command arrived
        self.late = 0  # commands that arrived after the next state was due

    def flags(self):
        if self.status == "left":
            return 0
        return bus.ACTIVE | (bus.WATCHDOG if self.watchdog else 0)

    def close(self):
        for port in (self.state_out, self.perception_out, self.commands):
            port.close()


class Driver:
    def __init__(self, scenario, run_id, log=None):
        self.scenario = scenario
        self.log = log or (lambda line: print(f"fleet_driver: {line}", file=sys.stderr,
                                              flush=True))
        ids = [a["id"] for a in scenario.agents]
        self.node = bus.Bus(run_id, ids, "python-driver")
        self.robots = [Robot(a, scenario, self.node) for a in scenario.agents]
        self.clock = bus.Inbox(self.node, "clock", bus.ClockTick, bus.CLOCK_BUFFER,
                               bus.validate_clock)
        self.perception = bus.Perception()
        self.stop_requested = False
        self.ticks = 0
        self.overruns = 0

    def publish(self, tick):
        """The tick's perception (planning ticks only) and states, in that order."""
        s, t = self.scenario, tick * self.scenario.control_dt
        plan = bus.is_plan_tick(tick, s.control_hz, s.plan_hz)
        for r in self.robots:
            header = bus.Header(sender=0, sim_time=t, tick=tick)
            if plan:
                self.sense(r, header, t)
                r.perception_out.send(self.perception)
            c = r.car
            if r.status == "driven":
                r.driven_states += 1
            r.state_out.send(bus.RobotState(header=header, id=r.id, flags=r.flags(), x=c.x,
                                            y=c.y, theta=c.theta, v=c.v, delta=c.delta))

    def sense(self, robot, header, t):
        """Every obstacle whose bounding disc comes within the sensing range of the rear axle
        (all of them without a range), as at time ``t``."""
        p, rng = self.perception, self.scenario.sensing_range
        p.header = header
        p.robot = robot.id
        p.sensing_range = -1.0 if rng is None else float(rng)
        count = 0
        for o in self.scenario.obstacles:
            cx, cy = o.center[0] + o.velocity[0] * t, o.center[1] + o.velocity[1] * t
            if rng is not None and math.hypot(cx - robot.car.x, cy - robot.car.y) - o.bounding > rng:
                continue
            if count < bus.MAX_OBSTACLES:
                p.obstacles[count] = bus.ObstacleMsg()
                o.message(t, p.obstacles[count])
                count += 1
        p.count = count

    def take_commands(self, tick):
        """Applies each robot's newest command answering ``tick`` or an earlier one; a DONE
        parks or removes the car. Counts the states answered (up to the agent's DONE) and the
        commands that came after the next state was due (late)."""
        now = tick * self.scenario.control_dt
        for r in self.robots:
            for cmd in r.commands.drain(self.log):
                if cmd.robot != r.id or cmd.flags & bus.HELLO:
                    continue
                if cmd.flags & bus.DONE:
                    if r.status == "driven":
                        r.answered.add(cmd.header.tick)
                        r.status = "left" if self.scenario.on_goal == "leave" else "parked"
                        self.log(f"robot {r.id} done at t = {now:.2f} s: it "
                                 f"{'leaves' if r.status == 'left' else 'parks'}")
                    continue
                if cmd.header.tick > tick or r.status != "driven":
                    continue
                r.answered.add(cmd.header.tick)
                if cmd.header.tick < tick:
                    r.late += 1
                r.steer, r.throttle = cmd.steer, cmd.throttle
                r.command_time = now

    def advance(self, tick):
        """Integrates every car over one control period from ``tick``."""
        now = tick * self.scenario.control_dt
        for r in self.robots:
            if r.status == "left":
                continue
            stale = r.command_time is not None and now - r.command_time > bus.WATCHDOG_TIMEOUT + 1e-9
            r.watchdog = stale and r.status == "driven"
            if r.status == "driven" and not stale:
                steer, throttle = r.steer, r.throttle
            else:
                # Watchdog, parked: full braking, the steering held where it is.
                steer, throttle = r.car.delta, FULL_BRAKE_THROTTLE
            for _ in range(self.scenario.substeps):
                r.car.step(steer, throttle)

    def run_end(self):
        """The phase of an end on the clock, if one came."""
        for c in self.clock.drain(self.log):
            if c.phase in (bus.FINISHED, bus.INTERRUPTED):
                return c.phase
        return None

    def run(self):
        """Drives the cars in real time until the clock says the run is over; the phase."""
        s = self.scenario
        started = time.monotonic()
        tick = 0
        while not self.stop_requested:
            self.publish(tick)
            self.ticks += 1
            due = started + (tick + 1) * s.control_dt
            wait = due - time.monotonic()
            if wait > 0:
                # Real-time pacing: the commands answering this tick arrive meanwhile.
                time.sleep(wait)
            else:
                self.overruns += 1
            self.take_commands(tick)
            phase = self.run_end()
            if phase is not None:
                return phase
            if tick * s.control_dt > s.duration + END_GRACE:
                self.log(f"no end of the run on the clock {END_GRACE:.0f} s after its duration: "
                         "giving up (is the launcher gone?)")
                return None
            self.advance(tick)
            tick += 1
        return bus.INTERRUPTED

    def summary(self):
        ticks = max(self.ticks, 1)
        parts = []
        for r in self.robots:
            parts.append(f"robot {r.id}: {r.status}, {len(r.answered)} of {r.driven_states} "
                         f"states answered, {r.late} commands late")
        return (f"{self.ticks} ticks, {self.overruns} overran ({100.0 * self.overruns / ticks:.1f} "
                "%); " + "; ".join(parts))

    def close(self):
        """Closes every port, then the node: the launcher removes the run's files once it is
        gone."""
        for r in self.robots:
            r.close()
        self.clock.close()
        self.robots, self.clock = [], None
        self.node.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run-id", required=True, help="the run id given to fleet run --run-id")
    ap.add_argument("--scenario", help="the scenario file (default: the running run's copy, "
                    "<temp dir>/fleet-runs/<run-id>/scenario.toml)")
    args = ap.parse_args(argv)
    try:
        bus.check_run_id(args.run_id)
    except ValueError as e:
        print(f"fleet_driver: {e}", file=sys.stderr)
        return 2
    path = args.scenario or registered_scenario(args.run_id)
    try:
        with open(path, encoding="utf-8") as f:
            scenario = Scenario(f.read(), path)
    except OSError as e:
        hint = "" if args.scenario else " (start fleet run --world external --run-id first)"
        print(f"fleet_driver: cannot read the scenario {path}: {e.strerror}{hint}",
              file=sys.stderr)
        return 2
    except ScenarioError as e:
        print(f"fleet_driver: {e}", file=sys.stderr)
        return 2
    driver = Driver(scenario, args.run_id)

    def stop(signum, _frame):
        driver.stop_requested = True

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    driver.log(f"driving {len(driver.robots)} robots of run {args.run_id} at "
               f"{scenario.control_hz:g} Hz")
    try:
        phase = driver.run()
    finally:
        summary = driver.summary()
        driver.close()
    ended = {bus.FINISHED: "finished", bus.INTERRUPTED: "interrupted"}.get(phase, "not ended")
    driver.log(f"the run {ended}: {summary}")
    return 0 if phase == bus.FINISHED else 1


if __name__ == "__main__":
    sys.exit(main())
