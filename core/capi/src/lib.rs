//! C interface to the f32 ROCMPC planner (horizon 20, up to 8 obstacles), the configuration
//! a single-precision ECU runs.
//!
//! Everything lives in storage the caller provides: the planner state (`RocmpcPlanner`, of
//! `ROCMPC_PLANNER_BYTES` bytes aligned to 8), the scene and the plan. Nothing allocates,
//! nothing panics across the boundary: every function returns a `RocmpcError` code.
#![cfg_attr(target_os = "none", no_std)]

/// On bare metal a staticlib needs its own panic handler; nothing in the planning path
/// panics on validated input, and an unreachable panic halts.
#[cfg(target_os = "none")]
#[panic_handler]
fn halt(_: &core::panic::PanicInfo<'_>) -> ! {
    loop {}
}

use core::mem::{align_of, size_of};
use rocmpc_core::planner::{Decision, FallbackReason, InputError, PlanStatus, Side};
use rocmpc_core::{
    AxisState, CurvatureProfile, Dimensions, EgoState, Forecast, Obstacle, Planner, Road, Rocmpc,
    Scene, Settings, Target,
};

/// Planning horizon, steps.
pub const ROCMPC_HORIZON: usize = 20;
/// Obstacle capacity.
pub const ROCMPC_MAX_OBSTACLES: usize = 8;
/// Steps for which an obstacle with a bad field is replaced by its last valid track.
pub const ROCMPC_HOLD_STEPS: u32 = 2;
const _: () = assert!(ROCMPC_HOLD_STEPS == rocmpc_core::planner::HOLD_STEPS);
/// Points of the curvature profile ahead a scene carries at most.
pub const ROCMPC_CURVATURE_POINTS: usize = 4;
const _: () = assert!(ROCMPC_CURVATURE_POINTS == rocmpc_core::CURVATURE_POINTS);

type Inner = Rocmpc<f32, ROCMPC_HORIZON, ROCMPC_MAX_OBSTACLES>;

/// Bytes of planner state (its layout holds `usize` fields, so it depends on the pointer
/// width).
#[cfg(target_pointer_width = "64")]
pub const ROCMPC_PLANNER_BYTES: usize = 35248;
/// Bytes of planner state (its layout holds `usize` fields, so it depends on the pointer
/// width).
#[cfg(target_pointer_width = "32")]
pub const ROCMPC_PLANNER_BYTES: usize = 35224;

const _: () = assert!(
    size_of::<Inner>() <= ROCMPC_PLANNER_BYTES,
    "ROCMPC_PLANNER_BYTES too small"
);
const _: () = assert!(
    size_of::<Inner>() + 64 > ROCMPC_PLANNER_BYTES,
    "ROCMPC_PLANNER_BYTES too large"
);
const _: () = assert!(
    align_of::<Inner>() <= 8,
    "planner needs more than 8-byte alignment"
);

/// Storage for one planner: declare it (static or on a large enough stack), pass it to
/// `rocmpc_init`, then to every `rocmpc_plan`. Opaque; 8-byte aligned.
#[repr(C, align(8))]
pub struct RocmpcPlanner {
    /// Do not touch.
    pub opaque: [u8; ROCMPC_PLANNER_BYTES],
    /// Set by `rocmpc_init`; `rocmpc_plan` refuses storage that was never initialised.
    pub magic: u32,
}

const MAGIC: u32 = 0x524f_434d; // "ROCM"

/// Result codes. Zero is success.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RocmpcError {
    /// Success.
    Ok = 0,
    /// A field is NaN or infinite; `RocmpcPlan::error_field` says which.
    NonFinite = 1,
    /// A field is out of its physical range; `RocmpcPlan::error_field` says which.
    OutOfRange = 2,
    /// `obstacle_count` exceeds `ROCMPC_MAX_OBSTACLES`.
    TooManyObstacles = 3,
    /// The road is not wider than the host.
    RoadTooNarrow = 4,
    /// The host's centre is off the road.
    EgoOffRoad = 5,
    /// An obstacle already overlaps the host (`error_field` is its index).
    ObstacleOverlapsHost = 6,
    /// `time` did not increase since the previous call.
    TimeNotIncreasing = 7,
    /// The planner storage was not initialised by `rocmpc_init`.
    NotInitialised = 8,
    /// A setting of `rocmpc_init_with` is out of its range (its `RocmpcSettings` field
    /// number is written to `bad_field`), or the settings together were refused.
    BadSettings = 9,
    /// A pointer argument is NULL; nothing was read or written.
    NullPointer = 10,
}

/// One axis of the host's state.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct RocmpcState {
    /// Position along the road, m.
    pub s: f32,
    /// Speed along the road, m/s.
    pub vs: f32,
    /// Lateral position from the right road edge, m.
    pub d: f32,
    /// Lateral speed, m/s.
    pub vd: f32,
}

/// An obstacle.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct RocmpcObstacle {
    /// Track id, stable across cycles.
    pub id: u32,
    /// Footprint, m.
    pub length: f32,
    /// Footprint, m.
    pub width: f32,
    /// Centre and velocity in the road frame.
    pub state: RocmpcState,
}

/// One cycle's input.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct RocmpcScene {
    /// Monotonic time, ns (any epoch: uptime, say). Must increase from call to call. An
    /// integer, so that it keeps its resolution however long the ECU runs: an f32 time in
    /// seconds lost a 25 ms frame to rounding after 11 days of uptime.
    pub time_ns: u64,
    /// Host state.
    pub ego: RocmpcState,
    /// Lanes, counted from the right edge.
    pub lanes: u8,
    /// Lane to keep.
    pub target_lane: u8,
    /// Lane width, m.
    pub lane_width: f32,
    /// Road curvature at the host, 1/m, positive turning left.
    pub curvature: f32,
    /// Points of the curvature ahead in use (at most `ROCMPC_CURVATURE_POINTS`); 0: the
    /// curvature at the host holds over the horizon.
    pub curvature_points: u32,
    /// Distances of those points ahead of the host along the road, m, increasing.
    pub curvature_distance: [f32; ROCMPC_CURVATURE_POINTS],
    /// Curvature at those points, 1/m; linear in between and from the host's.
    pub curvature_ahead: [f32; ROCMPC_CURVATURE_POINTS],
    /// Cruise speed, m/s.
    pub target_speed: f32,
    /// Obstacles present in `obstacles[0..obstacle_count]`.
    pub obstacle_count: u32,
    /// Obstacles.
    pub obstacles: [RocmpcObstacle; ROCMPC_MAX_OBSTACLES],
}

/// One cycle's output.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct RocmpcPlan {
    /// Longitudinal acceleration to apply now, m/s^2.
    pub a_s: f32,
    /// Lateral acceleration to apply now, m/s^2.
    pub a_d: f32,
    /// 0: optimal plan; 1: minimal-risk fallback (braking as the vehicle ahead requires,
    /// lane held); 2: the last optimal plan continued (no QP solved this cycle); see
    /// `fallback_reason`.
    pub fallback: u8,
    /// 0 none, 1 infeasible, 2 iteration cap, 3 invalid problem.
    pub fallback_reason: u8,
    /// 0 cruise, 1 steer, 2 brake.
    pub decision: u8,
    /// On an error: the field (2 ego s, 3 ego v_s, 4 ego d, 5 ego v_d, 6 lanes, 7 lane
    /// width, 8 curvature, 9 target lane, 10 target speed, 11 and 12 the applied a_s and a_d,
    /// 14 curvature points, 15 a curvature distance, 16 a curvature ahead;
    /// obstacle fields 100 + 10 * index + quantity, in `rocmpc_core::input::ObstacleField`'s
    /// order) or obstacle index. 1 and 13 named the f32 times of earlier versions: time is an
    /// integer now and cannot be bad.
    pub error_field: u32,
    /// Bit `i` set: obstacle `i` had a bad field (NaN, out of range) and was planned around
    /// its last valid track, at most `ROCMPC_HOLD_STEPS` steps old. Non-zero means degraded:
    /// log it. After that the scene is refused with the obstacle's error.
    pub held_obstacles: u32,
    /// Active-set changes in this call.
    pub iterations: u16,
    /// Axis QPs solved in this call.
    pub qps: u16,
    /// Predicted host states at steps 1..=20.
    pub states: [RocmpcState; ROCMPC_HORIZON],
    /// Planned inputs of steps 0..19: `[k][0]` a_s, `[k][1]` a_d, m/s^2 (`[0]` is `a_s`,
    /// `a_d`).
    pub inputs: [[f32; 2]; ROCMPC_HORIZON],
    /// The output box the plan was computed in, per step 1..=20: `s_lo`, `s_hi`, `d_lo`,
    /// `d_hi` of the host's centre (m, absolute road frame).
    pub output_box: [[f32; 4]; ROCMPC_HORIZON],
    /// Side chosen for each obstacle, in the scene's order: 0 clear, 1 pass on its left, 2
    /// pass on its right, 3 stay behind (brake), 4 stay ahead, 5 it follows the host.
    pub sides: [u8; ROCMPC_MAX_OBSTACLES],
    /// For a pass (sides 1, 2): the step from which it applies (0 now; before it the host
    /// stays behind that obstacle).
    pub pass_from: [u8; ROCMPC_MAX_OBSTACLES],
    /// Bit `i` set: a forecast was given for obstacle `i` (`rocmpc_plan_forecast`) and
    /// refused (a point NaN or out of range), and it was predicted at constant velocity.
    /// Non-zero means degraded: log it.
    pub forecast_refused: u32,
}

/// A prediction module's forecast of one obstacle (`rocmpc_plan_forecast`): its centre in
/// the road frame at the planner's steps 1..=20, in place of constant velocity.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct RocmpcForecast {
    /// The obstacle's track id (`RocmpcObstacle::id`).
    pub id: u32,
    /// Centre along the road at steps 1..=20, m.
    pub s: [f32; ROCMPC_HORIZON],
    /// Centre across the road at steps 1..=20, m.
    pub d: [f32; ROCMPC_HORIZON],
    /// Extent along the road at steps 1..=20, m (the footprint as it turns, grown by the
    /// forecast's uncertainty); a value below the obstacle's length, 0 included, stands for
    /// that length.
    pub length: [f32; ROCMPC_HORIZON],
    /// Extent across the road at steps 1..=20, m; below the obstacle's width (0 included):
    /// its width.
    pub width: [f32; ROCMPC_HORIZON],
}

/// What a C caller sets of the planner: the host's footprint, the sampling time and the
/// limits an integrator tunes; everything else is the paper's. Fill it with
/// `rocmpc_settings_paper`, change what differs, pass it to `rocmpc_init_with`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RocmpcSettings {
    /// 1: sampling time, s, in [0.01, 1].
    pub ts: f32,
    /// 2: host length, m, in [1, 30].
    pub host_length: f32,
    /// 3: host width, m, in [0.5, 5].
    pub host_width: f32,
    /// 4: comfort limit of the lateral acceleration, m/s^2, in [0.1, 10] (both signs).
    pub lateral_accel_limit: f32,
    /// 5: hardest braking, m/s^2 (positive), in [1, 15].
    pub braking_limit: f32,
    /// 6: strongest acceleration, m/s^2, in [0.1, 10].
    pub accel_limit: f32,
    /// 7: highest speed, m/s, in [1, 100].
    pub speed_limit: f32,
    /// 8: deceleration the host closes a margin at before braking harder, m/s^2, in
    /// [0.5, braking_limit].
    pub comfortable_braking: f32,
    /// 9: time to collision under which the host must brake when it cannot steer (Table 3),
    /// s, in [0, 10].
    pub ttc_threshold: f32,
    /// 10: lateral overlap above which a vehicle ahead is in the host's path (Table 3),
    /// fraction of the host's width, in [0, 1].
    pub overlap_threshold: f32,
}

impl RocmpcSettings {
    fn paper() -> Self {
        let p = Settings::<f32>::paper();
        RocmpcSettings {
            ts: p.ts,
            host_length: p.host.length,
            host_width: p.host.width,
            lateral_accel_limit: p.lateral_limits.a_max,
            braking_limit: -p.longitudinal_limits.a_min,
            accel_limit: p.longitudinal_limits.a_max,
            speed_limit: p.longitudinal_limits.v_max,
            comfortable_braking: p.comfortable_braking,
            ttc_threshold: p.decision.ttc_threshold,
            overlap_threshold: p.decision.overlap_threshold,
        }
    }

    /// The planner's settings, or the number of the first field out of its range.
    fn settings(&self) -> Result<Settings<f32>, u32> {
        let ranges = [
            (self.ts, 0.01, 1.0),
            (self.host_length, 1.0, 30.0),
            (self.host_width, 0.5, 5.0),
            (self.lateral_accel_limit, 0.1, 10.0),
            (self.braking_limit, 1.0, 15.0),
            (self.accel_limit, 0.1, 10.0),
            (self.speed_limit, 1.0, 100.0),
            (self.comfortable_braking, 0.5, self.braking_limit),
            (self.ttc_threshold, 0.0, 10.0),
            (self.overlap_threshold, 0.0, 1.0),
        ];
        for (i, (x, lo, hi)) in ranges.iter().enumerate() {
            // NaN fails both comparisons, so it is out of range too.
            if !(*x >= *lo && *x <= *hi) {
                return Err(i as u32 + 1);
            }
        }
        let mut s = Settings::<f32>::paper();
        s.ts = self.ts;
        s.host = Dimensions {
            length: self.host_length,
            width: self.host_width,
        };
        s.lateral_limits.a_min = -self.lateral_accel_limit;
        s.lateral_limits.a_max = self.lateral_accel_limit;
        s.longitudinal_limits.a_min = -self.braking_limit;
        s.longitudinal_limits.a_max = self.accel_limit;
        s.longitudinal_limits.v_max = self.speed_limit;
        s.comfortable_braking = self.comfortable_braking;
        s.decision.ttc_threshold = self.ttc_threshold;
        s.decision.overlap_threshold = self.overlap_threshold;
        Ok(s)
    }
}

/// Fill `settings` with the paper's (a 4.30 m x 1.67 m car, 250 ms steps).
/// `RocmpcError_NullPointer` for a NULL `settings`.
///
/// # Safety
/// `settings` is NULL or points to a writable `RocmpcSettings`.
#[allow(unsafe_code)]
#[no_mangle]
pub unsafe extern "C" fn rocmpc_settings_paper(settings: *mut RocmpcSettings) -> RocmpcError {
    // SAFETY: the caller's contract above; NULL is refused here.
    let Some(out) = (unsafe { settings.as_mut() }) else {
        return RocmpcError::NullPointer;
    };
    *out = RocmpcSettings::paper();
    RocmpcError::Ok
}

fn inner(p: &mut RocmpcPlanner) -> &mut Inner {
    // SAFETY: `RocmpcPlanner` is at least as large and as aligned as `Inner` (asserted at
    // compile time), and `rocmpc_init` (checked through `magic`) wrote an `Inner` there.
    #[allow(unsafe_code)]
    unsafe {
        &mut *p.opaque.as_mut_ptr().cast::<Inner>()
    }
}

/// Initialise `planner` with the paper's settings. Call once before `rocmpc_plan`; calling
/// again resets the planner. `RocmpcError_NullPointer` for a NULL `planner`.
///
/// # Safety
/// `planner` is NULL or points to writable storage of type `RocmpcPlanner`, not accessed
/// by anything else during the call.
#[allow(unsafe_code)]
#[no_mangle]
pub unsafe extern "C" fn rocmpc_init(planner: *mut RocmpcPlanner) -> RocmpcError {
    // SAFETY: the caller's contract above; NULL is refused here.
    let Some(planner) = (unsafe { planner.as_mut() }) else {
        return RocmpcError::NullPointer;
    };
    install(planner, Settings::paper())
}

/// Initialise `planner` with `settings` (see `RocmpcSettings` for each field's range).
/// `RocmpcError_BadSettings` with the field's number in `*bad_field` (1 to 10) when one is
/// out of its range, or 0 there when the settings together are refused; the planner is
/// then left as it was. `RocmpcError_NullPointer` when `planner` or `settings` is NULL;
/// `bad_field` may be NULL.
///
/// # Safety
/// `planner` is NULL or points to writable storage of type `RocmpcPlanner`; `settings` is
/// NULL or points to a `RocmpcSettings`; `bad_field` is NULL or points to a writable
/// `uint32_t`; none is accessed by anything else during the call.
#[allow(unsafe_code)]
#[no_mangle]
pub unsafe extern "C" fn rocmpc_init_with(
    planner: *mut RocmpcPlanner,
    settings: *const RocmpcSettings,
    bad_field: *mut u32,
) -> RocmpcError {
    // SAFETY: the caller's contract above; NULL is refused here.
    let (Some(planner), Some(settings)) =
        (unsafe { planner.as_mut() }, unsafe { settings.as_ref() })
    else {
        return RocmpcError::NullPointer;
    };
    // SAFETY: the caller's contract above; NULL means the caller does not ask.
    let bad = unsafe { bad_field.as_mut() };
    let (code, field) = match settings.settings() {
        Ok(s) => match install(planner, s) {
            RocmpcError::Ok => (RocmpcError::Ok, 0),
            e => (e, 0),
        },
        Err(field) => (RocmpcError::BadSettings, field),
    };
    if let Some(b) = bad {
        *b = field;
    }
    code
}

/// Write a planner with `settings` into `planner`'s storage and mark it initialised.
#[allow(unsafe_code)]
fn install(planner: &mut RocmpcPlanner, settings: Settings<f32>) -> RocmpcError {
    let Ok(p) = Inner::new(settings) else {
        return RocmpcError::BadSettings;
    };
    // SAFETY: as in `inner`: the storage is large and aligned enough; `write` does not read
    // or drop what was there.
    unsafe { planner.opaque.as_mut_ptr().cast::<Inner>().write(p) };
    planner.magic = MAGIC;
    RocmpcError::Ok
}

fn field_code(e: &InputError) -> u32 {
    use rocmpc_core::input::{Field, ObstacleField};
    let f = match e {
        InputError::NonFinite(f) | InputError::OutOfRange(f) => *f,
        InputError::ObstacleOverlapsHost { index } => return u32::from(*index),
        _ => return 0,
    };
    match f {
        Field::EgoS => 2,
        Field::EgoVs => 3,
        Field::EgoD => 4,
        Field::EgoVd => 5,
        Field::RoadLanes => 6,
        Field::RoadLaneWidth => 7,
        Field::RoadCurvature => 8,
        Field::RoadCurvaturePoints => 14,
        Field::RoadCurvatureDistance => 15,
        Field::RoadCurvatureAhead => 16,
        Field::TargetLane => 9,
        Field::TargetSpeed => 10,
        Field::AppliedAs => 11,
        Field::AppliedAd => 12,
        Field::Obstacle { index, field } => {
            100 + 10 * u32::from(index)
                + match field {
                    ObstacleField::Length => 0,
                    ObstacleField::Width => 1,
                    ObstacleField::S => 2,
                    ObstacleField::Vs => 3,
                    ObstacleField::D => 4,
                    ObstacleField::Vd => 5,
                }
        }
    }
}

fn state(a: &RocmpcState) -> EgoState<f32> {
    EgoState {
        s: AxisState { p: a.s, v: a.vs },
        d: AxisState { p: a.d, v: a.vd },
    }
}

/// Plan one cycle. On success `plan` holds the control and the prediction; on an error it
/// holds the failing field in `error_field` and the rest is zero.
/// `RocmpcError_NullPointer` when any pointer is NULL (then nothing is written).
///
/// # Safety
/// Each pointer is NULL or points to a valid object of its type (`planner` and `plan`
/// writable), the three do not overlap, and nothing else accesses them during the call.
#[allow(unsafe_code)]
#[no_mangle]
pub unsafe extern "C" fn rocmpc_plan(
    planner: *mut RocmpcPlanner,
    scene: *const RocmpcScene,
    plan: *mut RocmpcPlan,
) -> RocmpcError {
    // SAFETY: the caller's contract above, which is `rocmpc_plan_forecast`'s with no
    // forecast.
    unsafe { rocmpc_plan_forecast(planner, scene, core::ptr::null(), 0, plan) }
}

/// As `rocmpc_plan`, with forecasts of some obstacles in `forecasts[0..forecast_count]`
/// (matched by id; a forecast for an id not in the scene is not used). `forecasts` may be
/// NULL when `forecast_count` is 0. `RocmpcError_TooManyObstacles` when `forecast_count`
/// exceeds `ROCMPC_MAX_OBSTACLES`; `RocmpcError_NullPointer` when a pointer is NULL
/// (`forecasts` with a non-zero count included).
///
/// # Safety
/// As `rocmpc_plan`; `forecasts` is NULL or points to `forecast_count` valid
/// `RocmpcForecast`s, not written during the call.
#[allow(unsafe_code)]
#[no_mangle]
pub unsafe extern "C" fn rocmpc_plan_forecast(
    planner: *mut RocmpcPlanner,
    scene: *const RocmpcScene,
    forecasts: *const RocmpcForecast,
    forecast_count: u32,
    plan: *mut RocmpcPlan,
) -> RocmpcError {
    // SAFETY: the caller's contract above; NULL is refused here.
    let (Some(planner), Some(scene), Some(plan)) =
        (unsafe { (planner.as_mut(), scene.as_ref(), plan.as_mut()) })
    else {
        return RocmpcError::NullPointer;
    };
    *plan = RocmpcPlan::default();
    let count = forecast_count as usize;
    if count > ROCMPC_MAX_OBSTACLES {
        return RocmpcError::TooManyObstacles;
    }
    let given: &[RocmpcForecast] = if count == 0 {
        &[]
    } else if forecasts.is_null() {
        return RocmpcError::NullPointer;
    } else {
        // SAFETY: the caller's contract: `count` valid forecasts at a non-NULL pointer.
        unsafe { core::slice::from_raw_parts(forecasts, count) }
    };
    if planner.magic != MAGIC {
        return RocmpcError::NotInitialised;
    }
    if scene.obstacle_count as usize > ROCMPC_MAX_OBSTACLES {
        return RocmpcError::TooManyObstacles;
    }
    let mut fc = [Forecast::centre(0, &[], &[]); ROCMPC_MAX_OBSTACLES];
    for (f, g) in fc.iter_mut().zip(given) {
        *f = Forecast {
            id: g.id,
            s: &g.s,
            d: &g.d,
            length: &g.length,
            width: &g.width,
        };
    }
    let mut obstacles = [Obstacle::default(); ROCMPC_MAX_OBSTACLES];
    let n = scene.obstacle_count as usize;
    for (o, c) in obstacles.iter_mut().zip(&scene.obstacles).take(n) {
        let st = state(&c.state);
        *o = Obstacle {
            id: c.id,
            size: Dimensions {
                length: c.length,
                width: c.width,
            },
            s: st.s,
            d: st.d,
        };
    }
    let s = Scene {
        time_ns: scene.time_ns,
        ego: state(&scene.ego),
        road: Road {
            lanes: scene.lanes,
            lane_width: scene.lane_width,
            curvature: scene.curvature,
            curvature_ahead: CurvatureProfile {
                distance: scene.curvature_distance,
                curvature: scene.curvature_ahead,
                // More than the profile holds is refused by the planner as
                // `road.curvature_ahead.len`.
                len: u8::try_from(scene.curvature_points).unwrap_or(u8::MAX),
            },
        },
        target: Target {
            lane: scene.target_lane,
            speed: scene.target_speed,
        },
        obstacles: &obstacles[..n],
    };
    match inner(planner).plan_forecast(&s, fc.get(..count).unwrap_or(&[])) {
        Ok(p) => {
            plan.a_s = p.control.a_s;
            plan.a_d = p.control.a_d;
            (plan.fallback, plan.fallback_reason) = match p.status {
                PlanStatus::Solved => (0, 0),
                PlanStatus::Fallback(FallbackReason::Infeasible) => (1, 1),
                PlanStatus::Fallback(FallbackReason::IterationLimit) => (1, 2),
                PlanStatus::Fallback(FallbackReason::InvalidProblem) => (1, 3),
                PlanStatus::Continued(FallbackReason::Infeasible) => (2, 1),
                PlanStatus::Continued(FallbackReason::IterationLimit) => (2, 2),
                PlanStatus::Continued(FallbackReason::InvalidProblem) => (2, 3),
            };
            plan.decision = match p.decision {
                Decision::Cruise => 0,
                Decision::Steer => 1,
                Decision::Brake => 2,
            };
            plan.held_obstacles = bits(&p.held);
            plan.iterations = p.stats.iterations;
            plan.qps = p.stats.qps;
            for (o, z) in plan.states.iter_mut().zip(&p.states) {
                *o = RocmpcState {
                    s: z.s.p,
                    vs: z.s.v,
                    d: z.d.p,
                    vd: z.d.v,
                };
            }
            for (o, u) in plan.inputs.iter_mut().zip(&p.inputs) {
                *o = [u.a_s, u.a_d];
            }
            let b = &p.output_box;
            for (k, o) in plan.output_box.iter_mut().enumerate() {
                *o = [b.s_lo[k], b.s_hi[k], b.d_lo[k], b.d_hi[k]];
            }
            for (o, (_, side)) in plan.sides.iter_mut().zip(&p.sides) {
                *o = match side {
                    Side::Clear => 0,
                    Side::Left => 1,
                    Side::Right => 2,
                    Side::Behind => 3,
                    Side::Ahead => 4,
                    Side::Followed => 5,
                };
            }
            plan.pass_from = p.pass_from;
            plan.forecast_refused = bits(&p.forecast_refused);
            RocmpcError::Ok
        }
        Err(e) => {
            plan.error_field = field_code(&e);
            error_code(&e)
        }
    }
}

/// Bit `i` set where `flags[i]` is (at most `ROCMPC_MAX_OBSTACLES` = 8 flags).
fn bits(flags: &[bool]) -> u32 {
    flags
        .iter()
        .enumerate()
        .filter(|(_, f)| **f)
        .fold(0, |b, (i, _)| b | (1 << i))
}

fn error_code(e: &InputError) -> RocmpcError {
    match e {
        InputError::NonFinite(_) => RocmpcError::NonFinite,
        InputError::OutOfRange(_) => RocmpcError::OutOfRange,
        InputError::TooManyObstacles { .. } => RocmpcError::TooManyObstacles,
        InputError::RoadTooNarrow => RocmpcError::RoadTooNarrow,
        InputError::EgoOffRoad => RocmpcError::EgoOffRoad,
        InputError::ObstacleOverlapsHost { .. } => RocmpcError::ObstacleOverlapsHost,
        InputError::TimeNotIncreasing => RocmpcError::TimeNotIncreasing,
    }
}

/// Tell the planner that the vehicle applies `a_s`, `a_d` (m/s^2) since `since_ns` (the
/// scenes' clock) instead of the last plan's control: after a driver override, or a stop
/// commanded elsewhere. Its memory is reset, and the next plan ramps from that control
/// within the jerk of the time since. `RocmpcError_NonFinite` / `RocmpcError_OutOfRange`
/// (|a| up to 20 m/s^2) with the field in `*error_field` (11 a_s, 12 a_d; `error_field`
/// may be NULL): the planner is then reset from zero control. `RocmpcError_NullPointer`,
/// `RocmpcError_NotInitialised` as for `rocmpc_plan`.
///
/// # Safety
/// `planner` is NULL or points to a `RocmpcPlanner` initialised by `rocmpc_init`;
/// `error_field` is NULL or points to a writable `uint32_t`; neither is accessed by anything
/// else during the call.
#[allow(unsafe_code)]
#[no_mangle]
pub unsafe extern "C" fn rocmpc_reset_from(
    planner: *mut RocmpcPlanner,
    a_s: f32,
    a_d: f32,
    since_ns: u64,
    error_field: *mut u32,
) -> RocmpcError {
    // SAFETY: the caller's contract above; NULL is refused here.
    let Some(planner) = (unsafe { planner.as_mut() }) else {
        return RocmpcError::NullPointer;
    };
    if planner.magic != MAGIC {
        return RocmpcError::NotInitialised;
    }
    // SAFETY: the caller's contract above; NULL means the caller does not ask.
    let field = unsafe { error_field.as_mut() };
    let (code, f) = match inner(planner).reset_from(rocmpc_core::Control { a_s, a_d }, since_ns) {
        Ok(()) => (RocmpcError::Ok, 0),
        Err(e) => (error_code(&e), field_code(&e)),
    };
    if let Some(out) = field {
        *out = f;
    }
    code
}

/// The planner's safe stop from a state alone, for a cycle with no scene to plan (a sensor
/// frame that did not come, or was refused): braking at the limit and the lateral speed
/// damped, ramped from `applied_a_s` / `applied_a_d` (the control in force, commanded
/// `elapsed_s` seconds ago) within the jerk limits, on a road of `curvature` (1/m). Writes
/// the first control and the predicted states into `plan` with `fallback` 1 and `decision`
/// 2 (brake); the planner's memory is left alone (call `rocmpc_reset_from` with the stop's
/// control once it is applied). Non-finite inputs give zero controls, never NaN.
/// `RocmpcError_NullPointer`, `RocmpcError_NotInitialised` as for `rocmpc_plan`.
///
/// # Safety
/// `planner` is NULL or points to a `RocmpcPlanner` initialised by `rocmpc_init`; `ego` is
/// NULL or points to the host's `RocmpcState` (as `RocmpcScene::ego`); `plan` is NULL or points to a writable `RocmpcPlan`; none overlaps another or is
/// accessed by anything else during the call.
#[allow(unsafe_code)]
#[no_mangle]
pub unsafe extern "C" fn rocmpc_safe_stop(
    planner: *mut RocmpcPlanner,
    ego: *const RocmpcState,
    applied_a_s: f32,
    applied_a_d: f32,
    elapsed_s: f32,
    curvature: f32,
    plan: *mut RocmpcPlan,
) -> RocmpcError {
    // SAFETY: the caller's contract above; NULL is refused here.
    let (Some(planner), Some(ego), Some(plan)) = (
        unsafe { planner.as_mut() },
        unsafe { ego.as_ref() },
        unsafe { plan.as_mut() },
    ) else {
        return RocmpcError::NullPointer;
    };
    if planner.magic != MAGIC {
        return RocmpcError::NotInitialised;
    }
    let set = *inner(planner).settings();
    let applied = rocmpc_core::Control {
        a_s: applied_a_s,
        a_d: applied_a_d,
    };
    let inputs: [rocmpc_core::Control<f32>; ROCMPC_HORIZON] =
        rocmpc_core::planner::safe_stop(&set, state(ego), applied, elapsed_s, curvature);
    *plan = RocmpcPlan::default();
    plan.a_s = inputs[0].a_s;
    plan.a_d = inputs[0].a_d;
    plan.fallback = 1;
    plan.decision = 2;
    for (o, u) in plan.inputs.iter_mut().zip(&inputs) {
        *o = [u.a_s, u.a_d];
    }
    let mut z = state(ego);
    for (row, u) in plan.states.iter_mut().zip(&inputs) {
        z = z.step(*u, set.ts);
        *row = RocmpcState {
            s: z.s.p,
            vs: z.s.v,
            d: z.d.p,
            vd: z.d.v,
        };
    }
    RocmpcError::Ok
}

/// `sizeof(RocmpcPlanner)` as Rust sees it, for a C-side check against the header.
#[allow(unsafe_code)]
#[no_mangle]
pub extern "C" fn rocmpc_planner_bytes() -> usize {
    size_of::<RocmpcPlanner>()
}
