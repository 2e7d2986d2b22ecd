//! The core's error values are `core::error::Error`s, so the host can carry them with `?` and
//! context; a replay error names its cause as its `source`.
use core::error::Error;
use vinepilot_core::Config;
use vinepilot_core::wire::{ReplayError, WireError};

fn is_error<E: Error + Copy + 'static>() {}

#[test]
fn every_error_enum_is_an_error() {
    is_error::<vinepilot_core::config::ConfigError>();
    is_error::<vinepilot_core::depth::DepthError>();
    is_error::<vinepilot_core::waypoint::WaypointError>();
    is_error::<vinepilot_core::camera::CameraError>();
    is_error::<vinepilot_core::geometry::GeometryError>();
    is_error::<vinepilot_core::row::RowError>();
    is_error::<vinepilot_core::instance::InstanceError>();
    is_error::<vinepilot_core::observation::ObserveError>();
    is_error::<vinepilot_core::cluster::ClusterError>();
    is_error::<WireError>();
    is_error::<ReplayError>();
}

#[test]
fn a_replay_error_names_its_cause() {
    let bad = ReplayError::Frame {
        frame: 3,
        error: WireError::Crc,
    };
    let cause = bad.source().expect("a frame error has a source");
    assert_eq!(cause.to_string(), WireError::Crc.to_string());
    let mut cfg = Config::robust();
    cfg.cluster.gate_radius_m = -1.0;
    let e = cfg.validate().unwrap_err();
    assert!(ReplayError::Config(e).source().is_some());
    assert!(ReplayError::Truncated.source().is_none());
}
