//! `rocmpc crosscheck`: every QP of every shipped scenario, and random perturbations of them,
//! solved by the in-house solver and by Clarabel, compared.

use crate::plant::PlantKind;
use crate::reference_solver::{self, Answer, DenseQp, Deviation, Verdict};
use crate::scenario::{self, CAPACITY};
use crate::sim::{self, Controller, Options};
use rocmpc_core::qp::{QpData, POSITION};
use rocmpc_core::{AxisState, EgoState, Road, Rocmpc, Scene, Settings, Target};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Kinds of perturbed cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// A step of a shipped scenario, as simulated.
    Scenario,
    /// A shipped scene with obstacles, speeds and the initial state perturbed.
    Perturbed,
    /// The position box squeezed around the unconstrained path: many active rows.
    ActiveHeavy,
    /// A position bound moved out of reach: must be infeasible for both.
    Infeasible,
}

/// Tally of one kind.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Tally {
    /// Cases.
    pub cases: usize,
    /// Solved by both.
    pub solved: usize,
    /// Infeasible for both.
    pub infeasible: usize,
    /// Ours capped where Clarabel proved infeasibility (no plan either way; not a failure).
    pub capped: usize,
    /// Outside tolerance.
    pub failures: usize,
    /// Worst deviations over the solved ones.
    pub worst: Option<Deviation>,
}

impl Tally {
    fn add(&mut self, ours: &Answer, theirs: &Answer) -> Deviation {
        let d = Deviation::of(ours, theirs);
        self.cases += 1;
        if d.verdicts_agree && ours.status == Verdict::Solved {
            self.solved += 1;
        }
        if d.verdicts_agree && ours.status == Verdict::Infeasible {
            self.infeasible += 1;
        }
        if d.capped_infeasible {
            self.capped += 1;
        }
        if !d.ok() {
            self.failures += 1;
        }
        self.worst = Some(self.worst.map_or(d, |w| w.worst(d)));
        d
    }
}

#[derive(Serialize)]
struct Dump<'a> {
    kind: Kind,
    #[serde(flatten)]
    qp: &'a DenseQp,
    in_house: &'a Answer,
    clarabel: &'a Answer,
}

/// xorshift64*, seeded: the one random generator of the host, its tests and benches (the
/// same sequence on every machine).
pub struct Rng(u64);

impl Rng {
    /// Seeded generator (seed 0 is mapped to 1).
    pub fn new(seed: u64) -> Self {
        Rng(seed.max(1).wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }
    /// The generator in state `state` as it is (not 0: xorshift stays at 0), for a
    /// sequence pinned by its raw state.
    pub fn from_state(state: u64) -> Self {
        Rng(state.max(1))
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform in [x - by, x + by).
    pub fn around(&mut self, x: f64, by: f64) -> f64 {
        x + by * (2.0 * self.unit() - 1.0)
    }
}

/// One compared QP: its kind, the dense problem, our answer, Clarabel's.
pub type Case = (Kind, DenseQp, Answer, Answer);

/// The perturbed cases: `cases` QPs (both axes of a scene count as two).
///
/// # Errors
/// A shipped scenario that fails to load.
pub fn perturbed(cases: usize, seed: u64) -> Result<Vec<Case>, Box<dyn std::error::Error>> {
    let shipped = scenario::shipped()?;
    let mut rng = Rng::new(seed);
    let mut out = Vec::with_capacity(cases);
    let settings = Settings::<f64>::paper();
    let planner = Rocmpc::<f64, 20, CAPACITY>::new(settings).map_err(|e| e.to_string())?;
    let (lon, lat) = planner.axes();
    let mut attempts = 0;
    while out.len() < cases && attempts < cases * 20 {
        attempts += 1;
        let (_, sc) = &shipped[(rng.unit() * shipped.len() as f64) as usize];
        let t = rng.range(0.0, sc.steps as f64 * settings.ts);
        let road = Road {
            lanes: sc.road.lanes,
            lane_width: sc.road.lane_width_m,
            curvature: sc.road.curvature_per_m,
            curvature_ahead: Default::default(),
        };
        let v = sc.host.speed_kmh / 3.6 * rng.range(0.7, 1.2);
        let ego = EgoState {
            s: AxisState { p: 0.0, v },
            d: AxisState {
                p: (road.lane_centre(sc.host.lane) + rng.range(-0.8, 0.8))
                    .clamp(0.9, road.width() - 0.9),
                v: rng.range(-0.5, 0.5),
            },
        };
        let host_s = sc.host.speed_kmh / 3.6 * t;
        let obstacles: Vec<_> = (0..sc.obstacles.len())
            .map(|i| {
                let mut o = sim::obstacle_at(sc, i, t);
                o.s.p += rng.range(-20.0, 20.0) - host_s;
                o.s.v = (o.s.v * rng.range(0.8, 1.2)).max(0.0);
                o.d.p += rng.range(-0.5, 0.5);
                o
            })
            .collect();
        let scene = Scene {
            time_ns: 0,
            ego,
            road,
            target: Target {
                lane: sc.host.lane,
                speed: sc.host.speed_kmh / 3.6,
            },
            obstacles: &obstacles,
        };
        let Ok(pr) = planner.problems(&scene) else {
            continue; // an obstacle perturbed onto the host: not a planner QP
        };
        let kind = match out.len() / 2 % 4 {
            0 | 1 => Kind::Perturbed,
            2 => Kind::ActiveHeavy,
            _ => Kind::Infeasible,
        };
        for (axis, data) in [(lon, pr.lon), (lat, pr.lat)] {
            let data = reshape(kind, data, &mut rng, axis);
            let dense = DenseQp::from_axis(axis, &data);
            let ours = reference_solver::in_house(axis, &data);
            let theirs = reference_solver::clarabel(&dense);
            out.push((kind, dense, ours, theirs));
        }
    }
    Ok(out)
}

fn reshape<const N: usize>(
    kind: Kind,
    mut qp: QpData<f64, N>,
    rng: &mut Rng,
    axis: &rocmpc_core::qp::AxisQp<f64, N>,
) -> QpData<f64, N> {
    match kind {
        Kind::Scenario | Kind::Perturbed => {}
        Kind::ActiveHeavy => {
            // Squeeze the position rows around the unconstrained optimum, shifted: most of
            // them become active.
            let mut free = qp;
            for b in 0..rocmpc_core::solver::BLOCKS {
                free.lo[b] = [f64::NEG_INFINITY; N];
                free.hi[b] = [f64::INFINITY; N];
            }
            let x = reference_solver::in_house(axis, &free).x;
            let mut p = 0.0;
            let mut v = 0.0;
            let ts = axis.ts;
            let shift = rng.range(-0.5, 0.5);
            for k in 0..N {
                let a = x.get(k).copied().unwrap_or(0.0);
                p += ts * v + 0.5 * ts * ts * a;
                v += ts * a;
                let c = p + shift * (k as f64 / N as f64);
                qp.lo[POSITION][k] = c - 0.02;
                qp.hi[POSITION][k] = c + 0.02;
            }
        }
        Kind::Infeasible => {
            // Ask for a position 50 m away two steps ahead: far beyond reach, bounds not crossed.
            let k = 1 + (rng.unit() * 3.0) as usize;
            qp.lo[POSITION][k] = qp.hi[POSITION][k].min(1e3) + 50.0;
            qp.hi[POSITION][k] = qp.lo[POSITION][k] + 1.0;
        }
    }
    qp
}

/// Run the whole cross-check and print the worst deviations; true when every case is within
/// tolerance.
///
/// # Errors
/// Loading or simulating a shipped scenario, or writing a dump.
pub fn run(
    cases: usize,
    seed: u64,
    dump: Option<&Path>,
) -> Result<bool, Box<dyn std::error::Error>> {
    let mut tallies: BTreeMap<Kind, Tally> = BTreeMap::new();
    let mut written = 0usize;
    let mut write = |kind: Kind,
                     qp: &DenseQp,
                     a: &Answer,
                     b: &Answer|
     -> Result<(), Box<dyn std::error::Error>> {
        if let Some(dir) = dump {
            crate::output::create_dir(dir)?;
            let body = serde_json::to_string(&Dump {
                kind,
                qp,
                in_house: a,
                clarabel: b,
            })?;
            crate::output::write(&dir.join(format!("qp-{written:06}.json")), body)?;
            written += 1;
        }
        Ok(())
    };
    for (_, sc) in scenario::shipped()? {
        for plant in [PlantKind::Linear, PlantKind::Bicycle] {
            let r = sim::run(
                &sc,
                Options {
                    controller: Controller::Rocmpc,
                    plant,
                    crosscheck: true,
                    keep_qps: true,
                },
            )?;
            for (qp, ours, theirs) in &r.qps {
                tallies.entry(Kind::Scenario).or_default().add(ours, theirs);
                write(Kind::Scenario, qp, ours, theirs)?;
            }
        }
    }
    for (kind, qp, ours, theirs) in perturbed(cases, seed)? {
        let d = tallies.entry(kind).or_default().add(&ours, &theirs);
        if !d.ok() {
            eprintln!(
                "outside tolerance ({kind:?}): {d:?}, ours {:?}, clarabel {:?}",
                ours.status, theirs.status
            );
        }
        write(kind, &qp, &ours, &theirs)?;
    }
    let mut ok = true;
    println!(
        "{:<13} {:>7} {:>7} {:>10} {:>7} {:>8} {:>12} {:>12} {:>12} {:>12}",
        "kind",
        "cases",
        "solved",
        "infeasible",
        "capped",
        "failures",
        "objective",
        "primal",
        "stationarity",
        "clarabel-st"
    );
    for (kind, t) in &tallies {
        let w = t.worst.unwrap_or_default();
        println!(
            "{:<13} {:>7} {:>7} {:>10} {:>7} {:>8} {:>12.2e} {:>12.2e} {:>12.2e} {:>12.2e}",
            format!("{kind:?}").to_lowercase(),
            t.cases,
            t.solved,
            t.infeasible,
            t.capped,
            t.failures,
            w.objective_rel,
            w.primal_abs,
            w.ours_stationarity,
            w.clarabel_stationarity
        );
        ok &= t.failures == 0;
    }
    println!(
        "tolerances: verdicts equal (capped = our iteration cap on a problem Clarabel proves infeasible: no plan either way, counted, not failed), objective <= {:.0e} relative, inputs within {:.0e} m/s^2 (primal), our KKT residuals <= {:.0e}",
        reference_solver::OBJECTIVE_TOL,
        reference_solver::INPUT_TOL,
        reference_solver::RESIDUAL_TOL
    );
    if written > 0 {
        println!(
            "wrote {written} QPs to {}",
            dump.map_or(String::new(), |d| d.display().to_string())
        );
    }
    println!(
        "{}",
        if ok {
            "crosscheck: PASS"
        } else {
            "crosscheck: FAIL"
        }
    );
    Ok(ok)
}
