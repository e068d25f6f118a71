//! Scenario files: one TOML file per scenario, the paper's whole set shipped in
//! `host/scenarios/`. The format is documented in the README; every field is checked, and a
//! bad file gets an error that names the file, the field and what was expected.

use crate::geometry::ReferenceLine;
use rocmpc_core::{Dimensions, VehicleClass};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The largest scenario file read, bytes (the largest shipped one is a few kB).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// How far a run may take the host, m: the planner's range of positions (core/src/input.rs).
const MAX_RUN_M: f64 = 1.0e5;

/// Where the shipped scenarios were built from. Their text is embedded in the library
/// (`build.rs`), so this directory names them in messages but is never read at run time.
pub fn shipped_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// The shipped scenario files, `(file name, text)`, sorted by file name (`build.rs`).
const SHIPPED: &[(&str, &str)] = include!(concat!(env!("OUT_DIR"), "/shipped.rs"));

/// A scenario file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file.
        file: String,
        /// Why.
        source: std::io::Error,
    },
    /// The TOML does not match the schema (the message names the key and the expected type).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// Parser message with line, column, key and expectation.
        message: String,
    },
    /// The path is not a regular file (a directory, a FIFO, a device): it is not read, so a
    /// FIFO cannot hang the command and `/dev/zero` cannot fill the memory.
    #[error("{file}: not a regular file")]
    NotAFile {
        /// The file.
        file: String,
    },
    /// The file is larger than a scenario can be.
    #[error("{file}: {bytes} bytes, expected at most {MAX_FILE_BYTES} for a scenario file")]
    TooLarge {
        /// The file.
        file: String,
        /// Its size (at least).
        bytes: u64,
    },
    /// Neither a file nor the name of a shipped scenario.
    #[error("{name}: no such file, and no shipped scenario of that name (`rocmpc scenarios` lists them)")]
    Unknown {
        /// As given.
        name: String,
    },
    /// A value is of the right type but not usable.
    #[error("{file}: field `{field}`: expected {expected}, found {found}")]
    Invalid {
        /// The file.
        file: String,
        /// Dotted path of the field.
        field: String,
        /// What it must be.
        expected: String,
        /// What it is.
        found: String,
    },
}

/// Scenario family, for grouping in the report (the paper's tables).
#[derive(
    Clone, Copy, Debug, Deserialize, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// Scenario 1, stationary obstacle (Table 4).
    Stationary,
    /// Scenario 2, obstacle straight ahead at constant speed (Table 5).
    Straight,
    /// Scenario 3, cut-in.
    CutIn,
    /// Scenario 4, cut-out.
    CutOut,
    /// Curved road, scenarios 2-4 (Table 8).
    Curved,
    /// Three obstacles (Table 10).
    Multi,
    /// Three-lane road.
    ThreeLane,
    /// Steer-or-brake decision (Table 11).
    Braking,
}

/// Vehicle class as written in a file.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    /// Passenger car.
    PassengerCar,
    /// Luxury sedan.
    Sedan,
    /// Commercial van.
    Van,
}

impl From<Class> for VehicleClass {
    fn from(c: Class) -> Self {
        match c {
            Class::PassengerCar => VehicleClass::PassengerCar,
            Class::Sedan => VehicleClass::Sedan,
            Class::Van => VehicleClass::Van,
        }
    }
}

/// How an obstacle moves.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Behaviour {
    /// Does not move.
    Stationary,
    /// Constant speed in its lane.
    Straight,
    /// Changes from its lane into `target_lane` (the host's) during the change window.
    CutIn,
    /// Changes out of the host's lane into `target_lane` during the change window.
    CutOut,
}

/// `[road]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadSpec {
    /// Length, m (for plots; the simulation does not stop at the end).
    pub length_m: f64,
    /// Number of lanes.
    pub lanes: u8,
    /// Lane width, m.
    pub lane_width_m: f64,
    /// Curvature of the reference line, 1/m (positive turns left).
    #[serde(default)]
    pub curvature_per_m: f64,
    /// Where the road, straight until then, begins to turn into the arc of
    /// `curvature_per_m`, m along it; absent: the arc from the start.
    pub curve_entry_m: Option<f64>,
    /// Length of the clothoid (curvature linear along it) from the straight into the arc,
    /// m; with `curve_entry_m`.
    pub clothoid_m: Option<f64>,
    /// Road profile roughness for the vertical model: RMS height, m.
    #[serde(default = "default_roughness")]
    pub roughness_rms_m: f64,
}

fn default_roughness() -> f64 {
    0.003
}

/// `[host]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostSpec {
    /// Vehicle class; or give `length_m` and `width_m`.
    pub class: Option<Class>,
    /// Explicit length, m.
    pub length_m: Option<f64>,
    /// Explicit width, m.
    pub width_m: Option<f64>,
    /// Initial and cruise speed, km/h.
    pub speed_kmh: f64,
    /// Initial and target lane (0 = rightmost).
    pub lane: u8,
}

/// `[[obstacles]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Vehicle class; or give `length_m` and `width_m`.
    pub class: Option<Class>,
    /// Explicit length, m.
    pub length_m: Option<f64>,
    /// Explicit width, m.
    pub width_m: Option<f64>,
    /// Initial longitudinal position of its centre, m (host starts at 0).
    pub s_m: f64,
    /// Initial lane.
    pub lane: u8,
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// Motion.
    pub behaviour: Behaviour,
    /// Lane it changes into (cut-in, cut-out).
    pub target_lane: Option<u8>,
    /// When the lane change starts, s.
    #[serde(default)]
    pub change_start_s: f64,
    /// How long it takes, s.
    #[serde(default = "default_change")]
    pub change_duration_s: f64,
}

fn default_change() -> f64 {
    3.0
}

/// `[planner]`: overrides of the paper's settings.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerSpec {
    /// Horizon N: one of 10, 20, 30, 50.
    pub horizon: Option<usize>,
    /// Sampling time, s.
    pub ts_s: Option<f64>,
    /// Lateral acceleration limit, m/s^2.
    pub lateral_accel_limit: Option<f64>,
    /// Brake below this TTC, s.
    pub ttc_threshold_s: Option<f64>,
    /// Brake above this overlap (fraction).
    pub overlap_threshold: Option<f64>,
}

/// `[paper]`: the values the paper reports for this case, printed beside ours.
#[derive(Clone, Debug, Default, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PaperRef {
    /// Table number.
    pub table: u8,
    /// Row or column label in that table.
    pub label: String,
    /// MPC step time, ms (MATLAB).
    pub mpc_ms: Option<f64>,
    /// ROCMPC step time, ms (MATLAB).
    pub rocmpc_ms: Option<f64>,
    /// Decision the paper reports for MPC.
    pub mpc_decision: Option<String>,
    /// Decision the paper reports for ROCMPC.
    pub rocmpc_decision: Option<String>,
}

/// `[expect]`: what a correct run must show (tests and the report check it).
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Expect {
    /// Avoidance is possible: a collision is a failure.
    #[serde(default = "yes")]
    pub avoidable: bool,
    /// Decision ROCMPC must take at some step ("steer" or "brake").
    pub rocmpc_decision: Option<String>,
    /// Decision MPC must take at some step.
    pub mpc_decision: Option<String>,
    /// ROCMPC ends the run ahead of every obstacle that started ahead of the host slower than
    /// its cruise speed (it overtook them), or, `false`, behind one of them.
    pub rocmpc_overtakes: Option<bool>,
    /// The same for MPC.
    pub mpc_overtakes: Option<bool>,
    /// Most fallback steps (minimal-risk or continued) a run may take.
    pub max_fallback_steps: Option<usize>,
    /// Hardest braking a run may use, m/s^2 (positive).
    pub max_braking_mps2: Option<f64>,
    /// Largest lateral acceleration the passenger may feel in a run, m/s^2 (the curve's
    /// share included).
    pub max_lateral_accel_mps2: Option<f64>,
}

fn yes() -> bool {
    true
}

impl Default for Expect {
    fn default() -> Self {
        Expect {
            avoidable: true,
            rocmpc_decision: None,
            mpc_decision: None,
            rocmpc_overtakes: None,
            mpc_overtakes: None,
            max_fallback_steps: None,
            max_braking_mps2: None,
            max_lateral_accel_mps2: None,
        }
    }
}

/// One scenario file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, unique among the shipped files.
    pub name: String,
    /// One line for people.
    pub description: String,
    /// Family, for the report.
    pub family: Family,
    /// Planning steps to simulate (paper: 120 for scenario 1, 180 otherwise); at most 100000,
    /// and no more than keep the host within the planner's 100 km of `s` at its speed.
    pub steps: usize,
    /// Road.
    pub road: RoadSpec,
    /// Host vehicle.
    pub host: HostSpec,
    /// Obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Planner overrides.
    #[serde(default)]
    pub planner: PlannerSpec,
    /// The paper's values for this case.
    pub paper: Option<PaperRef>,
    /// What a correct run shows.
    #[serde(default)]
    pub expect: Expect,
}

/// Horizons the host has planners compiled for.
pub const HORIZONS: [usize; 4] = [10, 20, 30, 50];
/// Obstacle capacity of the host's planners.
pub const CAPACITY: usize = 8;

fn dims(class: Option<Class>, l: Option<f64>, w: Option<f64>) -> Option<Dimensions<f64>> {
    match (class, l, w) {
        (_, Some(length), Some(width)) => Some(Dimensions { length, width }),
        (Some(c), None, None) => Some(VehicleClass::from(c).dimensions()),
        _ => None,
    }
}

impl HostSpec {
    /// Footprint.
    pub fn size(&self) -> Dimensions<f64> {
        dims(self.class, self.length_m, self.width_m)
            .unwrap_or(VehicleClass::PassengerCar.dimensions())
    }
}

impl ObstacleSpec {
    /// Footprint.
    pub fn size(&self) -> Dimensions<f64> {
        dims(self.class, self.length_m, self.width_m)
            .unwrap_or(VehicleClass::PassengerCar.dimensions())
    }
}

impl Scenario {
    /// The road's reference line.
    pub fn frame(&self) -> ReferenceLine {
        ReferenceLine {
            k: self.road.curvature_per_m,
            entry: self.road.curve_entry_m.zip(self.road.clothoid_m),
        }
    }

    /// Read and check a file.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file, the field and what was expected.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        use std::io::Read;
        let file = path.display().to_string();
        let io = |source| ScenarioError::Io {
            file: file.clone(),
            source,
        };
        let too_large = |bytes| ScenarioError::TooLarge {
            file: file.clone(),
            bytes,
        };
        // Checked before opening: opening a FIFO blocks until a writer comes.
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_file() {
            return Err(ScenarioError::NotAFile { file });
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(too_large(meta.len()));
        }
        // Bounded again while reading: the file may grow after the check.
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes))
            .map_err(io)?;
        if bytes.len() as u64 > MAX_FILE_BYTES {
            return Err(too_large(bytes.len() as u64));
        }
        let text = String::from_utf8(bytes).map_err(|e| ScenarioError::Parse {
            file: file.clone(),
            message: format!("not UTF-8 text: {e}"),
        })?;
        Self::parse(&text, &file)
    }

    /// Parse and check TOML text; `file` names it in errors.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the file, the field and what was expected.
    pub fn parse(text: &str, file: &str) -> Result<Self, ScenarioError> {
        let sc: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            file: file.to_string(),
            message: in_words(e.to_string().trim_end()),
        })?;
        sc.check(file)?;
        Ok(sc)
    }

    fn check(&self, file: &str) -> Result<(), ScenarioError> {
        let bad = |field: &str, expected: &str, found: String| ScenarioError::Invalid {
            file: file.to_string(),
            field: field.to_string(),
            expected: expected.to_string(),
            found,
        };
        let range = |field: &str, x: f64, lo: f64, hi: f64| {
            if x.is_finite() && x >= lo && x <= hi {
                Ok(())
            } else {
                Err(bad(
                    field,
                    &format!("a number in [{lo}, {hi}]"),
                    format!("{x}"),
                ))
            }
        };
        // The name becomes a file stem of every output (`<name>-rocmpc-linear.csv`): a name
        // with a path separator or a leading dot would write outside `--out`.
        if !is_file_stem(&self.name) {
            return Err(bad(
                "name",
                "1 to 64 letters, digits, '-', '_' or '.', not starting with '.'",
                format!("{:?}", self.name),
            ));
        }
        if self.steps == 0 || self.steps > 100_000 {
            return Err(bad("steps", "1 ..= 100000", self.steps.to_string()));
        }
        range("road.length_m", self.road.length_m, 1.0, 1e5)?;
        if !(1..=8).contains(&self.road.lanes) {
            return Err(bad("road.lanes", "1 ..= 8", self.road.lanes.to_string()));
        }
        range("road.lane_width_m", self.road.lane_width_m, 2.0, 6.0)?;
        range(
            "road.curvature_per_m",
            self.road.curvature_per_m,
            -0.02,
            0.02,
        )?;
        range("road.roughness_rms_m", self.road.roughness_rms_m, 0.0, 0.05)?;
        match (self.road.curve_entry_m, self.road.clothoid_m) {
            (None, None) => {}
            (Some(at), Some(length)) => {
                range("road.curve_entry_m", at, 0.0, 1e5)?;
                range("road.clothoid_m", length, 1.0, 1000.0)?;
            }
            (at, _) => {
                let (field, given) = if at.is_some() {
                    ("road.clothoid_m", "curve_entry_m without it")
                } else {
                    ("road.curve_entry_m", "clothoid_m without it")
                };
                return Err(bad(field, "both or neither", given.into()));
            }
        }
        if dims(self.host.class, self.host.length_m, self.host.width_m).is_none() {
            return Err(bad(
                "host.class",
                "a class, or both length_m and width_m",
                "neither".into(),
            ));
        }
        // The planner's physical range of a footprint (core/src/input.rs).
        let size = |field: &str, x: Option<f64>| x.map_or(Ok(()), |x| range(field, x, 0.1, 30.0));
        size("host.length_m", self.host.length_m)?;
        size("host.width_m", self.host.width_m)?;
        let road_width = f64::from(self.road.lanes) * self.road.lane_width_m;
        let host = self.host.size();
        if host.width >= road_width {
            return Err(bad(
                "host.width_m",
                &format!("less than the road's width, {road_width} m"),
                format!("{}", host.width),
            ));
        }
        range("host.speed_kmh", self.host.speed_kmh, 0.0, 200.0)?;
        if let Some(b) = self.expect.max_braking_mps2 {
            range("expect.max_braking_mps2", b, 0.0, 20.0)?;
        }
        if let Some(a) = self.expect.max_lateral_accel_mps2 {
            range("expect.max_lateral_accel_mps2", a, 0.0, 20.0)?;
        }
        if self.host.lane >= self.road.lanes {
            return Err(bad(
                "host.lane",
                "a lane of the road",
                self.host.lane.to_string(),
            ));
        }
        if self.obstacles.len() > CAPACITY {
            return Err(bad(
                "obstacles",
                &format!("at most {CAPACITY}"),
                self.obstacles.len().to_string(),
            ));
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let f = |name: &str| format!("obstacles[{i}].{name}");
            if dims(o.class, o.length_m, o.width_m).is_none() {
                return Err(bad(
                    &f("class"),
                    "a class, or both length_m and width_m",
                    "neither".into(),
                ));
            }
            size(&f("length_m"), o.length_m)?;
            size(&f("width_m"), o.width_m)?;
            range(&f("s_m"), o.s_m, -1e4, 1e4)?;
            // Footprints that already touch are a collision before the first step: the
            // planner refuses such a scene (`ObstacleOverlapsHost`), so the file is refused.
            let (os, apart_d) = (
                o.size(),
                (f64::from(o.lane) - f64::from(self.host.lane)).abs() * self.road.lane_width_m,
            );
            if o.s_m.abs() < 0.5 * (os.length + host.length)
                && apart_d < 0.5 * (os.width + host.width)
            {
                return Err(bad(
                    &f("s_m"),
                    &format!(
                        "a footprint clear of the host's at the start: |s_m| >= {} m in its lane",
                        0.5 * (os.length + host.length)
                    ),
                    format!("{}", o.s_m),
                ));
            }
            range(&f("speed_kmh"), o.speed_kmh, 0.0, 200.0)?;
            if o.lane >= self.road.lanes {
                return Err(bad(&f("lane"), "a lane of the road", o.lane.to_string()));
            }
            match (o.behaviour, o.target_lane) {
                (Behaviour::CutIn | Behaviour::CutOut, None) => {
                    return Err(bad(
                        &f("target_lane"),
                        "a lane for a cut-in or cut-out",
                        "none".into(),
                    ))
                }
                (_, Some(t)) if t >= self.road.lanes => {
                    return Err(bad(&f("target_lane"), "a lane of the road", t.to_string()))
                }
                _ => {}
            }
            if o.behaviour == Behaviour::Stationary && o.speed_kmh != 0.0 {
                return Err(bad(
                    &f("speed_kmh"),
                    "0 for a stationary obstacle",
                    o.speed_kmh.to_string(),
                ));
            }
            range(&f("change_start_s"), o.change_start_s, 0.0, 1e4)?;
            range(&f("change_duration_s"), o.change_duration_s, 0.5, 30.0)?;
        }
        if let Some(n) = self.planner.horizon {
            if !HORIZONS.contains(&n) {
                return Err(bad(
                    "planner.horizon",
                    "one of 10, 20, 30, 50",
                    n.to_string(),
                ));
            }
        }
        if let Some(ts) = self.planner.ts_s {
            range("planner.ts_s", ts, 0.01, 1.0)?;
        }
        // The planner refuses a position beyond 100 km (core/src/input.rs: f32 keeps
        // centimetres there). The host cruises at its target speed, its start speed: a run
        // must end before it gets there (steps = 100000 at 80 km/h failed at step 18000 with
        // `EgoS is out of its physical range`). 5 % for speed overshoot.
        let ts = self
            .planner
            .ts_s
            .unwrap_or(rocmpc_core::Settings::<f64>::paper().ts);
        let speed = self.host.speed_kmh / 3.6 * 1.05;
        if self.steps as f64 * ts * speed > MAX_RUN_M {
            let most = (MAX_RUN_M / (ts * speed)).floor();
            return Err(bad(
                "steps",
                &format!(
                    "at most {most} at {} km/h and ts {ts} s: the host would pass {} km, the end of the planner's range of s",
                    self.host.speed_kmh,
                    MAX_RUN_M / 1e3
                ),
                self.steps.to_string(),
            ));
        }
        // The same range bounds the obstacles' positions: a fast car started far ahead
        // would pass it before the run ends (the planner refused the scene mid-run).
        for (i, o) in self.obstacles.iter().enumerate() {
            let end = o.s_m.abs() + self.steps as f64 * ts * o.speed_kmh / 3.6;
            if end > MAX_RUN_M {
                return Err(bad(
                    &format!("obstacles[{i}].speed_kmh"),
                    &format!(
                        "a speed that keeps it within {} km of the start for the {} steps of the run",
                        MAX_RUN_M / 1e3,
                        self.steps
                    ),
                    o.speed_kmh.to_string(),
                ));
            }
        }
        if let Some(a) = self.planner.lateral_accel_limit {
            range("planner.lateral_accel_limit", a, 0.1, 10.0)?;
        }
        if let Some(t) = self.planner.ttc_threshold_s {
            range("planner.ttc_threshold_s", t, 0.0, 10.0)?;
        }
        if let Some(o) = self.planner.overlap_threshold {
            range("planner.overlap_threshold", o, 0.0, 1.0)?;
        }
        for (field, d) in [
            ("expect.rocmpc_decision", &self.expect.rocmpc_decision),
            ("expect.mpc_decision", &self.expect.mpc_decision),
        ] {
            if let Some(d) = d {
                if d != "steer" && d != "brake" {
                    return Err(bad(field, "\"steer\" or \"brake\"", format!("{d:?}")));
                }
            }
        }
        Ok(())
    }

    /// The horizon to plan with.
    pub fn horizon(&self) -> usize {
        self.planner.horizon.unwrap_or(20)
    }
}

/// Every shipped scenario, sorted by file name, with the path of its source file (for
/// messages: the text is the one embedded at build time).
///
/// # Errors
/// The first file that fails to load.
pub fn shipped() -> Result<Vec<(PathBuf, Scenario)>, ScenarioError> {
    SHIPPED
        .iter()
        .map(|(name, text)| {
            let path = shipped_dir().join(name);
            Scenario::parse(text, &path.display().to_string()).map(|s| (path, s))
        })
        .collect()
}

/// The parser's message with Rust's type names (`expected u8`) said as what the field takes:
/// the person editing a scenario file has not read its struct.
fn in_words(message: &str) -> String {
    const TYPES: [(&str, &str); 5] = [
        ("expected u8", "expected a whole number from 0 to 255"),
        ("expected u16", "expected a whole number from 0 to 65535"),
        (
            "expected u32",
            "expected a whole number from 0 to 4294967295",
        ),
        ("expected usize", "expected a whole number, 0 or more"),
        ("expected f64", "expected a number"),
    ];
    message
        .lines()
        .map(|l| {
            // At the end of a line only: there `expected u8` is a prefix of nothing else.
            TYPES
                .iter()
                .find_map(|(rust, words)| l.strip_suffix(rust).map(|head| format!("{head}{words}")))
                .unwrap_or_else(|| l.to_string())
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// True when `name` is usable as a file stem in any output directory: 1 to 64 of
/// `[A-Za-z0-9._-]`, not starting with `.` (so neither `..` nor a hidden file).
pub fn is_file_stem(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && !name.starts_with('.')
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'))
}

/// Load a path, or find a shipped scenario by name. Anything that looks like a path (a
/// separator, a `.toml` ending) or exists is loaded as given, so its errors name it as the
/// user wrote it.
///
/// # Errors
/// [`ScenarioError`] for a path that cannot be loaded; [`ScenarioError::Unknown`] for a
/// name that is neither a file nor a shipped scenario.
pub fn resolve(name_or_path: &str) -> Result<Scenario, ScenarioError> {
    let p = Path::new(name_or_path);
    let path_like = name_or_path.contains('/')
        || name_or_path.contains(std::path::MAIN_SEPARATOR)
        || p.extension().is_some_and(|x| x == "toml");
    if path_like || p.symlink_metadata().is_ok() {
        return Scenario::load(p);
    }
    let file = format!("{name_or_path}.toml");
    if let Some((_, text)) = SHIPPED.iter().find(|(name, _)| *name == file) {
        return Scenario::parse(text, &shipped_dir().join(file).display().to_string());
    }
    Err(ScenarioError::Unknown {
        name: name_or_path.to_string(),
    })
}
