#!/usr/bin/env python3
"""Check vinepilot's ROS 2 node against Cyclone DDS, a DDS vinepilot did not write.

Replays the start of a `vinepilot sim --bag` recording into a running `vinepilot node` through
Cyclone DDS's Python binding: /tf_static (reliable, transient local), then in stamp order
camera info, depth and colour (sensor-data QoS) and /odom (reliable), paced by the counters of
the node's /vinepilot/status. It calls the operator's /vinepilot/start once the first odometry
is in, serves the arm's /vinepilot/task (answering success, "done"), and reads the goals on
/goal_pose. Services use rmw_cyclonedds_cpp's mapping (the node runs with
`service_mapping = "cyclone"`): a request or reply is the client's id (uint64) and the
sequence number (int64), then the message's own fields; a reply echoes the request's header.

The message types are written here from the ROS 2 definitions (Humble ... Jazzy); every
message read from the bag is decoded with them and must serialize back to the same bytes.
Must run inside tests/netns/run with the node already started on the same domain:

    python3 tests/readers/cyclone_interop.py BAG.mcap --domain N [--seconds 25] [--timeout 120]

Exits non-zero with one line on the first failure; prints a summary on success.
"""
import argparse
import math
import signal
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, byte, float32, float64, int32, int64, sequence, uint8, uint32, uint64
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from mcap.reader import make_reader


def dds(pkg, kind, name):
    return f"{pkg}::{kind}::dds_::{name}_"


@dataclass
class Time(IdlStruct, typename=dds("builtin_interfaces", "msg", "Time")):  # builtin_interfaces/msg/Time.msg
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename=dds("std_msgs", "msg", "Header")):  # std_msgs/msg/Header.msg
    stamp: Time
    frame_id: str


@dataclass
class Image(IdlStruct, typename=dds("sensor_msgs", "msg", "Image")):  # sensor_msgs/msg/Image.msg
    header: Header
    height: uint32
    width: uint32
    encoding: str
    is_bigendian: uint8
    step: uint32
    data: sequence[uint8]


@dataclass
class RegionOfInterest(IdlStruct, typename=dds("sensor_msgs", "msg", "RegionOfInterest")):  # .../RegionOfInterest.msg
    x_offset: uint32
    y_offset: uint32
    height: uint32
    width: uint32
    do_rectify: bool


@dataclass
class CameraInfo(IdlStruct, typename=dds("sensor_msgs", "msg", "CameraInfo")):  # sensor_msgs/msg/CameraInfo.msg
    header: Header
    height: uint32
    width: uint32
    distortion_model: str
    d: sequence[float64]
    k: array[float64, 9]
    r: array[float64, 9]
    p: array[float64, 12]
    binning_x: uint32
    binning_y: uint32
    roi: RegionOfInterest


@dataclass
class Point(IdlStruct, typename=dds("geometry_msgs", "msg", "Point")):  # geometry_msgs/msg/Point.msg
    x: float64
    y: float64
    z: float64


@dataclass
class Vector3(IdlStruct, typename=dds("geometry_msgs", "msg", "Vector3")):  # geometry_msgs/msg/Vector3.msg
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename=dds("geometry_msgs", "msg", "Quaternion")):  # .../Quaternion.msg
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename=dds("geometry_msgs", "msg", "Pose")):  # geometry_msgs/msg/Pose.msg
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename=dds("geometry_msgs", "msg", "PoseWithCovariance")):  # .msg of the name
    pose: Pose
    covariance: array[float64, 36]


@dataclass
class Twist(IdlStruct, typename=dds("geometry_msgs", "msg", "Twist")):  # geometry_msgs/msg/Twist.msg
    linear: Vector3
    angular: Vector3


@dataclass
class TwistWithCovariance(IdlStruct, typename=dds("geometry_msgs", "msg", "TwistWithCovariance")):  # .msg of the name
    twist: Twist
    covariance: array[float64, 36]


@dataclass
class Transform(IdlStruct, typename=dds("geometry_msgs", "msg", "Transform")):  # geometry_msgs/msg/Transform.msg
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename=dds("geometry_msgs", "msg", "TransformStamped")):  # .msg of the name
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class PoseStamped(IdlStruct, typename=dds("geometry_msgs", "msg", "PoseStamped")):  # .../PoseStamped.msg
    header: Header
    pose: Pose


@dataclass
class Odometry(IdlStruct, typename=dds("nav_msgs", "msg", "Odometry")):  # nav_msgs/msg/Odometry.msg
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


@dataclass
class TFMessage(IdlStruct, typename=dds("tf2_msgs", "msg", "TFMessage")):  # tf2_msgs/msg/TFMessage.msg
    transforms: sequence[TransformStamped]


@dataclass
class KeyValue(IdlStruct, typename=dds("diagnostic_msgs", "msg", "KeyValue")):  # diagnostic_msgs/msg/KeyValue.msg
    key: str
    value: str


@dataclass
class DiagnosticStatus(IdlStruct, typename=dds("diagnostic_msgs", "msg", "DiagnosticStatus")):  # .msg of the name
    level: byte
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]


@dataclass
class DiagnosticArray(IdlStruct, typename=dds("diagnostic_msgs", "msg", "DiagnosticArray")):  # .msg of the name
    header: Header
    status: sequence[DiagnosticStatus]


@dataclass
class TriggerRequest(IdlStruct, typename=dds("std_srvs", "srv", "Trigger_Request")):
    """std_srvs/srv/Trigger.srv request (empty: rosidl's placeholder), after rmw_cyclonedds's header."""
    client_guid: uint64
    sequence_number: int64
    structure_needs_at_least_one_member: uint8


@dataclass
class TriggerResponse(IdlStruct, typename=dds("std_srvs", "srv", "Trigger_Response")):
    """std_srvs/srv/Trigger.srv response, after rmw_cyclonedds's header."""
    client_guid: uint64
    sequence_number: int64
    success: bool
    message: str


def qos(reliable, depth, latched=False):
    rel = Policy.Reliability.Reliable(duration(seconds=1)) if reliable else Policy.Reliability.BestEffort
    dur = Policy.Durability.TransientLocal if latched else Policy.Durability.Volatile
    return Qos(rel, dur, Policy.History.KeepLast(depth), Policy.DataRepresentation(use_cdrv0_representation=True))


SENSOR, RELIABLE, ODOM, LATCHED = qos(False, 5), qos(True, 10), qos(True, 50), qos(True, 1, True)
INPUTS = {  # bag topic: (type, QoS, order within one stamp)
    "/camera/camera/color/camera_info": (CameraInfo, SENSOR, 0),
    "/camera/camera/aligned_depth_to_color/image_raw": (Image, SENSOR, 1),
    "/camera/camera/color/image_raw": (Image, SENSOR, 2),
    "/odom": (Odometry, ODOM, 3),
}
COUNTER = {"/camera/camera/color/camera_info": "info_in", "/camera/camera/aligned_depth_to_color/image_raw": "depth_in",
           "/camera/camera/color/image_raw": "colour_in", "/odom": "odom_in"}
REPUBLISH_S = 2.0


def fail(why):
    raise SystemExit(f"cyclone_interop: FAIL: {why}")


def stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def read_bag(path, seconds):
    """The /tf_static message and the inputs of the first `seconds`, as (stamp, order, topic, msg) in stamp order."""
    pad = lambda b: bytes(b).ljust((len(b) + 3) & ~3, b"\0")
    statics, inputs, t0 = None, [], None
    with open(path, "rb") as f:
        for _, channel, m in make_reader(f).iter_messages(topics=["/tf_static", *INPUTS]):
            ty = TFMessage if channel.topic == "/tf_static" else INPUTS[channel.topic][0]
            msg = ty.deserialize(m.data)
            if pad(msg.serialize()) != pad(m.data):
                fail(f"{channel.topic}: message {m.sequence} does not serialize back to the bag's bytes")
            if ty is TFMessage:
                statics = statics or msg
                continue
            t0 = t0 if t0 is not None else stamp_ns(msg)
            if stamp_ns(msg) - t0 > seconds * 1e9:
                if m.log_time - t0 > (seconds + 2) * 1e9:
                    break
                continue
            inputs.append((stamp_ns(msg), INPUTS[channel.topic][2], channel.topic, msg))
    if statics is None or not any(i[2] == "/odom" for i in inputs):
        fail(f"{path}: no /tf_static or no /odom in the first {seconds} s")
    return statics, sorted(inputs, key=lambda i: i[:2])


class Rig:
    """Cyclone's end of the graph, and what came from the node."""

    def __init__(self, domain):
        self.dp = DomainParticipant(domain)
        self.status, self.states, self.goals, self.tasks, self.replies = {}, [], [], [], []

        def topic(name, ty):
            return Topic(self.dp, "rt" + name, ty)
        self.writers = {t: DataWriter(self.dp, topic(t, ty), q) for t, (ty, q, _) in INPUTS.items()}
        self.tf = DataWriter(self.dp, topic("/tf_static", TFMessage), LATCHED)
        self.status_r = DataReader(self.dp, topic("/vinepilot/status", DiagnosticArray), RELIABLE)
        self.goal_r = DataReader(self.dp, topic("/goal_pose", PoseStamped), RELIABLE)
        self.task_r = DataReader(self.dp, Topic(self.dp, "rq/vinepilot/taskRequest", TriggerRequest), RELIABLE)
        self.task_w = DataWriter(self.dp, Topic(self.dp, "rr/vinepilot/taskReply", TriggerResponse), RELIABLE)
        self.start_w = DataWriter(self.dp, Topic(self.dp, "rq/vinepilot/startRequest", TriggerRequest), RELIABLE)
        self.start_r = DataReader(self.dp, Topic(self.dp, "rr/vinepilot/startReply", TriggerResponse), RELIABLE)

    def num(self, key):
        try:
            return int(self.status.get(key, "0"))
        except ValueError:
            fail(f"status {key} = {self.status[key]!r} is not a number")

    def pump(self):
        """Takes what came in; answers the node's task calls."""
        for s in self.take(self.status_r):
            if not s.status:
                fail("a /vinepilot/status without a status")
            self.status = {kv.key: kv.value for kv in s.status[0].values}
            if not self.states or self.states[-1] != self.status.get("state"):
                self.states.append(self.status.get("state"))
        self.goals += self.take(self.goal_r)
        for rq in self.take(self.task_r):
            self.tasks.append(rq)
            self.task_w.write(TriggerResponse(rq.client_guid, rq.sequence_number, True, "done"))
        self.replies += self.take(self.start_r)

    @staticmethod
    def take(reader):
        return [s for s in reader.take(N=64) if not isinstance(s, InvalidSample)]

    def wait(self, done, what, timeout, retry=None):
        end, again = min(time.monotonic() + timeout, DEADLINE), time.monotonic() + REPUBLISH_S
        while True:
            self.pump()
            if done():
                return
            now = time.monotonic()
            if now >= end:
                fail(f"timed out waiting for {what} (status: {self.brief()})")
            if retry and now >= again:
                retry()
                again = now + REPUBLISH_S
            time.sleep(0.001)

    def brief(self):
        keys = ("state", "odom_in", "colour_in", "depth_in", "info_in", "frames_fed", "goals_out", "tasks_out",
                "outcomes_in", "visited", "stale_outcomes", "bad_input", "last_bad", "first_skip")
        return ", ".join(f"{k} {self.status[k]}" for k in keys if k in self.status) or "none received"

    def discover(self):
        ends = [*self.writers.values(), self.tf, self.task_w, self.start_w]
        self.wait(lambda: all(w.get_matched_subscriptions() for w in ends)
                  and all(r.get_matched_publications() for r in (self.status_r, self.goal_r, self.task_r, self.start_r))
                  and self.status, "the node's endpoints to match ours and its first status", 30)

    def call_start(self):
        guid = self.start_w.get_instance_handle() & (2**64 - 1)  # rmw_cyclonedds uses the writer's handle
        self.start_w.write(TriggerRequest(guid, 1, 0))
        mine = lambda: [r for r in self.replies if (r.client_guid, r.sequence_number) == (guid, 1)]
        self.wait(lambda: mine() or self.replies, "the reply to /vinepilot/start", 10)
        if not mine():
            r = self.replies[0]
            fail(f"/vinepilot/start reply header ({r.client_guid:#x}, {r.sequence_number}) "
                 f"does not echo the request's ({guid:#x}, 1)")
        if not mine()[0].success:
            fail(f"/vinepilot/start answered success=false: {mine()[0].message!r}")
        return mine()[0]


def feed(rig, statics, inputs):
    """Publishes the recording, paced by the status; returns the start reply and the frames republished."""
    rig.tf.write(statics)
    want = {k: rig.num(k) for k in COUNTER.values()}
    started, republished, i = None, 0, 0
    while i < len(inputs):
        j = i + 1  # a frame (info, depth, colour of one stamp), or one odometry
        while inputs[i][1] < 3 and j < len(inputs) and inputs[j][1] < 3 and inputs[j][0] == inputs[i][0]:
            j += 1
        batch = inputs[i:j]
        for _, _, t, msg in batch:
            rig.writers[t].write(msg)
            want[COUNTER[t]] += 1

        def retry():
            nonlocal republished
            for _, _, t, msg in batch:
                if t != "/odom" and rig.num(COUNTER[t]) < want[COUNTER[t]]:
                    rig.writers[t].write(msg)
                    republished += 1
        keys = {COUNTER[t] for _, _, t, _ in batch}
        odom = "odom_in" in keys
        rig.wait(lambda: all(rig.num(k) >= want[k] for k in keys), f"the node to take in {', '.join(sorted(keys))} "
                 f"{[want[k] for k in sorted(keys)]}", 15 if odom else 10, None if odom else retry)
        if odom and started is None:
            started = rig.call_start()
        i = j
    return started, republished


def check(rig):
    """The status, the goals and the task calls: what the node must have done."""
    rig.wait(lambda: rig.num("visited") >= 1 and rig.num("outcomes_in") >= 1 and len(rig.goals) >= rig.num("goals_out"),
             "a vine visited (task answered and taken in) and every goal the status counts", 10)
    s = rig.status
    if all(x == "Idle" for x in rig.states):
        fail("the state never left Idle")
    if rig.num("frames_fed") <= 0:
        fail(f"no frame fed (first_skip: {s.get('first_skip')!r})")
    if s.get("bad_input") != "0":
        fail(f"bad_input {s.get('bad_input')}: {s.get('last_bad')!r}")
    if not rig.goals:
        fail("no goal on /goal_pose")
    for g in rig.goals:
        p = g.pose.position
        if g.header.frame_id != "odom" or not all(math.isfinite(v) for v in (p.x, p.y, p.z)):
            fail(f"goal in frame {g.header.frame_id!r} at ({p.x}, {p.y}, {p.z})")
    if rig.num("tasks_out") < 1 or not rig.tasks:
        fail(f"no task call (tasks_out {s.get('tasks_out')}, requests seen {len(rig.tasks)})")
    if rig.num("stale_outcomes") != 0:
        fail(f"{s['stale_outcomes']} task replies were not matched to their calls (the reply header?)")
    if "Working" not in rig.states[:-1]:
        fail(f"the state never went through Working and on: {' > '.join(rig.states)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag")
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--seconds", type=float, default=25.0, help="seconds of the recording to feed")
    ap.add_argument("--timeout", type=float, default=120.0, help="wall seconds for the whole check")
    a = ap.parse_args()
    global DEADLINE
    t_start = time.monotonic()
    DEADLINE = t_start + a.timeout
    signal.signal(signal.SIGALRM, lambda *_: fail(f"the whole check took over {a.timeout:.0f} s"))
    signal.alarm(int(a.timeout) + 5)
    statics, inputs = read_bag(a.bag, a.seconds)
    rig = Rig(a.domain)
    rig.discover()
    started, republished = feed(rig, statics, inputs)
    check(rig)
    s, t = rig.status, rig.tasks[0]
    print(f"cyclone_interop: OK in {time.monotonic() - t_start:.1f} s: fed {len(inputs)} messages "
          f"({a.seconds:g} s of {a.bag}; {republished} republished); states {' > '.join(rig.states)}; "
          f"frames_fed {s['frames_fed']}, {len(rig.goals)} goals (first at "
          f"{rig.goals[0].pose.position.x:.2f}, {rig.goals[0].pose.position.y:.2f}), "
          f"{len(rig.tasks)} task calls answered (first header {t.client_guid:#018x}/{t.sequence_number}), "
          f"visited {s['visited']}, tasks_out {s['tasks_out']}; start replied {started.message!r} "
          f"(header {started.client_guid:#x}/{started.sequence_number})")


DEADLINE = math.inf
if __name__ == "__main__":
    sys.exit(main())
