//! Passenger comfort by ISO 2631-1 (section 3 of the paper, eq. 9-10, Tables 1-2).
//!
//! Two modes, and the report says which is which:
//! - **Standard.** The frequency weightings of ISO 2631-1 are *filters*, not constants
//!   (NOTES.md): W_d for x and y, W_k for z, each the cascade of the band limit (Butterworth
//!   high-pass at 0.4 Hz and low-pass at 100 Hz), the acceleration-velocity transition and,
//!   for W_k, the upward step, with the parameters of the standard's Table 3 (annex A). Each
//!   second-order section is discretised by the bilinear transform with the frequency
//!   pre-warped to the section's own corner, at the simulation rate (1600 Hz for z, where
//!   W_k's band reaches 80 Hz; 400 Hz for x and y). The weighted signals give
//!   a running r.m.s. over 1 s (the standard's running r.m.s. method), and a_w combines the
//!   axes by eq. 10 with the multiplying factors k (seated comfort: 1, 1, 1; the paper's 1.4 is
//!   the standard's factor for health, a setting here).
//! - **Paper.** Eq. 10 as the paper uses it: the unfiltered accelerations with constant
//!   weights 1.4, 1.4 and 1.0.
//!
//! Either a_w is scored per output step by Table 2. Table 2's bands overlap (0.5-1 and
//! 0.8-1.6, ...); the rule here takes the upper limits 0.315, 0.63, 1.0, 1.6, 2.5 m/s^2 as
//! the boundaries, each band closed below: a_w < 0.315 scores 10, a_w < 0.63 scores 8,
//! a_w < 1.0 scores 6, a_w < 1.6 scores 4, a_w < 2.5 scores 2, else 0.

use std::f64::consts::PI;

/// The lateral motion of a run's manoeuvres, in the road frame (so a curve's own sideways
/// acceleration is not in it): what ride-comfort studies of lane changes compare, and what
/// the standard's score cannot resolve (its W_d weighting is band-limited from 0.4 Hz, and a
/// lane change of several seconds lies mostly below that).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Manoeuvre {
    /// Largest |lateral acceleration|, m/s^2.
    pub a_peak: f64,
    /// Its r.m.s. over the run, m/s^2.
    pub a_rms: f64,
    /// Largest |lateral jerk|, m/s^3.
    pub jerk_peak: f64,
    /// Its r.m.s. over the run, m/s^3.
    pub jerk_rms: f64,
}

/// [`Manoeuvre`] of lateral speeds `vd` sampled every `dt` s: the acceleration is the change
/// of speed over each window of `window` samples (one planning step: a plan's input is held
/// over it, so finer differences would see the hold's steps, not the ride), the jerk the
/// change of that acceleration from one window to the next. O(n).
pub fn manoeuvre(vd: &[f64], dt: f64, window: usize) -> Manoeuvre {
    let w = window.max(1);
    let span = dt * w as f64;
    let accel: Vec<f64> = vd
        .iter()
        .step_by(w)
        .zip(vd.iter().step_by(w).skip(1))
        .map(|(a, b)| (b - a) / span)
        .collect();
    let jerk: Vec<f64> = accel.windows(2).map(|p| (p[1] - p[0]) / span).collect();
    let peak = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let rms = |v: &[f64]| {
        if v.is_empty() {
            0.0
        } else {
            (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
        }
    };
    Manoeuvre {
        a_peak: peak(&accel),
        a_rms: rms(&accel),
        jerk_peak: peak(&jerk),
        jerk_rms: rms(&jerk),
    }
}

/// Score of one a_w by Table 2, with the upper-limit rule above.
pub fn score(a_w: f64) -> u8 {
    const BANDS: [(f64, u8); 5] = [(0.315, 10), (0.63, 8), (1.0, 6), (1.6, 4), (2.5, 2)];
    BANDS
        .iter()
        .find(|(limit, _)| a_w < *limit)
        .map_or(0, |(_, s)| *s)
}

/// One second-order section, transposed direct form II.
#[derive(Clone, Copy, Debug)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    z: [f64; 2],
}

impl Biquad {
    /// Bilinear transform of `(B0 + B1 s + B2 s^2) / (A0 + A1 s + A2 s^2)`, exact at
    /// angular frequency `warp`.
    fn bilinear(bn: [f64; 3], an: [f64; 3], warp: f64, fs: f64) -> Self {
        let k = warp / (warp / (2.0 * fs)).tan();
        let k2 = k * k;
        let num = [
            bn[0] + bn[1] * k + bn[2] * k2,
            2.0 * bn[0] - 2.0 * bn[2] * k2,
            bn[0] - bn[1] * k + bn[2] * k2,
        ];
        let den = [
            an[0] + an[1] * k + an[2] * k2,
            2.0 * an[0] - 2.0 * an[2] * k2,
            an[0] - an[1] * k + an[2] * k2,
        ];
        Biquad {
            b: [num[0] / den[0], num[1] / den[0], num[2] / den[0]],
            a: [den[1] / den[0], den[2] / den[0]],
            z: [0.0; 2],
        }
    }

    fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    /// Put the section in the steady state of a constant input `x` (the output is then
    /// its DC gain times `x` from the first sample on); returns that output.
    fn settle(&mut self, x: f64) -> f64 {
        let y = x * (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1]);
        self.z[1] = self.b[2] * x - self.a[1] * y;
        self.z[0] = y - self.b[0] * x;
        y
    }

    /// |H(e^{j w / fs})|.
    fn gain(&self, f: f64, fs: f64) -> f64 {
        let w = 2.0 * PI * f / fs;
        // z^-1 = e^{-jw}
        let (c1, s1) = ((-w).cos(), (-w).sin());
        let (c2, s2) = ((-2.0 * w).cos(), (-2.0 * w).sin());
        let nr = self.b[0] + self.b[1] * c1 + self.b[2] * c2;
        let ni = self.b[1] * s1 + self.b[2] * s2;
        let dr = 1.0 + self.a[0] * c1 + self.a[1] * c2;
        let di = self.a[0] * s1 + self.a[1] * s2;
        ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
    }
}

/// Which weighting of ISO 2631-1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weighting {
    /// Horizontal (x, y), seated.
    Wd,
    /// Vertical (z), seated.
    Wk,
    /// Motion sickness (the standard's for vertical motion, 0.1-0.5 Hz; see [`Comfort`]).
    Wf,
}

/// A frequency-weighting filter at sampling rate `fs`.
#[derive(Clone, Debug)]
pub struct WeightingFilter {
    sections: Vec<Biquad>,
    fs: f64,
}

impl WeightingFilter {
    /// Build `w` for sampling rate `fs` (Hz). Parameters: ISO 2631-1 Table 3 / annex A.
    pub fn new(w: Weighting, fs: f64) -> Self {
        let om = |f: f64| 2.0 * PI * f;
        // Band limits (annex A): 0.4-100 Hz for comfort, 0.08-0.63 Hz for motion sickness.
        let (w1, w2) = match w {
            Weighting::Wf => (om(0.08), om(0.63)),
            Weighting::Wd | Weighting::Wk => (om(0.4), om(100.0)),
        };
        let sqrt2 = std::f64::consts::SQRT_2;
        let mut sections = vec![
            // Band limit: high-pass s^2 / (s^2 + sqrt2 w1 s + w1^2).
            Biquad::bilinear([0.0, 0.0, 1.0], [w1 * w1, sqrt2 * w1, 1.0], w1, fs),
            // Band limit: low-pass w2^2 / (s^2 + sqrt2 w2 s + w2^2). Above Nyquist it cannot be
            // represented; it is then left out (its gain below 20 Hz differs from 1 by < 0.02 %).
        ];
        if fs > 2.0 * w2 / (2.0 * PI) {
            sections.push(Biquad::bilinear(
                [w2 * w2, 0.0, 0.0],
                [w2 * w2, sqrt2 * w2, 1.0],
                w2,
                fs,
            ));
        }
        // Acceleration-velocity transition (f3, f4, Q4) and upward step (f5, Q5, f6, Q6) of
        // annex A, Table A.2; W_f has no transition zero (f3 infinite) and W_d no step.
        let (f3, f4, q4, step) = match w {
            Weighting::Wd => (2.0, 2.0, 0.63, None),
            Weighting::Wk => (12.5, 12.5, 0.63, Some((2.37, 0.91, 3.35, 0.91))),
            Weighting::Wf => (f64::INFINITY, 0.25, 0.86, Some((0.0625, 0.80, 0.1, 0.80))),
        };
        let (w3, w4) = (om(f3), om(f4));
        // (1 + s / w3) / (1 + s / (w4 q4) + s^2 / w4^2).
        sections.push(Biquad::bilinear(
            [w4 * w4, w4 * w4 / w3, 0.0],
            [w4 * w4, w4 / q4, 1.0],
            w4,
            fs,
        ));
        if let Some((f5, q5, f6, q6)) = step {
            let (w5, w6) = (om(f5), om(f6));
            sections.push(Biquad::bilinear(
                [w5 * w5, w5 / q5, 1.0],
                [w6 * w6, w6 / q6, 1.0],
                (w5 * w6).sqrt(),
                fs,
            ));
        }
        WeightingFilter { sections, fs }
    }

    /// Filter one sample.
    pub fn step(&mut self, x: f64) -> f64 {
        self.sections.iter_mut().fold(x, |acc, s| s.step(acc))
    }

    /// Put the filter in the steady state of a constant input `x`, as if it had been
    /// applied forever: a run that starts in a curve (a constant sideways acceleration)
    /// opened with the high-pass's step response, a spike of a_w 0.70 at t = 0.225 s.
    pub fn settle(&mut self, x: f64) {
        self.sections.iter_mut().fold(x, |acc, s| s.settle(acc));
    }

    /// Gain of the discrete filter at `f` Hz.
    pub fn gain(&self, f: f64) -> f64 {
        self.sections.iter().map(|s| s.gain(f, self.fs)).product()
    }
}

/// Running r.m.s. over a fixed window (ISO 2631-1, running r.m.s. method).
#[derive(Clone, Debug)]
struct RunningRms {
    buf: Vec<f64>,
    next: usize,
    sum: f64,
    filled: usize,
}

impl RunningRms {
    fn new(n: usize) -> Self {
        RunningRms {
            buf: vec![0.0; n.max(1)],
            next: 0,
            sum: 0.0,
            filled: 0,
        }
    }

    fn push(&mut self, x: f64) -> f64 {
        let sq = x * x;
        self.sum += sq - self.buf[self.next];
        self.buf[self.next] = sq;
        self.next = (self.next + 1) % self.buf.len();
        self.filled = (self.filled + 1).min(self.buf.len());
        (self.sum.max(0.0) / self.filled as f64).sqrt()
    }
}

/// Multiplying factors `k` of eq. 10.
#[derive(Clone, Copy, Debug)]
pub struct Factors {
    /// x.
    pub kx: f64,
    /// y.
    pub ky: f64,
    /// z.
    pub kz: f64,
}

impl Factors {
    /// Seated comfort, ISO 2631-1 section 8.2: 1, 1, 1.
    pub const COMFORT: Factors = Factors {
        kx: 1.0,
        ky: 1.0,
        kz: 1.0,
    };
    /// The paper's constants (the standard's factors for health).
    pub const PAPER: Factors = Factors {
        kx: 1.4,
        ky: 1.4,
        kz: 1.0,
    };
}

/// Both comfort measures, sample by sample, and a lateral motion sickness dose.
///
/// The dose is ISO 2631-1's motion sickness dose value (section 9, MSDV = (integral of
/// a_w(t)^2 dt)^(1/2), m/s^1.5) with the W_f weighting, taken of the *lateral* acceleration
/// the passenger feels. Its limits: the standard defines W_f and the dose for vertical motion
/// only (0.1-0.5 Hz, where seated people are most sensitive to heave) and relates the dose
/// to the share of people who may vomit only for that axis. Lateral motion of lane changes
/// lies in the same band (0.1-0.3 Hz), and studies of lateral sickness weight it alike, so the
/// dose is used here as an index to compare two planners on the same run, not as a
/// prediction of sickness.
#[derive(Clone, Debug)]
pub struct Comfort {
    fx: WeightingFilter,
    fy: WeightingFilter,
    fz: WeightingFilter,
    fy_sickness: WeightingFilter,
    dose_y: f64,
    dt: f64,
    rx: RunningRms,
    ry: RunningRms,
    rz: RunningRms,
    factors: Factors,
    settled: bool,
}

/// a_w of one sample, both modes.
#[derive(Clone, Copy, Debug)]
pub struct ComfortSample {
    /// Standard: filtered, running r.m.s. over 1 s, factors applied.
    pub a_w: f64,
    /// Paper: unfiltered, constant weights.
    pub a_w_paper: f64,
}

impl Comfort {
    /// At sampling rate `fs` for x and y and `z_per_sample` times that for z (W_k reaches
    /// 80 Hz, where the bilinear filter needs well over 400 Hz; see the table test), with
    /// factors `factors` for the standard mode.
    pub fn new(fs: f64, z_per_sample: usize, factors: Factors) -> Self {
        let n = (fs * 1.0).round() as usize;
        let z_per_sample = z_per_sample.max(1);
        Comfort {
            fx: WeightingFilter::new(Weighting::Wd, fs),
            fy: WeightingFilter::new(Weighting::Wd, fs),
            fz: WeightingFilter::new(Weighting::Wk, fs * z_per_sample as f64),
            fy_sickness: WeightingFilter::new(Weighting::Wf, fs),
            dose_y: 0.0,
            dt: 1.0 / fs,
            rx: RunningRms::new(n),
            ry: RunningRms::new(n),
            rz: RunningRms::new(n * z_per_sample),
            factors,
            settled: false,
        }
    }

    /// The lateral motion sickness dose value so far, m/s^1.5 (see [`Comfort`]).
    pub fn lateral_msdv(&self) -> f64 {
        self.dose_y.sqrt()
    }

    /// Feed one sample of the accelerations the passenger feels, m/s^2: `az` holds the
    /// vertical samples since the last call, `z_per_sample` of them (more are taken as they
    /// come, the window then spanning less than 1 s). The first sample sets the filters'
    /// steady state (see [`WeightingFilter::settle`]).
    pub fn push(&mut self, ax: f64, ay: f64, az: &[f64]) -> ComfortSample {
        let az_last = az.last().copied().unwrap_or(0.0);
        if !self.settled {
            self.fx.settle(ax);
            self.fy.settle(ay);
            self.fy_sickness.settle(ay);
            self.fz.settle(az.first().copied().unwrap_or(0.0));
            self.settled = true;
        }
        let wx = self.rx.push(self.fx.step(ax));
        let wy = self.ry.push(self.fy.step(ay));
        let sick = self.fy_sickness.step(ay);
        self.dose_y += sick * sick * self.dt;
        let mut wz = 0.0;
        for &a in az {
            wz = self.rz.push(self.fz.step(a));
        }
        let az = az_last;
        let k = self.factors;
        let p = Factors::PAPER;
        ComfortSample {
            a_w: ((k.kx * wx).powi(2) + (k.ky * wy).powi(2) + (k.kz * wz).powi(2)).sqrt(),
            a_w_paper: ((p.kx * ax).powi(2) + (p.ky * ay).powi(2) + (p.kz * az).powi(2)).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ISO 2631-1 Table 3, weighting factors (x 1000) at one-third-octave centres, the whole
    /// band the standard evaluates (0.5-80 Hz). W_d at 10 Hz is 202, what the standard's
    /// analogue definition (annex A) gives; a transcription with 212 circulates.
    const WK: [(f64, f64); 23] = [
        (0.5, 418.0),
        (0.63, 459.0),
        (0.8, 477.0),
        (1.0, 482.0),
        (1.25, 484.0),
        (1.6, 494.0),
        (2.0, 531.0),
        (2.5, 631.0),
        (3.15, 804.0),
        (4.0, 967.0),
        (5.0, 1039.0),
        (6.3, 1054.0),
        (8.0, 1036.0),
        (10.0, 988.0),
        (12.5, 902.0),
        (16.0, 768.0),
        (20.0, 636.0),
        (25.0, 513.0),
        (31.5, 405.0),
        (40.0, 314.0),
        (50.0, 246.0),
        (63.0, 186.0),
        (80.0, 132.0),
    ];
    const WD: [(f64, f64); 23] = [
        (0.5, 853.0),
        (0.63, 944.0),
        (0.8, 992.0),
        (1.0, 1011.0),
        (1.25, 1008.0),
        (1.6, 968.0),
        (2.0, 890.0),
        (2.5, 776.0),
        (3.15, 642.0),
        (4.0, 512.0),
        (5.0, 409.0),
        (6.3, 323.0),
        (8.0, 253.0),
        (10.0, 202.0),
        (12.5, 161.0),
        (16.0, 125.0),
        (20.0, 100.0),
        (25.0, 80.0),
        (31.5, 63.2),
        (40.0, 49.4),
        (50.0, 38.8),
        (63.0, 29.5),
        (80.0, 21.1),
    ];

    #[test]
    fn a_run_that_starts_in_a_steady_curve_starts_at_rest() {
        // A constant 2 m/s^2 sideways from the first sample (a curve taken at constant
        // speed): the filters start in its steady state, so a_w stays at the high-pass's
        // DC response, zero, instead of the step response's spike.
        let mut c = Comfort::new(400.0, 4, Factors::COMFORT);
        let peak = (0..800)
            .map(|_| c.push(0.0, 2.0, &[0.0; 4]).a_w)
            .fold(0.0_f64, f64::max);
        assert!(peak < 1e-9, "a_w peaked at {peak}");
        // A step after the start is still seen.
        let later = (0..400)
            .map(|_| c.push(0.0, 3.0, &[0.0; 4]).a_w)
            .fold(0.0_f64, f64::max);
        assert!(later > 0.1, "a step of 1 m/s^2 gave a_w {later}");
    }

    #[test]
    fn manoeuvre_measures_acceleration_and_jerk_per_planning_step() {
        // 40 Hz samples, 100 ms steps: 1 m/s^2 for 2 s, then 3 m/s^2 for 2 s.
        let dt = 0.025;
        let mut vd = vec![0.0];
        for k in 0..160 {
            let a = if k < 80 { 1.0 } else { 3.0 };
            vd.push(vd[k] + a * dt);
        }
        let m = manoeuvre(&vd, dt, 4);
        assert!((m.a_peak - 3.0).abs() < 1e-9, "{m:?}");
        // Half the windows at 1, half at 3: r.m.s. sqrt(5).
        assert!((m.a_rms - 5.0_f64.sqrt()).abs() < 1e-9, "{m:?}");
        // One change of 2 m/s^2 over one 0.1 s step: 20 m/s^3, in 1 of 39 differences.
        assert!((m.jerk_peak - 20.0).abs() < 1e-6, "{m:?}");
        assert!(
            (m.jerk_rms - (400.0_f64 / 39.0).sqrt()).abs() < 1e-6,
            "{m:?}"
        );
        assert_eq!(manoeuvre(&[], dt, 4), Manoeuvre::default());
    }

    /// ISO 2631-1 Table 3, W_f (motion sickness), x 1000, 0.02-4 Hz.
    const WF: [(f64, f64); 24] = [
        (0.02, 24.2),
        (0.025, 37.7),
        (0.0315, 59.7),
        (0.04, 97.1),
        (0.05, 157.0),
        (0.063, 267.0),
        (0.08, 461.0),
        (0.1, 695.0),
        (0.125, 895.0),
        (0.16, 1006.0),
        (0.2, 992.0),
        (0.25, 854.0),
        (0.315, 619.0),
        (0.4, 384.0),
        (0.5, 224.0),
        (0.63, 116.0),
        (0.8, 53.0),
        (1.0, 23.5),
        (1.25, 9.98),
        (1.6, 3.77),
        (2.0, 1.55),
        (2.5, 0.64),
        (3.15, 0.25),
        (4.0, 0.097),
    ];

    #[test]
    fn motion_sickness_weighting_matches_the_standards_table() {
        let filter = WeightingFilter::new(Weighting::Wf, 1.0 / crate::sim::DT);
        for &(f, want) in &WF {
            let got = filter.gain(f) * 1000.0;
            let err = (got - want).abs() / want;
            assert!(
                err < 0.01,
                "W_f at {f} Hz: {got:.3} vs {want} ({:.2} %)",
                err * 100.0
            );
        }
    }

    #[test]
    fn the_lateral_dose_of_a_sinusoid_is_its_weighted_rms_times_root_time() {
        // 1 m/s^2 sideways at 0.2 Hz for 100 s (20 periods): W_f(0.2 Hz) = 0.992, so
        // MSDV = 0.992 / sqrt(2) * sqrt(100) = 7.01 m/s^1.5; the vertical axis adds nothing.
        let fs = 400.0;
        let mut c = Comfort::new(fs, 4, Factors::COMFORT);
        for k in 0..(100.0 * fs) as usize {
            let t = k as f64 / fs;
            c.push(0.0, (2.0 * PI * 0.2 * t).sin(), &[0.3; 4]);
        }
        let want = 0.992 / 2.0_f64.sqrt() * 10.0;
        let got = c.lateral_msdv();
        assert!((got - want).abs() / want < 0.02, "{got} vs {want}");
        // At 2 Hz, a lane-keeping wobble rather than a manoeuvre, the weighting leaves 0.16 %.
        let mut c = Comfort::new(fs, 4, Factors::COMFORT);
        for k in 0..(100.0 * fs) as usize {
            let t = k as f64 / fs;
            c.push(0.0, (2.0 * PI * 2.0 * t).sin(), &[0.0; 4]);
        }
        assert!(c.lateral_msdv() < 0.01 * want, "{}", c.lateral_msdv());
    }

    /// At the rates the simulation runs them: W_k (vertical) at 1600 Hz within 0.5 % of the
    /// table over the whole band, 0.5-80 Hz (at 400 Hz it was -8.8 % at 80 Hz); W_d
    /// (horizontal, at the planar model's 400 Hz) within 0.7 % up to 20 Hz and 2 % up to
    /// 31.5 Hz, falling to -9.4 % at 80 Hz, where its weight is 2 % of its peak and the
    /// plants' horizontal motion (steering, braking) has next to nothing.
    #[test]
    fn discrete_weightings_match_the_standards_table_over_its_whole_band() {
        let fs = 1.0 / crate::sim::DT;
        let fz = fs * crate::plant::VERTICAL_SUBSTEPS as f64;
        let cases = [
            (Weighting::Wk, fz, &WK, [0.005, 0.005, 0.005]),
            (Weighting::Wd, fs, &WD, [0.007, 0.02, 0.10]),
        ];
        for (w, rate, table, tol) in cases {
            let filter = WeightingFilter::new(w, rate);
            for &(f, want) in table.iter() {
                let got = filter.gain(f) * 1000.0;
                let err = (got - want).abs() / want;
                let allowed = if f <= 20.0 {
                    tol[0]
                } else if f <= 31.5 {
                    tol[1]
                } else {
                    tol[2]
                };
                assert!(
                    err < allowed,
                    "{w:?} at {f} Hz, fs {rate}: {got:.1} vs {want} ({:.2} %)",
                    err * 100.0
                );
            }
        }
        // The rate matters: at 400 Hz, W_k misses the table at 80 Hz by more than 8 %.
        let at_400 = WeightingFilter::new(Weighting::Wk, 400.0).gain(80.0) * 1000.0;
        assert!((at_400 - 132.0).abs() / 132.0 > 0.08, "{at_400}");
    }

    #[test]
    fn filter_gain_is_what_a_sine_comes_out_with() {
        // Drive W_d with a 1 Hz sine for 20 s and compare the steady-state r.m.s.
        let fs = 400.0;
        let mut f = WeightingFilter::new(Weighting::Wd, fs);
        let (mut sum, mut n) = (0.0, 0);
        for i in 0..(20.0 * fs) as usize {
            let t = i as f64 / fs;
            let y = f.step((2.0 * PI * t).sin());
            if t > 10.0 {
                sum += y * y;
                n += 1;
            }
        }
        let rms = (sum / n as f64).sqrt();
        let want = f.gain(1.0) / 2f64.sqrt();
        assert!((rms - want).abs() / want < 0.01, "{rms} vs {want}");
    }

    #[test]
    fn table_2_scores_with_the_upper_limit_rule() {
        assert_eq!(score(0.0), 10);
        assert_eq!(score(0.314), 10);
        assert_eq!(score(0.315), 8);
        assert_eq!(score(0.7), 6);
        assert_eq!(score(0.99), 6);
        assert_eq!(score(1.0), 4);
        assert_eq!(score(2.0), 2);
        assert_eq!(score(2.5), 0);
        assert_eq!(score(9.0), 0);
    }
}
