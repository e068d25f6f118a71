//! The road frame of a recorded scenario: a reference line along the lanelet network, and
//! every recorded vehicle projected into it as the planner's `(s, d)` (`model.rs`: `d = 0` on
//! the right edge, positive to the left).
//!
//! # How the road is found
//! - The reference line is the *left* bound of the leftmost same-direction lanelet, followed
//!   through its successors (at a fork, the successor that is itself leftmost). On a
//!   right-hand-traffic highway the median lane runs through; slip roads, exits and auxiliary
//!   lanes appear and end on the right.
//! - The road is the *through lanes*: as many lanes, counted from the left, as every lanelet
//!   of the chain has beside it. Lanes that appear or end on the right (an on-ramp, an exit,
//!   an auxiliary lane) are outside the road (`d < 0`); vehicles on them stay obstacles.
//! - The line is resampled every metre. OpenStreetMap lanelets carry metre-scale kinks, so
//!   the heading is the chord's direction over +-15 m and the curvature the heading's change
//!   over +-20 m (positions are not averaged, which would pull the line inside a curve).
//!   `curvature_at` gives the profile along `s`.
//! - Lane width is the mean width of the through lanes. NGSIM tracks sit up to about a metre
//!   off the OpenStreetMap lanelets (SOURCES.md), so the lateral offset and the lane width
//!   are then registered against the recorded tracks: the pair that brings the vehicles
//!   closest to lane centres (a robust least-squares grid search, +-1.2 m and +-0.4 m).

use crate::commonroad::{CommonRoad, Lanelet, Point};
use std::collections::{HashMap, HashSet};

/// Spacing of the resampled reference line, m.
const SPACING: f64 = 1.0;
/// Half window of the position smoothing, m.
const SMOOTH: f64 = 15.0;
/// Half window of the curvature estimate, m.
const CURVATURE_WINDOW: f64 = 20.0;

/// A road that cannot be built from a file.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// No lanelet chain runs in the traffic's direction.
    #[error("{scenario}: no chain of same-direction lanelets found ({why})")]
    NoChain {
        /// The scenario.
        scenario: String,
        /// What was missing.
        why: String,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct RefPoint {
    s: f64,
    x: f64,
    y: f64,
    heading: f64,
    curvature: f64,
}

/// The reference line and the lanes of a recorded road.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadFrame {
    line: Vec<RefPoint>,
    /// Through lanes.
    pub lanes: u8,
    /// Lane width, m (registered).
    pub lane_width: f64,
    /// Width of the through lanes from the lanelets, m (before registration).
    pub mapped_width: f64,
    /// Lateral shift added to every projection by the registration, m.
    pub shift: f64,
    /// R.m.s. distance of the recorded vehicles to their nearest lane centre after
    /// registration, m.
    pub registration_rms: f64,
}

/// Arc-length resampling of a polyline.
fn resample(points: &[Point], spacing: f64) -> Vec<Point> {
    let mut out = vec![points[0]];
    let mut carry = 0.0;
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let mut at = spacing - carry;
        while at <= len {
            let t = at / len;
            out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
            at += spacing;
        }
        carry = len - (at - spacing);
    }
    if let (Some(last), Some(end)) = (out.last().copied(), points.last().copied()) {
        if (end.0 - last.0).hypot(end.1 - last.1) > 0.25 * spacing {
            out.push(end);
        }
    }
    out
}

impl RoadFrame {
    /// Build the frame of a scenario and register it against its recorded vehicles.
    ///
    /// # Errors
    /// [`FrameError::NoChain`] when no lanelet chain of at least 10 m runs in the direction
    /// of the recorded traffic.
    pub fn new(cr: &CommonRoad) -> Result<Self, FrameError> {
        let no_chain = |why: &str| FrameError::NoChain {
            scenario: cr.name.clone(),
            why: why.to_owned(),
        };
        let by_id: ById<'_> = cr.lanelets.iter().map(|l| (l.id, l)).collect();
        let length = |c: &[&Lanelet]| -> f64 { c.iter().map(|l| polyline_length(&l.left)).sum() };
        // The traffic's direction: the mean of the recorded headings as a unit vector.
        let (hx, hy) = cr
            .obstacles
            .iter()
            .flat_map(|o| o.states.iter())
            .fold((0.0, 0.0), |(x, y), s| {
                (x + s.orientation.cos(), y + s.orientation.sin())
            });
        let along_traffic = |c: &[&Lanelet]| -> bool {
            let (a, b) = (
                c[0].left[0],
                c[c.len() - 1].left[c[c.len() - 1].left.len() - 1],
            );
            (hx == 0.0 && hy == 0.0) || (b.0 - a.0) * hx + (b.1 - a.1) * hy > 0.0
        };
        let starts = cr.lanelets.iter().filter(|l| {
            l.left_same.is_none() && !l.predecessors.iter().any(|p| by_id.contains_key(p))
        });
        // The chain with the most lane-metres beside it: the main carriageway, not a slip
        // road of similar length.
        let lane_metres = |c: &[&Lanelet]| -> f64 {
            c.iter()
                .map(|l| polyline_length(&l.left) * lanes_beside(&by_id, l).len() as f64)
                .sum()
        };
        let best = starts
            .map(|l| chain(&by_id, l))
            .filter(|c| along_traffic(c))
            .max_by(|a, b| lane_metres(a).total_cmp(&lane_metres(b)))
            .ok_or_else(|| {
                no_chain("no leftmost lanelet without predecessor runs with the traffic")
            })?;
        if length(&best) < 10.0 {
            return Err(no_chain("the longest chain is shorter than 10 m"));
        }
        // Through lanes: the fewest lanes beside any lanelet of the chain, and the lanelet
        // whose right bound is the road's right edge there.
        let lanes = best
            .iter()
            .map(|l| lanes_beside(&by_id, l).len())
            .min()
            .unwrap_or(1)
            .max(1);

        let mut raw: Vec<Point> = Vec::new();
        for l in &best {
            for &p in &l.left {
                let dup = raw
                    .last()
                    .is_some_and(|q| (q.0 - p.0).hypot(q.1 - p.1) < 0.05);
                if !dup {
                    raw.push(p);
                }
            }
        }
        let line = smooth_line(&resample(&raw, SPACING));
        let mut frame = RoadFrame {
            line,
            lanes: lanes as u8,
            lane_width: 3.5,
            mapped_width: 0.0,
            shift: 0.0,
            registration_rms: 0.0,
        };
        // Road width: distance from the reference line to the right bound of the last
        // through lane, over the chain.
        let mut widths = Vec::new();
        for l in &best {
            if let Some(edge) = lanes_beside(&by_id, l).get(lanes - 1) {
                for &(x, y) in &edge.right {
                    widths.push(-frame.project_raw(x, y).1);
                }
            }
        }
        let width = if widths.is_empty() {
            3.5 * lanes as f64
        } else {
            widths.iter().sum::<f64>() / widths.len() as f64
        };
        frame.mapped_width = width;
        frame.lane_width = width / lanes as f64;
        frame.register(cr);
        Ok(frame)
    }

    /// Width of the road between its edges, m.
    pub fn width(&self) -> f64 {
        f64::from(self.lanes) * self.lane_width
    }

    /// Length of the reference line, m.
    pub fn length(&self) -> f64 {
        self.line.last().map_or(0.0, |p| p.s)
    }

    /// Curvature of the reference line at `s`, 1/m, positive turning left (held constant
    /// beyond the ends).
    pub fn curvature_at(&self, s: f64) -> f64 {
        self.sample(s).curvature
    }

    /// Heading of the reference line at `s`, rad.
    pub fn heading_at(&self, s: f64) -> f64 {
        self.sample(s).heading
    }

    /// Mean curvature over the whole line, 1/m.
    pub fn mean_curvature(&self) -> f64 {
        let n = self.line.len().max(1) as f64;
        self.line.iter().map(|p| p.curvature).sum::<f64>() / n
    }

    /// Largest |curvature| of the profile, 1/m.
    pub fn max_abs_curvature(&self) -> f64 {
        self.line
            .iter()
            .map(|p| p.curvature.abs())
            .fold(0.0, f64::max)
    }

    fn sample(&self, s: f64) -> RefPoint {
        let i = self.line.partition_point(|p| p.s <= s);
        self.line[i.saturating_sub(1).min(self.line.len() - 1)]
    }

    /// Road-frame `(s, d)` of a Cartesian point.
    pub fn project(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, n) = self.project_raw(x, y);
        (s, self.width() + n + self.shift)
    }

    /// Road-frame velocities `(v_s, v_d)` of a vehicle at `(x, y)` moving at `speed` along
    /// `heading`: the speed split along and across the line; `v_s` is the rate of the
    /// reference line's arc length (the point's offset scales it on a curve).
    pub fn velocity(&self, x: f64, y: f64, heading: f64, speed: f64) -> (f64, f64) {
        let (s, n) = self.project_raw(x, y);
        let p = self.sample(s);
        let rel = heading - p.heading;
        let scale = (1.0 - p.curvature * n).max(0.1);
        (speed * rel.cos() / scale, speed * rel.sin())
    }

    /// Arc length and signed offset (left positive) from the reference line; beyond its
    /// ends the end segments are extended. O(points).
    fn project_raw(&self, x: f64, y: f64) -> (f64, f64) {
        let mut best = (f64::INFINITY, 0.0, 0.0);
        let last = self.line.len().saturating_sub(2);
        for (i, w) in self.line.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let (ex, ey) = (b.x - a.x, b.y - a.y);
            let len2 = ex * ex + ey * ey;
            if len2 <= 0.0 {
                continue;
            }
            let mut t = ((x - a.x) * ex + (y - a.y) * ey) / len2;
            let lo = if i == 0 { f64::NEG_INFINITY } else { 0.0 };
            let hi = if i == last { f64::INFINITY } else { 1.0 };
            t = t.clamp(lo, hi);
            let (px, py) = (a.x + t * ex, a.y + t * ey);
            let dist2 = (x - px).powi(2) + (y - py).powi(2);
            if dist2 < best.0 {
                let len = len2.sqrt();
                let side = (ex * (y - a.y) - ey * (x - a.x)) / len;
                best = (dist2, a.s + t * len, side);
            }
        }
        (best.1, best.2)
    }

    /// The lateral shift and lane width that bring the recorded vehicles closest to lane
    /// centres. Each sample's squared distance is capped at 1 m^2, so a vehicle changing
    /// lanes does not pull the fit.
    fn register(&mut self, cr: &CommonRoad) {
        let raw: Vec<f64> = cr
            .obstacles
            .iter()
            .flat_map(|o| o.states.iter())
            .map(|s| self.width() + self.project_raw(s.x, s.y).1)
            .filter(|q| *q > -1.0 && *q < self.width() + 1.0)
            .collect();
        if raw.is_empty() {
            return;
        }
        let w0 = self.lane_width;
        let lanes = f64::from(self.lanes);
        let cost = |shift: f64, w: f64| -> f64 {
            raw.iter()
                .map(|q| {
                    let d = q + shift;
                    let k = (d / w - 0.5).round().clamp(0.0, lanes - 1.0);
                    (d - (k + 0.5) * w).powi(2).min(1.0)
                })
                .sum()
        };
        let mut best = (cost(0.0, w0), 0.0, w0);
        for i in -60..=60 {
            for j in -20..=20 {
                let (shift, w) = (0.02 * f64::from(i), w0 + 0.02 * f64::from(j));
                let c = cost(shift, w);
                if c < best.0 - 1e-9 {
                    best = (c, shift, w);
                }
            }
        }
        self.shift = best.1;
        self.lane_width = best.2;
        // The shift was fitted with the old width: re-express it so the right edge stays.
        let moved = (best.2 - w0) * lanes;
        self.shift -= moved;
        self.registration_rms = (best.0 / raw.len() as f64).sqrt();
    }
}

type ById<'a> = HashMap<u64, &'a Lanelet>;

/// `start` and its successors, at a fork the leftmost one; each lanelet once.
fn chain<'a>(by_id: &ById<'a>, start: &'a Lanelet) -> Vec<&'a Lanelet> {
    let mut out = vec![start];
    let mut seen = HashSet::from([start.id]);
    let mut at = start;
    while let Some(next) = at
        .successors
        .iter()
        .filter_map(|id| by_id.get(id).copied())
        .filter(|l| !seen.contains(&l.id))
        .max_by_key(|l| l.left_same.is_none())
    {
        seen.insert(next.id);
        out.push(next);
        at = next;
    }
    out
}

/// `l` and the same-direction lanelets to its right, left to right (at most 8).
fn lanes_beside<'a>(by_id: &ById<'a>, l: &'a Lanelet) -> Vec<&'a Lanelet> {
    let mut out = vec![];
    let mut at = Some(l);
    let mut seen = HashSet::new();
    while let Some(x) = at {
        if !seen.insert(x.id) || out.len() >= 8 {
            break;
        }
        out.push(x);
        at = x.right_same.and_then(|id| by_id.get(&id).copied());
    }
    out
}

fn polyline_length(p: &[Point]) -> f64 {
    p.windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

/// Heading and curvature profiles of a resampled line. The points stay where the map puts
/// them (a moving average would pull the line inside every curve, by `L^2 / 6R`: 19 cm on a
/// 200 m radius); the heading is the direction of the chord over +-15 m, which on an arc is
/// exactly the tangent at its middle, and the curvature the heading's change over +-20 m.
fn smooth_line(points: &[Point]) -> Vec<RefPoint> {
    let n = points.len();
    let half = (SMOOTH / SPACING) as usize;
    let mut s = 0.0;
    let mut line: Vec<RefPoint> = Vec::with_capacity(n);
    for i in 0..n {
        if i > 0 {
            let (a, b) = (points[i - 1], points[i]);
            s += (b.0 - a.0).hypot(b.1 - a.1);
        }
        // A symmetric chord, shrunk near the ends.
        let h = half.min(i).min(n - 1 - i).max(1);
        let (a, b) = (points[i.saturating_sub(h)], points[(i + h).min(n - 1)]);
        line.push(RefPoint {
            s,
            x: points[i].0,
            y: points[i].1,
            heading: (b.1 - a.1).atan2(b.0 - a.0),
            curvature: 0.0,
        });
    }
    let win = (CURVATURE_WINDOW / SPACING) as usize;
    let headings: Vec<f64> = line.iter().map(|p| p.heading).collect();
    for i in 0..n {
        let (a, b) = (i.saturating_sub(win), (i + win).min(n - 1));
        let ds = line[b].s - line[a].s;
        if ds > 0.0 {
            let dh = (headings[b] - headings[a] + std::f64::consts::PI)
                .rem_euclid(2.0 * std::f64::consts::PI)
                - std::f64::consts::PI;
            line[i].curvature = dh / ds;
        }
    }
    line
}
