//! The `rocmpc traffic` batch: every ego insertion of every file, in parallel, and what it
//! writes (`summary.json`, `traffic.md`, a trace per at-fault collision, a plot per
//! scenario).
//!
//! Runs are independent and deterministic; they are collected in a fixed order (file,
//! replaced car, controller, plant), so the output does not depend on the number of threads.
//! `--shard K/N` keeps every N-th run of that order from the K-th on, so a large batch
//! splits across machines.

use crate::plant::PlantKind;
use crate::sim::{Controller, Percentiles};
use crate::traffic::{self, Forecasting, Recording, TrafficRun};
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What to run.
#[derive(Clone, Debug)]
pub struct Options {
    /// Controllers.
    pub controllers: Vec<Controller>,
    /// Plants.
    pub plants: Vec<PlantKind>,
    /// `(k, n)`: run number `i` is kept when `i % n == k - 1`.
    pub shard: (usize, usize),
    /// How the planners predict the recorded vehicles.
    pub forecasting: Forecasting,
}

/// A file that did not enter the batch.
#[derive(Clone, Debug, Serialize)]
pub struct Unreadable {
    /// The file.
    pub file: String,
    /// Why (names the element).
    pub error: String,
}

/// One scenario's road as the benchmark built it.
#[derive(Clone, Debug, Serialize)]
pub struct RoadInfo {
    /// Scenario.
    pub scenario: String,
    /// File.
    pub file: String,
    /// Through lanes.
    pub lanes: u8,
    /// Registered lane width, m.
    pub lane_width_m: f64,
    /// Lateral registration shift, m.
    pub shift_m: f64,
    /// R.m.s. distance of the tracks to lane centres, m.
    pub registration_rms_m: f64,
    /// Largest |curvature| of the profile, 1/m.
    pub max_abs_curvature: f64,
    /// Recorded vehicles.
    pub vehicles: usize,
    /// Of which the ego replaces.
    pub insertions: usize,
    /// Scenario length, s.
    pub duration_s: f64,
}

/// Everything a batch produced.
#[derive(Debug, Serialize)]
pub struct Batch {
    /// Roads built.
    pub roads: Vec<RoadInfo>,
    /// Files that could not be used.
    pub unreadable: Vec<Unreadable>,
    /// Runs, in the fixed order.
    pub runs: Vec<TrafficRun>,
    /// Shard `(k, n)`.
    pub shard: (usize, usize),
    /// The recordings, for the plots.
    #[serde(skip)]
    pub recordings: Vec<Recording>,
}

/// Totals over a set of runs.
#[derive(Clone, Debug, Serialize)]
pub struct Totals {
    /// Controller.
    pub controller: Controller,
    /// Plant.
    pub plant: PlantKind,
    /// Ego insertions.
    pub runs: usize,
    /// At-fault collisions.
    pub at_fault: usize,
    /// Not-at-fault collisions.
    pub not_at_fault: usize,
    /// Runs that ended on a refused scene.
    pub refused: usize,
    /// Planning steps.
    pub steps: usize,
    /// Minimal-risk fallback steps.
    pub fallback_steps: usize,
    /// Steps that continued the last solved plan.
    pub continued_steps: usize,
    /// Braking harder than 3 m/s^2 without a vehicle ahead requiring it, s (all runs).
    pub hard_braking_unrequired_s: f64,
    /// Runs with any such braking.
    pub runs_braking_unrequired: usize,
    /// Braking harder than 3 m/s^2 that a vehicle ahead required, s.
    pub hard_braking_required_s: f64,
    /// Smallest clearance of a run without collision, m.
    pub min_clearance_m: f64,
    /// Median over runs of the smallest time headway, s.
    pub median_min_headway_s: f64,
    /// Median over runs of ego distance / recorded driver's distance.
    pub median_distance_ratio: f64,
    /// Mean comfort score.
    pub comfort_score: f64,
    /// Largest |lateral acceleration|, m/s^2.
    pub max_abs_lateral_accel: f64,
    /// Largest |longitudinal acceleration|, m/s^2.
    pub max_abs_longitudinal_accel: f64,
    /// Step times over all runs, us.
    pub step_us: Percentiles,
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.retain(|x| x.is_finite());
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Braking beyond which a run gets a trace whatever required it, m/s^2 (the planner's
/// comfortable 3 m/s^2 and the physical 8 lie either side).
pub const EMERGENCY_BRAKING: f64 = 5.0;

/// Totals of the runs of one controller and plant.
pub fn totals(runs: &[&TrafficRun], controller: Controller, plant: PlantKind) -> Totals {
    let rs: Vec<&&TrafficRun> = runs
        .iter()
        .filter(|r| r.controller == controller && r.plant == plant)
        .collect();
    let times: Vec<f64> = rs
        .iter()
        .flat_map(|r| r.step_times.iter().copied())
        .collect();
    let fold = |f: &dyn Fn(&TrafficRun) -> f64| rs.iter().map(|r| f(r)).fold(0.0, f64::max);
    Totals {
        controller,
        plant,
        runs: rs.len(),
        at_fault: rs
            .iter()
            .filter(|r| r.collision.as_ref().is_some_and(|c| c.at_fault))
            .count(),
        not_at_fault: rs
            .iter()
            .filter(|r| r.collision.as_ref().is_some_and(|c| !c.at_fault))
            .count(),
        refused: rs.iter().filter(|r| r.refused.is_some()).count(),
        steps: rs.iter().map(|r| r.steps).sum(),
        fallback_steps: rs.iter().map(|r| r.fallback_steps).sum(),
        continued_steps: rs.iter().map(|r| r.continued_steps).sum(),
        hard_braking_unrequired_s: rs.iter().map(|r| r.hard_braking_unrequired_s).sum(),
        runs_braking_unrequired: rs
            .iter()
            .filter(|r| r.hard_braking_unrequired_s > 0.0)
            .count(),
        hard_braking_required_s: rs.iter().map(|r| r.hard_braking_required_s).sum(),
        min_clearance_m: rs
            .iter()
            .filter(|r| r.collision.is_none())
            .map(|r| r.min_clearance_m)
            .fold(f64::INFINITY, f64::min),
        median_min_headway_s: median(rs.iter().map(|r| r.min_headway_s).collect()),
        median_distance_ratio: median(
            rs.iter()
                .filter_map(|r| r.distance_m.map(|d| d / r.recorded_distance_m))
                .collect(),
        ),
        comfort_score: rs.iter().map(|r| r.comfort_score).sum::<f64>() / rs.len().max(1) as f64,
        max_abs_lateral_accel: fold(&|r| r.max_abs_lateral_accel),
        max_abs_longitudinal_accel: fold(&|r| r.max_abs_longitudinal_accel),
        step_us: Percentiles::of(&times),
    }
}

/// Parse `K/N` (1 <= K <= N).
///
/// # Errors
/// A message saying what was expected.
pub fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--shard {text:?}: expected K/N with 1 <= K <= N, e.g. 2/8");
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || n == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Read every file and run every insertion of the shard, in parallel with a progress bar.
pub fn run_batch(files: &[PathBuf], opt: &Options) -> Batch {
    let loaded: Vec<Result<Recording, Unreadable>> = files
        .par_iter()
        .map(|f| {
            Recording::load(f).map_err(|e| Unreadable {
                file: f.display().to_string(),
                error: e.to_string(),
            })
        })
        .collect();
    let mut recordings = Vec::new();
    let mut unreadable = Vec::new();
    for r in loaded {
        match r {
            Ok(rec) => recordings.push(rec),
            Err(u) => unreadable.push(u),
        }
    }
    let mut jobs = Vec::new();
    for (ri, rec) in recordings.iter().enumerate() {
        for car in rec.insertions() {
            for &c in &opt.controllers {
                for &p in &opt.plants {
                    jobs.push((ri, car, c, p));
                }
            }
        }
    }
    let (k, n) = opt.shard;
    let jobs: Vec<_> = jobs
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i % n == k - 1)
        .map(|(_, j)| j)
        .collect();
    let bar = ProgressBar::new(jobs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let results: Vec<Result<TrafficRun, Unreadable>> = jobs
        .par_iter()
        .map(|&(ri, car, c, p)| {
            let rec = &recordings[ri];
            let r = traffic::run(rec, car, c, p, opt.forecasting).map_err(|e| Unreadable {
                file: rec.file.clone(),
                error: format!("car {}: {e}", rec.tracks[car].id),
            });
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let mut runs = Vec::new();
    for r in results {
        match r {
            Ok(run) => runs.push(run),
            Err(u) => unreadable.push(u),
        }
    }
    let roads = recordings
        .iter()
        .map(|r| RoadInfo {
            scenario: r.name.clone(),
            file: r.file.clone(),
            lanes: r.frame.lanes,
            lane_width_m: r.frame.lane_width,
            shift_m: r.frame.shift,
            registration_rms_m: r.frame.registration_rms,
            max_abs_curvature: r.frame.max_abs_curvature(),
            vehicles: r.tracks.len(),
            insertions: r.insertions().len(),
            duration_s: r.end,
        })
        .collect();
    Batch {
        roads,
        unreadable,
        runs,
        shard: opt.shard,
        recordings,
    }
}

fn name(c: Controller, p: PlantKind) -> String {
    format!("{c:?} {p:?}").to_lowercase()
}

fn f2(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "-".to_owned()
    }
}

/// The totals table, one row per controller and plant, as Markdown.
pub fn totals_table(rows: &[Totals]) -> String {
    let mut s = String::from(
        "| planner | runs | at fault | not at fault | refused | fallback steps | continued steps | hard braking w/o reason (runs, s) | hard braking required (s) | min clearance (m) | median min headway (s) | distance vs driver | comfort | max abs a_lat | max abs a_lon | step p50 / p99 / max (us) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for t in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} of {} ({:.2} %) | {} | {}, {:.2} | {:.2} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.1} / {:.1} / {:.1} |",
            name(t.controller, t.plant),
            t.runs,
            t.at_fault,
            t.not_at_fault,
            t.refused,
            t.fallback_steps,
            t.steps,
            100.0 * t.fallback_steps as f64 / t.steps.max(1) as f64,
            t.continued_steps,
            t.runs_braking_unrequired,
            t.hard_braking_unrequired_s,
            t.hard_braking_required_s,
            f2(t.min_clearance_m),
            f2(t.median_min_headway_s),
            f2(t.median_distance_ratio),
            t.comfort_score,
            t.max_abs_lateral_accel,
            t.max_abs_longitudinal_accel,
            t.step_us.p50,
            t.step_us.p99,
            t.step_us.max,
        );
    }
    s
}

/// Totals per controller and plant present in `runs`.
pub fn all_totals(runs: &[&TrafficRun], opt: &Options) -> Vec<Totals> {
    let mut out = Vec::new();
    for &c in &opt.controllers {
        for &p in &opt.plants {
            out.push(totals(runs, c, p));
        }
    }
    out
}

/// Write `summary.json`, `traffic.md`, traces and plots into `dir`; returns the totals.
///
/// # Errors
/// I/O, serialisation and plotting errors.
pub fn write(
    dir: &Path,
    batch: &Batch,
    opt: &Options,
) -> Result<Vec<Totals>, Box<dyn std::error::Error>> {
    crate::output::create_dir(&dir.join("traces"))?;
    crate::output::create_dir(&dir.join("plots"))?;
    let all: Vec<&TrafficRun> = batch.runs.iter().collect();
    let totals = all_totals(&all, opt);
    crate::output::write_json(
        &dir.join("summary.json"),
        &serde_json::json!({
            "shard": batch.shard,
            "forecasting": opt.forecasting,
            "roads": batch.roads,
            "unreadable": batch.unreadable,
            "totals": totals,
            "runs": batch.runs,
        }),
    )?;
    let mut md = String::from("# Recorded traffic\n\n");
    let _ = writeln!(
        md,
        "Ego inserted in place of each recorded car in turn (`rocmpc traffic`); other vehicles replay their tracks and do not react. Shard {}/{}. The planners predict the other vehicles {}.\n",
        batch.shard.0,
        batch.shard.1,
        match opt.forecasting {
            Forecasting::ConstantVelocity => "at constant velocity (their own model)",
            Forecasting::Recorded =>
                "by their recorded future (`--forecast recorded`: the ideal prediction)",
        }
    );
    md.push_str("## All scenarios\n\n");
    md.push_str(&totals_table(&totals));
    md.push_str("\n## Roads\n\n| scenario | lanes | lane width (m) | registration shift (m) | rms to lane centre (m) | max abs curvature (1/m) | vehicles | insertions | duration (s) |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in &batch.roads {
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.5} | {} | {} | {:.1} |",
            r.scenario,
            r.lanes,
            r.lane_width_m,
            r.shift_m,
            r.registration_rms_m,
            r.max_abs_curvature,
            r.vehicles,
            r.insertions,
            r.duration_s
        );
    }
    if !batch.unreadable.is_empty() {
        md.push_str("\n## Not run\n\n");
        for u in &batch.unreadable {
            let _ = writeln!(md, "- `{}`: {}", u.file, u.error);
        }
    }
    for road in &batch.roads {
        let runs: Vec<&TrafficRun> = batch
            .runs
            .iter()
            .filter(|r| r.scenario == road.scenario)
            .collect();
        let _ = writeln!(md, "\n## {}\n", road.scenario);
        md.push_str(&totals_table(&all_totals(&runs, opt)));
        let _ = writeln!(md, "\n![{}](plots/{}.svg)", road.scenario, road.scenario);
    }
    let trace_file = |r: &TrafficRun| {
        format!(
            "traces/{}-{}-{}.json",
            r.scenario,
            r.replaced,
            name(r.controller, r.plant).replace(' ', "-")
        )
    };
    // A trace for every run a planning engineer would open: an at-fault collision, braking
    // harder than 3 m/s^2 that nothing ahead required, a fallback, or an emergency stop
    // (braking beyond EMERGENCY_BRAKING, required or not: why it came to that is worth
    // reading, e.g. an insertion 0.5 s behind a lead that brakes at 4 m/s^2).
    for r in batch.runs.iter().filter(|r| {
        r.collision.as_ref().is_some_and(|c| c.at_fault)
            || r.hard_braking_unrequired_s > 0.0
            || r.fallback_steps > 0
            || r.max_abs_longitudinal_accel > EMERGENCY_BRAKING
    }) {
        crate::output::write_json(
            &dir.join(trace_file(r)),
            &serde_json::json!({
                "scenario": r.scenario,
                "replaced": r.replaced,
                "controller": r.controller,
                "plant": r.plant,
                "host": r.host,
                "collision": r.collision,
                "scenes": r.scenes,
                "samples": r.samples,
            }),
        )?;
    }
    let faults: Vec<&TrafficRun> = batch
        .runs
        .iter()
        .filter(|r| r.collision.as_ref().is_some_and(|c| c.at_fault))
        .collect();
    md.push_str("\n## At-fault collisions\n\n");
    if faults.is_empty() {
        md.push_str("None.\n");
    } else {
        md.push_str("| scenario | replaced car | planner | t (s) | kind | other vehicle | trace |\n|---|---|---|---|---|---|---|\n");
    }
    for r in &faults {
        let Some(c) = &r.collision else { continue };
        let file = trace_file(r);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {:?} | {} | [{}]({}) |",
            r.scenario,
            r.replaced,
            name(r.controller, r.plant),
            c.t,
            c.kind,
            c.other,
            file,
            file
        );
    }
    let braking: Vec<&TrafficRun> = batch
        .runs
        .iter()
        .filter(|r| r.hard_braking_unrequired_s > 0.0)
        .collect();
    md.push_str("\n## Braking harder than 3 m/s^2 with nothing ahead requiring it\n\n");
    if braking.is_empty() {
        md.push_str("None.\n");
    } else {
        md.push_str(
            "| scenario | replaced car | planner | seconds | trace |\n|---|---|---|---|---|\n",
        );
    }
    for r in &braking {
        let file = trace_file(r);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | [{}]({}) |",
            r.scenario,
            r.replaced,
            name(r.controller, r.plant),
            r.hard_braking_unrequired_s,
            file,
            file
        );
    }
    crate::output::write(&dir.join("traffic.md"), md)?;
    for rec in &batch.recordings {
        let runs: Vec<&TrafficRun> = batch
            .runs
            .iter()
            .filter(|r| r.scenario == rec.name)
            .collect();
        plot(
            &dir.join("plots").join(format!("{}.svg", rec.name)),
            rec,
            &runs,
        )?;
    }
    Ok(totals)
}

/// The ego's paths among the recorded vehicles, in the road frame: recorded tracks grey, the
/// ego's paths of ROCMPC on the linear plant blue, every collision marked (red: at fault).
fn plot(
    file: &Path,
    rec: &Recording,
    runs: &[&TrafficRun],
) -> Result<(), Box<dyn std::error::Error>> {
    // Named when it cannot be written (plotters' error would not say which file).
    crate::output::create(file)?;
    let root = SVGBackend::new(file, (1400, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let (mut s0, mut s1) = (f64::INFINITY, f64::NEG_INFINITY);
    let recorded = rec
        .tracks
        .iter()
        .flat_map(|tr| tr.states.iter().map(|(s, _)| s.p));
    let driven = runs.iter().flat_map(|r| r.samples.iter().map(|x| x.s));
    for s in recorded.chain(driven) {
        s0 = s0.min(s);
        s1 = s1.max(s);
    }
    if !s0.is_finite() || s1 - s0 < 1.0 {
        (s0, s1) = (0.0, 100.0);
    }
    let w = rec.frame.width();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{}: ego paths (ROCMPC, linear) among recorded vehicles",
                rec.name
            ),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(s0..s1, -4.0..w + 1.0)?;
    chart
        .configure_mesh()
        .x_desc("s [m]")
        .y_desc("d [m]")
        .draw()?;
    for lane in 0..=rec.frame.lanes {
        let d = f64::from(lane) * rec.frame.lane_width;
        chart.draw_series(LineSeries::new([(s0, d), (s1, d)], BLACK.mix(0.4)))?;
    }
    for tr in &rec.tracks {
        chart.draw_series(LineSeries::new(
            tr.states.iter().map(|(s, d)| (s.p, d.p)),
            RGBColor(150, 150, 150).stroke_width(1),
        ))?;
    }
    for r in runs
        .iter()
        .filter(|r| r.controller == Controller::Rocmpc && r.plant == PlantKind::Linear)
    {
        chart.draw_series(LineSeries::new(
            r.samples.iter().map(|x| (x.s, x.d)),
            RGBColor(0, 90, 181).stroke_width(1),
        ))?;
    }
    for r in runs {
        if let (Some(c), Some(last)) = (&r.collision, r.samples.last()) {
            let colour = if c.at_fault {
                RGBColor(220, 50, 32)
            } else {
                RGBColor(230, 160, 0)
            };
            chart.draw_series(std::iter::once(Cross::new(
                (last.s, last.d),
                6,
                colour.stroke_width(2),
            )))?;
        }
    }
    root.present()?;
    Ok(())
}
