#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
//! tmp
pub mod model;
pub mod prediction;
pub mod qp;
pub mod real;
pub mod solver;
