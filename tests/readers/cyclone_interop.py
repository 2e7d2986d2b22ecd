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


def dds(pkg, name, kind="msg"):  # the DDS type name ROS 2 gives pkg/kind/name
    return f"{pkg}::{kind}::dds_::{name}_"

# The types, written from the ROS 2 definitions (each comment names the file), a package a paragraph.

@dataclass  # builtin_interfaces/msg/Time.msg
class Time(IdlStruct, typename=dds("builtin_interfaces", "Time")):
    sec: int32
    nanosec: uint32
@dataclass  # std_msgs/msg/Header.msg
class Header(IdlStruct, typename=dds("std_msgs", "Header")):
    stamp: Time
    frame_id: str

@dataclass  # sensor_msgs/msg/Image.msg
class Image(IdlStruct, typename=dds("sensor_msgs", "Image")):
    header: Header
    height: uint32
    width: uint32
    encoding: str
    is_bigendian: uint8
    step: uint32
    data: sequence[uint8]
@dataclass  # sensor_msgs/msg/RegionOfInterest.msg
class RegionOfInterest(IdlStruct, typename=dds("sensor_msgs", "RegionOfInterest")):
    x_offset: uint32
    y_offset: uint32
    height: uint32
    width: uint32
    do_rectify: bool
@dataclass  # sensor_msgs/msg/CameraInfo.msg
class CameraInfo(IdlStruct, typename=dds("sensor_msgs", "CameraInfo")):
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

@dataclass  # geometry_msgs/msg/Point.msg
class Point(IdlStruct, typename=dds("geometry_msgs", "Point")):
    x: float64
    y: float64
    z: float64
@dataclass  # geometry_msgs/msg/Vector3.msg
class Vector3(IdlStruct, typename=dds("geometry_msgs", "Vector3")):
    x: float64
    y: float64
    z: float64
@dataclass  # geometry_msgs/msg/Quaternion.msg
class Quaternion(IdlStruct, typename=dds("geometry_msgs", "Quaternion")):
    x: float64
    y: float64
    z: float64
    w: float64
@dataclass  # geometry_msgs/msg/Pose.msg
class Pose(IdlStruct, typename=dds("geometry_msgs", "Pose")):
    position: Point
    orientation: Quaternion
@dataclass  # geometry_msgs/msg/PoseWithCovariance.msg
class PoseWithCovariance(IdlStruct, typename=dds("geometry_msgs", "PoseWithCovariance")):
    pose: Pose
    covariance: array[float64, 36]
@dataclass  # geometry_msgs/msg/Twist.msg
class Twist(IdlStruct, typename=dds("geometry_msgs", "Twist")):
    linear: Vector3
    angular: Vector3
@dataclass  # geometry_msgs/msg/TwistWithCovariance.msg
class TwistWithCovariance(IdlStruct, typename=dds("geometry_msgs", "TwistWithCovariance")):
    twist: Twist
    covariance: array[float64, 36]
@dataclass  # geometry_msgs/msg/Transform.msg
class Transform(IdlStruct, typename=dds("geometry_msgs", "Transform")):
    translation: Vector3
    rotation: Quaternion
@dataclass  # geometry_msgs/msg/TransformStamped.msg
class TransformStamped(IdlStruct, typename=dds("geometry_msgs", "TransformStamped")):
    header: Header
    child_frame_id: str
    transform: Transform
@dataclass  # geometry_msgs/msg/PoseStamped.msg
class PoseStamped(IdlStruct, typename=dds("geometry_msgs", "PoseStamped")):
    header: Header
    pose: Pose

@dataclass  # nav_msgs/msg/Odometry.msg
class Odometry(IdlStruct, typename=dds("nav_msgs", "Odometry")):
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance

@dataclass  # tf2_msgs/msg/TFMessage.msg
class TFMessage(IdlStruct, typename=dds("tf2_msgs", "TFMessage")):
    transforms: sequence[TransformStamped]

@dataclass  # diagnostic_msgs/msg/KeyValue.msg
class KeyValue(IdlStruct, typename=dds("diagnostic_msgs", "KeyValue")):
    key: str
    value: str
@dataclass  # diagnostic_msgs/msg/DiagnosticStatus.msg
class DiagnosticStatus(IdlStruct, typename=dds("diagnostic_msgs", "DiagnosticStatus")):
    level: byte
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]
@dataclass  # diagnostic_msgs/msg/DiagnosticArray.msg
class DiagnosticArray(IdlStruct, typename=dds("diagnostic_msgs", "DiagnosticArray")):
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
    xcdr1 = Policy.DataRepresentation(use_cdrv0_representation=True)  # plain CDR, as ROS 2 uses
    return Qos(rel, dur, Policy.History.KeepLast(depth), xcdr1)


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
            elif stamp_ns(msg) - t0 > (seconds + 2) * 1e9:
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
        return int(self.status.get(key) or 0)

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
        ws = [*self.writers.values(), self.tf, self.task_w, self.start_w]
        rs = [self.status_r, self.goal_r, self.task_r, self.start_r]
        self.wait(lambda: all(w.get_matched_subscriptions() for w in ws) and self.status
                  and all(r.get_matched_publications() for r in rs), "the node to match our ends, and its status", 30)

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
    s, n = rig.status, rig.num
    odd = [g for g in rig.goals if g.header.frame_id != "odom"
           or not all(map(math.isfinite, (g.pose.position.x, g.pose.position.y, g.pose.position.z)))]
    for failed, why in [
        (all(x == "Idle" for x in rig.states), "the state never left Idle"),
        (n("frames_fed") <= 0, f"no frame fed (first_skip: {s.get('first_skip')!r})"),
        (s.get("bad_input") != "0", f"bad_input {s.get('bad_input')}: {s.get('last_bad')!r}"),
        (not rig.goals, "no goal on /goal_pose"),
        (odd, f"a goal not in odom or not finite: {odd[:1]}"),
        (n("tasks_out") < 1, f"tasks_out {n('tasks_out')} but {len(rig.tasks)} task calls seen"),
        (n("stale_outcomes") != 0, f"stale_outcomes {n('stale_outcomes')}: task replies not matched to calls"),
        ("Working" not in rig.states[:-1], f"the state never went through Working: {' > '.join(rig.states)}"),
    ]:
        if failed:
            fail(why)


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
          f"{a.seconds:g} s fed ({republished} republished), frames_fed {s['frames_fed']}, bad_input 0; start: "
          f"{started.message!r}; states {', '.join(dict.fromkeys(rig.states))} ({len(rig.states) - 1} "
          f"changes); {len(rig.goals)} goals in odom; {len(rig.tasks)} task calls answered (client id "
          f"{rig.tasks[0].client_guid:#x}, sequence numbers {seqs}); visited {s['visited']}")


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as e:  # a DDS error, an unreadable bag, a status counter that is not a number
        fail(f"{type(e).__name__}: {e}")
