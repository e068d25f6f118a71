//! A scene `cargo bench --bench search` kept, as `benches/search-worst.json` holds it: written
//! by the search, replayed by the counts harness.

use rocmpc_host::traffic::ObstacleRecord;
use serde::{Deserialize, Serialize};

/// One searched call's scene and what it cost the search (ROCMPC f64).
#[derive(Serialize, Deserialize)]
pub struct SearchedScene {
    /// The shipped scenario whose closed loop the search started from.
    pub scenario: String,
    /// The recorded step it perturbed.
    pub step: usize,
    /// Scene time, s.
    pub time_s: f64,
    /// `(s, v_s, d, v_d)`.
    pub ego: [f64; 4],
    /// The obstacles as traces store them.
    pub obstacles: Vec<ObstacleRecord>,
    /// Active-set changes summed over the call's QPs.
    pub iterations: u16,
    /// Axis QPs the call solved.
    pub qps: u16,
}
