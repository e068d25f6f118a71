//! The frames that cross shared memory between perception and the planner node, and their
//! validation. Both are `#[repr(C)]`, fixed capacity, pointer-free and `ZeroCopySend`, so an
//! iceoryx2 sample can be loaned and written in place.
//!
//! (The perception and planner-node processes and the deadline monitoring of issue 6 are not
//! written yet; this is the shared frame library they will use.)
#![forbid(clippy::unwrap_used)]

pub mod frame;
