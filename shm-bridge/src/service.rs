//! The iceoryx2 services of the bridge and the settings every process opens them with.
//!
//! Every participant opens the services through these functions, so the first one creates
//! them with exactly the settings the others verify. A `prefix` isolates one bridge from
//! another: it prefixes the service names and iceoryx2's own files (in `/dev/shm` and its
//! root directory), so parallel tests neither collide nor leave anything but their own
//! files, which [`Bridge::remove_files`] deletes.

use crate::frame::{HealthFrame, PlanFrame, SensorFrame};
use iceoryx2::node::NodeWaitFailure;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::port_factory::{event, publish_subscribe, PortFactory};
use std::fmt::Debug;
use std::time::Duration;

/// The transport: processes on one machine.
pub type Ipc = ipc::Service;

/// The roles of [`BridgeError::RoleTaken`].
const PERCEPTION: &str = "a perception process (it publishes the sensor frames)";
const PLANNER_NODE: &str = "a planner node (it publishes the plans)";

/// Frames a subscriber buffers: a second and a half of 40 Hz frames, so a node that stalls
/// for a second loses nothing; beyond it the oldest are overwritten (counted as gaps).
pub const BUFFER: usize = 64;

/// Why the bridge could not set up or use iceoryx2.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The prefix does not make a valid service or file name.
    #[error("prefix {prefix:?}: expected letters, digits, '-' or '_' (at most 32)")]
    Prefix {
        /// The prefix given.
        prefix: String,
    },
    /// Another live process already holds this role on the prefix: a bridge has one
    /// perception and one planner node (the services allow one publisher each), so that a
    /// node never plans from two sources and perception never gets two answers per frame.
    #[error("prefix {prefix:?}: {role} is already running on it (one per prefix): stop it, or use another --prefix")]
    RoleTaken {
        /// The bridge's prefix.
        prefix: String,
        /// The role: perception or the planner node.
        role: &'static str,
    },
    /// The bridge on this prefix runs with another period: its sensor-event deadline (1.5
    /// periods) is not the one this process asks for.
    #[error("prefix {prefix:?}: the bridge runs with a deadline of {running_ms:.1} ms (a period of {:.1} ms); this process asks for {asked_ms:.1} ms (a period of {:.1} ms): start both sides with the same period", running_ms / 1.5, asked_ms / 1.5)]
    PeriodMismatch {
        /// The bridge's prefix.
        prefix: String,
        /// The deadline of the running bridge, ms.
        running_ms: f64,
        /// The deadline this process asked for, ms.
        asked_ms: f64,
    },
    /// An iceoryx2 call failed.
    #[error("iceoryx2: {what}: {detail}")]
    Iceoryx {
        /// What was being done.
        what: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
}

fn ice<E: core::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> BridgeError {
    move |e| BridgeError::Iceoryx {
        what,
        detail: format!("{e:?}"),
    }
}

/// A bridge instance: its prefix and iceoryx2 configuration.
#[derive(Debug, Clone)]
pub struct Bridge {
    prefix: String,
    config: Config,
}

impl Bridge {
    /// The bridge named `prefix`.
    ///
    /// # Errors
    /// [`BridgeError::Prefix`] unless `prefix` is 1 to 32 letters, digits, `-` or `_`.
    pub fn new(prefix: &str) -> Result<Self, BridgeError> {
        let ok = !prefix.is_empty()
            && prefix.len() <= 32
            && prefix
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
        if !ok {
            return Err(BridgeError::Prefix {
                prefix: prefix.into(),
            });
        }
        let mut config = Config::default();
        config.global.prefix =
            FileName::new(file_prefix(prefix).as_bytes()).map_err(|_| BridgeError::Prefix {
                prefix: prefix.into(),
            })?;
        // iceoryx2 removes dead nodes when a node is created, without saying how many: the
        // processes remove them themselves, right after, and count them
        // (`HealthFrame::cleaned_nodes`, perception's "removed N dead nodes").
        config.global.node.cleanup_dead_nodes_on_creation = false;
        Ok(Bridge {
            prefix: prefix.into(),
            config,
        })
    }

    /// The prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// A node of this bridge. iceoryx2 catches SIGINT and SIGTERM for it: waits return a
    /// termination request instead of the process dying with its resources in place.
    ///
    /// # Errors
    /// [`BridgeError::Iceoryx`].
    pub fn node(&self, name: &str) -> Result<Node<Ipc>, BridgeError> {
        let name = NodeName::new(name).map_err(ice("node name"))?;
        NodeBuilder::new()
            .name(&name)
            .config(&self.config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<Ipc>()
            .map_err(ice("create node"))
    }

    fn path(&self, topic: &str) -> String {
        format!("{}/rocmpc/{topic}", self.prefix)
    }

    fn name(&self, topic: &str) -> Result<ServiceName, BridgeError> {
        ServiceName::new(&self.path(topic)).map_err(ice("service name"))
    }

    /// The error of a service that would not open, naming it in full.
    fn open_failed(&self, topic: &str, e: impl Debug) -> BridgeError {
        BridgeError::Iceoryx {
            what: "open service",
            detail: format!("{}: {e:?}", self.path(topic)),
        }
    }

    /// A publish-subscribe service of this bridge; every one is opened with the same
    /// capacities, so any process may be the first to create it. One publisher: each topic
    /// has one writer (perception the sensor frames, the node the plans and health), which
    /// is how the bridge's topology is enforced.
    fn topic<P: Debug + IceoryxSend + ZeroCopySend>(
        &self,
        node: &Node<Ipc>,
        topic: &'static str,
        buffer: usize,
        history: usize,
    ) -> Result<publish_subscribe::PortFactory<Ipc, P, ()>, BridgeError> {
        node.service_builder(&self.name(topic)?)
            .publish_subscribe::<P>()
            .subscriber_max_buffer_size(buffer)
            .history_size(history)
            .enable_safe_overflow(true)
            .max_publishers(1)
            .max_subscribers(4)
            .max_nodes(8)
            .open_or_create()
            .map_err(|e| self.open_failed(topic, e))
    }

    /// An event service of this bridge, with `deadline` when its listener monitors one. One
    /// notifier, the topic's one writer.
    fn events(
        &self,
        node: &Node<Ipc>,
        topic: &'static str,
        deadline: Option<Duration>,
    ) -> Result<event::PortFactory<Ipc>, BridgeError> {
        let name = self.name(topic)?;
        let mut builder = node.service_builder(&name).event();
        if let Some(d) = deadline {
            builder = builder.deadline(d);
        }
        let opened = builder
            .max_notifiers(1)
            .max_listeners(4)
            .max_nodes(8)
            .open_or_create();
        match (opened, deadline) {
            (Ok(f), _) => Ok(f),
            (
                Err(EventOpenOrCreateError::EventOpenError(EventOpenError::IncompatibleDeadline)),
                Some(asked),
            ) => {
                // Opened without asking for a deadline, the service says which it has.
                let running = node
                    .service_builder(&name)
                    .event()
                    .open()
                    .ok()
                    .and_then(|f| f.static_config().deadline());
                match running {
                    Some(r) => Err(BridgeError::PeriodMismatch {
                        prefix: self.prefix.clone(),
                        running_ms: r.as_secs_f64() * 1e3,
                        asked_ms: asked.as_secs_f64() * 1e3,
                    }),
                    None => Err(self.open_failed(topic, EventOpenError::IncompatibleDeadline)),
                }
            }
            (Err(e), _) => Err(self.open_failed(topic, e)),
        }
    }

    /// The sensor-frame service.
    ///
    /// # Errors
    /// [`BridgeError::Iceoryx`], e.g. when it exists with other settings.
    pub fn sensor(
        &self,
        node: &Node<Ipc>,
    ) -> Result<publish_subscribe::PortFactory<Ipc, SensorFrame, ()>, BridgeError> {
        self.topic(node, "sensor", BUFFER, 0)
    }

    /// The event service perception notifies after every frame; its deadline is the node's.
    ///
    /// # Errors
    /// [`BridgeError::Iceoryx`], e.g. when it exists with another deadline.
    pub fn sensor_event(
        &self,
        node: &Node<Ipc>,
        deadline: Duration,
    ) -> Result<event::PortFactory<Ipc>, BridgeError> {
        self.events(node, "sensor-event", Some(deadline))
    }

    /// The event service the node notifies after every plan.
    ///
    /// # Errors
    /// [`BridgeError::Iceoryx`].
    pub fn plan_event(&self, node: &Node<Ipc>) -> Result<event::PortFactory<Ipc>, BridgeError> {
        self.events(node, "plan-event", None)
    }

    /// The plan-frame service.
    ///
    /// # Errors
    /// [`BridgeError::Iceoryx`].
    pub fn plan(
        &self,
        node: &Node<Ipc>,
    ) -> Result<publish_subscribe::PortFactory<Ipc, PlanFrame, ()>, BridgeError> {
        self.topic(node, "plan", BUFFER, 0)
    }

    /// The health service (once a second; the latest sample kept for late subscribers).
    ///
    /// # Errors
    /// [`BridgeError::Iceoryx`].
    pub fn health(
        &self,
        node: &Node<Ipc>,
    ) -> Result<publish_subscribe::PortFactory<Ipc, HealthFrame, ()>, BridgeError> {
        self.topic(node, "health", 8, 1)
    }
}

/// The ports a perception process uses.
pub struct PerceptionPorts {
    /// Sensor frames out.
    pub sensor: Publisher<Ipc, SensorFrame, ()>,
    /// One notification per frame sent.
    pub notifier: Notifier<Ipc>,
    /// Plans in (to close the loop in the simulated world).
    pub plans: Subscriber<Ipc, PlanFrame, ()>,
}

/// The ports a planner node uses.
pub struct NodePorts {
    /// Sensor frames in.
    pub sensor: Subscriber<Ipc, SensorFrame, ()>,
    /// Perception's notifications, with the deadline.
    pub listener: Listener<Ipc>,
    /// Plans out.
    pub plans: Publisher<Ipc, PlanFrame, ()>,
    /// One notification per plan sent.
    pub plan_notifier: Notifier<Ipc>,
    /// Counters out.
    pub health: Publisher<Ipc, HealthFrame, ()>,
}

impl Bridge {
    /// The error of a publisher that would not be created: [`BridgeError::RoleTaken`] when
    /// the topic's one publisher is another process's.
    fn writer_failed(
        &self,
        role: &'static str,
        what: &'static str,
    ) -> impl FnOnce(PublisherCreateError) -> BridgeError + '_ {
        move |e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => BridgeError::RoleTaken {
                prefix: self.prefix.clone(),
                role,
            },
            other => ice(what)(other),
        }
    }

    /// Perception's ports.
    ///
    /// # Errors
    /// [`BridgeError::RoleTaken`] when another perception runs on the prefix;
    /// [`BridgeError::Iceoryx`].
    pub fn perception_ports(
        &self,
        node: &Node<Ipc>,
        deadline: Duration,
    ) -> Result<PerceptionPorts, BridgeError> {
        Ok(PerceptionPorts {
            sensor: self
                .sensor(node)?
                .publisher_builder()
                .create()
                .map_err(self.writer_failed(PERCEPTION, "create sensor publisher"))?,
            notifier: self
                .sensor_event(node, deadline)?
                .notifier_builder()
                .create()
                .map_err(ice("create notifier"))?,
            plans: self
                .plan(node)?
                .subscriber_builder()
                .create()
                .map_err(ice("create plan subscriber"))?,
        })
    }

    /// The planner node's ports.
    ///
    /// # Errors
    /// [`BridgeError::RoleTaken`] when another planner node runs on the prefix;
    /// [`BridgeError::Iceoryx`].
    pub fn node_ports(
        &self,
        node: &Node<Ipc>,
        deadline: Duration,
    ) -> Result<NodePorts, BridgeError> {
        Ok(NodePorts {
            sensor: self
                .sensor(node)?
                .subscriber_builder()
                .create()
                .map_err(ice("create sensor subscriber"))?,
            listener: self
                .sensor_event(node, deadline)?
                .listener_builder()
                .create()
                .map_err(ice("create listener"))?,
            plans: self
                .plan(node)?
                .publisher_builder()
                .create()
                .map_err(self.writer_failed(PLANNER_NODE, "create plan publisher"))?,
            plan_notifier: self
                .plan_event(node)?
                .notifier_builder()
                .create()
                .map_err(ice("create plan notifier"))?,
            health: self
                .health(node)?
                .publisher_builder()
                .create()
                .map_err(self.writer_failed(PLANNER_NODE, "create health publisher"))?,
        })
    }

    /// The ports of a process that watches the bridge (a logger, a test): sensor frames,
    /// plans with their notifications, health.
    ///
    /// # Errors
    /// [`BridgeError::Iceoryx`].
    pub fn observer_ports(&self, node: &Node<Ipc>) -> Result<ObserverPorts, BridgeError> {
        Ok(ObserverPorts {
            sensor: self
                .sensor(node)?
                .subscriber_builder()
                .create()
                .map_err(ice("create sensor subscriber"))?,
            plans: self
                .plan(node)?
                .subscriber_builder()
                .create()
                .map_err(ice("create plan subscriber"))?,
            plan_listener: self
                .plan_event(node)?
                .listener_builder()
                .create()
                .map_err(ice("create plan listener"))?,
            health: self
                .health(node)?
                .subscriber_builder()
                .create()
                .map_err(ice("create health subscriber"))?,
        })
    }

    /// Every file iceoryx2 holds for this bridge, in `/dev/shm` and its root directory.
    pub fn files(&self) -> Vec<std::path::PathBuf> {
        let ours = file_prefix(&self.prefix);
        let root = std::path::PathBuf::from(self.config.global.root_path().to_string());
        let mut out = Vec::new();
        for dir in [std::path::PathBuf::from("/dev/shm"), root] {
            collect(&dir, &ours, &mut out);
        }
        out
    }

    /// Remove every file iceoryx2 left for this bridge, and the directories of its nodes
    /// that this leaves empty (a clean exit leaves the bridge's global management segment,
    /// iceoryx2's 16-byte node counter for the prefix that every later run reuses; a
    /// SIGKILL leaves everything of the process). Returns how many files.
    ///
    /// Only for a bridge no process uses any more (a test's, or a prefix being retired):
    /// the files of a live process would go from under it.
    pub fn remove_files(&self) -> usize {
        let files = self.files();
        let removed = files
            .iter()
            .filter(|p| std::fs::remove_file(p).is_ok())
            .count();
        // A node's directory is named by its id, not the prefix: removed when emptied here
        // (`remove_dir` refuses a directory that still holds anything).
        for dir in files.iter().filter_map(|p| p.parent()) {
            if dir.parent().is_some_and(|d| d.ends_with("nodes")) {
                let _ = std::fs::remove_dir(dir);
            }
        }
        removed
    }
}

/// The ports of an observer.
pub struct ObserverPorts {
    /// Sensor frames.
    pub sensor: Subscriber<Ipc, SensorFrame, ()>,
    /// Plans.
    pub plans: Subscriber<Ipc, PlanFrame, ()>,
    /// One notification per plan.
    pub plan_listener: Listener<Ipc>,
    /// Health reports.
    pub health: Subscriber<Ipc, HealthFrame, ()>,
}

/// iceoryx2's file prefix for a bridge prefix.
fn file_prefix(prefix: &str) -> String {
    format!("rocmpc_{prefix}_")
}

fn collect(dir: &std::path::Path, prefix: &str, out: &mut Vec<std::path::PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        if path.is_dir() {
            collect(&path, prefix, out);
        } else if e.file_name().to_string_lossy().starts_with(prefix) {
            out.push(path);
        }
    }
}

/// Sleep on `node` until `until` (monotonic ns, [`crate::clock::monotonic_ns`]'s clock) has
/// passed, or a termination request (SIGINT or SIGTERM) comes. Any other signal that
/// interrupts the sleep (SIGSTOP then SIGCONT, which makes `nanosleep` fail with EINTR and
/// iceoryx2 report `Interrupt`) resumes it: a stopped and continued process is not asked to
/// end. Bound: one resumed sleep per interrupting signal.
///
/// # Errors
/// [`NodeWaitFailure::TerminationRequest`] when asked to end.
pub fn sleep_until(node: &Node<Ipc>, until: u64) -> Result<(), NodeWaitFailure> {
    loop {
        let now = crate::clock::monotonic_ns();
        if now >= until {
            return Ok(());
        }
        match node.wait(Duration::from_nanos(until - now)) {
            // iceoryx2 checks for a termination request first on the next call.
            Err(NodeWaitFailure::Interrupt) => continue,
            other => return other,
        }
    }
}
