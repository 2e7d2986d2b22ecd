#!/usr/bin/env python3
"""Write the rosbags-made test fixture of `vinepilot bag`: a rosbag2 MCAP written by an
independent writer (the `rosbags` package, pure Python), as a RealSense-carrying robot would
record it.

    python3 -m venv V && V/bin/pip install rosbags==0.11.9 pillow numpy
    V/bin/python tools/bag/make_fixture.py \\
        --images ../shared/datasets/vine-trunk-thumbnails/train \\
        --out targets/host/tests/fixtures/bags/rosbags-fixture

The frames are four real photographs of vine trunks (the thumbnail set, CC BY 4.0, see
`docs/model-card.md`), 128 x 128, resized to 480 x 480 and centred on a 640 x 480 frame
(the edge columns repeated). The set has no depth, so the depth is made from each photograph's
trunk mask: trunk pixels at 1.2 m, the rest at 3.0 m. Everything else follows the ROS 2
conventions, written from the message definitions and REP 103 / REP 118, not from vinepilot:

- `/camera/camera/color/image_raw`: sensor_msgs/msg/CompressedImage, JPEG, 5 Hz;
- `/camera/camera/aligned_depth_to_color/image_raw`: sensor_msgs/msg/CompressedImage,
  image_transport's `16UC1; compressedDepth png` (a 12-byte header, then a 16-bit PNG in mm);
- `/camera/camera/color/camera_info`: sensor_msgs/msg/CameraInfo, D435-like (fx = fy = 615 px);
- `/odom`: nav_msgs/msg/Odometry at 10 Hz, walking 0.3 m/s along +x;
- `/tf_static`: base_link -> camera_color_optical_frame, 0.28 m ahead, 0.35 m up, pitched
  down 0.15 rad.
"""
import argparse, glob, io, math, os, shutil, struct

import numpy as np
from PIL import Image
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

T0_NS = 1_767_225_600 * 1_000_000_000  # 2026-01-01T00:00:00Z


def frames(folder, count):
    """`count` photographs and their trunk masks as 640 x 480 arrays."""
    out = []
    for f in sorted(glob.glob(os.path.join(folder, "*.jpg")))[:count]:
        rgb = Image.open(f).convert("RGB").resize((480, 480), Image.BILINEAR)
        mask = Image.open(f[:-4] + "_mask.png").convert("L").resize((480, 480), Image.NEAREST)
        a = np.asarray(rgb)
        a = np.concatenate([np.repeat(a[:, :1], 80, 1), a, np.repeat(a[:, -1:], 80, 1)], 1)
        m = np.zeros((480, 640), bool)
        m[:, 80:560] = np.asarray(mask) > 0
        out.append((a, m))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--images", required=True, help="a folder of *.jpg photographs with *_mask.png")
    ap.add_argument("--out", required=True, help="the bag folder to write (replaced)")
    ap.add_argument("--frames", type=int, default=4, help="camera frames")
    a = ap.parse_args()
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    CompressedImage, CameraInfo = T["sensor_msgs/msg/CompressedImage"], T["sensor_msgs/msg/CameraInfo"]
    Odometry, TFMessage = T["nav_msgs/msg/Odometry"], T["tf2_msgs/msg/TFMessage"]
    gm = lambda n: T["geometry_msgs/msg/" + n]
    roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)

    def header(ns, frame):
        return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame)

    shots = frames(a.images, a.frames)
    if len(shots) < a.frames:
        ap.error(f"{a.images} holds {len(shots)} photographs with masks, fewer than --frames {a.frames}")
    if os.path.exists(a.out):
        shutil.rmtree(a.out)
    with Writer(a.out, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        c_rgb = w.add_connection("/camera/camera/color/image_raw", CompressedImage.__msgtype__, typestore=ts)
        c_depth = w.add_connection("/camera/camera/aligned_depth_to_color/image_raw", CompressedImage.__msgtype__, typestore=ts)
        c_info = w.add_connection("/camera/camera/color/camera_info", CameraInfo.__msgtype__, typestore=ts)
        c_odom = w.add_connection("/odom", Odometry.__msgtype__, typestore=ts)
        c_tf = w.add_connection("/tf_static", TFMessage.__msgtype__, typestore=ts)

        def put(conn, ns, msg):
            w.write(conn, ns, ts.serialize_cdr(msg, msg.__msgtype__))

        # REP 103: the optical frame is the body frame rotated roll -pi/2, yaw -pi/2, i.e. the
        # quaternion (x, y, z, w) = (-0.5, 0.5, -0.5, 0.5); the camera is pitched down first.
        p = 0.15
        qp = np.array([0.0, math.sin(p / 2), 0.0, math.cos(p / 2)])
        qo = np.array([-0.5, 0.5, -0.5, 0.5])
        x1, y1, z1, w1 = qp
        x2, y2, z2, w2 = qo
        q = (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
             w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)
        mount = gm("TransformStamped")(
            header=header(T0_NS, "base_link"), child_frame_id="camera_color_optical_frame",
            transform=gm("Transform")(translation=gm("Vector3")(x=0.28, y=0.0, z=0.35),
                                      rotation=gm("Quaternion")(x=q[0], y=q[1], z=q[2], w=q[3])))
        put(c_tf, T0_NS, TFMessage(transforms=[mount]))
        cov = np.zeros(36)
        for k in range(2 * a.frames + 1):
            ns = T0_NS + k * 100_000_000
            odom = Odometry(
                header=header(ns, "odom"), child_frame_id="base_link",
                pose=gm("PoseWithCovariance")(pose=gm("Pose")(
                    position=gm("Point")(x=0.03 * k, y=0.0, z=0.0),
                    orientation=gm("Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0)), covariance=cov),
                twist=gm("TwistWithCovariance")(twist=gm("Twist")(
                    linear=gm("Vector3")(x=0.3, y=0.0, z=0.0), angular=gm("Vector3")(x=0.0, y=0.0, z=0.0)),
                    covariance=cov))
            put(c_odom, ns, odom)
            if k % 2 == 1:
                rgb, mask = shots[k // 2]
                jpg = io.BytesIO()
                Image.fromarray(rgb).save(jpg, format="JPEG", quality=90)
                put(c_rgb, ns, CompressedImage(header=header(ns, "camera_color_optical_frame"), format="jpeg",
                                               data=np.frombuffer(jpg.getvalue(), np.uint8)))
                mm = np.where(mask, 1200, 3000).astype(np.uint16)
                png = io.BytesIO()
                Image.fromarray(mm).save(png, format="PNG")
                data = struct.pack("<iff", 0, 0.0, 0.0) + png.getvalue()
                put(c_depth, ns, CompressedImage(header=header(ns, "camera_color_optical_frame"),
                                                 format="16UC1; compressedDepth png",
                                                 data=np.frombuffer(data, np.uint8)))
                info = CameraInfo(header=header(ns, "camera_color_optical_frame"), height=480, width=640,
                                  distortion_model="plumb_bob", d=np.zeros(5),
                                  k=np.array([615.0, 0, 320.0, 0, 615.0, 240.0, 0, 0, 1]),
                                  r=np.array([1.0, 0, 0, 0, 1, 0, 0, 0, 1]),
                                  p=np.array([615.0, 0, 320.0, 0, 0, 615.0, 240.0, 0, 0, 0, 1, 0]),
                                  binning_x=0, binning_y=0, roi=roi)
                put(c_info, ns, info)
    print("wrote", a.out)


if __name__ == "__main__":
    main()
