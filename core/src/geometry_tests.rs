//! Frames, poses and transforms on worked examples: a transform's quaternion round trip, angle
//! wrapping, the camera mount's axes, composition across frames, non-finite input.
use super::*;

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn a_transform_survives_its_quaternion_bit_for_bit() {
    let m = Transform::camera_mount([0.6, 0.0, 0.75], 0.2).unwrap();
    let back = Transform::from_xyz_quaternion(
        Frame::CameraOptical,
        Frame::BaseLink,
        m.translation(),
        m.quaternion(),
    )
    .unwrap();
    assert_eq!(back, m);
    // Far from unit: normalised; zero or non-finite: refused.
    let t = Transform::from_xyz_quaternion(
        Frame::BaseLink,
        Frame::Odom,
        [0.0; 3],
        [0.0, 0.0, 0.0, 2.0],
    )
    .unwrap();
    assert_eq!(t.quaternion(), [0.0, 0.0, 0.0, 1.0]);
    assert!(
        Transform::from_xyz_quaternion(Frame::BaseLink, Frame::Odom, [0.0; 3], [0.0; 4]).is_err()
    );
    assert!(
        Transform::from_xyz_quaternion(
            Frame::BaseLink,
            Frame::Odom,
            [f32::NAN, 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0]
        )
        .is_err()
    );
}

#[test]
fn wrap_angle_lands_in_half_open_interval() {
    for (a, w) in [
        (0.0, 0.0),
        (PI, PI),
        (-PI, PI),
        (3.0 * PI, PI),
        (2.5 * PI, 0.5 * PI),
        (-2.5 * PI, -0.5 * PI),
        (7.0, 7.0 - 2.0 * PI),
    ] {
        assert!(
            close(wrap_angle(a), w, 1e-5),
            "wrap({a}) = {}",
            wrap_angle(a)
        );
    }
    assert!(wrap_angle(f32::NAN).is_nan());
}

#[test]
fn optical_axis_points_forward_in_base_link() {
    let cam = Transform::camera_mount([0.3, 0.0, 0.5], 0.0).unwrap();
    assert_eq!(cam.from_frame(), Frame::CameraOptical);
    assert_eq!(cam.to_frame(), Frame::BaseLink);
    // 2 m along the optical axis is 2 m ahead of the camera.
    let p = cam.apply(Point3::new(0.0, 0.0, 2.0));
    assert!(
        close(p.x, 2.3, 1e-5) && close(p.y, 0.0, 1e-5) && close(p.z, 0.5, 1e-5),
        "{p:?}"
    );
    // Optical +x (image right) is body -y; optical +y (image down) is body -z.
    let r = cam.apply(Point3::new(1.0, 0.0, 0.0));
    assert!(close(r.y, -1.0, 1e-5) && close(r.x, 0.3, 1e-5), "{r:?}");
    let d = cam.apply(Point3::new(0.0, 1.0, 0.0));
    assert!(close(d.z, -0.5, 1e-5), "{d:?}");
}

#[test]
fn pitched_camera_looks_down() {
    let pitch = 0.3f32;
    let cam = Transform::camera_mount([0.0, 0.0, 1.0], pitch).unwrap();
    let p = cam.apply(Point3::new(0.0, 0.0, 1.0));
    assert!(close(p.x, libm::cosf(pitch), 1e-5), "{p:?}");
    assert!(close(p.z, 1.0 - libm::sinf(pitch), 1e-5), "{p:?}");
}

#[test]
fn composition_checks_frames_and_inverts() {
    let cam = Transform::camera_mount([0.3, 0.1, 0.5], 0.2).unwrap();
    let base = Pose2::new(1.0, 2.0, PI / 2.0).base_to_odom().unwrap();
    assert_eq!(cam.then_after(base), Err(GeometryError::FrameMismatch));
    let cam_to_odom = base.then_after(cam).unwrap();
    assert_eq!(cam_to_odom.from_frame(), Frame::CameraOptical);
    assert_eq!(cam_to_odom.to_frame(), Frame::Odom);
    let p = Point3::new(0.1, -0.2, 3.0);
    let back = cam_to_odom.inverse().apply(cam_to_odom.apply(p));
    assert!(close(back.x, p.x, 1e-5) && close(back.y, p.y, 1e-5) && close(back.z, p.z, 1e-5));
    // Robot facing +y: a point 1 m ahead in base_link is at (1, 3) in odom.
    let q = base.apply(Point3::new(1.0, 0.0, 0.0));
    assert!(close(q.x, 1.0, 1e-5) && close(q.y, 3.0, 1e-5), "{q:?}");
}

#[test]
fn non_finite_transforms_are_rejected() {
    assert_eq!(
        Transform::from_xyz_rpy(Frame::BaseLink, Frame::Odom, [f32::NAN, 0.0, 0.0], [0.0; 3]),
        Err(GeometryError::NonFinite)
    );
    assert_eq!(
        Pose2::new(0.0, 0.0, f32::INFINITY).base_to_odom(),
        Err(GeometryError::NonFinite)
    );
    let t = Transform::from_xyz_rpy(
        Frame::BaseLink,
        Frame::Odom,
        [1.0, 2.0, 3.0],
        [0.1, 0.2, 0.3],
    )
    .unwrap();
    let [r, p, y] = t.rpy();
    assert!(close(r, 0.1, 1e-5) && close(p, 0.2, 1e-5) && close(y, 0.3, 1e-5));
    assert_eq!(t.translation(), [1.0, 2.0, 3.0]);
    assert_eq!(
        Transform::identity(Frame::Odom).apply(Point3::new(1.0, 2.0, 3.0)),
        Point3::new(1.0, 2.0, 3.0)
    );
}

#[test]
fn base_to_odom_is_the_yaw_only_transform() {
    for yaw in [0.0f32, 0.3, -2.0, 3.1] {
        let a = Pose2::new(1.0, -2.0, yaw).base_to_odom().unwrap();
        let b = Transform::from_xyz_rpy(
            Frame::BaseLink,
            Frame::Odom,
            [1.0, -2.0, 0.0],
            [0.0, 0.0, yaw],
        )
        .unwrap();
        let p = Point3::new(0.7, -0.4, 0.2);
        let (qa, qb) = (a.apply(p), b.apply(p));
        assert!(
            close(qa.x, qb.x, 1e-6) && close(qa.y, qb.y, 1e-6) && close(qa.z, qb.z, 1e-6),
            "{yaw}"
        );
    }
}

#[test]
fn point_helpers() {
    let a = Point2::new(0.0, 0.0);
    let b = Point2::new(3.0, 4.0);
    assert_eq!(a.distance(b), 5.0);
    assert_eq!(a.distance_sq(b), 25.0);
    assert!(!Point2::new(f32::NAN, 0.0).is_finite());
    assert_eq!(Point3::new(1.0, 2.0, 3.0).xy(), Point2::new(1.0, 2.0));
    let (c, s) = Pose2::new(0.0, 0.0, PI / 2.0).heading();
    assert!(close(c, 0.0, 1e-6) && close(s, 1.0, 1e-6));
}
