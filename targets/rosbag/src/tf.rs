//! Poses out of a recording: the camera's mount on the body from the static TF tree (a chain
//! of transforms from the body frame to the camera's optical frame, composed), and the
//! robot's pose at an image's stamp, interpolated between the two poses around it.

use crate::index::{BagError, PoseSample, input};
use crate::msgs::{Quaternion, TransformStamped, Vector3};
use vinepilot_core::Pose2;
use vinepilot_core::geometry::{Frame, Transform, wrap_angle};

/// Longest gap between two poses that an image's pose is interpolated across, seconds.
pub const MAX_POSE_GAP_S: f64 = 0.5;

/// Hamilton product `a · b`.
fn mul(a: &Quaternion, b: &Quaternion) -> Quaternion {
    Quaternion {
        w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
        x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
    }
}

/// `v` rotated by the unit quaternion `q`.
fn rotate(q: &Quaternion, v: &Vector3) -> Vector3 {
    let p = Quaternion {
        x: v.x,
        y: v.y,
        z: v.z,
        w: 0.0,
    };
    let c = Quaternion {
        x: -q.x,
        y: -q.y,
        z: -q.z,
        w: q.w,
    };
    let r = mul(&mul(q, &p), &c);
    Vector3 {
        x: r.x,
        y: r.y,
        z: r.z,
    }
}

/// `q` normalised: a link's rotation as it composes (one within 1e-5 of unit, as an f32
/// quaternion written as f64 is, is kept as it is, bit for bit).
fn unit(q: &Quaternion) -> Result<Quaternion, BagError> {
    let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if !(n.is_finite() && n > 1e-9) {
        return Err(input(format!(
            "a static transform's rotation is not a rotation: {q:?}"
        )));
    }
    if (n - 1.0).abs() <= 1e-5 {
        return Ok(*q);
    }
    Ok(Quaternion {
        x: q.x / n,
        y: q.y / n,
        z: q.z / n,
        w: q.w / n,
    })
}

/// The `camera_optical → base_link` mount: the static transforms from `base` down to
/// `camera`, composed (in f64, starting from the identity, so a single transform is taken
/// bit for bit). An `Input` error names the frames and the transforms there are.
pub fn mount(
    statics: &[TransformStamped],
    base: &str,
    camera: &str,
) -> Result<Transform, BagError> {
    // Walk up from the camera to the base: child → parent.
    let mut chain = Vec::new();
    let mut at = camera.to_string();
    while at != base {
        // The latest transform of a frame counts, as in tf2.
        let Some(t) = statics.iter().rfind(|t| t.child_frame_id == at) else {
            let have: Vec<String> = statics
                .iter()
                .map(|t| format!("{}→{}", t.header.frame_id, t.child_frame_id))
                .collect();
            return Err(input(format!(
                "no static transform from {base} to the camera frame {camera} (frame {at} has no parent; /tf_static holds: {})",
                if have.is_empty() {
                    "nothing".to_string()
                } else {
                    have.join(", ")
                }
            )));
        };
        if chain.len() > statics.len() {
            return Err(input(format!(
                "the static transforms above {camera} form a loop"
            )));
        }
        chain.push(t);
        at = t.header.frame_id.clone();
    }
    // base ← … ← camera: T = T_1 · T_2 · … (parent first).
    let mut q = Quaternion::default();
    let mut p = Vector3::default();
    for t in chain.iter().rev() {
        let r = rotate(&q, &t.transform.translation);
        p = Vector3 {
            x: p.x + r.x,
            y: p.y + r.y,
            z: p.z + r.z,
        };
        q = mul(&q, &unit(&t.transform.rotation)?);
    }
    Transform::from_xyz_quaternion(
        Frame::CameraOptical,
        Frame::BaseLink,
        [p.x as f32, p.y as f32, p.z as f32],
        [q.x as f32, q.y as f32, q.z as f32, q.w as f32],
    )
    .map_err(|e| {
        input(format!(
            "the camera's mount from /tf_static is unusable: {e}"
        ))
    })
}

/// Why there is no pose at a stamp.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoPose {
    /// Before the first pose or after the last.
    Outside,
    /// The poses around it are more than [`MAX_POSE_GAP_S`] apart.
    Gap,
}

/// The pose at `ns` (nanoseconds), from `poses` in stamp order: a pose at that very stamp as
/// it is, else interpolated (position linearly, heading along the shorter way).
pub fn pose_at(poses: &[PoseSample], ns: u64) -> Result<Pose2, NoPose> {
    let i = poses.partition_point(|p| p.ns < ns);
    if let Some(p) = poses.get(i)
        && p.ns == ns
    {
        return Ok(p.pose);
    }
    let (Some(a), Some(b)) = (i.checked_sub(1).and_then(|j| poses.get(j)), poses.get(i)) else {
        return Err(NoPose::Outside);
    };
    let gap = (b.ns - a.ns) as f64 / 1e9;
    if gap > MAX_POSE_GAP_S {
        return Err(NoPose::Gap);
    }
    let s = ((ns - a.ns) as f64 / 1e9 / gap) as f32;
    let (pa, pb) = (a.pose, b.pose);
    Ok(Pose2::new(
        pa.x + (pb.x - pa.x) * s,
        pa.y + (pb.y - pa.y) * s,
        wrap_angle(pa.yaw + wrap_angle(pb.yaw - pa.yaw) * s),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Transform as Tf};

    fn link(parent: &str, child: &str, t: [f64; 3], q: Quaternion) -> TransformStamped {
        TransformStamped {
            header: Header {
                frame_id: parent.into(),
                ..Header::default()
            },
            child_frame_id: child.into(),
            transform: Tf {
                translation: Vector3 {
                    x: t[0],
                    y: t[1],
                    z: t[2],
                },
                rotation: q,
            },
        }
    }

    #[test]
    fn one_link_is_taken_bit_for_bit_and_a_chain_composes() {
        let m = Transform::camera_mount([0.28, 0.0, 0.35], 0.15).unwrap();
        let [x, y, z] = m.translation();
        let [qx, qy, qz, qw] = m.quaternion();
        let q = Quaternion {
            x: qx.into(),
            y: qy.into(),
            z: qz.into(),
            w: qw.into(),
        };
        let one = [link("base_link", "cam", [x.into(), y.into(), z.into()], q)];
        assert_eq!(mount(&one, "base_link", "cam").unwrap(), m);
        // base → a (translate 1 m forward, turn 90° left) → cam (1 m forward of a).
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let two = [
            link("a", "cam", [1.0, 0.0, 0.0], Quaternion::default()),
            link(
                "base_link",
                "a",
                [1.0, 0.0, 0.0],
                Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: h,
                    w: h,
                },
            ),
        ];
        let t = mount(&two, "base_link", "cam").unwrap().translation();
        assert!(
            (t[0] - 1.0).abs() < 1e-6 && (t[1] - 1.0).abs() < 1e-6,
            "{t:?}"
        );
        let e = mount(&two, "base_link", "other").unwrap_err().to_string();
        assert!(e.contains("a→cam") && e.contains("other"), "{e}");
    }

    #[test]
    fn poses_are_interpolated_exact_at_stamps_and_refused_outside_or_across_gaps() {
        let s = |ns, x, yaw| PoseSample {
            ns,
            seq: 0,
            pose: Pose2::new(x, 0.0, yaw),
            twist: None,
        };
        let poses = [
            s(0, 0.0, 3.0),
            s(100_000_000, 1.0, -3.0),
            s(2_000_000_000, 2.0, 0.0),
        ];
        assert_eq!(pose_at(&poses, 100_000_000), Ok(poses[1].pose));
        let mid = pose_at(&poses, 50_000_000).unwrap();
        assert!((mid.x - 0.5).abs() < 1e-6);
        // 3 → −3 rad goes the short way, through π.
        assert!(mid.yaw.abs() > 3.1, "{}", mid.yaw);
        assert_eq!(pose_at(&poses, 1_000_000_000), Err(NoPose::Gap));
        assert_eq!(pose_at(&poses, 3_000_000_000), Err(NoPose::Outside));
    }
}
