//! Table 11 as a decision map. The paper's Table 11 rests on "obstacle initial position was
//! adjusted": ROCMPC steers where enumerated MPC brakes because it starts steering earlier.
//! One start position per speed cannot show that, so the report sweeps the initial gap
//! against the obstacle's speed, host at 80 km/h in the right lane of two, a car ahead in its
//! lane, for both planners on both plants, and draws the outcomes.

use crate::plant::PlantKind;
use crate::scenario::{Behaviour, Class, Expect, ObstacleSpec, Scenario};
use crate::sim::{self, Controller, Options, SimError};
use plotters::prelude::*;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Bumper-to-bumper gaps at the start, m: 2 to 80 in 2 m steps.
pub fn gaps_m() -> impl Iterator<Item = f64> {
    (1..=40).map(|i| 2.0 * f64::from(i))
}

/// The obstacle's speeds, km/h: 40 to 75 in 5 km/h steps (at the host's 80 km/h the gap
/// never closes, so there is nothing to decide).
pub fn speeds_kmh() -> impl Iterator<Item = f64> {
    (0..8).map(|i| 40.0 + 5.0 * f64::from(i))
}

/// First value, step and last value of an evenly spaced sweep axis (`gaps_m`, `speeds_kmh`),
/// for the text and the figure.
fn span(xs: impl Iterator<Item = f64>) -> (f64, f64, f64) {
    let xs: Vec<f64> = xs.collect();
    let (first, last) = (xs.first().copied(), xs.last().copied());
    let step = xs.get(1).zip(first).map_or(1.0, |(b, a)| b - a);
    (first.unwrap_or(0.0), step, last.unwrap_or(0.0))
}

/// Time a run goes on after the host would have closed the initial gap at its start speed,
/// s: room for the pass or the braking and what follows.
const AFTER_CLOSING_S: f64 = 20.0;

/// What the host did with the car ahead.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Outcome {
    /// Ended ahead of it, having steered: passed it.
    SteeredClear,
    /// Stayed behind it without contact (braked or followed).
    BrakedClear,
    /// Touched it.
    Collided,
}

impl Outcome {
    fn mark(self) -> char {
        match self {
            Outcome::SteeredClear => 'S',
            Outcome::BrakedClear => 'B',
            Outcome::Collided => 'X',
        }
    }
}

/// One run of the sweep.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Cell {
    /// Planner.
    pub controller: Controller,
    /// Plant.
    pub plant: PlantKind,
    /// Obstacle speed, km/h.
    pub speed_kmh: f64,
    /// Initial bumper-to-bumper gap, m.
    pub gap_m: f64,
    /// What happened.
    pub outcome: Outcome,
    /// Smallest clearance of the run, m.
    pub min_clearance_m: f64,
    /// Steps on the fallback.
    pub fallback_steps: usize,
}

/// The scenario of one cell: `base` (the shipped `braking-70`: host 80 km/h, right lane of
/// two 3 m lanes, paper settings) with its car ahead placed at `gap_m` and driving at
/// `speed_kmh`.
pub fn scenario(base: &Scenario, gap_m: f64, speed_kmh: f64) -> Scenario {
    let mut sc = base.clone();
    let host = sc.host.size();
    let car = ObstacleSpec {
        class: Some(Class::PassengerCar),
        length_m: None,
        width_m: None,
        s_m: 0.0,
        lane: sc.host.lane,
        speed_kmh,
        behaviour: Behaviour::Straight,
        target_lane: None,
        change_start_s: 0.0,
        change_duration_s: 0.0,
    };
    let s_m = gap_m + 0.5 * (host.length + car.size().length);
    sc.obstacles = vec![ObstacleSpec { s_m, ..car }];
    sc.name = format!("map-{speed_kmh:.0}kmh-{gap_m:.0}m");
    // Long enough to close the gap at the start speeds and then pass: at 75 km/h and 80 m
    // the host needs 58 s to close.
    let (v_host, v_car) = (sc.host.speed_kmh / 3.6, speed_kmh / 3.6);
    let seconds = gap_m / (v_host - v_car).max(0.1) + AFTER_CLOSING_S;
    sc.steps = (seconds / sim::settings(&sc).ts).ceil() as usize;
    sc.road.length_m = sc.road.length_m.max(v_host * seconds + 500.0);
    sc.paper = None;
    sc.expect = Expect::default();
    sc
}

/// Every cell, for both planners on both plants, in parallel.
///
/// # Errors
/// The first run that fails to simulate.
pub fn sweep(base: &Scenario) -> Result<Vec<Cell>, SimError> {
    let mut jobs = Vec::new();
    for plant in [PlantKind::Linear, PlantKind::Bicycle] {
        for controller in [Controller::Rocmpc, Controller::Mpc] {
            for speed_kmh in speeds_kmh() {
                for gap_m in gaps_m() {
                    jobs.push((controller, plant, speed_kmh, gap_m));
                }
            }
        }
    }
    jobs.into_par_iter()
        .map(|(controller, plant, speed_kmh, gap_m)| {
            cell(base, controller, plant, speed_kmh, gap_m)
        })
        .collect()
}

/// One cell: `controller` on `plant` with the car ahead at `gap_m` and `speed_kmh`.
///
/// # Errors
/// The run fails to simulate.
pub fn cell(
    base: &Scenario,
    controller: Controller,
    plant: PlantKind,
    speed_kmh: f64,
    gap_m: f64,
) -> Result<Cell, SimError> {
    let run = sim::run(
        &scenario(base, gap_m, speed_kmh),
        Options {
            controller,
            plant,
            crosscheck: false,
            keep_qps: false,
        },
    )?;
    let s = &run.summary;
    let outcome = if s.collision {
        Outcome::Collided
    } else if s.overtook && s.steer_steps > 0 {
        Outcome::SteeredClear
    } else {
        Outcome::BrakedClear
    };
    Ok(Cell {
        controller,
        plant,
        speed_kmh,
        gap_m,
        outcome,
        min_clearance_m: s.min_clearance_m,
        fallback_steps: s.fallback_steps,
    })
}

fn cells_of(
    cells: &[Cell],
    controller: Controller,
    plant: PlantKind,
    speed_kmh: f64,
) -> impl Iterator<Item = &Cell> {
    cells
        .iter()
        .filter(move |c| c.controller == controller && c.plant == plant && c.speed_kmh == speed_kmh)
}

/// The smallest gap at which `controller` steered clear at `speed_kmh` on `plant`.
pub fn smallest_steering_gap(
    cells: &[Cell],
    controller: Controller,
    plant: PlantKind,
    speed_kmh: f64,
) -> Option<f64> {
    cells_of(cells, controller, plant, speed_kmh)
        .filter(|c| c.outcome == Outcome::SteeredClear)
        .map(|c| c.gap_m)
        .min_by(f64::total_cmp)
}

/// The report's section: the maps as text (one row per speed, one mark per gap), the
/// smallest steering gaps side by side, what that says about the paper's claim, and the
/// figure `figures/table11-decision-map.svg`.
///
/// # Errors
/// Writing the figure.
pub fn write(
    md: &mut String,
    figs: &Path,
    base: &Scenario,
    cells: &[Cell],
) -> Result<(), Box<dyn std::error::Error>> {
    let ((g0, dg, g1), (v0, dv, v1)) = (span(gaps_m()), span(speeds_kmh()));
    writeln!(
        md,
        "## Table 11 as a decision map\n\nHost at {:.0} km/h in the right lane of two, a car \
         ahead in its lane at {v0:.0}-{v1:.0} km/h ({dv:.0} km/h steps), the initial \
         bumper-to-bumper gap swept from {g0:.0} to {g1:.0} m in {dg:.0} m steps; each run lasts \
         until {AFTER_CLOSING_S:.0} s after the host would close the gap at the start speeds. \
         S = steered clear (ended ahead of the car, having steered), B = braked clear (stayed \
         behind without contact), X = collided. One column per gap, {g0:.0} m first.\n",
        base.host.speed_kmh
    )?;
    let mut counts = String::new();
    for plant in [PlantKind::Linear, PlantKind::Bicycle] {
        for (controller, name) in [
            (Controller::Mpc, "enumerated MPC"),
            (Controller::Rocmpc, "ROCMPC"),
        ] {
            writeln!(md, "{name}, {plant} plant:\n\n```")?;
            for v in speeds_kmh() {
                let row: String = cells_of(cells, controller, plant, v)
                    .map(|c| c.outcome.mark())
                    .collect();
                writeln!(md, "{v:>3.0} km/h  {row}")?;
            }
            writeln!(md, "```\n")?;
            let mine = || {
                cells
                    .iter()
                    .filter(|c| c.controller == controller && c.plant == plant)
            };
            let of = |o| mine().filter(|c| c.outcome == o).count();
            let fallback: usize = mine().map(|c| c.fallback_steps).sum();
            writeln!(
                counts,
                "| {name} | {plant} | {} | {} | {} | {fallback} |",
                of(Outcome::SteeredClear),
                of(Outcome::BrakedClear),
                of(Outcome::Collided)
            )?;
        }
    }
    writeln!(
        md,
        "| planner | plant | steered clear | braked clear | collided | fallback steps |\n|---|---|---|---|---|---|\n{counts}"
    )?;
    writeln!(
        md,
        "Smallest initial gap at which each planner still steered clear [m] (- where it never did):\n\n\
         | obstacle [km/h] | MPC linear | ROCMPC linear | MPC bicycle | ROCMPC bicycle |\n|---|---|---|---|---|"
    )?;
    let gap = |c, p, v| {
        smallest_steering_gap(cells, c, p, v).map_or_else(|| "-".to_string(), |g| format!("{g:.0}"))
    };
    // Speeds at which ROCMPC steers clear from a smaller gap than MPC, and the reverse.
    let (mut earlier, mut later, mut same) = (0, 0, 0);
    for v in speeds_kmh() {
        writeln!(
            md,
            "| {v:.0} | {} | {} | {} | {} |",
            gap(Controller::Mpc, PlantKind::Linear, v),
            gap(Controller::Rocmpc, PlantKind::Linear, v),
            gap(Controller::Mpc, PlantKind::Bicycle, v),
            gap(Controller::Rocmpc, PlantKind::Bicycle, v)
        )?;
        for p in [PlantKind::Linear, PlantKind::Bicycle] {
            let r = smallest_steering_gap(cells, Controller::Rocmpc, p, v).unwrap_or(f64::INFINITY);
            let m = smallest_steering_gap(cells, Controller::Mpc, p, v).unwrap_or(f64::INFINITY);
            if r < m {
                earlier += 1;
            } else if r > m {
                later += 1;
            } else {
                same += 1;
            }
        }
    }
    // Collisions beside what braking could do at all: at the planner's full braking from the
    // first instant the closing stops within dv^2 / (2 |a_min|) (the rate limit on the
    // input makes the real figure a little longer).
    let a_min = sim::settings(base).longitudinal_limits.a_min.abs();
    writeln!(
        md,
        "\nGaps [m] at which a run collided, beside the distance in which braking at the full \
         {a_min:.1} m/s^2 from the first instant stops the closing (shorter gaps cannot be \
         braked for):\n\n\
         | obstacle [km/h] | closing stopped within [m] | MPC linear | ROCMPC linear | MPC bicycle | ROCMPC bicycle |\n|---|---|---|---|---|---|"
    )?;
    for v in speeds_kmh() {
        let dv = (base.host.speed_kmh - v) / 3.6;
        let hit = |c, p| {
            let gaps: Vec<String> = cells_of(cells, c, p, v)
                .filter(|x| x.outcome == Outcome::Collided)
                .map(|x| format!("{:.0}", x.gap_m))
                .collect();
            if gaps.is_empty() {
                "-".to_string()
            } else {
                gaps.join(", ")
            }
        };
        writeln!(
            md,
            "| {v:.0} | {:.1} | {} | {} | {} | {} |",
            dv * dv / (2.0 * a_min),
            hit(Controller::Mpc, PlantKind::Linear),
            hit(Controller::Rocmpc, PlantKind::Linear),
            hit(Controller::Mpc, PlantKind::Bicycle),
            hit(Controller::Rocmpc, PlantKind::Bicycle)
        )?;
    }
    writeln!(
        md,
        "\nThe paper's claim (Table 11) is that ROCMPC steers where MPC must brake. Over the {} \
         speed-plant pairs of this sweep, ROCMPC steers clear from a smaller gap than MPC in \
         {earlier}, from a larger one in {later}, and from the same gap (or neither ever \
         does) in {same}.\n",
        earlier + later + same
    )?;
    figure(&figs.join("table11-decision-map.svg"), cells)?;
    writeln!(
        md,
        "![Table 11 as a decision map](figures/table11-decision-map.svg)\n\n*Table 11 as a \
         decision map: one cell per run, the initial gap across and the obstacle's speed up, \
         for enumerated MPC (left) and ROCMPC (right) on the linear plant (top) and the \
         bicycle plant (bottom); green where the host steered past without contact, blue \
         where it braked and stayed behind without contact, red where it collided. Each \
         planner's boundary is where green begins.*\n"
    )?;
    Ok(())
}

/// Four panels (planner x plant), one cell per run, coloured by outcome.
fn figure(file: &Path, cells: &[Cell]) -> Result<(), Box<dyn std::error::Error>> {
    let ((g0, dg, g1), (v0, dv, v1)) = (span(gaps_m()), span(speeds_kmh()));
    // Named when it cannot be written (plotters' error would not say which file).
    crate::output::create(file)?;
    let root = SVGBackend::new(file, (1100, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 2));
    let layout = [
        (
            Controller::Mpc,
            PlantKind::Linear,
            "enumerated MPC, linear plant",
        ),
        (
            Controller::Rocmpc,
            PlantKind::Linear,
            "ROCMPC, linear plant",
        ),
        (
            Controller::Mpc,
            PlantKind::Bicycle,
            "enumerated MPC, bicycle plant",
        ),
        (
            Controller::Rocmpc,
            PlantKind::Bicycle,
            "ROCMPC, bicycle plant",
        ),
    ];
    for (area, (controller, plant, title)) in panels.iter().zip(layout) {
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{title}: green steered, blue braked, red collided"),
                ("sans-serif", 15),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(
                (g0 - 0.5 * dg)..(g1 + 0.5 * dg),
                (v0 - 0.5 * dv)..(v1 + 0.5 * dv),
            )?;
        chart
            .configure_mesh()
            .x_desc("initial gap [m]")
            .y_desc("obstacle [km/h]")
            .draw()?;
        chart.draw_series(
            cells
                .iter()
                .filter(|c| c.controller == controller && c.plant == plant)
                .map(|c| {
                    let colour = match c.outcome {
                        Outcome::SteeredClear => GREEN.mix(0.7),
                        Outcome::BrakedClear => BLUE.mix(0.5),
                        Outcome::Collided => RED.mix(0.8),
                    };
                    Rectangle::new(
                        [
                            (c.gap_m - 0.5 * dg, c.speed_kmh - 0.5 * dv),
                            (c.gap_m + 0.5 * dg, c.speed_kmh + 0.5 * dv),
                        ],
                        colour.filled(),
                    )
                }),
        )?;
    }
    root.present()?;
    Ok(())
}
