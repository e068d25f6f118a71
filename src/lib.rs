#![doc = include_str!("../README.md")]
// The crate users are pointed at re-exports the core: `no_std` like it, so that it builds for
// the ECU targets (CI builds it for thumbv7em-none-eabihf). Its `osqp` feature only adds the
// OSQP solver to the latency bench.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub use rocmpc_core::*;
