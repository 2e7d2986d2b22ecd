#!/usr/bin/env python3
"""Check vinepilot's ROS 2 node against Cyclone DDS, a DDS vinepilot did not write.

Replays the start of a `vinepilot sim --bag` recording into a running `vinepilot node` with
Cyclone DDS's Python binding: /tf_static (reliable, transient local, written before the node is
matched), then in stamp order camera info, depth and colour (sensor-data QoS) and /odom
(reliable), paced by the counters of /vinepilot/status. It calls /vinepilot/start once the
first odometry is in, serves the arm's /vinepilot/task (success, "done") and reads /goal_pose.
Services use rmw_cyclonedds_cpp's mapping (the node runs with `service_mapping = "cyclone"`):
client id (uint64) and sequence number (int64), then the message; a reply echoes the header.
The types are written from the ROS 2 .msg/.srv definitions (Humble ... Jazzy); every bag
message is decoded with them and must serialize back to its bytes. Run it inside
tests/netns/run, with the node already started on the same domain:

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
from cyclonedds.idl.types import array, byte, float64, int32, int64, sequence, uint8, uint32, uint64
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from mcap.reader import make_reader


def dds(pkg, name, kind="msg"):
    """The DDS type name ROS 2 gives pkg/kind/name."""
    return f"{pkg}::{kind}::dds_::{name}_"

# --- The types, from the ROS 2 definitions (the comment names each one's file). ---

@dataclass
class Time(IdlStruct, typename=dds("builtin_interfaces", "Time")):  # builtin_interfaces/msg/Time.msg
    sec: int32
    nanosec: uint32

@dataclass
class Header(IdlStruct, typename=dds("std_msgs", "Header")):  # std_msgs/msg/Header.msg
    stamp: Time
    frame_id: str

@dataclass
class Image(IdlStruct, typename=dds("sensor_msgs", "Image")):  # sensor_msgs/msg/Image.msg
    header: Header
    height: uint32
    width: uint32
    encoding: str
    is_bigendian: uint8
    step: uint32
    data: sequence[uint8]

@dataclass
class RegionOfInterest(IdlStruct, typename=dds("sensor_msgs", "RegionOfInterest")):  # sensor_msgs/msg/RegionOfInterest.msg
    x_offset: uint32
    y_offset: uint32
    height: uint32
    width: uint32
    do_rectify: bool

@dataclass
class CameraInfo(IdlStruct, typename=dds("sensor_msgs", "CameraInfo")):  # sensor_msgs/msg/CameraInfo.msg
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
class Point(IdlStruct, typename=dds("geometry_msgs", "Point")):  # geometry_msgs/msg/Point.msg
    x: float64
    y: float64
    z: float64

@dataclass
class Vector3(IdlStruct, typename=dds("geometry_msgs", "Vector3")):  # geometry_msgs/msg/Vector3.msg
    x: float64
    y: float64
    z: float64

@dataclass
class Quaternion(IdlStruct, typename=dds("geometry_msgs", "Quaternion")):  # geometry_msgs/msg/Quaternion.msg
    x: float64
    y: float64
    z: float64
    w: float64

@dataclass
class Pose(IdlStruct, typename=dds("geometry_msgs", "Pose")):  # geometry_msgs/msg/Pose.msg
    position: Point
    orientation: Quaternion

@dataclass
class PoseWithCovariance(IdlStruct, typename=dds("geometry_msgs", "PoseWithCovariance")):  # geometry_msgs/msg/PoseWithCovariance.msg
    pose: Pose
    covariance: array[float64, 36]

@dataclass
class Twist(IdlStruct, typename=dds("geometry_msgs", "Twist")):  # geometry_msgs/msg/Twist.msg
    linear: Vector3
    angular: Vector3

@dataclass
class TwistWithCovariance(IdlStruct, typename=dds("geometry_msgs", "TwistWithCovariance")):  # geometry_msgs/msg/TwistWithCovariance.msg
    twist: Twist
    covariance: array[float64, 36]

@dataclass
class Transform(IdlStruct, typename=dds("geometry_msgs", "Transform")):  # geometry_msgs/msg/Transform.msg
    translation: Vector3
    rotation: Quaternion

@dataclass
class TransformStamped(IdlStruct, typename=dds("geometry_msgs", "TransformStamped")):  # geometry_msgs/msg/TransformStamped.msg
    header: Header
    child_frame_id: str
    transform: Transform

@dataclass
class PoseStamped(IdlStruct, typename=dds("geometry_msgs", "PoseStamped")):  # geometry_msgs/msg/PoseStamped.msg
    header: Header
    pose: Pose

@dataclass
class Odometry(IdlStruct, typename=dds("nav_msgs", "Odometry")):  # nav_msgs/msg/Odometry.msg
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance

@dataclass
class TFMessage(IdlStruct, typename=dds("tf2_msgs", "TFMessage")):  # tf2_msgs/msg/TFMessage.msg
    transforms: sequence[TransformStamped]

@dataclass
class KeyValue(IdlStruct, typename=dds("diagnostic_msgs", "KeyValue")):  # diagnostic_msgs/msg/KeyValue.msg
    key: str
    value: str

@dataclass
class DiagnosticStatus(IdlStruct, typename=dds("diagnostic_msgs", "DiagnosticStatus")):  # diagnostic_msgs/msg/DiagnosticStatus.msg
    level: byte
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]

@dataclass
class DiagnosticArray(IdlStruct, typename=dds("diagnostic_msgs", "DiagnosticArray")):  # diagnostic_msgs/msg/DiagnosticArray.msg
    header: Header
    status: sequence[DiagnosticStatus]

# std_srvs/srv/Trigger.srv as rmw_cyclonedds_cpp puts it on DDS: its header (client id, sequence
# number) first, then the request (empty: rosidl's placeholder byte) or the response.

@dataclass
class TriggerRequest(IdlStruct, typename=dds("std_srvs", "Trigger_Request", "srv")):
    client_guid: uint64
    sequence_number: int64
    structure_needs_at_least_one_member: uint8

@dataclass
class TriggerResponse(IdlStruct, typename=dds("std_srvs", "Trigger_Response", "srv")):
    client_guid: uint64
    sequence_number: int64
    success: bool
    message: str


def qos(reliable, depth, latched=False):
    rel = Policy.Reliability.Reliable(duration(seconds=1)) if reliable else Policy.Reliability.BestEffort
    dur = Policy.Durability.TransientLocal if latched else Policy.Durability.Volatile
    return Qos(rel, dur, Policy.History.KeepLast(depth), Policy.DataRepresentation(use_cdrv0_representation=True))


SENSOR, RELIABLE, ODOM, LATCHED = qos(False, 5), qos(True, 10), qos(True, 50), qos(True, 1, True)
INPUTS = {  # bag topic: type, QoS, order within one stamp, the status counter that acknowledges it
    "/camera/camera/color/camera_info": (CameraInfo, SENSOR, 0, "info_in"),
    "/camera/camera/aligned_depth_to_color/image_raw": (Image, SENSOR, 1, "depth_in"),
    "/camera/camera/color/image_raw": (Image, SENSOR, 2, "colour_in"),
    "/odom": (Odometry, ODOM, 3, "odom_in"),
}
REPUBLISH_S = 2.0
DEADLINE = math.inf


def fail(why):
    raise SystemExit(f"cyclone_interop: FAIL: {why}")


def stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def read_bag(path, seconds):
    """The first /tf_static message, and the inputs of the first `seconds` as (stamp, order, topic, msg)."""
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
            t0 = stamp_ns(msg) if t0 is None else t0
            if stamp_ns(msg) - t0 <= seconds * 1e9:
                inputs.append((stamp_ns(msg), INPUTS[channel.topic][2], channel.topic, msg))
            elif m.log_time - t0 > (seconds + 2) * 1e9:
                break
    if statics is None or not any(i[2] == "/odom" for i in inputs):
        fail(f"{path}: no /tf_static, or no /odom in the first {seconds} s")
    return statics, sorted(inputs, key=lambda i: i[:2])


class Rig:
    """Cyclone's end of the graph, and what came from the node."""

    def __init__(self, domain):
        self.dp = DomainParticipant(domain)
        self.status, self.states, self.goals, self.tasks, self.replies = {}, [], [], [], []
        w = lambda name, ty, q: DataWriter(self.dp, Topic(self.dp, name, ty), q)
        r = lambda name, ty, q: DataReader(self.dp, Topic(self.dp, name, ty), q)
        self.writers = {t: w("rt" + t, ty, q) for t, (ty, q, _, _) in INPUTS.items()}
        self.tf = w("rt/tf_static", TFMessage, LATCHED)
        self.status_r = r("rt/vinepilot/status", DiagnosticArray, RELIABLE)
        self.goal_r = r("rt/goal_pose", PoseStamped, RELIABLE)
        self.task_r = r("rq/vinepilot/taskRequest", TriggerRequest, RELIABLE)
        self.task_w = w("rr/vinepilot/taskReply", TriggerResponse, RELIABLE)
        self.start_w = w("rq/vinepilot/startRequest", TriggerRequest, RELIABLE)
        self.start_r = r("rr/vinepilot/startReply", TriggerResponse, RELIABLE)

    def num(self, key):
        try:
            return int(self.status.get(key, "0"))
        except ValueError:
            fail(f"status {key} = {self.status[key]!r} is not a number")

    def pump(self):
        """Takes what came in; answers the node's task calls at once."""
        take = lambda reader: [s for s in reader.take(N=64) if not isinstance(s, InvalidSample)]
        for s in take(self.status_r):
            if not s.status:
                fail("a /vinepilot/status without a status")
            self.status = {kv.key: kv.value for kv in s.status[0].values}
            if self.states[-1:] != [self.status.get("state")]:
                self.states.append(self.status.get("state"))
        self.goals += take(self.goal_r)
        for rq in take(self.task_r):
            self.tasks.append(rq)
            self.task_w.write(TriggerResponse(rq.client_guid, rq.sequence_number, True, "done"))
        self.replies += take(self.start_r)

    def wait(self, done, what, timeout, retry=None):
        end, again = min(time.monotonic() + timeout, DEADLINE), time.monotonic() + REPUBLISH_S
        while True:
            self.pump()
            if done():
                return
            now = time.monotonic()
            if now >= end:
                keys = ("state", "odom_in", "colour_in", "depth_in", "info_in", "frames_fed", "goals_out",
                        "tasks_out", "outcomes_in", "visited", "stale_outcomes", "bad_input", "last_bad")
                seen = ", ".join(f"{k} {self.status[k]}" for k in keys if k in self.status)
                fail(f"timed out waiting for {what} (status: {seen or 'none received'})")
            if retry and now >= again:
                retry()
                again = now + REPUBLISH_S
            time.sleep(0.001)

    def discover(self):
        writers = [*self.writers.values(), self.tf, self.task_w, self.start_w]
        readers = [self.status_r, self.goal_r, self.task_r, self.start_r]
        self.wait(lambda: all(w.get_matched_subscriptions() for w in writers)
                  and all(r.get_matched_publications() for r in readers) and self.status,
                  "the node's endpoints to match all of ours, and its first status", 30)

    def call_start(self):
        guid = self.start_w.get_instance_handle() & (2**64 - 1)  # as rmw_cyclonedds: the writer's handle
        self.start_w.write(TriggerRequest(guid, 1, 0))
        self.wait(lambda: self.replies, "the reply to /vinepilot/start", 10)
        r = self.replies[0]
        if (r.client_guid, r.sequence_number) != (guid, 1):
            fail(f"/vinepilot/start reply header ({r.client_guid:#x}, {r.sequence_number}) "
                 f"does not echo the request's ({guid:#x}, 1)")
        if not r.success:
            fail(f"/vinepilot/start answered success=false: {r.message!r}")
        return r


def feed(rig, statics, inputs):
    """Publishes the recording, paced by the status; returns the start reply and the republished count."""
    rig.tf.write(statics)  # before the node's reader matches: transient local must deliver it
    rig.discover()
    want = {v[3]: rig.num(v[3]) for v in INPUTS.values()}
    started, republished, i = None, 0, 0
    while i < len(inputs):
        j = i + 1  # a batch is a frame (info, depth, colour of one stamp), or one odometry
        while inputs[i][1] < 3 and j < len(inputs) and inputs[j][1] < 3 and inputs[j][0] == inputs[i][0]:
            j += 1
        batch, keys = inputs[i:j], {INPUTS[b[2]][3] for b in inputs[i:j]}
        for _, _, t, msg in batch:
            rig.writers[t].write(msg)
            want[INPUTS[t][3]] += 1

        def retry():  # best effort may drop a frame's message: again what is not acknowledged
            nonlocal republished
            for _, _, t, msg in batch:
                if rig.num(INPUTS[t][3]) < want[INPUTS[t][3]]:
                    rig.writers[t].write(msg)
                    republished += 1
        odom = "odom_in" in keys  # reliable: never again (a repeated stamp is bad odometry)
        rig.wait(lambda: all(rig.num(k) >= want[k] for k in keys),
                 f"the node to take in {', '.join(f'{k} {want[k]}' for k in sorted(keys))}",
                 15 if odom else 10, None if odom else retry)
        if odom and started is None:
            started = rig.call_start()
        i = j
    return started, republished


def check(rig):
    """The status, the goals and the task calls: what the node must have done."""
    rig.wait(lambda: rig.num("visited") >= 1 and rig.num("outcomes_in") >= len(rig.tasks) > 0
             and len(rig.goals) >= rig.num("goals_out"),
             "a vine visited, every task reply taken in, and every goal the status counts", 10)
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
            fail(f"a goal in frame {g.header.frame_id!r} at ({p.x}, {p.y}, {p.z})")
    if rig.num("tasks_out") < 1:
        fail(f"tasks_out {s.get('tasks_out')} but {len(rig.tasks)} task calls seen")
    if rig.num("stale_outcomes") != 0:
        fail(f"stale_outcomes {s['stale_outcomes']}: task replies not matched to their calls (the header?)")
    if "Working" not in rig.states[:-1]:
        fail(f"the state never went through Working and on: {' > '.join(rig.states)}")


def main():
    global DEADLINE
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag")
    ap.add_argument("--domain", type=int, required=True, help="the DDS domain the node is on")
    ap.add_argument("--seconds", type=float, default=25.0, help="seconds of the recording to feed")
    ap.add_argument("--timeout", type=float, default=120.0, help="wall seconds for the whole check")
    a = ap.parse_args()
    t_start = time.monotonic()
    DEADLINE = t_start + a.timeout
    signal.signal(signal.SIGALRM, lambda *_: fail(f"the whole check took over {a.timeout:g} s"))
    signal.alarm(int(a.timeout) + 5)
    statics, inputs = read_bag(a.bag, a.seconds)
    rig = Rig(a.domain)
    started, republished = feed(rig, statics, inputs)
    check(rig)
    s, seqs = rig.status, ", ".join(f"{t.sequence_number:#x}" for t in rig.tasks)
    print(f"cyclone_interop: OK in {time.monotonic() - t_start:.1f} s: {len(inputs)} messages of the first "
          f"{a.seconds:g} s fed ({republished} republished), frames_fed {s['frames_fed']}, bad_input 0; "
          f"start: {started.message!r}; states seen {' > '.join(dict.fromkeys(rig.states))} "
          f"({len(rig.states) - 1} changes); {len(rig.goals)} goals in odom; {len(rig.tasks)} task calls "
          f"answered (client id {rig.tasks[0].client_guid:#x}, sequence numbers {seqs}); visited {s['visited']}")


if __name__ == "__main__":
    sys.exit(main())
