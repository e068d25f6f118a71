//! The plants the planners drive: the planner's own linear model (the paper's MATLAB set-up)
//! and a dynamic bicycle model with tyre forces and a quarter-car vertical model over a road
//! profile (the role CarSim played in the paper).

use crate::geometry::ReferenceLine;
use rocmpc_core::{AxisState, Control, EgoState};

/// Which plant.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum PlantKind {
    /// The planner's double integrator in the road frame.
    Linear,
    /// Dynamic bicycle model with Pacejka tyres, tracking the plan, plus a vertical model.
    Bicycle,
}

/// As a reader writes it: "linear", "bicycle" (a caption adds "plant").
impl std::fmt::Display for PlantKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PlantKind::Linear => "linear",
            PlantKind::Bicycle => "bicycle",
        })
    }
}

/// What the plant shows the world after a step.
#[derive(Clone, Copy, Debug, Default)]
pub struct PlantOutput {
    /// Road-frame state (what perception reports to the planner).
    pub ego: EgoState<f64>,
    /// Cartesian position of the centre.
    pub x: f64,
    /// Cartesian position of the centre.
    pub y: f64,
    /// Cartesian heading, rad.
    pub heading: f64,
    /// Accelerations the passenger feels, body frame, m/s^2 (centripetal included).
    pub ax: f64,
    /// Lateral.
    pub ay: f64,
    /// Vertical, at [`VERTICAL_SUBSTEPS`] instants evenly through the step, the last at its
    /// end.
    pub az: [f64; VERTICAL_SUBSTEPS],
    /// Front wheel steering angle, rad (bicycle only).
    pub steer: f64,
}

/// The plan the plant tracks: its start state and inputs.
#[derive(Clone, Copy, Debug)]
pub struct Reference<'a> {
    /// State the plan starts from.
    pub start: EgoState<f64>,
    /// Inputs per planning step.
    pub inputs: &'a [Control<f64>],
    /// Planning step, s.
    pub ts: f64,
}

impl Reference<'_> {
    /// Planned state and input `tau` seconds after the plan's start (exact rollout of the
    /// double integrator).
    pub fn at(&self, tau: f64) -> (EgoState<f64>, Control<f64>) {
        let mut z = self.start;
        let mut left = tau.max(0.0);
        for u in self.inputs {
            if left <= self.ts {
                return (z.step(*u, left), *u);
            }
            z = z.step(*u, self.ts);
            left -= self.ts;
        }
        let u = Control::default();
        (z.step(u, left), u)
    }
}

/// Linear plant: the planner's model, exactly.
#[derive(Clone, Debug)]
pub struct Linear {
    ego: EgoState<f64>,
    frame: ReferenceLine,
    last: Control<f64>,
}

impl Linear {
    /// Start at `ego`.
    pub fn new(ego: EgoState<f64>, frame: ReferenceLine) -> Self {
        Linear {
            ego,
            frame,
            last: Control::default(),
        }
    }

    /// Apply `u` for `dt`.
    pub fn step(&mut self, u: Control<f64>, dt: f64) {
        self.ego = self.ego.step(u, dt);
        self.last = u;
    }

    /// Current output.
    pub fn output(&self) -> PlantOutput {
        let e = self.ego;
        let (x, y) = self.frame.to_xy(e.s.p, e.d.p);
        // The point mass has no heading of its own: that of its velocity, which at a crawl
        // (below 1 m/s) is taken as if at 1 m/s, so a lateral creep does not spin the
        // footprint across the lane.
        let rel = e.d.v.atan2(e.s.v.max(1.0));
        PlantOutput {
            ego: e,
            x,
            y,
            heading: self.frame.heading(e.s.p) + rel,
            ax: self.last.a_s,
            ay: self.last.a_d + self.frame.curvature(e.s.p) * e.s.v * e.s.v,
            az: [0.0; VERTICAL_SUBSTEPS],
            steer: 0.0,
        }
    }
}

/// Vehicle parameters of the bicycle plant (a mid-size passenger car).
#[derive(Clone, Copy, Debug)]
pub struct VehicleParams {
    /// Mass, kg.
    pub m: f64,
    /// Yaw inertia, kg m^2.
    pub iz: f64,
    /// Centre of gravity to front axle, m.
    pub lf: f64,
    /// Centre of gravity to rear axle, m.
    pub lr: f64,
    /// Cornering stiffness per axle, N/rad.
    pub c_alpha: f64,
    /// Friction coefficient.
    pub mu: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams {
            m: 1500.0,
            iz: 2500.0,
            lf: 1.2,
            lr: 1.4,
            c_alpha: 90_000.0,
            mu: 1.0,
        }
    }
}

const G: f64 = 9.81;

/// Quarter-car parameters.
const MS: f64 = 375.0;
const MU: f64 = 40.0;
const KS: f64 = 20_000.0;
const CS: f64 = 1_500.0;
const KT: f64 = 180_000.0;

/// Steps of the vertical model (profile, quarter car) per plant step. The planar motion
/// needs 400 Hz; the vertical chain is judged by W_k up to 80 Hz, which the bilinear filter
/// matches at 400 Hz only to -8.8 % there and at 1600 Hz to 0.3 % (`comfort`'s table test),
/// and the wheel's response to the profile's shortest waves (200 Hz at 40 m/s) needs more
/// than the 400 Hz rate's 200 Hz Nyquist limit.
pub const VERTICAL_SUBSTEPS: usize = 4;

/// Shortest road wave, cycles per metre: 0.2 m, about a passenger car tyre's contact length.
/// A tyre envelopes waves shorter than its contact patch (it rolls over them, averaging the
/// profile along it), so they do not reach the wheel; the profile ran to 10 cycles per metre,
/// 278-361 Hz at 100-130 km/h, above what even the vertical model's rate can hold.
const SHORTEST_WAVE_PER_M: f64 = 5.0;

/// A deterministic road profile: sinusoids with an ISO 8608-like spectrum (`G(n) ~ n^-2`),
/// scaled to the given r.m.s. height.
#[derive(Clone, Debug)]
struct Profile {
    waves: Vec<(f64, f64, f64)>,
}

impl Profile {
    fn new(rms: f64, seed: u64) -> Self {
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let count = 60;
        let (n0, n1) = (0.05f64, SHORTEST_WAVE_PER_M);
        let mut waves = Vec::with_capacity(count);
        let mut power = 0.0;
        for i in 0..count {
            let n = n0 * (n1 / n0).powf(i as f64 / (count - 1) as f64);
            let dn = n * ((n1 / n0).ln() / (count - 1) as f64);
            let amp = (2.0 * dn / (n * n)).sqrt();
            power += amp * amp / 2.0;
            waves.push((
                amp,
                2.0 * std::f64::consts::PI * n,
                2.0 * std::f64::consts::PI * rnd(),
            ));
        }
        let scale = if power > 0.0 { rms / power.sqrt() } else { 0.0 };
        for w in &mut waves {
            w.0 *= scale;
        }
        Profile { waves }
    }

    fn height(&self, s: f64) -> f64 {
        self.waves
            .iter()
            .map(|(a, k, ph)| a * (k * s + ph).sin())
            .sum()
    }

    /// The quarter car's state (zs, vzs, zu, vzu) at `s = 0` in the steady state of driving
    /// over this profile at constant speed `v`: each wave is a sinusoid of angular frequency
    /// `k v` at the wheel, and the linear quarter car's response to it is its frequency
    /// response times the wave. O(waves).
    fn steady_quarter_car(&self, v: f64) -> [f64; 4] {
        type C = (f64, f64);
        let mul = |a: C, b: C| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
        let div = |a: C, b: C| {
            let d = b.0 * b.0 + b.1 * b.1;
            ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
        };
        let mut z = [0.0; 4];
        for &(a, k, ph) in &self.waves {
            let w = k * v;
            // Zs = A Zu with A = (CS s + KS) / (MS s^2 + CS s + KS); Zu = KT Zr / (MU s^2
            // + CS s + KS + KT - (CS s + KS) A), at s = j w.
            let link: C = (KS, CS * w);
            let body: C = (KS - MS * w * w, CS * w);
            let ratio = div(link, body);
            let wheel_den = (
                KS + KT - MU * w * w - mul(link, ratio).0,
                CS * w - mul(link, ratio).1,
            );
            let hu = div((KT, 0.0), wheel_den);
            let hs = mul(ratio, hu);
            // The wave a sin(w t + ph) is Im(a e^{j(w t + ph)}): at t = 0 a state is
            // Im(H a e^{j ph}), its speed Im(j w H a e^{j ph}).
            let e = (a * ph.cos(), a * ph.sin());
            let (us, uu) = (mul(hs, e), mul(hu, e));
            z[0] += us.1;
            z[1] += w * us.0;
            z[2] += uu.1;
            z[3] += w * uu.0;
        }
        z
    }
}

/// One RK4 step of the quarter car (zs, vzs, zu, vzu) over road height `zr`: the new state
/// and the sprung mass's vertical acceleration.
fn quarter_car_step(z0: [f64; 4], zr: f64, dt: f64) -> ([f64; 4], f64) {
    let f = |z: &[f64; 4]| {
        let fs = KS * (z[0] - z[2]) + CS * (z[1] - z[3]);
        [z[1], -fs / MS, z[3], (fs - KT * (z[2] - zr)) / MU]
    };
    let add4 = |a: &[f64; 4], b: &[f64; 4], h: f64| {
        [
            a[0] + h * b[0],
            a[1] + h * b[1],
            a[2] + h * b[2],
            a[3] + h * b[3],
        ]
    };
    let q1 = f(&z0);
    let q2 = f(&add4(&z0, &q1, dt / 2.0));
    let q3 = f(&add4(&z0, &q2, dt / 2.0));
    let q4 = f(&add4(&z0, &q3, dt));
    let mut z = z0;
    for i in 0..4 {
        z[i] = z0[i] + dt / 6.0 * (q1[i] + 2.0 * q2[i] + 2.0 * q3[i] + q4[i]);
    }
    let az = f(&z)[1];
    (z, az)
}

/// Dynamic bicycle plant with a tracking controller.
#[derive(Clone, Debug)]
pub struct Bicycle {
    p: VehicleParams,
    frame: ReferenceLine,
    /// X, Y, psi, vx, vy, r.
    x: [f64; 6],
    /// zs, vzs, zu, vzu.
    z: [f64; 4],
    profile: Profile,
    travelled: f64,
    steer: f64,
    last_acc: (f64, f64, [f64; VERTICAL_SUBSTEPS]),
}

impl Bicycle {
    /// Start at `ego` (road frame) on `frame`, over a profile of r.m.s. height `roughness`.
    pub fn new(ego: EgoState<f64>, frame: ReferenceLine, roughness: f64) -> Self {
        let (x, y) = frame.to_xy(ego.s.p, ego.d.p);
        let psi = frame.heading(ego.s.p) + ego.d.v.atan2(ego.s.v.max(1e-6));
        let v = (ego.s.v * ego.s.v + ego.d.v * ego.d.v).sqrt();
        let yaw_rate = v * frame.curvature(ego.s.p);
        let profile = Profile::new(roughness, 7);
        // The suspension starts in the steady state of the road at this speed, not at rest
        // above it: it started compressed by the profile's height there, and a_z opened
        // with a spike of 0.887 m/s^2 at t = 0.025 s.
        let z = profile.steady_quarter_car(v);
        Bicycle {
            p: VehicleParams::default(),
            frame,
            x: [x, y, psi, v, 0.0, yaw_rate],
            z,
            profile,
            travelled: 0.0,
            steer: 0.0,
            last_acc: (0.0, 0.0, [0.0; VERTICAL_SUBSTEPS]),
        }
    }

    fn tyre(&self, alpha: f64, fz: f64) -> f64 {
        // Pacejka's simplified magic formula, stiffness c_alpha at zero slip.
        let c = 1.3;
        let d = self.p.mu * fz;
        let b = self.p.c_alpha / (c * d);
        d * (c * (b * alpha).atan()).sin()
    }

    /// Body-frame derivatives and felt accelerations for steer `delta` and force `fx`.
    fn deriv(&self, s: &[f64; 6], delta: f64, fx: f64) -> ([f64; 6], f64, f64) {
        let p = &self.p;
        let l = p.lf + p.lr;
        let (psi, vx, vy, r) = (s[2], s[3], s[4], s[5]);
        let (sp, cp) = psi.sin_cos();
        let mut ds = [vx * cp - vy * sp, vx * sp + vy * cp, r, 0.0, 0.0, 0.0];
        if vx < 1.0 {
            // Kinematic model near standstill, where slip angles are undefined.
            ds[3] = fx / p.m;
            ds[4] = -vy * 10.0;
            ds[5] = (vx * delta.tan() / l - r) * 10.0;
            return (ds, fx / p.m, vx * r);
        }
        let fzf = p.m * G * p.lr / l;
        let fzr = p.m * G * p.lf / l;
        let af = delta - (vy + p.lf * r).atan2(vx);
        let ar = -(vy - p.lr * r).atan2(vx);
        let fyf = self.tyre(af, fzf);
        let fyr = self.tyre(ar, fzr);
        let ax = (fx - fyf * delta.sin()) / p.m;
        let ay = (fyf * delta.cos() + fyr) / p.m;
        ds[3] = ax + vy * r;
        ds[4] = ay - vx * r;
        ds[5] = (p.lf * fyf * delta.cos() - p.lr * fyr) / p.iz;
        (ds, ax, ay)
    }

    fn road_state(&self) -> EgoState<f64> {
        let (s, d) = self.frame.to_sd(self.x[0], self.x[1]);
        let (psi, vx, vy) = (self.x[2], self.x[3], self.x[4]);
        let th = self.frame.heading(s);
        let rel = psi - th;
        let (sr, cr) = rel.sin_cos();
        let v_t = vx * cr - vy * sr;
        let v_n = vx * sr + vy * cr;
        EgoState {
            s: AxisState {
                p: s,
                v: v_t / (1.0 - self.frame.curvature(s) * d),
            },
            d: AxisState { p: d, v: v_n },
        }
    }

    /// Track `reference` at `tau` s into the plan for `dt`.
    pub fn step(&mut self, reference: &Reference<'_>, tau: f64, dt: f64) {
        let now = self.road_state();
        let (want, u) = reference.at(tau);
        let p = self.p;
        let l = p.lf + p.lr;
        let vs = now.s.v.max(1.0);
        // Longitudinal: feed-forward of the planned acceleration plus speed and gap feedback.
        let a_cmd = u.a_s + 1.0 * (want.s.v - now.s.v) + 0.3 * (want.s.p - now.s.p);
        let fx = (p.m * a_cmd).clamp(-p.mu * p.m * G, 0.5 * p.mu * p.m * G);
        // Lateral: planned lateral acceleration plus position and speed feedback, turned into
        // a path curvature and then a steering angle with the understeer gradient.
        let a_d = u.a_d + 1.0 * (want.d.p - now.d.p) + 2.0 * (want.d.v - now.d.v);
        let a_lat = a_d + self.frame.curvature(now.s.p) * vs * vs;
        let k_us = p.m / l * (p.lr / p.c_alpha - p.lf / p.c_alpha);
        let delta = (l * a_lat / (vs * vs) + k_us * a_lat).clamp(-0.5, 0.5);
        self.steer = delta;

        // RK4 for the planar motion.
        let s0 = self.x;
        let add = |a: &[f64; 6], b: &[f64; 6], h: f64| {
            let mut o = [0.0; 6];
            for i in 0..6 {
                o[i] = a[i] + h * b[i];
            }
            o
        };
        let (k1, ax, ay) = self.deriv(&s0, delta, fx);
        let (k2, _, _) = self.deriv(&add(&s0, &k1, dt / 2.0), delta, fx);
        let (k3, _, _) = self.deriv(&add(&s0, &k2, dt / 2.0), delta, fx);
        let (k4, _, _) = self.deriv(&add(&s0, &k3, dt), delta, fx);
        for i in 0..6 {
            self.x[i] = s0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if self.x[3] < 0.0 {
            // Brakes hold the car at standstill; they do not reverse it.
            self.x[3] = 0.0;
            self.x[4] = 0.0;
            self.x[5] = 0.0;
        }
        // The wheel rolls the step's distance at the speed's mean over it.
        let h = dt / VERTICAL_SUBSTEPS as f64;
        let ds = 0.5 * (s0[3] + self.x[3]) * h;
        let mut az = [0.0; VERTICAL_SUBSTEPS];
        for a in &mut az {
            self.travelled += ds;
            (self.z, *a) = quarter_car_step(self.z, self.profile.height(self.travelled), h);
        }
        self.last_acc = (ax, ay, az);
    }

    /// Current output.
    pub fn output(&self) -> PlantOutput {
        PlantOutput {
            ego: self.road_state(),
            x: self.x[0],
            y: self.x[1],
            heading: self.x[2],
            ax: self.last_acc.0,
            ay: self.last_acc.1,
            az: self.last_acc.2,
            steer: self.steer,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quarter_car_starts_in_the_steady_state_of_its_road() {
        // Driven from rest 400 m before s = 0 at 25 m/s, the transient is long gone when the
        // wheel reaches s = 0 (16 s; the body's mode decays within about a second): the
        // state there is the steady state the plant now starts in.
        let profile = Profile::new(0.003, 7);
        let (v, dt) = (25.0, 0.0025 / VERTICAL_SUBSTEPS as f64);
        let mut z = [0.0; 4];
        let steps = (400.0 / (v * dt)) as usize;
        for k in 0..steps {
            let s = -400.0 + k as f64 * v * dt;
            z = quarter_car_step(z, profile.height(s), dt).0;
        }
        let steady = profile.steady_quarter_car(v);
        // Positions to 0.1 mm, speeds to 1 mm/s: driven at the vertical model's rate over a
        // profile whose shortest waves reach the wheel at 125 Hz at 25 m/s, the simulation
        // holds what the exact response has (at 400 Hz over waves up to 250 Hz, the wheel's
        // speed was off by 7.5 mm/s, issue 16's aliasing).
        for (i, (a, b)) in z.iter().zip(&steady).enumerate() {
            let tol = [1e-4, 1e-3, 1e-4, 1e-3][i];
            assert!((a - b).abs() < tol, "state {i}: driven {a}, steady {b}");
        }
    }
}
