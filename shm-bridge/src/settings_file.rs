//! The planner node's settings file: what an integrator tunes for the vehicle, in TOML, on
//! top of the paper's settings. A planner process in a car reads this, not a simulator
//! scenario: the node depends on the core and iceoryx2 only.
//!
//! ```toml
//! [host]
//! length_m = 4.3    # footprint of the vehicle the node plans for
//! width_m = 1.8
//!
//! [planner]
//! ts_s = 0.25                # sampling time of the model (eq. 1)
//! lateral_accel_limit = 2.0  # comfort bound of the lateral manoeuvre, m/s^2
//! ttc_threshold_s = 3.0      # decision rule (Table 3)
//! overlap_threshold = 0.3
//! ```
//!
//! Every key is optional; an unknown key is an error (a misspelt limit must not be ignored).
//! The values are checked by the planner's own validation when the node is built.

use rocmpc_core::Settings;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a settings file was not read.
#[derive(Debug, thiserror::Error)]
pub enum SettingsFileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
    /// Not TOML of this shape (an unknown key, a string for a number, ...).
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What the parser said, with the line.
        message: String,
    },
}

/// The file as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SettingsFile {
    /// The vehicle.
    #[serde(default)]
    pub host: HostSection,
    /// The planner.
    #[serde(default)]
    pub planner: PlannerSection,
}

/// `[host]`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HostSection {
    /// Footprint length, m.
    pub length_m: Option<f64>,
    /// Footprint width, m.
    pub width_m: Option<f64>,
}

/// `[planner]`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerSection {
    /// Sampling time, s.
    pub ts_s: Option<f64>,
    /// Symmetric comfort bound of the lateral acceleration, m/s^2.
    pub lateral_accel_limit: Option<f64>,
    /// Time-to-collision threshold of the decision rule, s.
    pub ttc_threshold_s: Option<f64>,
    /// Lateral overlap threshold of the decision rule.
    pub overlap_threshold: Option<f64>,
}

impl SettingsFile {
    /// Parse `text`; `path` names it in errors.
    ///
    /// # Errors
    /// [`SettingsFileError::Format`] with the parser's message.
    pub fn parse(text: &str, path: &str) -> Result<Self, SettingsFileError> {
        toml::from_str(text).map_err(|e| SettingsFileError::Format {
            path: path.to_owned(),
            message: e.to_string(),
        })
    }

    /// Read and parse the file at `path`.
    ///
    /// # Errors
    /// [`SettingsFileError::Io`] or [`SettingsFileError::Format`].
    pub fn read(path: &Path) -> Result<Self, SettingsFileError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SettingsFileError::Io {
            path: name.clone(),
            source,
        })?;
        Self::parse(&text, &name)
    }

    /// The file that states every tunable of `s` (for a node to run with settings computed
    /// elsewhere, e.g. a test that replays a scenario).
    pub fn of(s: &Settings<f64>) -> Self {
        SettingsFile {
            host: HostSection {
                length_m: Some(s.host.length),
                width_m: Some(s.host.width),
            },
            planner: PlannerSection {
                ts_s: Some(s.ts),
                lateral_accel_limit: Some(s.lateral_limits.a_max),
                ttc_threshold_s: Some(s.decision.ttc_threshold),
                overlap_threshold: Some(s.decision.overlap_threshold),
            },
        }
    }

    /// As TOML text.
    pub fn to_toml(&self) -> String {
        // Plain data with no maps keyed by non-strings: serialisation cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// The paper's settings with what the file states in place.
    pub fn settings(&self) -> Settings<f64> {
        let mut s = Settings::paper();
        if let Some(l) = self.host.length_m {
            s.host.length = l;
        }
        if let Some(w) = self.host.width_m {
            s.host.width = w;
        }
        if let Some(ts) = self.planner.ts_s {
            s.ts = ts;
        }
        if let Some(a) = self.planner.lateral_accel_limit {
            s.lateral_limits.a_min = -a;
            s.lateral_limits.a_max = a;
        }
        if let Some(t) = self.planner.ttc_threshold_s {
            s.decision.ttc_threshold = t;
        }
        if let Some(o) = self.planner.overlap_threshold {
            s.decision.overlap_threshold = o;
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_states_what_differs_and_round_trips() {
        let f = SettingsFile::parse("[host]\nlength_m = 5.2\n[planner]\nts_s = 0.2\n", "t")
            .expect("parses");
        let s = f.settings();
        let paper = Settings::<f64>::paper();
        assert_eq!((s.host.length, s.host.width), (5.2, paper.host.width));
        assert_eq!(s.ts, 0.2);
        assert_eq!(s.lateral_limits, paper.lateral_limits);
        let again = SettingsFile::parse(&SettingsFile::of(&s).to_toml(), "t").expect("parses");
        assert_eq!(again.settings().host, s.host);
        assert_eq!(again.settings().ts, s.ts);
        assert_eq!(SettingsFile::default().settings().host, paper.host);
    }

    #[test]
    fn a_misspelt_key_is_an_error_naming_it() {
        let e = SettingsFile::parse("[planner]\nts = 0.2\n", "node.toml").unwrap_err();
        let text = e.to_string();
        assert!(text.contains("node.toml") && text.contains("ts"), "{text}");
    }
}
