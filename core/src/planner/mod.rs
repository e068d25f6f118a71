//! The planners: ROCMPC (eq. 5) and enumerated MPC (eq. 4), behind one trait.
//!
//! Both share everything but the choice of sides: the model, the QP, the solver, the
//! validation, the decision rule, the braking second chance and the fallback. One call of
//! [`Planner::plan`] per cycle takes the scene and returns a [`Plan`] or an [`InputError`].
//!
//! # Worst case of one call
//! Validation O(M); tubes O(M N); ROCMPC's side choice at most `M + 1` passes over `M`
//! obstacles at O(N) each; then at most three attempts (the plan, the retry with whole
//! margins and the braking second chance, each only if the one before failed), each a
//! lateral QP and one or two longitudinal ones (the second at the physical floor): nine axis
//! QPs ([`QPS_PER_CALL`]), each capped at `solver.max_iterations` active-set changes and all
//! of them together at `max_call_iterations`. Enumerated MPC solves up to `2^M` pairs plus
//! the second chance, under the same budget of changes.

mod curve;
mod enumerated;
mod fallback;
mod memory;
mod plan;
mod rocmpc;
mod settings;
#[cfg(test)]
mod tests;

use curve::hull;
pub(crate) use curve::{curve_ahead, CurveAhead};
pub use enumerated::EnumeratedMpc;
pub use fallback::safe_stop;
pub use memory::HOLD_STEPS;
use memory::{Memory, Tracks};
pub use plan::{FallbackReason, Plan, PlanStats, PlanStatus, Planner, Threat, CONTINUE_CYCLES};
pub use rocmpc::{Problems, Rocmpc, BLOCKED_HOLD, FASTER_LANE, QPS_PER_CALL, STEADY_GAP};
pub use settings::{LimitTerm, SettingField, Settings, SettingsError, WeightTerm};

pub use crate::decision::{Decision, DecisionSettings};
pub use crate::input::InputError;
pub use crate::output_box::{BoxSettings, OutputBox, Side};
pub use crate::qp::{AxisLimits, AxisWeights};
pub use crate::solver::{SolveStatus, SolverSettings};

use crate::decision::{must_brake, overlap, time_to_collision};
use crate::input::{
    check_clear_of_host, check_field, forecast_usable, validate, validate_obstacle, validate_scene,
    Field,
};
use crate::model::{
    cast_real, AxisState, Cast, Control, Dimensions, EgoState, Forecast, Obstacle, Road, Scene,
    VehicleClass,
};
use crate::output_box::{
    assemble, longitudinal_box, queue_limit, reach, settles, BoxInputs, Cuts, InputRate, Sides,
    Tube,
};
use crate::qp::{AxisQp, AxisStep};
use crate::real::{seconds_between, Real};
use crate::solver::{Solution, WorkingSet};
use core::fmt;

/// Deceleration an obstacle must show before it is predicted to go on braking, m/s^2.
const BRAKING_SHOWN: f64 = 1.0;

/// Lateral speed always allowed, m/s: what a plant's tracking error leaves at a standstill.
const LATERAL_CREEP: f64 = 0.3;

/// Speed along the road, m/s, below which a vehicle ahead counts as standing for the speed
/// reference behind a vehicle the host follows.
pub const STANDING: f64 = 0.5;

/// The references a box's QPs track: lateral position and speed along the road, per step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct References<T, const N: usize> {
    pub d: [T; N],
    pub v: [T; N],
}

/// The tubes of a cycle's obstacles, in scene order: the buffer a frame is built in.
pub(crate) type Tubes<T, const N: usize, const M: usize> = [Option<Tube<T, N>>; M];

/// One cycle's inputs, in the planning frame (`s` relative to the host), prepared once and
/// shared by every QP the cycle solves.
pub(crate) struct Frame<'a, T, const N: usize, const M: usize> {
    pub obstacles: &'a [Obstacle<T>],
    pub s0: T,
    pub ego: EgoState<T>,
    /// What the box is assembled from (eq. 8).
    pub boxing: BoxInputs<'a, T, N, M>,
    pub lane_d: T,
    /// The road (for the fallback's lane centres).
    pub road: Road<T>,
    pub a_prev: Control<T>,
    /// Share of a whole step's jerk budget the first input may use: the time since `a_prev`
    /// was commanded over `ts`, at most 1.
    pub rate_fraction: T,
    /// The curvature each step meets: lateral input bounds and the speed cap.
    pub curve: CurveAhead<T, N>,
    /// The deceleration a margin is closed at (> 0): `comfortable_braking`, or more where
    /// closing at it would carry the host nearly onto a vehicle ahead in its lane
    /// ([`firm_braking`]), up to the limit.
    pub margin_braking: T,
    /// Lateral speed bounds of this cycle (coupled to the forward speed).
    pub v_lat: (T, T),
    pub threat: Option<Threat<T>>,
    /// Sides forced by the decision rule (Table 3) before any choice.
    pub braking: [bool; M],
    /// Followers: behind the host and overlapping it across the road ([`Side::Followed`]).
    pub followed: [bool; M],
    /// Filtered deceleration each obstacle has shown (remembered for the next cycle).
    pub shown: [T; M],
    /// A forecast given for the obstacle was refused ([`Plan::forecast_refused`]).
    pub forecast_refused: [bool; M],
}

/// Outcome of solving one box.
pub(crate) struct Solved<T, const N: usize> {
    pub lon: Solution<T, N>,
    pub lat: Solution<T, N>,
    pub cost: T,
}

/// The machinery both planners share.
#[derive(Clone, Debug)]
pub(crate) struct Engine<T: Real, const N: usize, const M: usize> {
    pub settings: Settings<T>,
    pub lon: AxisQp<T, N>,
    pub lat: AxisQp<T, N>,
    /// `tan(settings.heading_limit)`, once: a tangent per cycle was the f32 firmware's last
    /// use of double precision (libm's `tanf` computes in `f64`).
    heading_slope: T,
    memory: Memory<T, N, M>,
}

/// The warm starts of the two axes.
#[derive(Clone, Debug, Default)]
pub(crate) struct WarmStart<T: Real, const N: usize> {
    pub lon: WorkingSet<T, N>,
    pub lat: WorkingSet<T, N>,
}

impl<T: Real, const N: usize> WarmStart<T, N> {
    pub fn clear(&mut self) {
        self.lon.clear();
        self.lat.clear();
    }

    /// The working sets moved along the horizon to this frame: one step on when at least
    /// half a step has passed since the last applied control (`rate_fraction`), in place
    /// otherwise (a frame between steps sees the same horizon). The sets are only a start
    /// for the solver, so this changes how fast a plan is found, never which.
    pub fn advance<const M: usize>(&mut self, e: &Engine<T, N, M>, f: &Frame<'_, T, N, M>) {
        if f.rate_fraction >= T::lit(0.5) {
            e.lon.shift(&mut self.lon, &e.settings.solver);
            e.lat.shift(&mut self.lat, &e.settings.solver);
        }
    }
}

impl<T: Real, const N: usize, const M: usize> Engine<T, N, M> {
    pub fn new(settings: Settings<T>) -> Result<Self, SettingsError> {
        if N == 0 || N > 250 {
            return Err(SettingsError::Invalid {
                field: SettingField::Horizon,
                expected: "1 ..= 250 steps",
            });
        }
        settings.validate()?;
        let s = &settings;
        let invalid_weights = SettingsError::Invalid {
            field: SettingField::Weights,
            expected: "a positive definite Hessian",
        };
        let lon =
            AxisQp::new(s.ts, s.longitudinal, s.longitudinal_limits).ok_or(invalid_weights)?;
        let lat = AxisQp::new(s.ts, s.lateral, s.lateral_limits).ok_or(invalid_weights)?;
        Ok(Engine {
            heading_slope: settings.heading_limit.tan(),
            settings,
            lon,
            lat,
            memory: Memory {
                time: None,
                applied_at: None,
                plan_s: [AxisState::default(); N],
                plan_d: [AxisState::default(); N],
                has_plan: false,
                last: Control::default(),
                sides: heapless::Vec::new(),
                solved_inputs: [Control::default(); N],
                solved_at: None,
                continued: 0,
                speeds: heapless::Vec::new(),
                tracks: heapless::Vec::new(),
                held: [false; M],
            },
        })
    }

    /// `scene` with each obstacle whose fields are bad replaced, in `buf`, by its last valid
    /// track predicted at constant velocity to the scene's time, when that track is at most
    /// [`HOLD_STEPS`] steps old; the number of obstacles and which were held, with the tracks
    /// to keep written to `tracks` (in the caller's frame, not moved out of a `Result`).
    /// Memory is left alone ([`Engine::accept`] keeps them once the scene is accepted). O(M^2).
    ///
    /// # Errors
    /// [`InputError::TooManyObstacles`]; the obstacle's own error when it has no usable
    /// track.
    pub fn hold(
        &self,
        scene: &Scene<'_, T>,
        buf: &mut [Obstacle<T>; M],
        tracks: &mut Tracks<T, M>,
    ) -> Result<(usize, [bool; M]), InputError> {
        let n = scene.obstacles.len();
        if n > M {
            return Err(InputError::TooManyObstacles {
                given: n,
                capacity: M,
            });
        }
        let max_age = self.settings.ts * T::from_int(HOLD_STEPS) * T::lit(1.0 + 1e-6);
        let mut held = [false; M];
        tracks.clear();
        for (i, (o, slot)) in scene.obstacles.iter().zip(buf.iter_mut()).enumerate() {
            let index = i.min(usize::from(u8::MAX)) as u8;
            let kept = match validate_obstacle(o, index) {
                Ok(()) => {
                    *slot = *o;
                    (o.id, *o, scene.time_ns)
                }
                Err(e) => {
                    let last = self.memory.tracks.iter().find(|(id, _, _)| *id == o.id);
                    let Some(&(id, measured, at)) = last else {
                        return Err(e);
                    };
                    let Some(age) = seconds_between::<T>(scene.time_ns, at) else {
                        return Err(e);
                    };
                    if age > max_age {
                        return Err(e);
                    }
                    let mut track = measured;
                    track.s.p += track.s.v * age;
                    track.d.p += track.d.v * age;
                    *slot = track;
                    if let Some(h) = held.get_mut(i) {
                        *h = true;
                    }
                    // Kept as measured and aged from its measurement, so a track held twice
                    // is predicted once from where it was seen, not twice.
                    (id, measured, at)
                }
            };
            // At most M obstacles, checked above: the push cannot fail.
            let _ = tracks.push(kept);
        }
        Ok((n, held))
    }

    /// The scene as planned (bad tracks held in `buf`, [`Engine::hold`]) and its frame; the
    /// tracks are kept only when the scene is accepted. Each field is checked once: the ego,
    /// road and target first (their errors come first: a bad one refuses the scene whatever
    /// the obstacles), each obstacle's fields while holding, then where the obstacles are
    /// (a held track, predicted on, must still be in range and clear of the host).
    /// O(M^2 + N M).
    ///
    /// # Errors
    /// As [`Engine::hold`] and [`Engine::frame`].
    // Inlined for the reason given at `frame_of_valid`.
    #[inline(always)]
    pub fn accept<'b>(
        &mut self,
        scene: &Scene<'_, T>,
        forecasts: &[Forecast<'_, T>],
        buf: &'b mut [Obstacle<T>; M],
        tubes: &'b mut Tubes<T, N, M>,
    ) -> Result<(Scene<'b, T>, Frame<'b, T, N, M>), InputError> {
        let host = self.settings.host;
        validate_scene(scene, &host, M)?;
        let mut tracks = Tracks::new();
        let (n, held) = self.hold(scene, buf, &mut tracks)?;
        let buf: &'b [Obstacle<T>; M] = buf;
        let held_scene = Scene {
            time_ns: scene.time_ns,
            ego: scene.ego,
            road: scene.road,
            target: scene.target,
            obstacles: buf.get(..n).unwrap_or(&[]),
        };
        for (i, (o, h)) in held_scene.obstacles.iter().zip(&held).enumerate() {
            let index = i.min(usize::from(u8::MAX)) as u8;
            if *h {
                validate_obstacle(o, index)?;
            }
            check_clear_of_host(&held_scene, &host, o, index)?;
        }
        let f = self.frame_of_valid(&held_scene, forecasts, tubes)?;
        self.memory.tracks = tracks;
        self.memory.held = held;
        Ok((held_scene, f))
    }

    pub fn reset(&mut self) {
        self.memory.time = None;
        self.memory.applied_at = None;
        self.memory.has_plan = false;
        self.memory.last = Control::default();
        self.memory.sides.clear();
        self.memory.solved_at = None;
        self.memory.continued = 0;
        self.memory.speeds.clear();
        self.memory.tracks.clear();
        self.memory.held = [false; M];
    }

    pub fn reset_from(&mut self, applied: Control<T>, since_ns: u64) -> Result<(), InputError> {
        self.reset();
        check_field(applied.a_s, Field::AppliedAs)?;
        check_field(applied.a_d, Field::AppliedAd)?;
        self.memory.last = applied;
        self.memory.applied_at = Some(since_ns);
        Ok(())
    }

    /// The side this obstacle id had last cycle.
    pub fn previous_side(&self, id: u32) -> Option<Side> {
        self.memory
            .sides
            .iter()
            .find(|(i, _)| *i == id)
            .map(|(_, s)| *s)
    }

    /// The deceleration obstacle `o` has shown, filtered over the cycles it was seen (half
    /// the last estimate, half the new one); 0 for one first seen or seen more than a second
    /// ago. O(M).
    fn braking_filtered(&self, o: &Obstacle<T>, time_ns: u64) -> T {
        let (Some(t), Some(&(_, v, a))) = (
            self.memory.time,
            self.memory.speeds.iter().find(|(id, _, _)| *id == o.id),
        ) else {
            return T::zero();
        };
        let Some(dt) = seconds_between::<T>(time_ns, t) else {
            return T::zero();
        };
        if dt > T::one() {
            return T::zero();
        }
        let raw = ((o.s.v - v) / dt).at_least(self.settings.longitudinal_limits.a_min);
        T::lit(0.5) * (a + raw)
    }

    /// Validate the scene and prepare the cycle's frame. O(M N).
    ///
    /// # Errors
    /// The scene's first [`InputError`] ([`validate`]), or `TimeNotIncreasing`.
    pub fn frame<'a>(
        &self,
        scene: &Scene<'a, T>,
        tubes: &'a mut Tubes<T, N, M>,
    ) -> Result<Frame<'a, T, N, M>, InputError> {
        validate(scene, &self.settings.host, M)?;
        self.frame_of_valid(scene, &[], tubes)
    }

    /// The frame of a scene whose fields were validated. O(M^2 + M N).
    // Inlined so that the frame is built where the planner uses it instead of moved out of
    // two `Result`s: when it held its tubes (8.5 kB in f64 with 8 obstacles) the moves were
    // a quarter of the f64 planning call's instructions under callgrind (`rep movsb`,
    // counted byte by byte). Then not on bare metal, where inlining took the stack of a
    // planning call from 7.8 kB to 17.9 kB; with the tubes in the caller's buffer it takes
    // the M4 image's median call from 40960 to 40480 instructions and its stack from 13036
    // to 13620 bytes (`cargo test --release --test firmware_qemu -- --nocapture`).
    #[inline(always)]
    fn frame_of_valid<'a>(
        &self,
        scene: &Scene<'a, T>,
        forecasts: &[Forecast<'_, T>],
        tubes: &'a mut Tubes<T, N, M>,
    ) -> Result<Frame<'a, T, N, M>, InputError> {
        let set = &self.settings;
        if let Some(t) = self.memory.time {
            if scene.time_ns <= t {
                return Err(InputError::TimeNotIncreasing);
            }
        }
        let half = T::lit(0.5);
        let ts = set.ts;
        let s0 = scene.ego.s.p;
        let ego = EgoState {
            s: AxisState {
                p: T::zero(),
                v: scene.ego.s.v,
            },
            d: scene.ego.d,
        };
        let half_s = half * set.output_box.length_factor * set.host.length;
        let half_d = half * set.output_box.width_factor * set.host.width;

        // Rule 1: the box centre is the previous plan, read at the times of this cycle's
        // steps. A planner called faster than `ts` (a 40 Hz node with a 250 ms model) reads
        // the plan between its points, on the constant-acceleration arcs of eq. 1.
        let mut centre_s = [T::zero(); N];
        let mut centre_d = [T::zero(); N];
        let mut from_plan = false;
        let since_plan = self.memory.time.filter(|_| self.memory.has_plan);
        if let Some(elapsed) = since_plan.and_then(|t| seconds_between::<T>(scene.time_ns, t)) {
            let elapsed = elapsed / ts;
            // Called every `ts` on a clock of whole nanoseconds, `elapsed` is a whole number
            // exactly, and so is every step read from it.
            let steps = elapsed.whole();
            let whole = steps >= 1 && T::from_int(steps) == elapsed;
            let m = &self.memory;
            if elapsed <= T::from_int(N as u32) {
                let (ps, pd) = if whole {
                    m.plan_at_step(steps, ts)
                } else {
                    m.plan_at(elapsed, ts)
                };
                // Usable only if it predicted the host's present position to within the box.
                if (ps - s0).abs() < half_s && (pd - scene.ego.d.p).abs() < half_d {
                    if whole {
                        m.plan_from_step(steps, ts, s0, &mut centre_s, &mut centre_d);
                    } else {
                        for k in 0..N {
                            let (s, d) = m.plan_at(elapsed + T::from_int(k as u32 + 1), ts);
                            centre_s[k] = s - s0;
                            centre_d[k] = d;
                        }
                    }
                    from_plan = true;
                }
            }
        }
        if !from_plan {
            for k in 0..N {
                let t = T::from_int(k as u32 + 1) * ts;
                centre_s[k] = ego.s.v * t;
                centre_d[k] = ego.d.p;
            }
        }

        // A road narrower than the host and both edge margins gives up the margins evenly,
        // keeping half of what is spare on each side: the band the centre may use is about
        // the road's middle, never empty (a 2.0 m lane for a 1.67 m host: 0.08 m a side).
        let spare = half * (scene.road.width() - set.host.width);
        let edge = half * set.host.width + set.output_box.edge_margin.at_most(half * spare);
        // A host already inside the edge margin (a wide car near the line, a plant that drifted)
        // is not forced back out of it at once: the soft edge is where it is, and the lane
        // reference brings it back (rule 5 for the road edge).
        let d_min = edge.at_most(scene.ego.d.p);
        let d_max = (scene.road.width() - edge).at_least(scene.ego.d.p);
        // Over the edge is not a collision: the hard limit is the centre on the road.
        let d_min_hard = T::zero();
        let d_max_hard = scene.road.width();
        for tube in tubes.iter_mut() {
            *tube = None;
        }
        let mut braking = [false; M];
        let mut followed = [false; M];
        let mut shown = [T::zero(); M];
        let mut forecast_refused = [false; M];
        let mut threat: Option<Threat<T>> = None;
        let mut margin_braking = set.comfortable_braking;
        for (j, o) in scene.obstacles.iter().enumerate().take(M) {
            let mut rel = *o;
            rel.s.p -= s0;
            let beside = (o.d.p - ego.d.p).abs() < half * (o.size.width + set.host.width);
            if beside && rel.s.p > T::zero() {
                margin_braking = margin_braking.at_least(firm_braking(set, &ego, &rel));
            }
            shown[j] = self.braking_filtered(o, scene.time_ns);
            // Only braking beyond BRAKING_SHOWN is predicted: recorded speeds jitter by that.
            let predicted = if shown[j] < -T::lit(BRAKING_SHOWN) {
                shown[j]
            } else {
                T::zero()
            };
            // Cutting in front of a vehicle needs the gap it must keep, at its speed, with
            // its closing speed cancelled at the comfortable deceleration (RSS's safe
            // distance with a human headway in place of its worst-case braking). Kept for
            // vehicles ahead too, the ones a pass will cut in front of: were it added only
            // once the host is past, the box would jump then and strand the pass.
            let room = {
                let closing = (o.s.v - ego.s.v).at_least(T::zero());
                o.s.v.at_least(T::zero()) * set.cut_in_headway
                    + closing * closing / (T::lit(2.0) * set.comfortable_braking)
            };
            // A forecast replaces constant velocity, and the queue, which it answers for: the
            // queue is not built for it.
            let forecast = match forecasts.iter().find(|fc| fc.id == o.id) {
                Some(fc) if forecast_usable(fc, N) => Some((fc, s0)),
                Some(_) => {
                    forecast_refused[j] = true;
                    None
                }
                None => None,
            };
            let mut queue = [T::one() / T::zero(); N];
            if forecast.is_none() {
                queue = queue_limit::<T, N>(scene.obstacles, j, ts);
                for q in &mut queue {
                    *q -= s0;
                }
            }
            // Predicted where it is kept: built beside it and moved in, it cost a copy.
            let tube = tubes[j].insert(Tube::default());
            tube.predict(
                &rel,
                (predicted, &queue, forecast),
                room,
                &set.host,
                &set.output_box,
                &scene.road,
                ts,
            );
            // A vehicle wholly behind the host that is moving into the host's lane merges
            // behind it: like one already in the lane, it answers for the gap (RSS), and its
            // predicted lane change does not push the host aside.
            let wholly_behind = rel.s.p + half * (o.size.length + set.host.length) < T::zero();
            let merging = wholly_behind
                && tube
                    .d_lo
                    .last()
                    .zip(tube.d_hi.last())
                    .is_some_and(|(lo, hi)| {
                        *lo + tube.margin_d < ego.d.p && ego.d.p < *hi - tube.margin_d
                    });
            followed[j] = rel.s.p < T::zero() && (beside || merging);
            let ttc = time_to_collision(&ego, &set.host, &rel);
            let ov = overlap(&ego, &set.host, &rel);
            braking[j] = must_brake(&set.decision, ttc, ov);
            let closer = match (threat, ttc) {
                (None, _) => true,
                (Some(Threat { ttc: None, .. }), Some(_)) => true,
                (Some(Threat { ttc: Some(a), .. }), Some(b)) => b < a,
                _ => false,
            };
            if closer {
                threat = Some(Threat {
                    id: o.id,
                    ttc,
                    overlap: ov,
                });
            }
        }
        let ll = &set.lateral_limits;
        let curve = curve_ahead::<T, N>(set, &scene.road, scene.ego.s.v, scene.target.speed);
        let lim = &set.longitudinal_limits;
        let a_prev = self.memory.last;
        // Called faster than `ts`, the actuator has had less than a step to move away from
        // `a_prev`; the first rate row shrinks with it (snapped to 1 near a whole step so a
        // planner called every `ts` is unchanged).
        let rate_fraction = match self.memory.applied_at {
            // Timed at or before it: the control has not yet been in force at all.
            Some(t) if scene.time_ns <= t => T::zero(),
            // More than 4.29 s ago (`seconds_between`'s None) is a whole step and more.
            Some(t) => seconds_between::<T>(scene.time_ns, t).map_or(T::one(), |e| {
                let r = (e / ts).at_most(T::one());
                if r > T::one() - T::lit(1e-6) {
                    T::one()
                } else {
                    r
                }
            }),
            None => T::one(),
        };
        let du_d = ll.jerk * ts;
        // A car moves across the road only as it moves along it: |v_d| <= v_s tan(psi_max),
        // with a floor for what a plant's tracking error leaves at a standstill.
        let v_lat = (scene.ego.s.v.at_least(T::zero()) * self.heading_slope)
            .at_least(T::lit(LATERAL_CREEP))
            .at_most(ll.v_max.at_most(-ll.v_min));
        // Never tighter than the lateral speed the host already has: it cannot be cancelled
        // in no time, and a bound just under it leaves the QP degenerate (f32 cycled on one).
        let v_lat = (
            (-v_lat).at_most(scene.ego.d.v),
            v_lat.at_least(scene.ego.d.v),
        );
        let reach_d = reach(
            ego.d,
            a_prev.a_d,
            (&curve.a_lo, &curve.a_hi),
            du_d * rate_fraction,
            du_d,
            v_lat,
            ts,
        );
        let du_s = lim.jerk * ts;
        let reach_s = reach(
            ego.s,
            a_prev.a_s,
            (&[(-margin_braking).at_least(lim.a_min); N], &[lim.a_max; N]),
            du_s * rate_fraction,
            du_s,
            (lim.v_min, lim.v_max),
            ts,
        );
        let tubes: &'a Tubes<T, N, M> = tubes;
        Ok(Frame {
            obstacles: scene.obstacles,
            s0,
            ego,
            boxing: BoxInputs {
                tubes,
                centre_s,
                centre_d,
                half_s,
                half_d,
                d_min,
                d_max,
                d_min_hard,
                d_max_hard,
                reach_d,
                reach_s,
                fade: ts / set.output_box.margin_recovery_time,
            },
            lane_d: scene.road.lane_centre(scene.target.lane),
            road: scene.road,
            a_prev,
            rate_fraction,
            curve,
            margin_braking,
            v_lat,
            threat,
            braking,
            followed,
            shown,
            forecast_refused,
        })
    }
}

impl<T: Real, const N: usize, const M: usize> Engine<T, N, M> {
    /// The whole box, and the lateral reference that goes with it ([`Cuts::reference`]).
    /// With `feedback` (ROCMPC) the lateral box is the nominal box about the previous plan,
    /// cut and pushed; without it (enumerated MPC) it is the road between the cuts; both
    /// relaxed to what the host can reach (rule 5).
    pub fn output_box(
        &self,
        f: &Frame<'_, T, N, M>,
        sides: &Sides<M>,
        feedback: bool,
    ) -> (OutputBox<T, N>, References<T, N>) {
        let (bx, cuts) = assemble(&f.boxing, sides, feedback);
        (bx, self.references(f, sides, &cuts))
    }

    /// The references that go with a box: the lateral one from its cuts
    /// ([`Cuts::reference`]), the speed from the obstacles followed. O(M N).
    pub fn references(
        &self,
        f: &Frame<'_, T, N, M>,
        sides: &Sides<M>,
        cuts: &Cuts<T, N>,
    ) -> References<T, N> {
        References {
            d: cuts.reference(f.lane_d),
            v: self.speed_reference(f, sides),
        }
    }

    /// The speed reference over the horizon: the cruise speed ([`curve_ahead`]) where nothing
    /// is in the way. Behind a vehicle the host follows ([`Side::Behind`]) and is
    /// closing on, the reference falls at the constant deceleration that cancels the closing
    /// speed at the rear of its margin (at most `margin_braking`), as a careful driver brakes
    /// early and evenly. With the cruise speed as the reference and only the box to stop it,
    /// the QP held speed as long as the box allowed: for a van parked 80 m ahead at 80 km/h
    /// (3.4 m/s^2 would stop the host at its margin) each plan reached the margin at the
    /// horizon's end still moving, and the next, a step later, braked harder, up to
    /// 7.8 m/s^2. O(M N).
    fn speed_reference(&self, f: &Frame<'_, T, N, M>, sides: &Sides<M>) -> [T; N] {
        let ts = self.settings.ts;
        let comfortable = self.settings.comfortable_braking;
        let step_time = |k: usize| T::from_int(k as u32 + 1) * ts;
        let mut v_ref = f.curve.speed;
        let each = f.boxing.tubes.iter().zip(&sides.side).zip(f.obstacles);
        for ((tube, side), o) in each {
            let Some(tube) = tube.as_ref().filter(|_| *side == Side::Behind) else {
                continue;
            };
            let closing = f.ego.s.v - o.s.v;
            // The rear of the margin now: the tube's first point is a step ahead.
            let room = tube.s_lo.first().map_or(T::zero(), |s| *s - o.s.v * ts);
            // Behind a standing vehicle, no faster than what still stops at the margin's rear
            // at the comfortable deceleration (zero at the margin), reached at no more than
            // half of it, like a lower cruise speed. A host stopped behind a parked van asked
            // for the cruise speed pressed on every position bound with its speed at zero, a
            // degenerate working set that took the longitudinal QP up to 38 iterations per
            // cycle (the costliest calls of the counts harness). Not for a moving lead: capped
            // at its speed, a host inside the margin of a lead stopping at 1.5 m/s^2 braked at
            // 3.1 m/s^2, beyond the comfortable deceleration.
            if o.s.v < T::lit(STANDING) {
                let cap = (T::lit(2.0) * comfortable * room.at_least(T::zero())).sqrt();
                let half = T::lit(0.5) * comfortable;
                for (k, v) in v_ref.iter_mut().enumerate() {
                    *v = v.at_most(cap.at_least(f.ego.s.v - half * step_time(k)));
                }
            }
            if closing <= T::zero() || room <= T::zero() {
                continue;
            }
            let a = closing * closing / (T::lit(2.0) * room);
            if a < T::lit(0.5) * comfortable {
                continue;
            }
            let a = a.at_most(comfortable);
            for (k, v) in v_ref.iter_mut().enumerate() {
                *v = v.at_most((f.ego.s.v - a * step_time(k)).at_least(o.s.v));
            }
        }
        v_ref
    }

    /// Solve both axis QPs in the box `bx` with references `refs`. O(N^2) set-up plus two
    /// capped solves.
    pub fn solve(
        &self,
        f: &Frame<'_, T, N, M>,
        bx: &OutputBox<T, N>,
        refs: &References<T, N>,
        warm: &mut WarmStart<T, N>,
        stats: &mut PlanStats,
    ) -> Result<Solved<T, N>, FallbackReason> {
        // A lateral box the host could only enter too fast to stay in is infeasible: said
        // in O(N) for most boxes, where the QP would take an active-set change per row it
        // must try before it proves it (two lateral QPs of 11-12 changes each, in the cut-in
        // steps that fall to the braking second chance).
        let rate = self.input_rate(&self.settings.lateral_limits, f.a_prev.a_d, f);
        if !settles(
            f.ego.d,
            &bx.d_lo,
            &bx.d_hi,
            hull(&f.curve.a_lo, &f.curve.a_hi),
            rate,
            self.settings.ts,
        ) {
            warm.lat.clear();
            return Err(FallbackReason::Infeasible);
        }
        let lat_step = self.lat_step(f, bx, refs);
        // The lateral QP first: it is the one that fails when a pass is out of reach, and
        // the braking second chance or the retry with whole margins then solves both axes
        // again, so a longitudinal solve before it is wasted (multi-s2 step 147, the
        // costliest call of the counts harness: a longitudinal QP of 12 active-set changes
        // solved, then a lateral one proved infeasible in 7, then both solved again).
        let lat_qp = self.lat.data(&lat_step);
        let lat_sol = self.lat.solve_within(
            &lat_qp,
            &mut warm.lat,
            &self.settings.solver,
            self.left(stats)?,
        );
        count(stats, &lat_sol);
        check(lat_sol.status)?;
        if !self.stops_within(f, &bx.s_hi) || !self.lon_settles(f, bx) {
            warm.lon.clear();
            return Err(FallbackReason::Infeasible);
        }
        let mut lon_step = self.lon_step(f, bx, refs);
        let mut lon_qp = self.lon.data(&lon_step);
        let mut lon_sol = self.lon.solve_within(
            &lon_qp,
            &mut warm.lon,
            &self.settings.solver,
            self.left(stats)?,
        );
        count(stats, &lon_sol);
        let a_min = self.settings.longitudinal_limits.a_min;
        if lon_sol.status == SolveStatus::Infeasible && lon_step.a_lo[0] > a_min {
            // The comfortable floor leaves the QP feasible where the greedy rollout's rate
            // steps fit the jerk limit (the paper's settings); where they do not, the
            // physical limit, once.
            lon_step.a_lo = [a_min; N];
            lon_qp = self.lon.data(&lon_step);
            lon_sol = self.lon.solve_within(
                &lon_qp,
                &mut warm.lon,
                &self.settings.solver,
                self.left(stats)?,
            );
            count(stats, &lon_sol);
        }
        check(lon_sol.status)?;
        let cost = self.lon.plan_cost(&lon_qp, &lon_step, &lon_sol)
            + self.lat.plan_cost(&lat_qp, &lat_step, &lat_sol);
        Ok(Solved {
            lon: lon_sol,
            lat: lat_sol,
            cost,
        })
    }

    /// The rate rows of an axis whose input was `a_prev` (eq. 7): the jerk limit over a
    /// step, the first step's scaled by the share of it left since the control was applied
    /// (`Frame::rate_fraction`), as in the QP's own rows. O(1).
    fn input_rate(&self, lim: &AxisLimits<T>, a_prev: T, f: &Frame<'_, T, N, M>) -> InputRate<T> {
        let step = lim.jerk * self.settings.ts;
        InputRate {
            a_prev,
            first: step * f.rate_fraction,
            step,
        }
    }

    /// What is left of the call's budget of active-set changes
    /// ([`Settings::max_call_iterations`]) for its next QP: with nothing left, the call has
    /// hit its iteration limit before the QP starts. O(1).
    fn left(&self, stats: &PlanStats) -> Result<u16, FallbackReason> {
        match self
            .settings
            .max_call_iterations
            .saturating_sub(stats.iterations)
        {
            0 => Err(FallbackReason::IterationLimit),
            left => Ok(left),
        }
    }

    /// [`settles`] on the longitudinal box: false proves its QP infeasible at either floor
    /// (the test takes the physical one). It runs only where the floor jumps ahead between
    /// two steps by more than the host covers in one at its top speed: a cut, "ahead of that
    /// vehicle from this step on", not a vehicle's path. That is the box that asks the host
    /// to slow under one bound and then be ahead of another soon after (a gap to merge into:
    /// the searched multi-s2 step 117, whose longitudinal QPs each took 28 active-set changes
    /// to prove infeasible; every longitudinal QP the searched scenes prove infeasible that
    /// this refuses has a jump of 15 m or more). A floor that follows a vehicle behind, the
    /// common one, rises with it and is not tested: run on every box, the test cost the mean
    /// recorded call 2.7 % (callgrind), and it refused none of them. Skipping is sound: only a
    /// refusal is a claim. O(N) without a cut.
    fn lon_settles(&self, f: &Frame<'_, T, N, M>, bx: &OutputBox<T, N>) -> bool {
        let lim = &self.settings.longitudinal_limits;
        let ts = self.settings.ts;
        let step = lim.v_max * ts;
        let mut cut = false;
        for w in bx.s_lo.windows(2) {
            cut |= w[1] - w[0] > step;
        }
        if !cut {
            return true;
        }
        let rate = self.input_rate(lim, f.a_prev.a_s, f);
        settles(
            f.ego.s,
            &bx.s_lo,
            &bx.s_hi,
            (lim.a_min, lim.a_max),
            rate,
            ts,
        )
    }

    /// False when even the hardest braking the longitudinal QP allows (its physical floor,
    /// rate rows and speed floor, [`Engine::hardest_braking`]) leaves the host past
    /// the box's upper bound `s_hi` at some step by more than the QP's verification
    /// tolerance there: the QP is infeasible at either floor, said in O(N) (O(N^2) where the
    /// speed nears its floor) where the solver takes an active-set change per row it tries
    /// before it proves it (17 to 30 changes per QP, up to three QPs, in the costliest scenes
    /// `cargo bench --bench search` finds). The hardest braking's positions lie below every
    /// sequence's, so the test is sound; a box that does not cut into the comfortable reach,
    /// where that reach is a sequence the QP allows, passes without the rollout.
    fn stops_within(&self, f: &Frame<'_, T, N, M>, s_hi: &[T; N]) -> bool {
        let comfortable = &f.boxing.reach_s.0;
        let ts = self.settings.ts;
        // [`reach`]'s envelope holds the speed floor by releasing the brake in one step, which
        // the rate rows need not allow; once it has stopped (its last step moves little more
        // than the floor speed), it is no sequence of the QP and may lie below the hardest
        // braking (staggered-parked-vans step 24: the box on it, 1.057 m, the hardest
        // braking 1.100 m).
        let v_min = self.settings.longitudinal_limits.v_min;
        let mut cuts_in = comfortable
            .windows(2)
            .last()
            .is_none_or(|w| w[1] - w[0] <= ts * (v_min + T::lit(0.01)));
        for (hi, r) in s_hi.iter().zip(comfortable) {
            cuts_in |= hi < r;
        }
        if !cuts_in {
            return true;
        }
        let hardest = self.hardest_braking(f);
        // The QP's row is the position less the free response, which a solved point meets
        // to `verify_tol` relative to max(1, |bound|); four times that leaves rounding of the
        // two rollouts no say (1e-12 m in f64, 1e-4 m in f32).
        let tol = T::lit(4.0) * self.settings.solver.verify_tol;
        let mut free = f.ego.s.p;
        let mut within = true;
        for (hi, lo) in s_hi.iter().zip(&hardest) {
            free += ts * f.ego.s.v;
            within &= *lo - *hi <= tol * T::one().at_least((*hi - free).abs());
        }
        within
    }

    /// The host's positions under the hardest braking the longitudinal QP allows, at or
    /// below every sequence's: the physical floor `a_min`, the QP's rate rows (`du0` on the
    /// first step), and the speed floor `v_min` kept at every step with the brake released
    /// no faster than the jerk limit. [`reach`]'s lower envelope releases the brake in one
    /// step where the speed would cross its floor, so a box the host can only keep by
    /// stopping sooner than jerk allows passed, and the solver took 30 active-set changes
    /// to prove each of two longitudinal QPs infeasible (staggered-parked-vans step 24, the
    /// costliest scene `cargo bench --bench search` finds: stopping from 4 m/s within
    /// 1.06 m). O(N^2) at worst, O(N) while the speed is far from its floor.
    ///
    /// Each step takes the lowest input whose state can still keep the floor. With input `a`
    /// now from speed `v`, then released at the full rate `du`, the speed `n` steps later is
    /// `v + ts ((n + 1) a + du n (n + 1) / 2)`, lowest where the inputs turn positive or the
    /// horizon ends; so the state is viable iff `a >= a_n = g / (n + 1) - du n / 2` for
    /// every `n` up to the steps left, with `g = (v_min - v) / ts`. `a_n` is concave in `n`,
    /// so the scan stops at its peak. Braking harder now only lowers every later speed as
    /// long as the state stays viable, so these speeds, and the positions they sum to, are
    /// pointwise the lowest. The test
    /// `a_box_the_hardest_braking_cannot_keep_is_refused_without_its_qp` cuts each step
    /// below them and the QP proves it infeasible, and puts the box on them and the QP
    /// solves. The caps `a_max` and `v_max` are left out: fewer rows, lower positions, still
    /// sound. The floor is lowered by the solver's primal tolerance on its speed rows, so a
    /// point the solver would accept is never refused.
    fn hardest_braking(&self, f: &Frame<'_, T, N, M>) -> [T; N] {
        let lim = &self.settings.longitudinal_limits;
        let ts = self.settings.ts;
        let du = lim.jerk * ts;
        let half_du = T::lit(0.5) * du;
        // The QP's speed rows bound the speed less its free response (`z0.v` at every
        // step), and a solved point misses a row by at most `primal_tol` relative to
        // max(1, |bound|).
        let slack =
            self.settings.solver.primal_tol * T::one().at_least((lim.v_min - f.ego.s.v).abs());
        let v_floor = lim.v_min - slack;
        let mut positions = [T::zero(); N];
        let mut z = f.ego.s;
        let mut a = f.a_prev.a_s;
        for k in 0..N {
            let du_k = if k == 0 { du * f.rate_fraction } else { du };
            let lo = (a - du_k).at_least(lim.a_min);
            let left = N - 1 - k;
            // Braking at `lo` (or coasting, if it is not braking) to the horizon's end keeps
            // the floor: every `a_n` is below `lo`, nothing to release.
            let mut least = lo;
            if z.v + ts * lo.at_most(T::zero()) * T::from_int(left as u32 + 1) < v_floor {
                let g = (v_floor - z.v) / ts;
                let mut peak = g;
                // At most `left` terms, and the scan stops at the peak.
                for n in 1..=left {
                    let a_n = g / T::from_int(n as u32 + 1) - half_du * T::from_int(n as u32);
                    if a_n <= peak {
                        break;
                    }
                    peak = a_n;
                }
                // A state that is not viable has no feasible sequence at all: the rate cap
                // then only keeps the rollout a rollout.
                least = lo.at_least(peak.at_most(a + du_k));
            }
            a = least;
            z = z.step(a, ts);
            positions[k] = z.p;
        }
        positions
    }

    /// The longitudinal problem (state, speed reference, box, limits) for box `bx`. O(N).
    // Inlined, and one per axis, not a pair: built where `solve` uses it, not moved out of
    // a tuple (1 kB each in f64).
    #[inline(always)]
    pub fn lon_step(
        &self,
        f: &Frame<'_, T, N, M>,
        bx: &OutputBox<T, N>,
        refs: &References<T, N>,
    ) -> AxisStep<T, N> {
        let lim = &self.settings.longitudinal_limits;
        AxisStep {
            z0: f.ego.s,
            a_prev: f.a_prev.a_s,
            p_ref: [T::zero(); N],
            v_ref: refs.v,
            p_lo: bx.s_lo,
            p_hi: bx.s_hi,
            // The floor sits where the box rides the comfortable rollout, so the QP is
            // feasible only to rounding; four solver tolerances below it keep it feasible in
            // f32 (staggered-parked-vans step 2 was infeasible at exactly -3 in f32 and fell
            // to the physical limit, planning 0.87 m apart from f64) and are 1.2e-8 m/s^2 in
            // f64.
            a_lo: [if margin_gives(&bx.s_lo, &bx.s_hi, &f.boxing.reach_s.0) {
                (-f.margin_braking * (T::one() + T::lit(4.0) * T::PRIMAL_TOL)).at_least(lim.a_min)
            } else {
                lim.a_min
            }; N],
            a_hi: [lim.a_max; N],
            v_lo: lim.v_min,
            v_hi: lim.v_max,
            first_rate: lim.jerk * self.settings.ts * f.rate_fraction,
        }
    }

    /// The lateral problem (state, lateral reference, box, limits) for box `bx`. O(N).
    #[inline(always)]
    pub fn lat_step(
        &self,
        f: &Frame<'_, T, N, M>,
        bx: &OutputBox<T, N>,
        refs: &References<T, N>,
    ) -> AxisStep<T, N> {
        AxisStep {
            z0: f.ego.d,
            a_prev: f.a_prev.a_d,
            p_ref: refs.d,
            v_ref: [T::zero(); N],
            p_lo: bx.d_lo,
            p_hi: bx.d_hi,
            a_lo: f.curve.a_lo,
            a_hi: f.curve.a_hi,
            v_lo: f.v_lat.0,
            v_hi: f.v_lat.1,
            first_rate: self.settings.lateral_limits.jerk * self.settings.ts * f.rate_fraction,
        }
    }

    /// Sides that turn a failed plan into the braking second chance: every obstacle ahead
    /// in the host's path is followed ([`Side::Behind`]); every other keeps its side. In
    /// the path means: at the first step its tube meets the longitudinal box of `sides`, its
    /// footprint would overlap the host's held at its present lateral position. A vehicle
    /// in the next lane is passed, not braked for. O(M N).
    pub fn braking_sides(&self, f: &Frame<'_, T, N, M>, sides: &Sides<M>) -> [Side; M] {
        let mut out = sides.side;
        let (s_lo, s_hi) = longitudinal_box(&f.boxing, sides);
        for (j, o) in f.obstacles.iter().enumerate().take(M) {
            if o.s.p <= f.s0 || !matches!(sides.side[j], Side::Left | Side::Right) {
                continue;
            }
            let Some(tube) = &f.boxing.tubes[j] else {
                continue;
            };
            if in_path(f, tube, &tube.meets(&s_lo, &s_hi)) {
                out[j] = Side::Behind;
            }
        }
        out
    }

    /// The last solved plan's inputs from now on (the steps elapsed since it was made
    /// dropped, the end padded with zero), if fewer than [`CONTINUE_CYCLES`] cycles have
    /// continued it and, rolled out from the present state, it keeps within this cycle's
    /// input and first-rate bounds, on the road, at a non-negative speed, and clear of the
    /// footprint of every obstacle but followers at every step. O(M N).
    fn continuation(&self, f: &Frame<'_, T, N, M>, time_ns: u64) -> Option<[Control<T>; N]> {
        let m = &self.memory;
        let at = m.solved_at?;
        if m.continued >= CONTINUE_CYCLES {
            return None;
        }
        let set = &self.settings;
        let ts = set.ts;
        // Whole steps since it was solved (1e-6: a planner called every `ts` on a clock of
        // whole nanoseconds); at most N, so the count is bounded.
        let steps = seconds_between::<T>(time_ns, at)? / ts + T::lit(1e-6);
        let shift = (0..N)
            .take_while(|k| T::from_int(*k as u32 + 1) <= steps)
            .count();
        if shift >= N {
            return None;
        }
        let mut u = [Control::default(); N];
        for (k, slot) in u.iter_mut().enumerate() {
            if let Some(x) = m.solved_inputs.get(k + shift) {
                *slot = *x;
            }
        }
        let lon = &set.longitudinal_limits;
        let eps = T::lit(1e-6);
        let rate_s = lon.jerk * ts * f.rate_fraction + eps;
        let rate_d = set.lateral_limits.jerk * ts * f.rate_fraction + eps;
        if (u[0].a_s - f.a_prev.a_s).abs() > rate_s || (u[0].a_d - f.a_prev.a_d).abs() > rate_d {
            return None;
        }
        let mut z = f.ego;
        for k in 0..N {
            let a = u[k];
            if a.a_s < lon.a_min - eps
                || a.a_s > lon.a_max + eps
                || a.a_d < f.curve.a_lo[k] - eps
                || a.a_d > f.curve.a_hi[k] + eps
            {
                return None;
            }
            z = z.step(a, ts);
            if z.s.v < -T::lit(0.05) || z.d.p < f.boxing.d_min_hard || z.d.p > f.boxing.d_max_hard {
                return None;
            }
            for (j, tube) in f.boxing.tubes.iter().enumerate() {
                let follower = f.followed.get(j).copied().unwrap_or(false);
                if let (Some(tube), false) = (tube, follower) {
                    if tube.hits(k, z.s.p, z.d.p) {
                        return None;
                    }
                }
            }
        }
        Some(u)
    }

    /// Assemble the plan from a solution or the fallback, and remember it. O(N + M).
    // Inlined into each planner's only call: the solutions and the plan's pieces are then
    // not moved through a call (callgrind, mean per call: x86-64-v3 -205 instructions,
    // baseline -82).
    #[inline(always)]
    pub fn finish(
        &mut self,
        scene: &Scene<'_, T>,
        f: &Frame<'_, T, N, M>,
        bx: &OutputBox<T, N>,
        chosen: &Sides<M>,
        outcome: Result<Solved<T, N>, FallbackReason>,
        stats: PlanStats,
    ) -> Plan<T, N, M> {
        let sides = &chosen.side;
        let mut pass_from = [0u8; M];
        for (p, k) in pass_from.iter_mut().zip(&chosen.from) {
            *p = (*k).min(usize::from(u8::MAX)) as u8;
        }
        let ts = self.settings.ts;
        let (inputs, status, cost) = match outcome {
            Err(reason) => match self.continuation(f, scene.time_ns) {
                Some(u) => (u, PlanStatus::Continued(reason), T::zero()),
                None => (
                    fallback::minimal_risk(&self.settings, f),
                    PlanStatus::Fallback(reason),
                    T::zero(),
                ),
            },
            Ok(sol) => {
                let mut u = [Control::default(); N];
                for k in 0..N {
                    u[k] = Control {
                        a_s: sol.lon.x[k],
                        a_d: sol.lat.x[k],
                    };
                }
                (u, PlanStatus::Solved, sol.cost)
            }
        };
        let mut states = [EgoState::default(); N];
        let mut z = f.ego;
        for k in 0..N {
            z = z.step(inputs[k], ts);
            states[k] = EgoState {
                s: AxisState {
                    p: z.s.p + f.s0,
                    v: z.s.v,
                },
                d: z.d,
            };
        }
        let mut abs_box = *bx;
        for k in 0..N {
            abs_box.s_lo[k] += f.s0;
            abs_box.s_hi[k] += f.s0;
        }
        let mut side_list = heapless::Vec::new();
        let mut decision = Decision::Cruise;
        for (j, o) in scene.obstacles.iter().enumerate().take(M) {
            // Capacity M was checked by validation, so the push cannot fail.
            let _ = side_list.push((o.id, sides[j]));
            decision = match (decision, sides[j]) {
                (_, Side::Behind) | (Decision::Brake, _) => Decision::Brake,
                (_, Side::Left | Side::Right | Side::Ahead) => Decision::Steer,
                (d, Side::Clear | Side::Followed) => d,
            };
        }
        let mut speeds = heapless::Vec::new();
        for (o, a) in scene.obstacles.iter().zip(&f.shown) {
            // Capacity M was checked by validation, so the push cannot fail.
            let _ = speeds.push((o.id, o.s.v, *a));
        }
        let m = &mut self.memory;
        m.time = Some(scene.time_ns);
        m.applied_at = Some(scene.time_ns);
        for k in 0..N {
            m.plan_s[k] = states[k].s;
            m.plan_d[k] = states[k].d;
        }
        m.has_plan = true;
        m.last = inputs[0];
        m.sides = side_list.clone();
        m.speeds = speeds;
        match status {
            PlanStatus::Solved => {
                m.solved_inputs = inputs;
                m.solved_at = Some(scene.time_ns);
                m.continued = 0;
            }
            PlanStatus::Continued(_) => m.continued = m.continued.saturating_add(1),
            PlanStatus::Fallback(_) => m.solved_at = None,
        }
        Plan {
            time_ns: scene.time_ns,
            states,
            inputs,
            control: inputs[0],
            output_box: abs_box,
            decision,
            sides: side_list,
            pass_from,
            threat: f.threat,
            status,
            cost,
            stats,
            held: self.memory.held,
            forecast_refused: f.forecast_refused,
        }
    }
}

/// True when, at the first step the tube meets the longitudinal box (`meets`), the host's
/// footprint held at its present lateral position would overlap the obstacle's: it is in the
/// host's path, not beside it. O(N).
pub(crate) fn in_path<T: Real, const N: usize, const M: usize>(
    f: &Frame<'_, T, N, M>,
    tube: &Tube<T, N>,
    meets: &[bool; N],
) -> bool {
    meets.iter().position(|m| *m).is_some_and(|k| {
        f.ego.d.p > tube.d_lo[k] + tube.margin_d && f.ego.d.p < tube.d_hi[k] - tube.margin_d
    })
}

/// The deceleration that cancels the host's closing speed on `rel` (a vehicle ahead
/// overlapping it across the road, in the planning frame) while a gap is left: half the
/// margin a vehicle of the host's length gets, or half the gap there is now when that is
/// less. Closing a margin at the comfortable deceleration is what a careful driver does when
/// a lead brakes or a car cuts in close at about its speed; closing fast on a slower car, it
/// carried the host to within centimetres of its bumper (the decision map's 40 km/h car from
/// 14 m, on the bicycle: a pass then begun from 0.9 m touched it). O(1).
pub(crate) fn firm_braking<T: Real>(set: &Settings<T>, ego: &EgoState<T>, rel: &Obstacle<T>) -> T {
    let half = T::lit(0.5);
    let closing = (ego.s.v - rel.s.v).at_least(T::zero());
    let gap = rel.s.p - half * (rel.size.length + set.host.length);
    let keep = half * set.output_box.margin_length_factor * set.host.length;
    let room = (gap - keep).at_least(half * gap);
    if room > T::zero() {
        closing * closing / (T::lit(2.0) * room)
    } else {
        T::zero()
    }
}

/// True when rule 5 put an upper bound onto the margin-braking reach `r_lo` (a margin
/// gives) and the greedy rollout at `margin_braking`, which is at `r_lo`, meets every bound:
/// no upper bound below it (the hard set asks for no more), no lower bound above it. Then
/// the plan brakes no harder than `margin_braking`, and that floor leaves the QP feasible;
/// without it the QP traded a little harder braking now for a smoother release later
/// (-3.26 m/s^2 behind a lead stopping 3 m ahead in US-101). O(N).
fn margin_gives<T: Real, const N: usize>(lo: &[T; N], hi: &[T; N], r_lo: &[T; N]) -> bool {
    let meets = (0..N).all(|k| lo[k] <= r_lo[k] && hi[k] >= r_lo[k]);
    meets && (0..N).any(|k| hi[k] == r_lo[k])
}

fn count<T: Real, const N: usize>(stats: &mut PlanStats, sol: &Solution<T, N>) {
    stats.qps = stats.qps.saturating_add(1);
    stats.iterations = stats.iterations.saturating_add(sol.iterations);
    stats.max_iterations = stats.max_iterations.max(sol.iterations);
}

fn check(status: SolveStatus) -> Result<(), FallbackReason> {
    match status {
        SolveStatus::Solved => Ok(()),
        SolveStatus::Infeasible => Err(FallbackReason::Infeasible),
        SolveStatus::IterationLimit => Err(FallbackReason::IterationLimit),
        SolveStatus::InvalidInput => Err(FallbackReason::InvalidProblem),
    }
}
