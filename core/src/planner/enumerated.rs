//! Enumerated MPC (eq. 4), the paper's baseline: one QP per pass-left / pass-right
//! combination of the obstacles in range, best feasible cost wins.

use super::{Engine, Plan, PlanStats, Planner, Settings, SettingsError, Side, WarmStart};
use crate::input::InputError;
use crate::model::Scene;
use crate::model::{Control, Forecast, Obstacle};
use crate::output_box::{longitudinal_box, Sides};
use crate::real::Real;

/// The best path so far: its solution, sides, box and final working sets.
type Candidate<T, const N: usize, const M: usize> = (
    super::Solved<T, N>,
    [Side; M],
    super::OutputBox<T, N>,
    WarmStart<T, N>,
);

/// Enumerated MPC with horizon `N` and obstacle capacity `M`.
///
/// Same model, solver, decision rule and fallback as [`Rocmpc`](super::Rocmpc); what
/// differs is what eq. 4 prescribes:
/// - no feedback box: laterally the host may use the whole road between the obstacles;
/// - each of the `P = 2^k` combinations of sides for the `k` obstacles that meet the
///   longitudinal box is its own path `a`, with its own reference `y_a,ref`: the middle of
///   the free corridor at the steps where an obstacle constrains it, the lane centre
///   elsewhere;
/// - every path is solved as the whole problem of eq. 4's inner minimisation, both axes,
///   each warm-started from the previous cycle's winner. The longitudinal half is the same for
///   every path; a planner that noticed would save `P - 1` longitudinal solves, which the
///   paper's formulation does not.
///
/// Loop bound: `2^k <= 2^M` paths, plus the braking second chance when none is feasible.
#[derive(Clone, Debug)]
pub struct EnumeratedMpc<T: Real, const N: usize, const M: usize> {
    engine: Engine<T, N, M>,
    warm: WarmStart<T, N>,
}

impl<T: Real, const N: usize, const M: usize> EnumeratedMpc<T, N, M> {
    /// Build the planner.
    ///
    /// # Errors
    /// [`SettingsError`] naming the first invalid setting.
    pub fn new(settings: Settings<T>) -> Result<Self, SettingsError> {
        if M > 16 {
            return Err(SettingsError::Invalid {
                field: super::SettingField::Capacity,
                expected: "at most 16 obstacles: 2^M paths",
            });
        }
        Ok(EnumeratedMpc {
            engine: Engine::new(settings)?,
            warm: WarmStart::default(),
        })
    }
}

impl<T: Real, const N: usize, const M: usize> Planner<T, N, M> for EnumeratedMpc<T, N, M> {
    fn plan_forecast(
        &mut self,
        scene: &Scene<'_, T>,
        forecasts: &[Forecast<'_, T>],
    ) -> Result<Plan<T, N, M>, InputError> {
        let mut buf = [Obstacle::default(); M];
        let mut tubes = [None; M];
        let (held_scene, f) = self.engine.accept(scene, forecasts, &mut buf, &mut tubes)?;
        let scene = &held_scene;
        self.warm.advance(&self.engine, &f);
        let e = &self.engine;
        let mut base = [Side::Clear; M];
        // `.min(M)`, `get` and clamps restate what validation guarantees so that no bounds
        // check (and no panic path) is left.
        let last = M.saturating_sub(1);
        for j in 0..f.obstacles.len().min(M) {
            if f.followed[j] {
                base[j] = Side::Followed;
            }
            if f.braking[j] {
                base[j] = Side::Behind;
            }
        }
        let (s_lo, s_hi) = longitudinal_box(&f.boxing, &Sides::of(base));
        let mut in_range = [0usize; M];
        let mut k = 0;
        for (j, tube) in f.boxing.tubes.iter().enumerate() {
            if let Some(tube) = tube {
                if base[j] == Side::Clear && tube.meets(&s_lo, &s_hi).iter().any(|m| *m) {
                    if let Some(slot) = in_range.get_mut(k) {
                        *slot = j;
                        k += 1;
                    }
                }
            }
        }
        let mut stats = PlanStats::default();
        let mut best: Option<Candidate<T, N, M>> = None;
        for combo in 0..(1usize << k) {
            let mut sides = base;
            for (bit, &j) in in_range.iter().take(k).enumerate() {
                sides[j.min(last)] = if combo >> bit & 1 == 1 {
                    Side::Left
                } else {
                    Side::Right
                };
            }
            let (bx, refs) = e.output_box(&f, &Sides::of(sides), false);
            let mut warm = self.warm.clone();
            if let Ok(sol) = e.solve(&f, &bx, &refs, &mut warm, &mut stats) {
                if best.as_ref().is_none_or(|b| sol.cost < b.0.cost) {
                    best = Some((sol, sides, bx, warm));
                }
            }
        }
        let (outcome, sides, bx) = match best {
            Some((sol, sides, bx, warm)) => {
                self.warm = warm;
                (Ok(sol), sides, bx)
            }
            None => {
                // Second chance: follow everything ahead that is in range.
                let mut sides = base;
                for &j in in_range.iter().take(k) {
                    let j = j.min(last);
                    let Some(obstacle) = f.obstacles.get(j) else {
                        continue;
                    };
                    // Obstacles behind keep the side the host is on; braking_sides turns
                    // those ahead into Behind.
                    sides[j] = if f.ego.d.p >= obstacle.d.p {
                        Side::Left
                    } else {
                        Side::Right
                    };
                }
                let sides = e.braking_sides(&f, &Sides::of(sides));
                let (bx, refs) = e.output_box(&f, &Sides::of(sides), false);
                let out = e.solve(&f, &bx, &refs, &mut self.warm, &mut stats);
                if out.is_err() {
                    self.warm.clear();
                }
                (out, sides, bx)
            }
        };
        Ok(self
            .engine
            .finish(scene, &f, &bx, &Sides::of(sides), outcome, stats))
    }

    fn reset(&mut self) {
        self.engine.reset();
        self.warm.clear();
    }

    fn reset_from(&mut self, applied: Control<T>, since_ns: u64) -> Result<(), InputError> {
        self.warm.clear();
        self.engine.reset_from(applied, since_ns)
    }

    fn settings(&self) -> &Settings<T> {
        &self.engine.settings
    }
}
