//! What both ends share on DDS: the participant and node on a domain, the wait for the other
//! end's discovery, the QoS profiles (ROS 2's sensor-data, reliable and latched profiles), and
//! topic, service and action names made from absolute ROS 2 names.

use crate::params::split_name;
use ros2_client::dds::rustdds::Topic;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    ActionTypeName, Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions,
    QosProfile, ServiceTypeName,
};
use std::fmt::Debug;
use std::future::Future;
use std::time::{Duration, Instant};

/// How often [`discovered`] makes its waits afresh, seconds of wall time.
pub const DISCOVERY_RECHECK_S: f64 = 0.25;

/// A DDS error as one line naming what was being done.
pub fn err<E: Debug>(what: &str) -> impl Fn(E) -> String + '_ {
    move |e| format!("{what}: {e:?}")
}

/// ROS 2's sensor-data profile: best effort, the last 5, volatile.
pub fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

/// Reliable, the last `depth`, volatile (ROS 2's default profile has depth 10).
pub fn reliable_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// Reliable and transient local, the last one: `/tf_static`'s profile.
pub fn latched_qos() -> QosProfile {
    reliable_qos(1).durability(Durability::TransientLocal)
}

/// A node `name` in namespace `/` on DDS domain `domain`, its spinner (the ROS graph's
/// discovery) running on a thread of its own.
pub fn node(domain: u16, name: &str) -> Result<Node, String> {
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(err("cannot start DDS"))?;
    let mut node = ctx
        .new_node(
            NodeName::new("/", name).map_err(err("node name"))?,
            NodeOptions::new(),
        )
        .map_err(err("cannot create the ROS 2 node"))?;
    let spinner = node
        .spinner()
        .map_err(err("cannot start the node's spinner"))?;
    std::thread::Builder::new()
        .name("ros2-spinner".into())
        .spawn(move || {
            if let Err(e) = smol::block_on(spinner.spin()) {
                eprintln!("warning: the ROS 2 spinner stopped: {e:?}");
            }
        })
        .map_err(|e| format!("cannot start the spinner thread: {e}"))?;
    Ok(node)
}

/// Whether the discovery waits that `round` makes (ros2-client's `wait_for_subscription`,
/// `wait_for_publisher`, `wait_for_service`) all resolve within `limit` of wall time.
///
/// ros2-client 0.12 tells a waiting future of new matches through a channel of 8 events sent
/// with `try_send`, and the future looks at its matches again only on an event of its own
/// kind. In a burst of discovery (a node with a dozen endpoints) the channel can be full when
/// the one match it waits for comes in, and that wait never resolves. A wait looks at the
/// matches when it is made, so `round` is called again every [`DISCOVERY_RECHECK_S`].
pub fn discovered<F, Fut>(limit: Duration, mut round: F) -> bool
where
    F: FnMut() -> Fut,
    Fut: Future<Output = ()>,
{
    let began = Instant::now();
    loop {
        let waits = round();
        let done = smol::block_on(smol::future::or(
            async {
                waits.await;
                true
            },
            async {
                smol::Timer::after(Duration::from_secs_f64(DISCOVERY_RECHECK_S)).await;
                false
            },
        ));
        if done {
            return true;
        }
        if began.elapsed() >= limit {
            return false;
        }
    }
}

/// Whether `wait` (one of ros2-client's discovery waits, just made) has resolved already.
pub fn matched(wait: impl Future<Output = ()>) -> bool {
    smol::block_on(smol::future::poll_once(wait)).is_some()
}

/// A `Name` from an absolute ROS 2 name.
pub fn name(full: &str) -> Result<Name, String> {
    let (ns, base) = split_name(full)?;
    Name::new(&ns, &base).map_err(err(full))
}

/// The topic `full` of type `pkg/Type`.
pub fn topic(node: &Node, full: &str, ty: &str, qos: &QosProfile) -> Result<Topic, String> {
    let (pkg, t) = ty.split_once('/').unwrap_or(("", ty));
    node.create_topic(&name(full)?, MessageTypeName::new(pkg, t), qos)
        .map_err(err(full))
}

/// The service type `pkg/Type`.
pub fn service_type(ty: &str) -> ServiceTypeName {
    let (pkg, t) = ty.split_once('/').unwrap_or(("", ty));
    ServiceTypeName::new(pkg, t)
}

/// The action type `pkg/Type`.
pub fn action_type(ty: &str) -> ActionTypeName {
    let (pkg, t) = ty.split_once('/').unwrap_or(("", ty));
    ActionTypeName::new(pkg, t)
}
