//! `rocmpc-host`: the std side of rocmpc.
//!
//! Drives the core planners through whole scenarios on a workstation: scenario files,
//! plants (the planner's own linear model and a dynamic bicycle model with a vertical model),
//! ISO 2631-1 comfort, collision checking of the true footprints, the Clarabel cross-check,
//! and the report that rebuilds the paper's tables.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod comfort;
pub mod commonroad;
pub mod crosscheck;
pub mod decision_map;
pub mod geometry;
pub mod output;
pub mod plant;
pub mod plot;
pub mod reference_solver;
pub mod report;
pub mod road_frame;
pub mod scenario;
pub mod sim;
pub mod traffic;
pub mod traffic_report;
