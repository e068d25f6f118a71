//! The closed-loop simulator: a scenario, a controller, a plant; every planning step timed.
//!
//! The plant is integrated at 400 Hz, its vertical model (road profile, quarter car) at 1600 Hz
//! (`plant::VERTICAL_SUBSTEPS`: W_k's band reaches 80 Hz), the planner runs every `Ts`, and the trajectory is recorded at 40 Hz (CarSim's 25 ms).

use crate::comfort::{score, Comfort, Factors};
use crate::geometry::{clearance, Footprint, ReferenceLine};
use crate::plant::{Bicycle, Linear, PlantKind, PlantOutput, Reference, VERTICAL_SUBSTEPS};
use crate::reference_solver::{self, DenseQp, Deviation};
use crate::scenario::{Behaviour, Scenario, CAPACITY};
use rocmpc_core::input::{Field, InputError, ObstacleField};
use rocmpc_core::planner::{Decision, OutputBox, PlanStatus, Planner, Settings};
use rocmpc_core::{
    nanoseconds, AxisState, Cast, CurvatureProfile, Dimensions, EgoState, Obstacle, Road, Scene,
    Target,
};
use rocmpc_core::{EnumeratedMpc, Rocmpc};
use serde::Serialize;
use std::time::Instant;

/// Plant integration step, s.
pub const DT: f64 = 0.0025;
/// Recording interval, in plant steps (25 ms).
pub const RECORD_EVERY: usize = 10;

/// Which planner drives the host.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Controller {
    /// ROCMPC (eq. 5).
    Rocmpc,
    /// Enumerated MPC (eq. 4), the paper's baseline.
    Mpc,
}

/// As a reader writes it: "ROCMPC", "enumerated MPC".
impl std::fmt::Display for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Controller::Rocmpc => "ROCMPC",
            Controller::Mpc => "enumerated MPC",
        })
    }
}

/// One recorded sample (every 25 ms).
#[derive(Clone, Debug, Serialize)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Road frame.
    pub s: f64,
    /// Road frame.
    pub d: f64,
    /// Road frame.
    pub vs: f64,
    /// Road frame.
    pub vd: f64,
    /// Cartesian.
    pub x: f64,
    /// Cartesian.
    pub y: f64,
    /// Felt accelerations, m/s^2.
    pub ax: f64,
    /// Felt accelerations.
    pub ay: f64,
    /// Felt accelerations.
    pub az: f64,
    /// ISO 2631-1 a_w (standard mode).
    pub a_w: f64,
    /// Table 2 score of `a_w`.
    pub score: u8,
    /// a_w in the paper's mode.
    pub a_w_paper: f64,
    /// Table 2 score of `a_w_paper`.
    pub score_paper: u8,
    /// Decision of the plan in force.
    pub decision: &'static str,
    /// Status of the plan in force.
    pub status: &'static str,
    /// Time the plan in force took, us.
    pub solve_us: f64,
    /// Smallest clearance to any obstacle at this instant, m.
    pub clearance: f64,
    /// Obstacle centres (s, d, x, y).
    pub obstacles: Vec<(f64, f64, f64, f64)>,
}

/// What the planner saw at one step: time, host state, obstacles.
pub type Seen = (f64, EgoState<f64>, Vec<Obstacle<f64>>);

/// One planning step, kept for plots and cross-checks.
#[derive(Clone, Debug)]
pub struct Step {
    /// Time, s.
    pub t: f64,
    /// The box (absolute road frame), for plots.
    pub output_box: (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>),
    /// The plan's predicted centres (s, d).
    pub predicted: Vec<(f64, f64)>,
    /// Planning time, us.
    pub solve_us: f64,
    /// Decision.
    pub decision: Decision,
    /// Solved or fallback.
    pub solved: bool,
    /// Solver iterations (sum).
    pub iterations: u16,
    /// Axis QPs solved.
    pub qps: u16,
}

/// How many times the p99 a step must take before [`Summary::max_looks_preempted`] may call
/// it a preemption.
pub const PREEMPTED_OVER_P99: f64 = 3.0;

/// [`Summary::max_looks_preempted`] of these steps. O(n log n).
fn looks_preempted(steps: &[Step]) -> bool {
    let Some(slowest) = steps
        .iter()
        .max_by(|a, b| a.solve_us.total_cmp(&b.solve_us))
    else {
        return false;
    };
    let times: Vec<f64> = steps.iter().map(|s| s.solve_us).collect();
    let iterations: Vec<f64> = steps.iter().map(|s| f64::from(s.iterations)).collect();
    slowest.solve_us > PREEMPTED_OVER_P99 * Percentiles::of(&times).p99
        && f64::from(slowest.iterations) <= Percentiles::of(&iterations).p99
}

/// Percentiles of the step times.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Percentiles {
    /// Median, us.
    pub p50: f64,
    /// 99th percentile, us.
    pub p99: f64,
    /// Largest, us.
    pub max: f64,
    /// Mean, us.
    pub mean: f64,
}

impl Percentiles {
    /// Of a set of samples (nearest-rank).
    pub fn of(xs: &[f64]) -> Self {
        if xs.is_empty() {
            return Percentiles::default();
        }
        let mut v = xs.to_vec();
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| nearest_rank(&v, p).unwrap_or(f64::NAN);
        Percentiles {
            p50: rank(0.5),
            p99: rank(0.99),
            max: v[v.len() - 1],
            mean: v.iter().sum::<f64>() / v.len() as f64,
        }
    }
}

/// The `p`-quantile (`p` in [0, 1]) of `sorted` by nearest rank, the one the harnesses,
/// the report and the bridge tests quote; `None` when empty. O(1).
pub fn nearest_rank<T: Copy>(sorted: &[T], p: f64) -> Option<T> {
    let rank = (p.clamp(0.0, 1.0) * sorted.len() as f64).ceil() as usize;
    sorted.get(rank.max(1) - 1).copied()
}

/// The summary of a run, as `summary.json` holds it.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Family.
    pub family: crate::scenario::Family,
    /// Controller.
    pub controller: Controller,
    /// Plant.
    pub plant: PlantKind,
    /// Planning steps.
    pub steps: usize,
    /// Any footprint overlap.
    pub collision: bool,
    /// Smallest clearance between footprints over the run, m (sampled at 400 Hz).
    pub min_clearance_m: f64,
    /// Largest |lateral acceleration| felt, m/s^2.
    pub max_abs_lateral_accel: f64,
    /// Mean Table 2 score, standard mode.
    pub comfort_score: f64,
    /// Mean Table 2 score, the paper's mode.
    pub comfort_score_paper: f64,
    /// Share of samples per score (10, 8, 6, 4, 2, 0), standard mode.
    pub comfort_bands: [f64; 6],
    /// Share of samples per score, paper mode.
    pub comfort_bands_paper: [f64; 6],
    /// Lateral acceleration and jerk of the manoeuvres (road frame, per planning step).
    pub manoeuvre: crate::comfort::Manoeuvre,
    /// Lateral motion sickness dose value, m/s^1.5 ([`Comfort`]: W_f of the lateral
    /// acceleration felt, an index to compare planners on one run).
    pub lateral_msdv: f64,
    /// "brake" if any step braked, else "steer" if any steered, else "cruise".
    pub decision: &'static str,
    /// Steps that steered.
    pub steer_steps: usize,
    /// Steps that braked.
    pub brake_steps: usize,
    /// Steps that returned the fallback.
    pub fallback_steps: usize,
    /// Planning time per step, us.
    pub solve_us: Percentiles,
    /// The slowest step looks preempted rather than costly: it took over
    /// [`PREEMPTED_OVER_P99`] times the p99 while its solver iterations were no more than the
    /// p99 of the run's (a single wall-clock call on a shared machine; `cargo bench --bench
    /// latency` replays each step and keeps the fastest of five).
    pub max_looks_preempted: bool,
    /// Largest active-set changes in one step.
    pub max_iterations: u16,
    /// Mean axis QPs per step.
    pub qps_per_step: f64,
    /// |d - target lane centre| at the end, m.
    pub final_lane_error_m: f64,
    /// Lowest speed, m/s.
    pub min_speed_mps: f64,
    /// Expected avoidable (from the scenario).
    pub avoidable: bool,
    /// The host ended ahead of every obstacle that started ahead of it slower than its
    /// cruise speed (by half their lengths).
    pub overtook: bool,
    /// Hardest longitudinal deceleration felt, m/s^2 (positive).
    pub max_braking_mps2: f64,
    /// How far across the road the plant ended up from the plan one planning step later, at
    /// each step where the plan was solved: `|actual - planned|` at `t + ts` for the plan made
    /// at `t`, m. The linear plant follows its plan exactly; the bicycle's lag and tyres show
    /// here (what a lateral safety margin must cover).
    pub tracking_error_d_m: Percentiles,
    /// Clarabel cross-check of every step's QPs (ROCMPC only), when requested.
    pub crosscheck: Option<CrossSummary>,
    /// Step at which the run ended early because the footprints overlapped.
    pub ended_at_step: Option<usize>,
    /// Step at which the run ended early because the host's centre had left the road.
    pub left_road_at_step: Option<usize>,
}

/// Worst deviation from Clarabel over a run.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CrossSummary {
    /// QPs compared.
    pub qps: usize,
    /// QPs outside tolerance.
    pub failures: usize,
    /// Worst deviations.
    pub worst: Deviation,
}

/// Everything a run produces.
#[derive(Clone, Debug)]
pub struct Run {
    /// Summary.
    pub summary: Summary,
    /// Samples at 40 Hz.
    pub samples: Vec<Sample>,
    /// Planning steps.
    pub steps: Vec<Step>,
    /// Dense QPs of every step (when cross-checking), with both answers.
    pub qps: Vec<(DenseQp, reference_solver::Answer, reference_solver::Answer)>,
    /// What the planner saw at every step (time, host state, obstacles), for replay.
    pub scenes: Vec<Seen>,
}

/// Options of a run.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Controller.
    pub controller: Controller,
    /// Plant.
    pub plant: PlantKind,
    /// Re-solve every QP with Clarabel (ROCMPC only).
    pub crosscheck: bool,
    /// Keep the dense QPs (for `--dump`).
    pub keep_qps: bool,
}

/// Errors of a run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A shipped scenario file did not parse ([`shipped_closed_loops`]).
    #[error("shipped scenarios: {0}")]
    Shipped(#[from] crate::scenario::ScenarioError),
    /// The planner refused its settings.
    #[error("scenario {scenario}: planner settings: {error}")]
    Settings {
        /// Scenario.
        scenario: String,
        /// Why.
        error: rocmpc_core::planner::SettingsError,
    },
    /// The planner refused a scene the run made from the file: the scene's field, what the
    /// planner takes, and the file's fields it came from.
    #[error("scenario {scenario}: step {step}: the planner refused {error} (the scene's value comes from the file's {})", from_file(error))]
    Input {
        /// Scenario.
        scenario: String,
        /// Step.
        step: usize,
        /// Why.
        error: InputError,
    },
}

/// The scenario file's fields a scene's refused value was made from.
fn from_file(error: &InputError) -> String {
    let field = match error {
        InputError::NonFinite(f) | InputError::OutOfRange(f) => *f,
        InputError::TooManyObstacles { .. } => return "obstacles".into(),
        InputError::RoadTooNarrow => {
            return "road.lanes and road.lane_width_m against host.width_m".into()
        }
        InputError::EgoOffRoad => return "host.lane, after the steps run so far".into(),
        InputError::ObstacleOverlapsHost { index } => {
            return format!("obstacles[{index}], after the steps run so far")
        }
        InputError::TimeNotIncreasing => return "planner.ts_s".into(),
    };
    match field {
        Field::EgoS | Field::EgoVs | Field::EgoD | Field::EgoVd => {
            "host.speed_kmh and host.lane, after the steps run so far (steps)".into()
        }
        Field::RoadLanes => "road.lanes".into(),
        Field::RoadLaneWidth => "road.lane_width_m".into(),
        Field::RoadCurvature => "road.curvature_per_m".into(),
        // A scenario's road is an arc: the planner is given no profile ahead.
        Field::RoadCurvaturePoints | Field::RoadCurvatureDistance | Field::RoadCurvatureAhead => {
            "road.curvature_per_m (an arc: no profile ahead)".into()
        }
        Field::TargetLane => "host.lane".into(),
        Field::TargetSpeed => "host.speed_kmh".into(),
        Field::AppliedAs | Field::AppliedAd => "planner section (the control in force)".into(),
        Field::Obstacle { index, field } => {
            let which = match field {
                ObstacleField::Length => "length_m or class",
                ObstacleField::Width => "width_m or class",
                ObstacleField::S => "s_m and speed_kmh, after the steps run so far",
                ObstacleField::Vs => "speed_kmh",
                ObstacleField::D => "lane and target_lane",
                ObstacleField::Vd => "change_duration_s",
            };
            format!("obstacles[{index}].{which}")
        }
    }
}

/// The scenes ROCMPC saw in its own closed loop on the linear plant, for each of
/// `scenarios`: what the benchmarks (`benches/latency.rs`, `benches/counts.rs`) replay.
///
/// # Errors
/// The first scenario's [`SimError`].
pub fn closed_loop_scenes(
    scenarios: Vec<Scenario>,
) -> Result<Vec<(Scenario, Vec<Seen>)>, SimError> {
    scenarios
        .into_iter()
        .map(|sc| {
            let opt = Options {
                controller: Controller::Rocmpc,
                plant: PlantKind::Linear,
                crosscheck: false,
                keep_qps: false,
            };
            let scenes = run(&sc, opt)?.scenes;
            Ok((sc, scenes))
        })
        .collect()
}

/// [`closed_loop_scenes`] of every shipped scenario planned over `horizon` steps: the
/// recorded calls that the counts harness counts, the search perturbs and the firmware test
/// replays on the Cortex-M4 image.
///
/// # Errors
/// [`SimError::Shipped`], or the first scenario's [`SimError`].
pub fn shipped_closed_loops(horizon: usize) -> Result<Vec<(Scenario, Vec<Seen>)>, SimError> {
    let shipped = crate::scenario::shipped()?;
    closed_loop_scenes(
        shipped
            .into_iter()
            .map(|(_, sc)| sc)
            .filter(|sc| sc.horizon() == horizon)
            .collect(),
    )
}

/// The f32 planner set-up for a scenario: [`settings`], every field cast.
pub fn settings_f32(sc: &Scenario) -> Settings<f32> {
    settings(sc).cast()
}

/// The planner settings a scenario asks for.
pub fn settings(sc: &Scenario) -> Settings<f64> {
    let mut s = Settings::paper();
    s.host = sc.host.size();
    if let Some(ts) = sc.planner.ts_s {
        s.ts = ts;
    }
    if let Some(a) = sc.planner.lateral_accel_limit {
        s.lateral_limits.a_min = -a;
        s.lateral_limits.a_max = a;
    }
    if let Some(t) = sc.planner.ttc_threshold_s {
        s.decision.ttc_threshold = t;
    }
    if let Some(o) = sc.planner.overlap_threshold {
        s.decision.overlap_threshold = o;
    }
    s
}

/// The road and target of a scenario as the planner sees them with the host at `s`: the
/// curvature there and, on a road that turns in along a clothoid, the clothoid's ends still
/// ahead as the profile's points (a map's horizon gives them so).
pub fn road_and_target(sc: &Scenario, s: f64) -> (Road<f64>, Target<f64>) {
    let frame = sc.frame();
    let mut curvature_ahead = CurvatureProfile::default();
    if let Some((at, length)) = frame.entry {
        for end in [at, at + length] {
            if end > s {
                let i = usize::from(curvature_ahead.len);
                curvature_ahead.distance[i] = end - s;
                curvature_ahead.curvature[i] = frame.curvature(end);
                curvature_ahead.len += 1;
            }
        }
    }
    (
        Road {
            lanes: sc.road.lanes,
            lane_width: sc.road.lane_width_m,
            curvature: frame.curvature(s),
            curvature_ahead,
        },
        Target {
            lane: sc.host.lane,
            speed: sc.host.speed_kmh / 3.6,
        },
    )
}

/// True state of obstacle `i` at time `t`.
pub fn obstacle_at(sc: &Scenario, i: usize, t: f64) -> Obstacle<f64> {
    let o = &sc.obstacles[i];
    let road = &sc.road;
    let lane_d = |lane: u8| (lane as f64 + 0.5) * road.lane_width_m;
    let v = o.speed_kmh / 3.6;
    let (d, vd) = match (o.behaviour, o.target_lane) {
        (Behaviour::CutIn | Behaviour::CutOut, Some(target)) => {
            let (d0, d1) = (lane_d(o.lane), lane_d(target));
            let tau = ((t - o.change_start_s) / o.change_duration_s).clamp(0.0, 1.0);
            let moving = t > o.change_start_s && t < o.change_start_s + o.change_duration_s;
            let pi = std::f64::consts::PI;
            let d = d0 + (d1 - d0) * 0.5 * (1.0 - (pi * tau).cos());
            let vd = if moving {
                (d1 - d0) * 0.5 * pi / o.change_duration_s * (pi * tau).sin()
            } else {
                0.0
            };
            (d, vd)
        }
        _ => (lane_d(o.lane), 0.0),
    };
    Obstacle {
        id: i as u32,
        size: o.size(),
        s: AxisState {
            p: o.s_m + v * t,
            v,
        },
        d: AxisState { p: d, v: vd },
    }
}

/// `|actual - planned|` across the road one planning step after each solved plan (see
/// [`Summary::tracking_error_d_m`]): the plan's first predicted point against the host state
/// the next step's scene starts from.
fn lateral_tracking_errors(steps: &[Step], scenes: &[Seen]) -> Vec<f64> {
    steps
        .iter()
        .zip(scenes.iter().skip(1))
        .filter(|(st, _)| st.solved)
        .filter_map(|(st, (_, ego, _))| st.predicted.first().map(|p| (ego.d.p - p.1).abs()))
        .collect()
}

enum AnyPlanner<const N: usize> {
    Roc(Box<Rocmpc<f64, N, CAPACITY>>),
    Mpc(Box<EnumeratedMpc<f64, N, CAPACITY>>),
}

/// Run a scenario.
///
/// # Errors
/// [`SimError`] when the planner refuses its settings or a scene.
pub fn run(sc: &Scenario, opt: Options) -> Result<Run, SimError> {
    match sc.horizon() {
        10 => run_n::<10>(sc, opt),
        30 => run_n::<30>(sc, opt),
        50 => run_n::<50>(sc, opt),
        _ => run_n::<20>(sc, opt),
    }
}

fn status_name(s: PlanStatus) -> &'static str {
    match s {
        PlanStatus::Solved => "solved",
        PlanStatus::Continued(_) => "continued",
        PlanStatus::Fallback(_) => "fallback",
    }
}

fn decision_name(d: Decision) -> &'static str {
    match d {
        Decision::Cruise => "cruise",
        Decision::Steer => "steer",
        Decision::Brake => "brake",
    }
}

/// Cross-check this step's two axis QPs (as the planner would build them for `scene`)
/// against Clarabel, folding the deviations into `cross`; `keep` collects the dense QPs with
/// both answers.
fn cross_check_step<const N: usize>(
    p: &Rocmpc<f64, N, CAPACITY>,
    scene: &Scene<'_, f64>,
    cross: &mut Option<CrossSummary>,
    mut keep: Option<&mut Vec<(DenseQp, reference_solver::Answer, reference_solver::Answer)>>,
) {
    let Ok(pr) = p.problems(scene) else { return };
    let (lon, lat) = p.axes();
    let mut worst = cross.map(|c| c.worst);
    let (mut n, mut bad) = (0, 0);
    for (axis_qp, data) in [(lon, &pr.lon), (lat, &pr.lat)] {
        let dense = DenseQp::from_axis(axis_qp, data);
        let ours = reference_solver::in_house(axis_qp, data);
        let theirs = reference_solver::clarabel(&dense);
        let dev = Deviation::of(&ours, &theirs);
        n += 1;
        bad += usize::from(!dev.ok());
        worst = Some(worst.map_or(dev, |w: Deviation| w.worst(dev)));
        if let Some(k) = keep.as_deref_mut() {
            k.push((dense, ours, theirs));
        }
    }
    let prev = cross.map_or((0, 0), |c| (c.qps, c.failures));
    *cross = worst.map(|w| CrossSummary {
        qps: prev.0 + n,
        failures: prev.1 + bad,
        worst: w,
    });
}

/// The smallest clearance between the host's footprint and the scenario's obstacles at time
/// `tk`, and each obstacle's position there (road frame and Cartesian) for the sample.
fn clearance_at(
    sc: &Scenario,
    frame: &ReferenceLine,
    dims: &[Dimensions<f64>],
    host_fp: &Footprint,
    tk: f64,
) -> (f64, Vec<(f64, f64, f64, f64)>) {
    let mut here = f64::INFINITY;
    let mut obs_rec = Vec::with_capacity(dims.len());
    for (i, dim) in dims.iter().enumerate() {
        let o = obstacle_at(sc, i, tk);
        let (ox, oy) = frame.to_xy(o.s.p, o.d.p);
        let heading = frame.heading(o.s.p) + o.d.v.atan2(o.s.v.max(1e-6));
        let fp = Footprint {
            x: ox,
            y: oy,
            heading,
            length: dim.length,
            width: dim.width,
        };
        here = here.min(clearance(host_fp, &fp));
        obs_rec.push((o.s.p, o.d.p, ox, oy));
    }
    (here, obs_rec)
}

fn run_n<const N: usize>(sc: &Scenario, opt: Options) -> Result<Run, SimError> {
    let set = settings(sc);
    let err = |error| SimError::Settings {
        scenario: sc.name.clone(),
        error,
    };
    let mut planner: AnyPlanner<N> = match opt.controller {
        Controller::Rocmpc => AnyPlanner::Roc(Box::new(Rocmpc::new(set).map_err(err)?)),
        Controller::Mpc => AnyPlanner::Mpc(Box::new(EnumeratedMpc::new(set).map_err(err)?)),
    };
    let (road, target) = road_and_target(sc, 0.0);
    let frame = sc.frame();
    let host = set.host;
    let ego0 = EgoState {
        s: AxisState {
            p: 0.0,
            v: target.speed,
        },
        d: AxisState {
            p: road.lane_centre(sc.host.lane),
            v: 0.0,
        },
    };
    let mut linear = Linear::new(ego0, frame);
    let mut bicycle = Bicycle::new(ego0, frame, sc.road.roughness_rms_m);
    let output = |lin: &Linear, bic: &Bicycle| -> PlantOutput {
        match opt.plant {
            PlantKind::Linear => lin.output(),
            PlantKind::Bicycle => bic.output(),
        }
    };
    let sub = (set.ts / DT).round().max(1.0) as usize;
    let mut comfort = Comfort::new(1.0 / DT, VERTICAL_SUBSTEPS, Factors::COMFORT);
    let mut samples = Vec::new();
    let mut steps = Vec::with_capacity(sc.steps);
    let mut qps = Vec::new();
    let mut scenes = Vec::with_capacity(sc.steps);
    let mut tally = Tally {
        times: Vec::with_capacity(sc.steps),
        min_clear: f64::INFINITY,
        max_lat: 0.0,
        min_speed: f64::INFINITY,
        steer: 0,
        brake: 0,
        fallbacks: 0,
        max_iterations: 0,
        qps: 0,
        cross: None,
        aborted: None,
        left_road: None,
    };
    let mut obstacles: Vec<Obstacle<f64>> = Vec::with_capacity(sc.obstacles.len());
    let dims: Vec<_> = sc.obstacles.iter().map(|o| o.size()).collect();

    for step in 0..sc.steps {
        let t = step as f64 * set.ts;
        let now = output(&linear, &bicycle);
        obstacles.clear();
        obstacles.extend((0..sc.obstacles.len()).map(|i| obstacle_at(sc, i, t)));
        let scene = Scene {
            time_ns: nanoseconds(t),
            ego: now.ego,
            road: road_and_target(sc, now.ego.s.p).0,
            target,
            obstacles: &obstacles,
        };
        if opt.crosscheck {
            if let AnyPlanner::Roc(p) = &planner {
                cross_check_step(
                    p,
                    &scene,
                    &mut tally.cross,
                    opt.keep_qps.then_some(&mut qps),
                );
            }
        }
        scenes.push((t, now.ego, obstacles.clone()));
        let t0 = Instant::now();
        let result = match &mut planner {
            AnyPlanner::Roc(p) => p.plan(&scene),
            AnyPlanner::Mpc(p) => p.plan(&scene),
        };
        let us = t0.elapsed().as_secs_f64() * 1e6;
        let plan = match result {
            Ok(plan) => plan,
            // The footprints already overlap: the collision is recorded and the run ends.
            Err(rocmpc_core::planner::InputError::ObstacleOverlapsHost { .. }) => {
                tally.min_clear = tally.min_clear.min(0.0);
                tally.aborted = Some(step);
                break;
            }
            // The plant carried the host's centre off the road: a result of the run (its
            // CSV shows how), not an input error of the scenario.
            Err(rocmpc_core::planner::InputError::EgoOffRoad) => {
                tally.left_road = Some(step);
                break;
            }
            Err(error) => {
                return Err(SimError::Input {
                    scenario: sc.name.clone(),
                    step,
                    error,
                })
            }
        };
        tally.times.push(us);
        match plan.decision {
            Decision::Steer => tally.steer += 1,
            Decision::Brake => tally.brake += 1,
            Decision::Cruise => {}
        }
        if plan.status != PlanStatus::Solved {
            tally.fallbacks += 1;
        }
        tally.max_iterations = tally.max_iterations.max(plan.stats.max_iterations);
        tally.qps += plan.stats.qps as usize;
        let OutputBox {
            s_lo,
            s_hi,
            d_lo,
            d_hi,
        } = plan.output_box;
        steps.push(Step {
            t,
            output_box: (s_lo.to_vec(), s_hi.to_vec(), d_lo.to_vec(), d_hi.to_vec()),
            predicted: plan.states.iter().map(|z| (z.s.p, z.d.p)).collect(),
            solve_us: us,
            decision: plan.decision,
            solved: plan.status == PlanStatus::Solved,
            iterations: plan.stats.iterations,
            qps: plan.stats.qps,
        });
        let reference = Reference {
            start: now.ego,
            inputs: &plan.inputs,
            ts: set.ts,
        };
        for k in 0..sub {
            let tau = k as f64 * DT;
            match opt.plant {
                PlantKind::Linear => linear.step(plan.control, DT),
                PlantKind::Bicycle => bicycle.step(&reference, tau, DT),
            }
            let out = output(&linear, &bicycle);
            let tk = t + (k + 1) as f64 * DT;
            let c = comfort.push(out.ax, out.ay, &out.az);
            tally.max_lat = tally.max_lat.max(out.ay.abs());
            tally.min_speed = tally.min_speed.min(out.ego.s.v);
            let host_fp = Footprint {
                x: out.x,
                y: out.y,
                heading: out.heading,
                length: host.length,
                width: host.width,
            };
            let (here, obs_rec) = clearance_at(sc, &frame, &dims, &host_fp, tk);
            tally.min_clear = tally.min_clear.min(here);
            if (step * sub + k + 1) % RECORD_EVERY == 0 {
                samples.push(Sample {
                    t: tk,
                    s: out.ego.s.p,
                    d: out.ego.d.p,
                    vs: out.ego.s.v,
                    vd: out.ego.d.v,
                    x: out.x,
                    y: out.y,
                    ax: out.ax,
                    ay: out.ay,
                    az: out.az[VERTICAL_SUBSTEPS - 1],
                    a_w: c.a_w,
                    score: score(c.a_w),
                    a_w_paper: c.a_w_paper,
                    score_paper: score(c.a_w_paper),
                    decision: decision_name(plan.decision),
                    status: status_name(plan.status),
                    solve_us: us,
                    clearance: here,
                    obstacles: obs_rec,
                });
            }
        }
    }
    let end = output(&linear, &bicycle);
    let run = Run {
        summary: summarise(
            sc,
            opt,
            &tally,
            (&samples, &steps, &scenes),
            &comfort,
            &end.ego,
        ),
        samples,
        steps,
        qps,
        scenes,
    };
    Ok(run)
}

/// What a closed loop counted as it ran, for its [`Summary`].
struct Tally {
    times: Vec<f64>,
    min_clear: f64,
    max_lat: f64,
    min_speed: f64,
    steer: usize,
    brake: usize,
    fallbacks: usize,
    max_iterations: u16,
    qps: usize,
    cross: Option<CrossSummary>,
    aborted: Option<usize>,
    left_road: Option<usize>,
}

/// The summary of a closed loop from what it counted and recorded; `end` is the host's
/// state when it ended.
fn summarise(
    sc: &Scenario,
    opt: Options,
    t: &Tally,
    (samples, steps, scenes): (&[Sample], &[Step], &[Seen]),
    comfort: &Comfort,
    end: &EgoState<f64>,
) -> Summary {
    let set = settings(sc);
    let (road, target) = road_and_target(sc, 0.0);
    let bands = |f: &dyn Fn(&Sample) -> u8| {
        let mut b = [0.0; 6];
        for s in samples {
            b[(5 - f(s) / 2) as usize] += 1.0;
        }
        let n = samples.len().max(1) as f64;
        b.map(|x| x / n)
    };
    let mean = |f: &dyn Fn(&Sample) -> u8| {
        samples.iter().map(|s| f64::from(f(s))).sum::<f64>() / samples.len().max(1) as f64
    };
    Summary {
        scenario: sc.name.clone(),
        family: sc.family,
        controller: opt.controller,
        plant: opt.plant,
        steps: sc.steps,
        collision: t.min_clear <= 0.0 || t.aborted.is_some(),
        min_clearance_m: if sc.obstacles.is_empty() {
            f64::NAN
        } else {
            t.min_clear
        },
        max_abs_lateral_accel: t.max_lat,
        comfort_score: mean(&|s| s.score),
        comfort_score_paper: mean(&|s| s.score_paper),
        comfort_bands: bands(&|s| s.score),
        comfort_bands_paper: bands(&|s| s.score_paper),
        lateral_msdv: comfort.lateral_msdv(),
        manoeuvre: crate::comfort::manoeuvre(
            &samples.iter().map(|s| s.vd).collect::<Vec<_>>(),
            DT * RECORD_EVERY as f64,
            ((set.ts / (DT * RECORD_EVERY as f64)).round() as usize).max(1),
        ),
        decision: if t.brake > 0 {
            "brake"
        } else if t.steer > 0 {
            "steer"
        } else {
            "cruise"
        },
        steer_steps: t.steer,
        brake_steps: t.brake,
        fallback_steps: t.fallbacks,
        solve_us: Percentiles::of(&t.times),
        max_looks_preempted: looks_preempted(steps),
        max_iterations: t.max_iterations,
        qps_per_step: t.qps as f64 / sc.steps.max(1) as f64,
        final_lane_error_m: (end.d.p - road.lane_centre(sc.host.lane)).abs(),
        min_speed_mps: t.min_speed,
        avoidable: sc.expect.avoidable,
        overtook: {
            let t_end = samples.last().map_or(0.0, |x| x.t);
            (0..sc.obstacles.len())
                .filter(|&i| {
                    let o = obstacle_at(sc, i, 0.0);
                    o.s.p > 0.0 && o.s.v < target.speed
                })
                .all(|i| {
                    let o = obstacle_at(sc, i, t_end);
                    end.s.p > o.s.p + 0.5 * (o.size.length + set.host.length)
                })
        },
        max_braking_mps2: samples.iter().map(|x| -x.ax).fold(0.0, f64::max),
        tracking_error_d_m: Percentiles::of(&lateral_tracking_errors(steps, scenes)),
        crosscheck: t.cross,
        ended_at_step: t.aborted,
        left_road_at_step: t.left_road,
    }
}
