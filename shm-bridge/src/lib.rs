//! The shared-memory bridge: perception processes publish sensor frames over iceoryx2, the
//! planner node answers each with a plan, zero copy both ways.
//!
//! In a vehicle the planner is a process fed by others, and what matters is that every
//! frame gets an answer in bounded time and that silence is noticed: a frame that is late,
//! stale or malformed, or no frame at all, is answered with the core's safe stop and
//! counted, never dropped. The frames are `#[repr(C)]`, fixed capacity and pointer-free
//! (`ZeroCopySend`); samples are loaned from the publisher and written in place.
//!
//! - [`frame`]: the sensor, plan and health frames and their validation into a core scene.
//! - [`node`]: the planner node's logic (checks, planning, counters), free of iceoryx2.
//! - [`service`]: the iceoryx2 services and the settings every process opens them with.
//! - [`settings_file`]: the node's settings (TOML): the vehicle and the tuned limits.
//! - `world` (feature `stand-in`, on by default): perception's stand-in, a shipped scenario
//!   replayed in real time with faults.
//! - [`clock`]: the monotonic clock frames are stamped with.
//!
//! The binaries `rocmpc-perception` and `rocmpc-planner-node` put these together.
#![forbid(clippy::unwrap_used)]

pub mod clock;
pub mod frame;
pub mod node;
pub mod service;
pub mod settings_file;
#[cfg(feature = "stand-in")]
pub mod world;
