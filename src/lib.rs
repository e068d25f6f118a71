//! `rocmpc`: real-time output constrained MPC for highway obstacle avoidance.
//!
//! This facade re-exports the `no_std` planning core, [`rocmpc_core`]. Its integration tests
//! (`tests/`) and benchmarks (`benches/`) exercise the workspace as a user would.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub use rocmpc_core::*;
