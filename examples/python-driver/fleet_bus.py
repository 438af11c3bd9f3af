"""fleet's topic contract in Python: message layouts, service names, limits, and the iceoryx2 ports.

Everything here is docs/contract.md written as code, for a robot driver that takes the place of
fleet's simulated world (``fleet run SCENARIO --world external``). It uses only the standard
library and iceoryx2's Python package (0.10, the version the Rust processes are built with).

The ctypes structures reproduce the Rust ``#[repr(C)]`` messages of ``ipc-types/src/msg/``
byte for byte; ``test_driver.py`` checks every size and offset against the contract.
"""

import ctypes
import math
import os

import iceoryx2 as iox2

# The iceoryx2 version the Rust processes are built with; another one may not talk to them.
ICEORYX2_VERSION = "0.10"

MAX_AGENTS = 64
MAX_OBSTACLES = 256
MAX_POLYGON_VERTICES = 16
TRAJECTORY_CAPACITY = 512

# RobotState.flags
ACTIVE = 1
WATCHDOG = 2
DEAD = 4
# Command.flags
HELLO = 1
DONE = 2
# ClockTick.phase
RUNNING = 1
FINISHED = 2
INTERRUPTED = 3
# ObstacleMsg.kind
CIRCLE = 1
RECT = 2
POLYGON = 3

# Seconds without a fresh command after which the car is braked to rest.
WATCHDOG_TIMEOUT = 0.2

# Subscriber buffers fleet uses (any size up to the service's 256 works).
COMMAND_BUFFER = 16
CLOCK_BUFFER = 16


class Header(ctypes.Structure):
    """The first 32 bytes of every message."""

    _fields_ = [
        ("sender", ctypes.c_uint32),  # 0 for the world (and so for a driver in its place)
        ("_pad", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),  # per publisher, from 0
        ("sim_time", ctypes.c_double),  # s
        ("tick", ctypes.c_uint64),  # control tick
    ]


class RobotState(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("id", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("x", ctypes.c_double),
        ("y", ctypes.c_double),
        ("theta", ctypes.c_double),
        ("v", ctypes.c_double),
        ("delta", ctypes.c_double),
    ]

    @staticmethod
    def type_name():
        return "fleet::RobotState"


class ObstacleMsg(ctypes.Structure):
    _fields_ = [
        ("id", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("n_vertices", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("center", ctypes.c_double * 2),
        ("velocity", ctypes.c_double * 2),
        ("radius", ctypes.c_double),
        ("size", ctypes.c_double * 2),
        ("angle", ctypes.c_double),
        ("vertices", (ctypes.c_double * 2) * MAX_POLYGON_VERTICES),
    ]


class Perception(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("robot", ctypes.c_uint32),
        ("count", ctypes.c_uint32),
        ("sensing_range", ctypes.c_double),  # negative: unlimited
        ("obstacles", ObstacleMsg * MAX_OBSTACLES),
    ]

    @staticmethod
    def type_name():
        return "fleet::Perception"


class Command(ctypes.Structure):
    _fields_ = [
        ("header", Header),  # tick: the state this answers
        ("robot", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("steer", ctypes.c_double),
        ("throttle", ctypes.c_double),
        ("v_ref", ctypes.c_double),
    ]

    @staticmethod
    def type_name():
        return "fleet::Command"


class ClockTick(ctypes.Structure):
    _fields_ = [
        ("header", Header),
        ("phase", ctypes.c_uint32),
        ("live_agents", ctypes.c_uint32),
        ("control_dt", ctypes.c_double),
    ]

    @staticmethod
    def type_name():
        return "fleet::ClockTick"


def run_prefix(run_id):
    """The iceoryx2 file prefix of a run: ``fleet_<run-id>_``, or ``fleet<domain>_<run-id>_``
    when ``FLEET_DOMAIN`` is set (a bus of its own, as fleet's processes started with it use)."""
    return "fleet" + os.environ.get("FLEET_DOMAIN", "") + "_" + run_id + "_"


def check_run_id(run_id):
    """Raises ValueError unless ``run_id`` is 1 to 32 characters of A-Z a-z 0-9 -."""
    ok = 1 <= len(run_id) <= 32 and all(c.isascii() and (c.isalnum() or c == "-") for c in run_id)
    if not ok:
        raise ValueError(
            f"invalid run id {run_id!r}: use 1 to 32 characters of A-Z a-z 0-9 -")
    return run_id


def service_name(run_id, topic):
    """``fleet/<run-id>/<topic>``, e.g. ``topic = "robot/1/state"``."""
    return f"fleet/{run_id}/{topic}"


def is_plan_tick(tick, control_hz, plan_hz):
    """Tick 0 and every tick at which ``floor(k * plan_hz / control_hz)`` increases."""
    if tick == 0:
        return True

    def periods(k):
        return math.floor(k * plan_hz / control_hz + 1e-9)

    return periods(tick) > periods(tick - 1)


class Qos:
    """The limits every service of a run with ``agents`` robots is created with. The first
    process to create a service fixes them; an opener asking for more is refused."""

    def __init__(self, agents):
        processes = agents + 3  # agents, world, monitor, launcher
        observers = 4
        self.max_publishers = 2
        self.max_subscribers = processes + observers
        self.max_nodes = processes + observers + 2
        self.max_notifiers = processes + observers
        self.max_listeners = processes + observers
        self.history = 1
        self.max_buffer = 256


class InvalidMessage(ValueError):
    """A received message that fails the contract's checks; the caller logs and skips it."""


def _finite(message, field, value):
    if not math.isfinite(value):
        raise InvalidMessage(f"{message}: field {field} is not finite ({value})")


def validate_header(message, header, known_ids):
    _finite(message, "header.sim_time", header.sim_time)
    if header.sender != 0 and header.sender not in known_ids:
        raise InvalidMessage(f"{message}: header.sender = {header.sender} is not known")


def validate_command(cmd, known_ids):
    validate_header("Command", cmd.header, known_ids)
    if cmd.robot not in known_ids:
        raise InvalidMessage(f"Command: robot = {cmd.robot} is not known")
    for field in ("steer", "throttle", "v_ref"):
        _finite("Command", field, getattr(cmd, field))


def validate_clock(tick, known_ids):
    validate_header("ClockTick", tick.header, known_ids)
    _finite("ClockTick", "control_dt", tick.control_dt)
    if tick.phase not in (RUNNING, FINISHED, INTERRUPTED):
        raise InvalidMessage(f"ClockTick: phase = {tick.phase} is not known")


class Outbox:
    """A publisher and the notifier of the service's paired event service: ``send`` stamps the
    header's sender and sequence number, sends a copy and notifies."""

    def __init__(self, bus, topic, payload, sender=0):
        pubsub, event = bus.services(topic, payload)
        self.name = service_name(bus.run_id, topic)
        self._publisher = pubsub.publisher_builder().create()
        self._notifier = event.notifier_builder().create()
        self._services = (pubsub, event)
        self._sender = sender
        self._seq = 0

    def send(self, msg):
        msg.header.sender = self._sender
        msg.header.seq = self._seq
        self._publisher.send_copy(msg)
        self._seq += 1
        self._notifier.notify()

    def close(self):
        self._publisher.delete()
        self._notifier.delete()
        self._services = None


class Inbox:
    """A subscriber; ``drain`` yields every queued message that passes ``validate`` and reports
    the others through ``on_invalid``."""

    def __init__(self, bus, topic, payload, buffer, validate):
        pubsub, event = bus.services(topic, payload)
        self.name = service_name(bus.run_id, topic)
        self._subscriber = (
            pubsub.subscriber_builder().buffer_size(min(buffer, bus.qos.max_buffer)).create())
        self._services = (pubsub, event)
        self._payload = payload
        self._validate = validate
        self._known = bus.known_ids

    def drain(self, on_invalid):
        while True:
            sample = self._subscriber.receive()
            if sample is None:
                return
            msg = self._payload.from_buffer_copy(sample.payload().contents)
            sample.delete()
            try:
                self._validate(msg, self._known)
            except InvalidMessage as e:
                on_invalid(f"invalid message on {self.name}: {e}")
                continue
            yield msg

    def close(self):
        self._subscriber.delete()
        self._services = None


class Bus:
    """One node of run ``run_id`` (robot ids ``known_ids``), configured as every fleet process
    is: the default iceoryx2 configuration with the file prefix ``fleet_<run-id>_``."""

    def __init__(self, run_id, known_ids, node_name):
        self.run_id = check_run_id(run_id)
        self.known_ids = list(known_ids)
        self.qos = Qos(len(self.known_ids))
        config = iox2.config.default()
        config.global_cfg.prefix = iox2.FileName.new(run_prefix(run_id))
        # SIGINT and SIGTERM stay Python's: KeyboardInterrupt and the driver's handler.
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(node_name))
            .config(config)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc))

    def services(self, topic, payload):
        """The publish-subscribe service ``fleet/<run-id>/<topic>`` and its event service,
        opened or created with the contract's limits."""
        name = iox2.ServiceName.new(service_name(self.run_id, topic))
        q = self.qos
        pubsub = (
            self.node.service_builder(name)
            .publish_subscribe(payload)
            .max_publishers(q.max_publishers)
            .max_subscribers(q.max_subscribers)
            .max_nodes(q.max_nodes)
            .history_size(q.history)
            .subscriber_max_buffer_size(q.max_buffer)
            .enable_safe_overflow(True)
            .open_or_create())
        event = (
            self.node.service_builder(name)
            .event()
            .max_notifiers(q.max_notifiers)
            .max_listeners(q.max_listeners)
            .max_nodes(q.max_nodes)
            .open_or_create())
        return pubsub, event

    def close(self):
        """Lets the node go (close every port first): the launcher removes the run's files once
        no node of the run is left."""
        self.node = None
