//! The planner step on arbitrary inputs: the bytes become a few cycles of scenes (every field
//! any f64, NaN and infinities included, up to capacity + 2 obstacles), fed to ROCMPC and
//! enumerated MPC in f64 and ROCMPC in f32. Asserts: no panic, every plan finite, and a solved
//! plan within its input limits with the host's centre on the road.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rocmpc_core::{
    AxisState, Cast, CurvatureProfile, Dimensions, EgoState, EnumeratedMpc, Obstacle, PlanStatus,
    Planner, Real, Road, Rocmpc, Scene, Settings, Target, CURVATURE_POINTS,
};

const N: usize = 20;
const M: usize = 4;

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let Some((b, rest)) = self.0.split_first() else {
            return 0;
        };
        self.0 = rest;
        *b
    }
    /// Mostly plausible values, sometimes raw bit patterns (NaN, inf, subnormal, huge).
    fn f64(&mut self, lo: f64, hi: f64) -> f64 {
        let tag = self.u8();
        if tag < 16 {
            let mut b = [0u8; 8];
            for x in &mut b {
                *x = self.u8();
            }
            return f64::from_le_bytes(b);
        }
        let raw = u16::from_le_bytes([self.u8(), self.u8()]);
        lo + (hi - lo) * f64::from(raw) / 65535.0
    }
}

fn check<T: Real, const K: usize>(
    plan: &rocmpc_core::Plan<T, N, K>,
    s: &Settings<T>,
    road: &Road<T>,
    v: T,
) {
    // Whatever the scene, a call takes no more active-set changes than its budget.
    assert!(
        plan.stats.iterations <= s.max_call_iterations,
        "over the call's budget"
    );
    for (z, u) in plan.states.iter().zip(&plan.inputs) {
        for x in [z.s.p, z.s.v, z.d.p, z.d.v, u.a_s, u.a_d] {
            assert!(x.is_finite(), "non-finite output");
        }
        if plan.status == PlanStatus::Solved {
            // Solved plans hold their rows to the solver's verification tolerance relative to
            // max(1, |bound|) (1e-7 in f64, 1e-3 in f32), here taken at the largest limit, 8.
            let tol = T::VERIFY_TOL * T::lit(8.0);
            // Each step's bounds are those at the curvature the host meets there (between the
            // extremes of the profile's points and the host's own) and a speed no higher than
            // the present one: within the hull of those, reached at the extremes and at zero.
            let ahead = &road.curvature_ahead;
            let (mut k_lo, mut k_hi) = (road.curvature, road.curvature);
            for k in ahead.curvature.iter().take(usize::from(ahead.len)) {
                k_lo = k_lo.min(*k);
                k_hi = k_hi.max(*k);
            }
            let (mut lo, mut hi) = s.lateral_bounds(T::zero(), T::zero());
            for k in [k_lo, k_hi] {
                let (l, h) = s.lateral_bounds(v, k);
                lo = lo.min(l);
                hi = hi.max(h);
            }
            assert!(
                u.a_s >= s.longitudinal_limits.a_min - tol
                    && u.a_s <= s.longitudinal_limits.a_max + tol
            );
            assert!(u.a_d >= lo - tol && u.a_d <= hi + tol);
            assert!(
                z.d.p >= -tol * T::one().max(road.width())
                    && z.d.p <= road.width() * (T::one() + tol) + tol
            );
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let mut roc = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let mut mpc = EnumeratedMpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let mut roc32 = Rocmpc::<f32, N, M>::new(Settings::paper()).unwrap();
    let mut time = 0.0;
    for _cycle in 0..(1 + b.u8() % 4) {
        time += b.f64(-0.5, 1.0);
        // Up to one point more than the profile holds, at distances in any order: the
        // refusals are exercised as well as the profile.
        let mut curvature_ahead = CurvatureProfile::default();
        curvature_ahead.len = b.u8() % (CURVATURE_POINTS as u8 + 2);
        for i in 0..CURVATURE_POINTS {
            curvature_ahead.distance[i] = b.f64(-10.0, 300.0);
            curvature_ahead.curvature[i] = b.f64(-0.12, 0.12);
        }
        let road = Road {
            lanes: b.u8() % 5,
            lane_width: b.f64(0.0, 6.0),
            curvature: b.f64(-0.05, 0.05),
            curvature_ahead,
        };
        let ego = EgoState {
            s: AxisState {
                p: b.f64(-1e3, 1e3),
                v: b.f64(-5.0, 60.0),
            },
            d: AxisState {
                p: b.f64(-1.0, 12.0),
                v: b.f64(-4.0, 4.0),
            },
        };
        let target = Target {
            lane: b.u8() % 4,
            speed: b.f64(-5.0, 60.0),
        };
        let n = (b.u8() % (M as u8 + 3)) as usize;
        let obstacles: Vec<Obstacle<f64>> = (0..n)
            .map(|i| Obstacle {
                id: u32::from(b.u8() % 8) + i as u32 * 0,
                size: Dimensions {
                    length: b.f64(-1.0, 12.0),
                    width: b.f64(-1.0, 4.0),
                },
                s: AxisState {
                    p: b.f64(-100.0, 300.0),
                    v: b.f64(-40.0, 60.0),
                },
                d: AxisState {
                    p: b.f64(-2.0, 14.0),
                    v: b.f64(-5.0, 5.0),
                },
            })
            .collect();
        // Negative times saturate to 0 ns: a clock that does not increase.
        let time_ns = rocmpc_core::nanoseconds(time);
        let scene = Scene {
            time_ns,
            ego,
            road,
            target,
            obstacles: &obstacles,
        };
        if std::env::var_os("FUZZ_DEBUG").is_some() {
            eprintln!("scene {scene:?}");
        }
        if let Ok(p) = roc.plan(&scene) {
            if std::env::var_os("FUZZ_DEBUG").is_some() {
                eprintln!("roc {p:?}");
            }
            check(&p, &Settings::paper(), &road, ego.s.v);
        }
        if let Ok(p) = mpc.plan(&scene) {
            if std::env::var_os("FUZZ_DEBUG").is_some() {
                eprintln!("mpc {p:?}");
            }
            check(&p, &Settings::paper(), &road, ego.s.v);
        }
        let o32: Vec<Obstacle<f32>> = obstacles.iter().map(Cast::cast).collect();
        let road32: Road<f32> = road.cast();
        let scene32 = Scene {
            time_ns,
            ego: ego.cast(),
            road: road32,
            target: target.cast(),
            obstacles: &o32,
        };
        if let Ok(p) = roc32.plan(&scene32) {
            if std::env::var_os("FUZZ_DEBUG").is_some() {
                eprintln!("roc32 {p:?}");
            }
            check(&p, &Settings::paper(), &road32, ego.s.v as f32);
        }
    }
});
