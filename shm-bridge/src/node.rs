//! The planner node's logic, apart from iceoryx2: every sensor frame gets exactly one plan
//! frame, and so does every missed deadline.
//!
//! The checks run in this order, each answered with the safe stop when it fails: the
//! publisher (a new one restarts the sequence), the sequence (duplicates and reordering), the
//! frame layout, the clock (backwards, ahead), the core's validation of every field, then the
//! age. Only
//! a frame that passes them all reaches the planner. After any safe stop the planner's memory
//! is reset, keeping the stop's command as the control in force: the vehicle has done
//! something the previous plan did not say, so the next plan starts fresh from what is
//! applied (and says so with [`FLAG_FRESH`]).
//!
//! Nothing here allocates; the whole answer is written into the caller's (loaned) frame.

use crate::frame::{
    forecasts, scene, Answer, HealthFrame, PlanFrame, Refusal, SensorFrame, FLAG_DEGRADED,
    FLAG_FRESH, FLAG_LATE, FRAME_HORIZON, FRAME_OBSTACLES,
};
use rocmpc_core::input::validate;
use rocmpc_core::planner::{safe_stop, Decision, PlanStatus, Planner, Settings, SettingsError};
use rocmpc_core::{Control, EgoState, Forecast, Obstacle, Plan, Rocmpc};
use std::time::Instant;

/// The planner the node runs.
pub type NodePlanner = Rocmpc<f64, FRAME_HORIZON, FRAME_OBSTACLES>;

/// Timing contract of the node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeSettings {
    /// Perception's period, ns.
    pub period_ns: u64,
    /// A frame older than this when it arrives is stale, ns.
    pub max_age_ns: u64,
    /// Planning time over this is late, ns.
    pub budget_ns: u64,
    /// A timestamp this far ahead of the node's clock is refused, ns.
    pub clock_tolerance_ns: u64,
}

impl NodeSettings {
    /// The defaults for a period: stale after two periods, a budget of a tenth of a period,
    /// timestamps up to 1 ms ahead accepted.
    pub fn for_period(period_ns: u64) -> Self {
        NodeSettings {
            period_ns,
            max_age_ns: 2 * period_ns,
            budget_ns: period_ns / 10,
            clock_tolerance_ns: 1_000_000,
        }
    }

    /// The deadline between two frames: one and a half periods, so a lost perception is
    /// noticed within two periods of its last frame.
    pub fn deadline_ns(&self) -> u64 {
        self.period_ns + self.period_ns / 2
    }
}

/// The last [`Window::LEN`] values of a time, for its percentiles, and its extremes since
/// start. Fixed size: recording is O(1) on the planning path; the percentiles are taken
/// once a second for the health report.
#[derive(Debug, Clone)]
pub struct Window {
    values: [i32; Self::LEN],
    len: usize,
    next: usize,
    min: i32,
    max: i32,
}

impl Window {
    /// Values the percentiles are taken over.
    pub const LEN: usize = 1024;

    fn new() -> Self {
        Window {
            values: [0; Self::LEN],
            len: 0,
            next: 0,
            min: i32::MAX,
            max: i32::MIN,
        }
    }

    /// Record `ns`, saturated to the i32 range (2.1 s either way).
    fn record(&mut self, ns: i64) {
        let v = i32::try_from(ns).unwrap_or(if ns < 0 { i32::MIN } else { i32::MAX });
        self.values[self.next] = v;
        self.next = (self.next + 1) % Self::LEN;
        self.len = (self.len + 1).min(Self::LEN);
        self.min = self.min.min(v);
        self.max = self.max.max(v);
    }

    /// The `p`-quantile of the window (`p` in [0, 1]; 0 before any value), nearest rank.
    /// O(W log W) on a stack copy.
    pub fn percentile(&self, p: f64) -> i64 {
        let mut sorted = self.values;
        let used = &mut sorted[..self.len];
        used.sort_unstable();
        let rank = (p.clamp(0.0, 1.0) * self.len as f64).ceil() as usize;
        used.get(rank.max(1) - 1).map_or(0, |v| i64::from(*v))
    }

    /// Smallest since start (0 before any value).
    pub fn min(&self) -> i64 {
        if self.len == 0 {
            0
        } else {
            i64::from(self.min)
        }
    }

    /// Largest since start (0 before any value).
    pub fn max(&self) -> i64 {
        if self.len == 0 {
            0
        } else {
            i64::from(self.max)
        }
    }
}

/// The planner node's state: the planner, what it knows of the last frames, its counters.
#[derive(Debug, Clone)]
pub struct PlannerNode {
    planner: NodePlanner,
    settings: NodeSettings,
    health: HealthFrame,
    /// Planning time of each plan, ns.
    times: Window,
    /// Deadline slack of each frame: the deadline less the time since the frame before
    /// arrived, ns (negative: the deadline was missed before it came).
    slack: Window,
    source: Option<u128>,
    last_sequence: Option<u64>,
    last_timestamp: Option<u64>,
    last_arrival: Option<u64>,
    /// The last valid host state and the road's curvature, for the safe stop.
    known: Option<(EgoState<f64>, f64)>,
    /// The control of the last plan published: what the vehicle applies now.
    applied: Control<f64>,
    /// When it was published (the node's clock, ns).
    applied_at: Option<u64>,
    fresh: bool,
}

impl PlannerNode {
    /// A node planning with `planner_settings`.
    ///
    /// # Errors
    /// The core's [`SettingsError`] when the planner refuses its settings.
    pub fn new(
        planner_settings: Settings<f64>,
        settings: NodeSettings,
    ) -> Result<Self, SettingsError> {
        Ok(PlannerNode {
            planner: Rocmpc::new(planner_settings)?,
            settings,
            health: HealthFrame::default(),
            times: Window::new(),
            slack: Window::new(),
            source: None,
            last_sequence: None,
            last_timestamp: None,
            last_arrival: None,
            known: None,
            applied: Control::default(),
            applied_at: None,
            fresh: true,
        })
    }

    /// The node's timing contract.
    pub fn settings(&self) -> &NodeSettings {
        &self.settings
    }

    /// Answer one sensor frame from publisher `source`, taken at `now_ns`, into `out`.
    pub fn answer(&mut self, frame: &SensorFrame, source: u128, now_ns: u64, out: &mut PlanFrame) {
        let h = &mut self.health;
        h.received += 1;
        if let Some(t) = self.last_arrival {
            let since = now_ns.saturating_sub(t);
            if since < self.settings.period_ns / 4 {
                h.flood += 1;
            }
            let deadline = self.settings.deadline_ns();
            self.slack.record(if since <= deadline {
                (deadline - since) as i64
            } else {
                -(i64::try_from(since - deadline).unwrap_or(i64::MAX))
            });
        }
        self.last_arrival = Some(now_ns);
        if self.source != Some(source) {
            // A new perception process counts its frames from zero.
            self.source = Some(source);
            self.last_sequence = None;
            h.sources += 1;
        }
        out.sequence = frame.sequence;
        out.sensor_timestamp_ns = frame.timestamp_ns;
        out.received_ns = now_ns;
        match self.last_sequence {
            Some(last) if frame.sequence <= last => {
                h.out_of_order += 1;
                return self.safe_stop(Answer::Refused, Refusal::Sequence, out);
            }
            Some(last) => h.gaps += frame.sequence - last - 1,
            None => {}
        }
        self.last_sequence = Some(frame.sequence);

        let mut obstacles = [Obstacle::default(); FRAME_OBSTACLES];
        let sc = match scene(frame, &mut obstacles) {
            Ok(sc) => sc,
            Err(e) => {
                self.health.invalid += 1;
                return self.safe_stop(Answer::Refused, e.into(), out);
            }
        };
        if self.last_timestamp.is_some_and(|t| frame.timestamp_ns <= t) {
            self.health.clock_faults += 1;
            return self.safe_stop(Answer::Refused, Refusal::ClockBackwards, out);
        }
        if frame.timestamp_ns > now_ns.saturating_add(self.settings.clock_tolerance_ns) {
            self.health.clock_faults += 1;
            return self.safe_stop(Answer::Refused, Refusal::ClockAhead, out);
        }
        self.last_timestamp = Some(frame.timestamp_ns);
        if now_ns.saturating_sub(frame.timestamp_ns) > self.settings.max_age_ns {
            // Not planned, so checked here: a stale frame's host state is remembered for the
            // safe stop, so it must be a valid one. A frame that is planned is checked once,
            // inside `plan`.
            let set = self.planner.settings();
            if validate(&sc, &set.host, FRAME_OBSTACLES).is_err() {
                self.health.invalid += 1;
                return self.safe_stop(Answer::Refused, Refusal::Input, out);
            }
            self.health.stale += 1;
            self.remember(&sc.ego, sc.road.curvature);
            return self.safe_stop(Answer::Stale, Refusal::None, out);
        }

        let fresh = self.fresh;
        let started = Instant::now();
        let mut given = [Forecast::centre(0, &[], &[]); FRAME_OBSTACLES];
        let result = self
            .planner
            .plan_forecast(&sc, forecasts(frame, &mut given));
        let took = u32::try_from(started.elapsed().as_nanos()).unwrap_or(u32::MAX);
        self.times.record(i64::from(took));
        match result {
            Ok(plan) => {
                self.remember(&sc.ego, sc.road.curvature);
                write_plan(&plan, out);
                out.flags = if fresh { FLAG_FRESH } else { 0 };
                if plan.held.iter().chain(&plan.forecast_refused).any(|h| *h) {
                    out.flags |= FLAG_DEGRADED;
                }
                if u64::from(took) > self.settings.budget_ns {
                    self.health.late += 1;
                    out.flags |= FLAG_LATE;
                }
                out.planning_ns = took;
                self.applied = plan.control;
                self.applied_at = Some(now_ns);
                self.fresh = false;
                self.health.published += 1;
                if plan.status != PlanStatus::Solved {
                    // The core's own marked fallback: already a safe stop, from this frame.
                    self.health.safe_stops += 1;
                    // In force from this frame's time. The core made it, so it is in range;
                    // were it not, the planner would start from zero, which is safe too.
                    let _ = self.planner.reset_from(plan.control, sc.time_ns);
                    self.fresh = true;
                }
            }
            Err(_) => {
                self.health.invalid += 1;
                self.safe_stop(Answer::Refused, Refusal::Input, out);
            }
        }
    }

    /// True until the first frame arrives. Before it there is no stream whose deadline can
    /// be missed and no host state to stop from, so the node stays quiet.
    pub fn awaiting_first_frame(&self) -> bool {
        self.health.received == 0
    }

    /// Answer a missed deadline at `now_ns` into `out` (once per deadline period without a
    /// frame, after the first frame).
    pub fn deadline_missed(&mut self, now_ns: u64, out: &mut PlanFrame) {
        self.health.deadline_missed += 1;
        out.sequence = self.last_sequence.unwrap_or(0);
        out.sensor_timestamp_ns = self.last_timestamp.unwrap_or(0);
        out.received_ns = now_ns;
        self.safe_stop(Answer::DeadlineMissed, Refusal::None, out);
    }

    /// Count frames discarded unanswered at start-up ([`HealthFrame::skipped_at_start`]).
    pub fn skipped_at_start(&mut self, frames: u64) {
        self.health.skipped_at_start += frames;
    }

    /// Count dead iceoryx2 nodes whose resources were removed.
    pub fn cleaned(&mut self, nodes: u64) {
        self.health.cleaned_nodes += nodes;
    }

    /// The counters, stamped `now_ns`.
    pub fn health(&self, now_ns: u64) -> HealthFrame {
        let mut h = self.health;
        h.published_ns = now_ns;
        h.planning_p50_ns = self.times.percentile(0.5).unsigned_abs();
        h.planning_max_ns = self.times.max().unsigned_abs();
        h.slack_p50_ns = self.slack.percentile(0.5);
        h.slack_p01_ns = self.slack.percentile(0.01);
        h.slack_window_min_ns = self.slack.percentile(0.0);
        h.slack_min_ns = self.slack.min();
        h
    }

    fn remember(&mut self, ego: &EgoState<f64>, curvature: f64) {
        self.known = Some((*ego, curvature));
    }

    /// The safe stop from the last valid state, written into `out`; the planner starts fresh
    /// afterwards.
    fn safe_stop(&mut self, answer: Answer, reason: Refusal, out: &mut PlanFrame) {
        let set = *self.planner.settings();
        let (ego, curvature) = self.known.unwrap_or_default();
        let now = out.received_ns;
        let elapsed = self
            .applied_at
            .map_or(set.ts, |t| now.saturating_sub(t) as f64 * 1e-9);
        let inputs: [Control<f64>; FRAME_HORIZON] =
            safe_stop(&set, ego, self.applied, elapsed, curvature);
        let mut z = ego;
        for (row, u) in out.trajectory.iter_mut().zip(&inputs) {
            z = z.step(*u, set.ts);
            *row = [z.s.p, z.s.v, z.d.p, z.d.v];
        }
        out.a_s = inputs[0].a_s;
        out.a_d = inputs[0].a_d;
        out.answer = answer as u32;
        out.reason = reason as u32;
        out.flags = 0;
        out.decision = 2;
        out.qps = 0;
        out.iterations = 0;
        out.max_iterations = 0;
        out.planning_ns = 0;
        self.applied = inputs[0];
        self.applied_at = Some(now);
        // The host follows the stop from here on, not the plan.
        if let Some((e, _)) = self.known.as_mut() {
            *e = ego.step(inputs[0], set.ts.min(self.settings.period_ns as f64 * 1e-9));
        }
        // In force from `now` (the frames' clock): the next plan ramps from the stop within
        // the jerk of the time since, not of a whole step. The stop is the core's and `now`
        // is the node's monotonic clock, both in range; were they not, the planner would
        // start from zero, which is safe too.
        let _ = self.planner.reset_from(inputs[0], now);
        self.fresh = true;
        self.health.safe_stops += 1;
        self.health.published += 1;
    }
}

/// A core plan into a plan frame (the timing fields and flags are the caller's).
pub fn write_plan(plan: &Plan<f64, FRAME_HORIZON, FRAME_OBSTACLES>, out: &mut PlanFrame) {
    out.a_s = plan.control.a_s;
    out.a_d = plan.control.a_d;
    out.answer = match plan.status {
        PlanStatus::Solved => Answer::Solved,
        PlanStatus::Fallback(_) => Answer::Fallback,
        PlanStatus::Continued(_) => Answer::Continued,
    } as u32;
    out.reason = Refusal::None as u32;
    out.decision = decision_code(plan.decision);
    out.qps = u32::from(plan.stats.qps);
    out.iterations = u32::from(plan.stats.iterations);
    out.max_iterations = u32::from(plan.stats.max_iterations);
    for (row, z) in out.trajectory.iter_mut().zip(&plan.states) {
        *row = [z.s.p, z.s.v, z.d.p, z.d.v];
    }
}

/// The wire code of a decision.
pub fn decision_code(d: Decision) -> u32 {
    match d {
        Decision::Cruise => 0,
        Decision::Steer => 1,
        Decision::Brake => 2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{AxisFrame, ObstacleFrame, FRAME_HORIZON, FRAME_VERSION};

    const PERIOD: u64 = 25_000_000;
    const T0: u64 = 1_000_000_000_000;

    fn node() -> PlannerNode {
        PlannerNode::new(Settings::paper(), NodeSettings::for_period(PERIOD)).expect("settings")
    }

    /// Frame `k` of a host at 22 m/s behind a stationary van, stamped on time.
    fn frame(k: u64) -> SensorFrame {
        let t = k as f64 * PERIOD as f64 * 1e-9;
        let mut f = SensorFrame {
            version: FRAME_VERSION,
            obstacle_count: 1,
            sequence: k,
            timestamp_ns: T0 + k * PERIOD,
            ego_s: AxisFrame {
                p: 22.0 * t,
                v: 22.0,
            },
            ego_d: AxisFrame { p: 1.5, v: 0.0 },
            lanes: 2,
            target_lane: 0,
            lane_width: 3.0,
            curvature: 0.0,
            target_speed: 22.0,
            ..SensorFrame::default()
        };
        f.obstacles[0] = ObstacleFrame {
            id: 1,
            class: 3,
            length: 4.57,
            width: 1.84,
            s: AxisFrame { p: 120.0, v: 0.0 },
            d: AxisFrame { p: 1.5, v: 0.0 },
            forecast: Default::default(),
        };
        f
    }

    fn answer(n: &mut PlannerNode, f: &SensorFrame, now: u64) -> PlanFrame {
        let mut out = PlanFrame::default();
        n.answer(f, 7, now, &mut out);
        out
    }

    fn on_time(k: u64) -> u64 {
        T0 + k * PERIOD + 100_000
    }

    #[test]
    fn a_clean_stream_is_planned_frame_by_frame_and_only_the_first_plan_is_fresh() {
        let mut n = node();
        let mut reference = NodePlanner::new(Settings::paper()).expect("settings");
        for k in 0..20 {
            let f = frame(k);
            let p = answer(&mut n, &f, on_time(k));
            assert_eq!(Answer::from_code(p.answer), Some(Answer::Solved));
            assert_eq!(p.sequence, k);
            assert_eq!(p.flags & FLAG_FRESH != 0, k == 0);
            let mut buf = [Obstacle::default(); FRAME_OBSTACLES];
            let plan = reference
                .plan(&scene(&f, &mut buf).expect("valid"))
                .expect("plan");
            assert_eq!((p.a_s, p.a_d), (plan.control.a_s, plan.control.a_d));
            assert_eq!(p.trajectory[19][0], plan.states[19].s.p);
        }
        let h = n.health(0);
        assert_eq!(
            (h.received, h.published, h.gaps, h.safe_stops),
            (20, 20, 0, 0)
        );
        assert_eq!(h.sources, 1);
        assert!(h.planning_max_ns >= h.planning_p50_ns && h.planning_p50_ns > 0);
    }

    #[test]
    fn the_deadline_slack_of_the_stream_is_reported_late_frames_below_zero() {
        // A 25 ms stream against its 37.5 ms deadline leaves 12.5 ms; one frame 20 ms late
        // leaves -7.5 ms, and the window's 1st percentile and minimum show it.
        let mut n = node();
        for k in 0..100 {
            let late = if k == 50 { 20_000_000 } else { 0 };
            answer(&mut n, &frame(k), on_time(k) + late);
        }
        let h = n.health(0);
        assert_eq!(h.slack_p50_ns, 12_500_000);
        assert_eq!(h.slack_min_ns, -7_500_000);
        assert_eq!(h.slack_window_min_ns, -7_500_000);
        assert_eq!(h.slack_p01_ns, -7_500_000);
        // The frame after the late one came 5 ms after it: 32.5 ms of slack.
        assert!(h.slack_p01_ns < h.slack_p50_ns);
    }

    #[test]
    fn a_bad_obstacle_track_is_held_and_flagged_not_a_safe_stop() {
        // One perception track with a NaN: the node answered with a braking safe stop and
        // reset the side memory. Now the core plans around the track's last valid state and
        // the plan says so.
        let mut n = node();
        answer(&mut n, &frame(0), on_time(0));
        let mut f = frame(1);
        assert!(f.obstacle_count > 0, "the test frame has an obstacle");
        f.obstacles[0].s.v = f64::NAN;
        let p = answer(&mut n, &f, on_time(1));
        assert_eq!(Answer::from_code(p.answer), Some(Answer::Solved));
        assert_ne!(p.flags & FLAG_DEGRADED, 0);
        assert_eq!(p.flags & FLAG_FRESH, 0, "the planner's memory was kept");
        let h = n.health(0);
        assert_eq!((h.invalid, h.safe_stops), (0, 0));
    }

    #[test]
    fn a_frames_forecast_is_planned_with_and_a_bad_one_flagged_degraded() {
        // The van's forecast moves it into the next lane by 2 s: the node plans as the core
        // does with that forecast, not as with constant velocity.
        let mut f = frame(0);
        let fc = &mut f.obstacles[0].forecast;
        fc.given = 1;
        for k in 0..FRAME_HORIZON {
            let t = (k + 1) as f64 * Settings::<f64>::paper().ts;
            fc.s[k] = 40.0;
            fc.d[k] = 1.5 + 3.0 * (t / 2.0).min(1.0);
        }
        f.obstacles[0].s.p = 40.0;
        let p = answer(&mut node(), &f, on_time(0));
        assert_eq!(Answer::from_code(p.answer), Some(Answer::Solved));
        assert_eq!(p.flags & FLAG_DEGRADED, 0);
        let mut buf = [Obstacle::default(); FRAME_OBSTACLES];
        let sc = scene(&f, &mut buf).expect("valid");
        let mut given = [Forecast::centre(0, &[], &[]); FRAME_OBSTACLES];
        let with = NodePlanner::new(Settings::paper())
            .expect("settings")
            .plan_forecast(&sc, forecasts(&f, &mut given))
            .expect("plan");
        let without = NodePlanner::new(Settings::paper())
            .expect("settings")
            .plan(&sc)
            .expect("plan");
        assert_eq!((p.a_s, p.a_d), (with.control.a_s, with.control.a_d));
        assert_ne!(with.states, without.states, "the forecast changes the plan");
        // A NaN in it: planned at constant velocity, flagged, not a safe stop.
        f.obstacles[0].forecast.d[4] = f64::NAN;
        let p = answer(&mut node(), &f, on_time(0));
        assert_eq!(Answer::from_code(p.answer), Some(Answer::Solved));
        assert_ne!(p.flags & FLAG_DEGRADED, 0);
        assert_eq!((p.a_s, p.a_d), (without.control.a_s, without.control.a_d));
    }

    #[test]
    fn corrupted_frames_are_refused_by_cause_and_answered_with_the_safe_stop() {
        let mut n = node();
        answer(&mut n, &frame(0), on_time(0));
        type Spoil = fn(&mut SensorFrame);
        let cases: [(Spoil, Refusal); 4] = [
            (|f| f.version = 99, Refusal::Version),
            (|f| f.obstacle_count = 9, Refusal::ObstacleCount),
            (|f| f.lanes = 1000, Refusal::Lanes),
            (|f| f.ego_s.v = f64::NAN, Refusal::Input),
        ];
        let mut stop = PlanFrame::default();
        for (i, (spoil, why)) in cases.iter().enumerate() {
            let k = 1 + i as u64;
            let mut f = frame(k);
            spoil(&mut f);
            let p = answer(&mut n, &f, on_time(k));
            stop = p;
            assert_eq!(
                Answer::from_code(p.answer),
                Some(Answer::Refused),
                "{why:?}"
            );
            assert_eq!(Refusal::from_code(p.reason), Some(*why));
            assert_eq!(p.sequence, k);
            assert!(p.a_s <= 0.0 && p.a_s.is_finite() && p.a_d.is_finite());
            assert!(p.trajectory.iter().flatten().all(|x| x.is_finite()));
        }
        // The stream goes on: the next good frame is planned, fresh, ramping from the last
        // stop within the jerk of the time between that stop and this frame.
        let p = answer(&mut n, &frame(5), on_time(5));
        assert_eq!(Answer::from_code(p.answer), Some(Answer::Solved));
        assert_ne!(p.flags & FLAG_FRESH, 0);
        let set = Settings::<f64>::paper();
        let since = (frame(5).timestamp_ns - on_time(4)) as f64 * 1e-9;
        let (ds, dd) = ((p.a_s - stop.a_s).abs(), (p.a_d - stop.a_d).abs());
        assert!(
            ds <= set.longitudinal_limits.jerk * since + 1e-9,
            "a_s jumped {ds}"
        );
        assert!(
            dd <= set.lateral_limits.jerk * since + 1e-9,
            "a_d jumped {dd}"
        );
        let h = n.health(0);
        assert_eq!(
            (h.received, h.published, h.invalid, h.safe_stops),
            (6, 6, 4, 4)
        );
    }

    #[test]
    fn gaps_duplicates_clocks_and_age_are_each_counted() {
        let mut n = node();
        answer(&mut n, &frame(0), on_time(0));
        // Frames 1 and 2 lost.
        assert_eq!(
            answer(&mut n, &frame(3), on_time(3)).answer,
            Answer::Solved as u32
        );
        // The same frame again, and an older one.
        let dup = answer(&mut n, &frame(3), on_time(3) + 10);
        assert_eq!(dup.reason, Refusal::Sequence as u32);
        assert_eq!(
            answer(&mut n, &frame(2), on_time(3) + 20).reason,
            Refusal::Sequence as u32
        );
        // A clock that went backwards, then one that runs ahead.
        let mut f = frame(4);
        f.timestamp_ns = frame(2).timestamp_ns;
        assert_eq!(
            answer(&mut n, &f, on_time(4)).reason,
            Refusal::ClockBackwards as u32
        );
        let mut f = frame(5);
        f.timestamp_ns = on_time(5) + 10_000_000;
        assert_eq!(
            answer(&mut n, &f, on_time(5)).reason,
            Refusal::ClockAhead as u32
        );
        // A frame three periods old when it arrives.
        let p = answer(&mut n, &frame(6), on_time(6) + 3 * PERIOD);
        assert_eq!(p.answer, Answer::Stale as u32);
        let h = n.health(0);
        assert_eq!(h.gaps, 2);
        assert_eq!(h.out_of_order, 2);
        assert_eq!(h.clock_faults, 2);
        assert_eq!(h.stale, 1);
        assert_eq!(h.received, h.published);
    }

    #[test]
    fn a_new_publisher_restarts_the_sequence_and_a_flood_is_counted_but_answered() {
        let mut n = node();
        for k in 0..5 {
            answer(&mut n, &frame(k), on_time(k));
        }
        // A restarted perception counts from 0 again, with a later clock.
        let mut f = frame(0);
        f.timestamp_ns = frame(10).timestamp_ns;
        let mut out = PlanFrame::default();
        n.answer(&f, 8, on_time(10), &mut out);
        assert_eq!(out.answer, Answer::Solved as u32);
        // Forty frames within one period.
        for k in 1..=40 {
            let mut f = frame(k);
            f.timestamp_ns = frame(10).timestamp_ns + k * 10_000;
            n.answer(&f, 8, on_time(10) + k * 10_000, &mut out);
            assert_eq!(out.answer, Answer::Solved as u32, "flood frame {k}");
        }
        let h = n.health(0);
        assert_eq!((h.sources, h.gaps, h.out_of_order), (2, 0, 0));
        assert_eq!(h.flood, 40);
        assert_eq!(h.received, 46);
        assert_eq!(h.published, 46);
    }

    #[test]
    fn a_missed_deadline_gets_the_safe_stop_from_the_last_state_and_the_ramp_continues() {
        let mut n = node();
        assert!(n.awaiting_first_frame());
        for k in 0..4 {
            answer(&mut n, &frame(k), on_time(k));
        }
        let mut first = PlanFrame::default();
        n.deadline_missed(on_time(5), &mut first);
        assert_eq!(first.answer, Answer::DeadlineMissed as u32);
        assert_eq!(first.sequence, 3);
        let jerk = Settings::<f64>::paper().longitudinal_limits.jerk * 0.25;
        assert!(
            first.a_s < 0.0 && first.a_s >= -jerk - 1e-9,
            "first stop {}",
            first.a_s
        );
        let mut second = PlanFrame::default();
        n.deadline_missed(on_time(7), &mut second);
        assert!(
            second.a_s < first.a_s,
            "the braking ramp continues: {} then {}",
            first.a_s,
            second.a_s
        );
        assert!(second.trajectory[0][1] < first.trajectory[0][1]);
        // Stop for a while, then frames again: the fresh plan ramps from the stop's command.
        let mut stop = second;
        for k in 0..8 {
            n.deadline_missed(on_time(9 + 2 * k), &mut stop);
        }
        let p = answer(&mut n, &frame(30), on_time(30));
        assert_eq!(p.answer, Answer::Solved as u32);
        assert_ne!(p.flags & FLAG_FRESH, 0);
        assert!(
            (p.a_s - stop.a_s).abs() <= jerk + 1e-9,
            "a jump from the stop's {} to {}",
            stop.a_s,
            p.a_s
        );
        // Late plans are marked (a budget of 1 ns cannot be met).
        let mut tight = NodeSettings::for_period(PERIOD);
        tight.budget_ns = 1;
        let mut n = PlannerNode::new(Settings::paper(), tight).expect("settings");
        let p = answer(&mut n, &frame(0), on_time(0));
        assert_eq!(p.answer, Answer::Solved as u32);
        assert_ne!(p.flags & FLAG_LATE, 0);
        assert_eq!(n.health(0).late, 1);
    }
}
