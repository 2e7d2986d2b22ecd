//! The ROS 2 message definitions of [`crate::msgs`] as the `ros2msg` schema text that a
//! rosbag2 MCAP carries: the definition, then each nested type once, after a line of 80 `=`,
//! headed `MSG: pkg/Type`, as rosbag2 writes them. Written from the ROS 2 `.msg` files
//! (Humble … Jazzy), field by field.

/// One message definition: its name (`pkg/msg/Type`), its text, and the nested types it uses.
struct Def {
    name: &'static str,
    text: &'static str,
    uses: &'static [&'static str],
}

const DEFS: &[Def] = &[
    Def {
        name: "builtin_interfaces/msg/Time",
        text: "int32 sec\nuint32 nanosec\n",
        uses: &[],
    },
    Def {
        name: "std_msgs/msg/Header",
        text: "builtin_interfaces/Time stamp\nstring frame_id\n",
        uses: &["builtin_interfaces/msg/Time"],
    },
    Def {
        name: "std_msgs/msg/String",
        text: "string data\n",
        uses: &[],
    },
    Def {
        name: "geometry_msgs/msg/Vector3",
        text: "float64 x\nfloat64 y\nfloat64 z\n",
        uses: &[],
    },
    Def {
        name: "geometry_msgs/msg/Point",
        text: "float64 x\nfloat64 y\nfloat64 z\n",
        uses: &[],
    },
    Def {
        name: "geometry_msgs/msg/Quaternion",
        text: "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
        uses: &[],
    },
    Def {
        name: "geometry_msgs/msg/Pose",
        text: "Point position\nQuaternion orientation\n",
        uses: &["geometry_msgs/msg/Point", "geometry_msgs/msg/Quaternion"],
    },
    Def {
        name: "geometry_msgs/msg/PoseWithCovariance",
        text: "Pose pose\nfloat64[36] covariance\n",
        uses: &["geometry_msgs/msg/Pose"],
    },
    Def {
        name: "geometry_msgs/msg/Twist",
        text: "Vector3 linear\nVector3 angular\n",
        uses: &["geometry_msgs/msg/Vector3"],
    },
    Def {
        name: "geometry_msgs/msg/TwistWithCovariance",
        text: "Twist twist\nfloat64[36] covariance\n",
        uses: &["geometry_msgs/msg/Twist"],
    },
    Def {
        name: "geometry_msgs/msg/Transform",
        text: "Vector3 translation\nQuaternion rotation\n",
        uses: &["geometry_msgs/msg/Vector3", "geometry_msgs/msg/Quaternion"],
    },
    Def {
        name: "geometry_msgs/msg/TransformStamped",
        text: "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
        uses: &["std_msgs/msg/Header", "geometry_msgs/msg/Transform"],
    },
    Def {
        name: "geometry_msgs/msg/PoseStamped",
        text: "std_msgs/Header header\nPose pose\n",
        uses: &["std_msgs/msg/Header", "geometry_msgs/msg/Pose"],
    },
    Def {
        name: "geometry_msgs/msg/PoseArray",
        text: "std_msgs/Header header\nPose[] poses\n",
        uses: &["std_msgs/msg/Header", "geometry_msgs/msg/Pose"],
    },
    Def {
        name: "nav_msgs/msg/Odometry",
        text: "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
        uses: &[
            "std_msgs/msg/Header",
            "geometry_msgs/msg/PoseWithCovariance",
            "geometry_msgs/msg/TwistWithCovariance",
        ],
    },
    Def {
        name: "tf2_msgs/msg/TFMessage",
        text: "geometry_msgs/TransformStamped[] transforms\n",
        uses: &["geometry_msgs/msg/TransformStamped"],
    },
    Def {
        name: "sensor_msgs/msg/Image",
        text: "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n",
        uses: &["std_msgs/msg/Header"],
    },
    Def {
        name: "sensor_msgs/msg/CompressedImage",
        text: "std_msgs/Header header\nstring format\nuint8[] data\n",
        uses: &["std_msgs/msg/Header"],
    },
    Def {
        name: "sensor_msgs/msg/RegionOfInterest",
        text: "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
        uses: &[],
    },
    Def {
        name: "sensor_msgs/msg/CameraInfo",
        text: "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nRegionOfInterest roi\n",
        uses: &["std_msgs/msg/Header", "sensor_msgs/msg/RegionOfInterest"],
    },
];

/// The `ros2msg` schema text of `name` (`pkg/msg/Type`): its definition, then every nested
/// type once. `None` for a type not in this module.
pub fn schema(name: &str) -> Option<String> {
    let def = DEFS.iter().find(|d| d.name == name)?;
    let mut out = def.text.to_string();
    let mut done: Vec<&str> = vec![def.name];
    let mut todo: Vec<&str> = def.uses.iter().rev().copied().collect();
    while let Some(n) = todo.pop() {
        if done.contains(&n) {
            continue;
        }
        done.push(n);
        let d = DEFS.iter().find(|d| d.name == n)?;
        out.push_str(&"=".repeat(80));
        out.push_str("\nMSG: ");
        out.push_str(&n.replace("/msg/", "/"));
        out.push('\n');
        out.push_str(d.text);
        todo.extend(d.uses.iter().rev());
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_complete_and_lists_each_nested_type_once() {
        for d in DEFS {
            let s = schema(d.name).unwrap();
            for u in d.uses {
                let head = format!("MSG: {}\n", u.replace("/msg/", "/"));
                assert_eq!(s.matches(&head).count(), 1, "{} in {}", u, d.name);
            }
        }
        let odom = schema("nav_msgs/msg/Odometry").unwrap();
        for n in [
            "Header",
            "Time",
            "Pose",
            "Point",
            "Quaternion",
            "Twist",
            "Vector3",
        ] {
            assert!(odom.contains(&format!("/{n}\n")), "{n}");
        }
        assert!(schema("no_msgs/msg/Nothing").is_none());
    }
}
