//! # rocmpc-core
//!
//! The planning core of ROCMPC (Kim, Pae and Lim, IJCAS 2019): real-time output constrained
//! model predictive control for obstacle avoidance on highways, and the paper's baseline,
//! enumerated MPC, on the same model and the same solver.
//!
//! A planner in a car is judged by its slowest cycle, not its average. Everything here is
//! therefore fixed-size and bounded: the horizon `N` and the obstacle capacity `M` are const
//! generics, every buffer is an array or a nalgebra static matrix, nothing allocates, nothing
//! recurses, and every loop on the planning path states its bound. The QP solver
//! ([`solver`]) caps its iterations, so one planning call has a worst-case cost you can
//! write down.
//!
//! `no_std` (std only for the unit tests), no `alloc`, no `unsafe`.
//!
//! ## Map to the paper
//! | paper | here |
//! |---|---|
//! | eq. 1-3, vehicle model | [`model`], [`prediction`] |
//! | eq. 4, enumerated MPC | [`planner::EnumeratedMpc`] |
//! | eq. 5, ROCMPC's single QP | [`planner::Rocmpc`], [`qp`] |
//! | eq. 6-7, input and rate bounds | [`qp::AxisLimits`] |
//! | eq. 8, output constraint box | [`output_box`] |
//! | section 2.3 / Fig. 5, obstacle model and margin | [`model::Obstacle`], [`output_box`] |
//! | section 3.3 / Table 3, steer or brake | [`decision`] |
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod decision;
pub mod input;
pub mod model;
pub mod output_box;
pub mod planner;
pub mod prediction;
pub mod qp;
pub mod real;
pub mod solver;

pub use model::{
    nanoseconds, AxisState, Cast, Control, CurvatureProfile, Dimensions, EgoState, Forecast,
    Obstacle, Road, Scene, Target, VehicleClass, CURVATURE_POINTS,
};
pub use planner::{
    Decision, EnumeratedMpc, FallbackReason, Plan, PlanStatus, Planner, Rocmpc, Settings,
};
pub use real::Real;
