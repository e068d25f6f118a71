//! `rocmpc report`: every shipped scenario for both controllers on both plants, and
//! `report.md` with the paper's Tables 4-11 rebuilt beside the paper's values, the figures
//! (Figs. 10-13, 15-17) and `summary.json`. Every number in it comes from the run that wrote
//! it.

use crate::decision_map;
use crate::output;
use crate::plant::PlantKind;
use crate::plot;
use crate::scenario::{self, Family, Scenario};
use crate::sim::{self, Controller, Options, Run, Summary, PREEMPTED_OVER_P99};
use std::fmt::Write as _;
use std::path::Path;

struct Entry {
    sc: Scenario,
    runs: Vec<Run>,
}

impl Entry {
    fn get(&self, c: Controller, p: PlantKind) -> Option<&Run> {
        self.runs
            .iter()
            .find(|r| r.summary.controller == c && r.summary.plant == p)
    }
}

/// The smallest gap between the host's footprint and another car's that counts as clear in a
/// scenario that can be avoided, m: about what a door mirror reaches beyond the body (the
/// footprints are the bodies' rectangles, mirrors left out), so a smaller gap is a touch in a
/// real car.
pub const SAFE_CLEARANCE_M: f64 = 0.2;

/// Does a run show what its scenario expects? The problems found, none when it does: contact
/// or a gap under [`SAFE_CLEARANCE_M`] where the scenario can be avoided, leaving the road, the
/// expected decision never taken (or a stationary blockage not stopped for), overtaking where
/// it should not (or not where it should), and more fallback steps or harder braking than the
/// scenario allows.
pub fn meets_expectations(sc: &Scenario, s: &Summary) -> Vec<String> {
    let mut problems = Vec::new();
    if sc.expect.avoidable && s.collision {
        problems.push("collision".to_string());
    } else if sc.expect.avoidable && s.min_clearance_m < SAFE_CLEARANCE_M {
        problems.push(format!(
            "clearance {:.2} m (at least {SAFE_CLEARANCE_M})",
            s.min_clearance_m
        ));
    }
    if let Some(k) = s.left_road_at_step {
        problems.push(format!("left the road at step {k}"));
    }
    let (want, overtakes) = match s.controller {
        Controller::Rocmpc => (&sc.expect.rocmpc_decision, sc.expect.rocmpc_overtakes),
        Controller::Mpc => (&sc.expect.mpc_decision, sc.expect.mpc_overtakes),
    };
    match overtakes {
        Some(true) if !s.overtook => problems.push("did not overtake".to_string()),
        Some(false) if s.overtook => problems.push("overtook".to_string()),
        _ => {}
    }
    if let Some(n) = sc.expect.max_fallback_steps {
        if s.fallback_steps > n {
            problems.push(format!("{} fallback steps (at most {n})", s.fallback_steps));
        }
    }
    if let Some(b) = sc.expect.max_braking_mps2 {
        if s.max_braking_mps2 > b + 1e-9 {
            problems.push(format!(
                "braked at {:.2} m/s^2 (at most {b})",
                s.max_braking_mps2
            ));
        }
    }
    if let Some(a) = sc.expect.max_lateral_accel_mps2 {
        if s.max_abs_lateral_accel > a + 1e-9 {
            problems.push(format!(
                "lateral acceleration {:.2} m/s^2 (at most {a})",
                s.max_abs_lateral_accel
            ));
        }
    }
    if let Some(want) = want {
        let seen = match want.as_str() {
            "brake" => s.brake_steps > 0,
            _ => s.steer_steps > 0,
        };
        if !seen {
            problems.push(format!("never decided {want}"));
        }
        if want == "brake"
            && s.min_speed_mps > 0.5
            && sc.obstacles.iter().all(|o| o.speed_kmh == 0.0)
        {
            problems.push("did not stop".to_string());
        }
    }
    problems
}

fn cpu() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".to_string())
}

/// `p50 / p99 / max` of a run's step times, the maximum marked * where it looks preempted.
fn times(s: &Summary) -> String {
    let t = &s.solve_us;
    let mark = if s.max_looks_preempted { "*" } else { "" };
    format!("{:.1} / {:.1} / {:.1}{mark}", t.p50, t.p99, t.max)
}

/// A clearance, m, or "-" for a run with no obstacle to be clear of (its summary holds NaN).
fn clearance(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "-".into()
    }
}

fn fmt_ratio(a: f64, b: f64) -> String {
    if b > 0.0 {
        format!("{:.2}x", a / b)
    } else {
        "-".into()
    }
}

/// Run everything and write the report into `out`.
///
/// # Errors
/// Loading, simulating, plotting or writing.
pub fn write(out: &Path) -> Result<(), Box<dyn std::error::Error>> {
    crate::output::create_dir(out)?;
    let figs = out.join("figures");
    crate::output::create_dir(&figs)?;
    let shipped = scenario::shipped()?;
    let combos = [
        (Controller::Rocmpc, PlantKind::Linear),
        (Controller::Mpc, PlantKind::Linear),
        (Controller::Rocmpc, PlantKind::Bicycle),
        (Controller::Mpc, PlantKind::Bicycle),
    ];
    let bar = indicatif::ProgressBar::new((shipped.len() * combos.len()) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    // Off a terminal the bar is hidden: a line per scenario says how far the report is.
    let lines = !std::io::IsTerminal::is_terminal(&std::io::stderr());
    let total = shipped.len();
    let mut entries = Vec::new();
    for (i, (_, sc)) in shipped.into_iter().enumerate() {
        if lines {
            eprintln!("report: scenario {}/{total}: {}", i + 1, sc.name);
        }
        let mut runs = Vec::new();
        for (controller, plant) in combos {
            bar.set_message(format!("{} {controller:?} {plant:?}", sc.name));
            runs.push(sim::run(
                &sc,
                Options {
                    controller,
                    plant,
                    crosscheck: false,
                    keep_qps: false,
                },
            )?);
            bar.inc(1);
        }
        entries.push(Entry { sc, runs });
    }
    bar.finish_and_clear();
    let summaries: Vec<&Summary> = entries
        .iter()
        .flat_map(|e| e.runs.iter().map(|r| &r.summary))
        .collect();
    output::write_json(&out.join("summary.json"), &summaries)?;

    let mut md = String::new();
    let date = std::process::Command::new("date")
        .arg("-u")
        .arg("+%Y-%m-%d %H:%M UTC")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    writeln!(md, "# rocmpc report\n")?;
    writeln!(
        md,
        "Written by `rocmpc report --out {}` on {date}, on {} ({} cores). Every number below \
         comes from this run. Step times are wall-clock times of single planning calls in a \
         release build on a shared machine: compare the ratios within this report, not the \
         absolute values across machines (`cargo bench --bench latency` measures the worst case \
         properly).\n",
        out.display(),
        cpu(),
        std::thread::available_parallelism().map_or(0, |n| n.get())
    )?;
    writeln!(
        md,
        "- **Plants.** *linear*: the planner's own double integrator (the paper's MATLAB set-up). \
         *bicycle*: a dynamic bicycle model with Pacejka tyres tracking the plan, plus a \
         quarter-car over a road profile (the role CarSim played).\n\
         - **Comfort.** *standard*: ISO 2631-1 W_d / W_k filters, 1 s running r.m.s., factors \
         1/1/1 (seated comfort). *paper*: the paper's eq. 10 with constant weights 1.4/1.4/1.0 on \
         unfiltered accelerations. Both scored per 25 ms sample by Table 2 with the upper-limit \
         rule (see `host/src/comfort.rs`).\n\
         - **Paper values** are MATLAB milliseconds on an i7-4770; ours are microseconds.\n"
    )?;

    // Safety.
    writeln!(md, "## Safety: every run\n")?;
    writeln!(
        md,
        "| scenario | controller | plant | collision | min clearance [m] | decision | fallback steps | max lat. accel [m/s²] | final lane error [m] | expectations |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|")?;
    let (mut total, mut met, mut collisions) = (0, 0, 0);
    for e in &entries {
        for r in &e.runs {
            let s = &r.summary;
            let problems = meets_expectations(&e.sc, s);
            total += 1;
            met += usize::from(problems.is_empty());
            collisions += usize::from(s.collision);
            writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {} |",
                s.scenario,
                s.controller,
                s.plant,
                if s.collision { "**yes**" } else { "no" },
                clearance(s.min_clearance_m),
                s.decision,
                s.fallback_steps,
                s.max_abs_lateral_accel,
                s.final_lane_error_m,
                if problems.is_empty() {
                    "met".to_string()
                } else {
                    format!("**{}**", problems.join(", "))
                }
            )?;
        }
    }
    writeln!(
        md,
        "\n{met} of {total} runs meet their scenario's expectations; {collisions} collisions. \
         A run meets them when, in a scenario that can be avoided, the host never touches another \
         car and keeps at least {SAFE_CLEARANCE_M} m from every one (clearance: the smallest gap \
         between footprints over the run, 0 at contact), stays on the road, takes the decision \
         the scenario expects (and stops short of a blockage it must brake for), overtakes \
         exactly where it should, and stays within the scenario's fallback and braking limits \
         where it sets them.\n"
    )?;
    // What a margin must cover: how far each plant ends up from its plan one planning step
    // later (issue 13, item 4).
    writeln!(md, "How far across the road the plant is from its plan one planning step after the plan was made (`|d - d_planned|` at t + Ts, solved steps; the worst run's p99 and the largest over every run of the plant). Each cycle replans from where the plant is, so this is the error a lateral margin must cover per cycle; an overshoot that builds up over several cycles (the bicycle's lag in a late swerve) does not show in it:\n\n| plant | p99 [m] | max [m] |\n|---|---|---|")?;
    for plant in [PlantKind::Linear, PlantKind::Bicycle] {
        let sums: Vec<&Summary> = entries
            .iter()
            .flat_map(|e| e.runs.iter().map(|r| &r.summary))
            .filter(|s| s.plant == plant)
            .collect();
        let worst = |f: &dyn Fn(&Summary) -> f64| sums.iter().map(|s| f(s)).fold(0.0, f64::max);
        writeln!(
            md,
            "| {plant} | {:.3} | {:.3} |",
            worst(&|s| s.tracking_error_d_m.p99),
            worst(&|s| s.tracking_error_d_m.max),
        )?;
    }
    writeln!(md)?;

    // Timing tables.
    writeln!(md, "## Step times\n\nThe tables below time each planning call of a run once, wall clock: the maximum of a single call on a shared machine is often a preemption, not the planner's cost. A maximum marked * looks like one: over {PREEMPTED_OVER_P99} times the run's p99 while its solver iterations were no more than the run's p99. The worst case is measured by `cargo bench --bench latency` (fastest of 5 replays per step) and, free of timing noise, by `cargo bench --bench counts` (instructions).\n")?;
    ratio_by_qps(&mut md, &entries)?;
    let timing = |md: &mut String, title: &str, fam: &[Family]| -> std::fmt::Result {
        writeln!(md, "## {title}\n")?;
        writeln!(
            md,
            "| case | paper MPC [ms] | paper ROCMPC [ms] | paper ratio | MPC p50 / p99 / max [us] | ROCMPC p50 / p99 / max [us] | ratio of medians | QPs per step MPC / ROCMPC |"
        )?;
        writeln!(md, "|---|---|---|---|---|---|---|---|")?;
        for e in entries.iter().filter(|e| fam.contains(&e.sc.family)) {
            let (Some(m), Some(r)) = (
                e.get(Controller::Mpc, PlantKind::Linear),
                e.get(Controller::Rocmpc, PlantKind::Linear),
            ) else {
                continue;
            };
            let p = e.sc.paper.clone().unwrap_or_default();
            let (pm, pr) = (
                p.mpc_ms.unwrap_or(f64::NAN),
                p.rocmpc_ms.unwrap_or(f64::NAN),
            );
            writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {:.1} / {:.1} |",
                e.sc.name,
                if pm.is_nan() {
                    "-".into()
                } else {
                    format!("{pm:.2}")
                },
                if pr.is_nan() {
                    "-".into()
                } else {
                    format!("{pr:.2}")
                },
                if pm.is_nan() {
                    "-".into()
                } else {
                    fmt_ratio(pm, pr)
                },
                times(&m.summary),
                times(&r.summary),
                fmt_ratio(m.summary.solve_us.p50, r.summary.solve_us.p50),
                m.summary.qps_per_step,
                r.summary.qps_per_step,
            )?;
        }
        writeln!(md)
    };
    timing(
        &mut md,
        "Table 4: stationary obstacle (scenario 1), step time, linear plant",
        &[Family::Stationary],
    )?;
    timing(
        &mut md,
        "Table 5: obstacle straight ahead (scenario 2), step time, linear plant",
        &[Family::Straight],
    )?;
    timing(
        &mut md,
        "Scenarios 3 and 4 (cut-in, cut-out), step time, linear plant (the paper gives no table)",
        &[Family::CutIn, Family::CutOut],
    )?;
    timing(
        &mut md,
        "Table 8: curved road, step time, linear plant",
        &[Family::Curved],
    )?;
    timing(
        &mut md,
        "Table 10: three obstacles, step time, linear plant",
        &[Family::Multi],
    )?;
    timing(
        &mut md,
        "Three-lane road, step time, linear plant",
        &[Family::ThreeLane],
    )?;

    // Comfort.
    let comfort = |md: &mut String,
                   title: &str,
                   plant: PlantKind,
                   names: &[&str]|
     -> std::fmt::Result {
        writeln!(md, "## {title}\n")?;
        writeln!(md, "| scenario | controller | score (standard) | score (paper mode) | share 10 / 8 / 6 / 4 / 2 / 0, standard | share, paper mode | lateral accel. peak / r.m.s. [m/s²] | lateral jerk peak / r.m.s. [m/s³] | lateral sickness dose [m/s^1.5] |")?;
        writeln!(md, "|---|---|---|---|---|---|---|---|---|")?;
        for e in entries
            .iter()
            .filter(|e| names.contains(&e.sc.name.as_str()))
        {
            for c in [Controller::Mpc, Controller::Rocmpc] {
                if let Some(r) = e.get(c, plant) {
                    let s = &r.summary;
                    let pct = |b: &[f64; 6]| {
                        b.iter()
                            .map(|x| format!("{:.0}", x * 100.0))
                            .collect::<Vec<_>>()
                            .join(" / ")
                    };
                    let m = &s.manoeuvre;
                    writeln!(
                        md,
                        "| {} | {} | {:.2} | {:.2} | {} | {} | {:.2} / {:.3} | {:.2} / {:.3} | {:.3} |",
                        s.scenario,
                        c,
                        s.comfort_score,
                        s.comfort_score_paper,
                        pct(&s.comfort_bands),
                        pct(&s.comfort_bands_paper),
                        m.a_peak,
                        m.a_rms,
                        m.jerk_peak,
                        m.jerk_rms,
                        s.lateral_msdv
                    )?;
                }
            }
        }
        writeln!(md)
    };
    comfort(
        &mut md,
        "Table 6: comfort, linear plant (paper, MATLAB: scenario 1 MPC 6.81 / ROCMPC 7.15; scenario 2 7.52 / 8.13)",
        PlantKind::Linear,
        &["s1-stationary-car", "s2-straight-car-50"],
    )?;
    comfort(
        &mut md,
        "Table 7: comfort, bicycle plant with vertical model (paper, CarSim: scenario 1 MPC 8.24 / ROCMPC 8.31; scenario 2 8.48 / 8.63)",
        PlantKind::Bicycle,
        &["s1-stationary-car", "s2-straight-car-50"],
    )?;
    separation(
        &mut md,
        &entries,
        &["s1-stationary-car", "s2-straight-car-50"],
    )?;
    comfort(
        &mut md,
        "Table 9: comfort on the curved road (the paper's Table 9 repeats Table 8's timings; these are the first curved-road comfort figures), bicycle plant",
        PlantKind::Bicycle,
        &["curved-s2-van", "curved-s3-van", "curved-s4-van"],
    )?;
    writeln!(md, "In paper mode the accelerations are not filtered, so on the curve the constant sideways acceleration the curve itself asks for (v^2 times the curvature) counts in full, sample after sample: that, not the manoeuvres, is what scores the curved runs near 2 in paper mode. The standard's W_d removes it (a constant lies below its 0.4 Hz band limit), and the lateral measures are taken in the road frame, without it.\n")?;

    // Decisions.
    writeln!(
        md,
        "## Table 11: steer or brake (TTC 1.00 s, overlap 50 %)\n"
    )?;
    writeln!(md, "| scenario | paper MPC | paper ROCMPC | ours MPC | ours ROCMPC | min clearance MPC / ROCMPC [m] | min speed MPC / ROCMPC [m/s] |")?;
    writeln!(md, "|---|---|---|---|---|---|---|")?;
    // What each planner did with the car ahead: passed it, or stayed behind (braking).
    let outcome = |s: &Summary| {
        if s.overtook && s.steer_steps > 0 {
            "steered past"
        } else {
            s.decision
        }
    };
    let mut split = None;
    for e in entries.iter().filter(|e| e.sc.family == Family::Braking) {
        let (Some(m), Some(r)) = (
            e.get(Controller::Mpc, PlantKind::Linear),
            e.get(Controller::Rocmpc, PlantKind::Linear),
        ) else {
            continue;
        };
        let p = e.sc.paper.clone().unwrap_or_default();
        if e.sc.name == "braking-60" {
            split = Some(outcome(&r.summary) == "steered past" && !m.summary.overtook);
        }
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} / {} | {:.1} / {:.1} |",
            e.sc.name,
            p.mpc_decision.unwrap_or_else(|| "-".into()),
            p.rocmpc_decision.unwrap_or_else(|| "-".into()),
            outcome(&m.summary),
            outcome(&r.summary),
            clearance(m.summary.min_clearance_m),
            clearance(r.summary.min_clearance_m),
            m.summary.min_speed_mps,
            r.summary.min_speed_mps
        )?;
    }
    let verdict = match split {
        Some(true) => {
            "At 60 km/h the paper's split is reproduced: enumerated MPC stays behind, while \
             ROCMPC begins its pass by following (it stays behind the car until the step from \
             which the lane change is within reach) and then steers past."
        }
        _ => {
            "The paper's split at 60 km/h (MPC brakes, ROCMPC steers) is not reproduced in this \
             run."
        }
    };
    writeln!(
        md,
        "\nBoth planners share the decision rule of Table 3; \"steered past\" means the host \
         ended ahead of the car. {verdict}\n"
    )?;

    // The sweep behind Table 11's "initial position was adjusted".
    if let Some(base) = entries.iter().find(|e| e.sc.name == "braking-70") {
        if lines {
            eprintln!("report: Table 11 decision map");
        }
        let cells = decision_map::sweep(&base.sc)?;
        decision_map::write(&mut md, &figs, &base.sc, &cells)?;
    }

    // Figures.
    writeln!(md, "## Figures\n")?;
    let fig = |md: &mut String,
               name: &str,
               file: &str,
               caption: &str,
               plant: PlantKind|
     -> Result<(), Box<dyn std::error::Error>> {
        if let Some(e) = entries.iter().find(|e| e.sc.name == name) {
            let runs: Vec<(&str, &Run)> = [
                (Controller::Rocmpc, "ROCMPC"),
                (Controller::Mpc, "enumerated MPC"),
            ]
            .iter()
            .filter_map(|(c, n)| e.get(*c, plant).map(|r| (*n, r)))
            .collect();
            plot::paths(
                &figs.join(file),
                &format!("{caption}: {name}, {plant} plant, road frame"),
                &e.sc,
                &runs,
            )?;
            writeln!(
                md,
                "![{caption}](figures/{file})\n\n*{caption}. Scenario `{name}` ({}), {plant} plant. \
                 The host's centre path under ROCMPC and under enumerated MPC in the road frame \
                 (s along the road, d across it{}), ROCMPC's output boxes, the footprints of \
                 ROCMPC's host (outline) and of every obstacle (filled) at five instants, one \
                 colour per instant, and a marker at every contact and fallback step (the \
                 legend gives their counts).*\n",
                e.sc.description,
                if e.sc.road.curvature_per_m != 0.0 {
                    "; the curve unrolled, so the manoeuvres stay visible"
                } else {
                    ""
                }
            )?;
        }
        Ok(())
    };
    fig(
        &mut md,
        "s1-stationary-car",
        "fig10-11-stationary-paths.svg",
        "Figs. 10-11: stationary obstacle, paths and output boxes",
        PlantKind::Linear,
    )?;
    if let Some(e) = entries.iter().find(|e| e.sc.name == "s1-stationary-car") {
        // One line per controller of `value` over time, on `plant`.
        let per_controller =
            |plant: PlantKind, value: fn(&sim::Sample) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
                [
                    (Controller::Rocmpc, "ROCMPC"),
                    (Controller::Mpc, "enumerated MPC"),
                ]
                .iter()
                .filter_map(|(c, n)| {
                    e.get(*c, plant).map(|r| {
                        (
                            n.to_string(),
                            r.samples.iter().map(|s| (s.t, value(s))).collect(),
                        )
                    })
                })
                .collect()
            };
        let lines = per_controller(PlantKind::Linear, |s| s.vd);
        plot::series(
            &figs.join("fig12-lateral-velocity.svg"),
            "Fig. 12: lateral velocity, s1-stationary-car, linear plant",
            "v_d [m/s]",
            &lines,
        )?;
        writeln!(md, "![Fig. 12](figures/fig12-lateral-velocity.svg)\n\n*Fig. 12. Scenario `s1-stationary-car`, linear plant: the host's lateral speed in the road frame under ROCMPC and under enumerated MPC (where the two coincide, the thinner line lies on the thicker one).*\n")?;
        let lines = per_controller(PlantKind::Bicycle, |s| s.a_w);
        plot::series(
            &figs.join("comfort-scenario1-bicycle.svg"),
            "a_w (ISO 2631-1 filters, 1 s running r.m.s.), s1-stationary-car, bicycle plant",
            "a_w [m/s^2]",
            &lines,
        )?;
        writeln!(md, "![comfort](figures/comfort-scenario1-bicycle.svg)\n\n*Scenario `s1-stationary-car`, bicycle plant with the quarter car over the road profile: the standard's a_w (W_d, W_d, W_k filters, 1 s running r.m.s., seated-comfort factors) under ROCMPC and under enumerated MPC.*\n")?;
    }
    for (name, file) in [
        ("s2-straight-car-50", "fig13-scenario2-paths.svg"),
        ("s3-cutin-car-50", "fig13-scenario3-paths.svg"),
        ("s4-cutout-car-50", "fig13-scenario4-paths.svg"),
    ] {
        fig(
            &mut md,
            name,
            file,
            "Fig. 13: dynamic obstacle",
            PlantKind::Linear,
        )?;
    }
    for (name, file) in [
        ("curved-s2-van", "fig15-16-curved-s2.svg"),
        ("curved-s3-van", "fig15-16-curved-s3.svg"),
        ("curved-s4-van", "fig15-16-curved-s4.svg"),
    ] {
        fig(
            &mut md,
            name,
            file,
            "Figs. 15-16: curved road",
            PlantKind::Bicycle,
        )?;
    }
    for (name, file) in [
        ("multi-s1", "fig17-multi-s1.svg"),
        ("multi-s2", "fig17-multi-s2.svg"),
        ("multi-s3", "fig17-multi-s3.svg"),
        ("multi-s4", "fig17-multi-s4.svg"),
    ] {
        fig(
            &mut md,
            name,
            file,
            "Fig. 17: three obstacles",
            PlantKind::Linear,
        )?;
    }
    crate::output::write(&out.join("report.md"), md)?;
    Ok(())
}

/// Why the measured MPC / ROCMPC step-time ratio is what it is: over the linear-plant runs,
/// the median ratio of median step times, and for each planner the share of planning steps
/// that solved more than one pair of axis QPs (for MPC: more than one path to enumerate).
fn ratio_by_qps(md: &mut String, entries: &[Entry]) -> std::fmt::Result {
    let mut ratios = Vec::new();
    let (mut steps, mut multi) = ([0usize; 2], [0usize; 2]);
    for e in entries {
        let (Some(m), Some(r)) = (
            e.get(Controller::Mpc, PlantKind::Linear),
            e.get(Controller::Rocmpc, PlantKind::Linear),
        ) else {
            continue;
        };
        if r.summary.solve_us.p50 > 0.0 {
            ratios.push(m.summary.solve_us.p50 / r.summary.solve_us.p50);
        }
        for (i, run) in [m, r].into_iter().enumerate() {
            steps[i] += run.steps.len();
            multi[i] += run.steps.iter().filter(|s| s.qps > 2).count();
        }
    }
    ratios.sort_by(f64::total_cmp);
    let n = ratios.len();
    if n == 0 {
        return Ok(());
    }
    let share = |i: usize| 100.0 * multi[i] as f64 / steps[i].max(1) as f64;
    writeln!(
        md,
        "Over the {n} linear-plant runs, the median MPC / ROCMPC ratio of median step times is {:.2} (from {:.2} to {:.2}). Enumerated MPC solved more than one pair of axis QPs (more than one path) in {:.1} % of its planning steps, ROCMPC (its retries) in {:.1} %: in most steps of these scenarios no obstacle is in range of a side choice, so enumerated MPC has a single path, both planners solve one pair of QPs and share the rest of the step's work (prediction, the box, the side choice), and the ratio stays near 1. The paper's 1.3-1.5 (MATLAB, milliseconds) is not reproduced.\n",
        0.5 * (ratios[(n - 1) / 2] + ratios[n / 2]),
        ratios[0],
        ratios[n - 1],
        share(0),
        share(1),
    )
}

/// Why the standard's score cannot tell the planners apart.
const SCORE_NOTE: &str = "The standard's score cannot tell planners apart on these runs: W_d weights the lateral axis from its 0.4 Hz band limit up, and a lane change lasting seconds (0.2-0.3 Hz) lies mostly below it, so what the score sees is the road's roughness through W_k on the bicycle plant (a_w between 0.315 and 0.63: a score of 8) and next to nothing on the linear plant, which has no vertical motion (a_w under 0.315: 10). That is why most runs score 10.00 on the linear plant and 8.00 on the bicycle in standard mode (the shares in the tables above).";

/// What the lateral sickness dose is, and what it is not.
const DOSE_NOTE: &str = "The sickness dose is ISO 2631-1's motion sickness dose value (square root of the time integral of the squared W_f-weighted acceleration) of the lateral acceleration felt: W_f weights 0.1-0.5 Hz, where a lane change lies, but the standard defines it for vertical motion only and relates it to sickness only there, so here it is an index to compare planners on the same run, not a prediction of how many passengers would be sick.";

/// Which comfort measure tells the planners apart on the paper's comfort scenarios
/// (`names`, both plants): for each measure, the median over the scenario-plant pairs of
/// MPC's figure over ROCMPC's (a score is higher when better, so its ratio is inverted),
/// and the measure furthest from 1 named.
fn separation(md: &mut String, entries: &[Entry], names: &[&str]) -> std::fmt::Result {
    type Measure = (&'static str, fn(&Summary) -> f64, bool);
    let measures: [Measure; 7] = [
        ("comfort score (standard)", |s| s.comfort_score, true),
        (
            "comfort score (paper mode)",
            |s| s.comfort_score_paper,
            true,
        ),
        ("peak lateral acceleration", |s| s.manoeuvre.a_peak, false),
        ("r.m.s. lateral acceleration", |s| s.manoeuvre.a_rms, false),
        ("peak lateral jerk", |s| s.manoeuvre.jerk_peak, false),
        ("r.m.s. lateral jerk", |s| s.manoeuvre.jerk_rms, false),
        ("lateral sickness dose (W_f)", |s| s.lateral_msdv, false),
    ];
    let mut rows = Vec::new();
    for (name, f, higher_better) in measures {
        let mut ratios: Vec<f64> = entries
            .iter()
            .filter(|e| names.contains(&e.sc.name.as_str()))
            .flat_map(|e| {
                [PlantKind::Linear, PlantKind::Bicycle].map(|p| {
                    let (m, r) = (e.get(Controller::Mpc, p)?, e.get(Controller::Rocmpc, p)?);
                    let (m, r) = (f(&m.summary), f(&r.summary));
                    let ratio = if higher_better { r / m } else { m / r };
                    ratio.is_finite().then_some(ratio)
                })
            })
            .flatten()
            .collect();
        if ratios.is_empty() {
            continue;
        }
        ratios.sort_by(f64::total_cmp);
        let (lo, hi) = (ratios[0], ratios[ratios.len() - 1]);
        let n = ratios.len();
        let median = 0.5 * (ratios[(n - 1) / 2] + ratios[n / 2]);
        rows.push((name, median, lo, hi, n));
    }
    writeln!(md, "### Which measure tells the planners apart\n")?;
    writeln!(md, "Median over the scenario-plant pairs of Tables 6 and 7 of how much worse enumerated MPC is than ROCMPC (MPC / ROCMPC for the lateral measures; ROCMPC / MPC for the scores, which grow when better): 1 means no difference.\n")?;
    writeln!(
        md,
        "| measure | MPC worse by (median ratio) | smallest / largest ratio | pairs |"
    )?;
    writeln!(md, "|---|---|---|---|")?;
    for (name, ratio, lo, hi, n) in &rows {
        writeln!(md, "| {name} | {ratio:.3} | {lo:.3} / {hi:.3} | {n} |")?;
    }
    // Within half a percent everywhere, the two planners drove alike.
    let alike = rows
        .iter()
        .all(|r| (r.2 - 1.0).abs() < 0.005 && (r.3 - 1.0).abs() < 0.005);
    if alike {
        writeln!(md, "\n{SCORE_NOTE}")?;
        writeln!(md, "\nNo measure separates them here: every ratio is within half a percent of 1. With one obstacle in each of these scenarios, both planners pass on the same side towards the same lateral reference (the target lane, or the corridor the obstacle leaves where that excludes it) and solve the same QPs; ROCMPC's box about its previous plan does not bind, so the plans coincide. The paper's differences (Table 6: 6.81 against 7.15 and 7.52 against 8.13) are not reproduced. Where the planners can differ is the decision: see Table 11's map below. {DOSE_NOTE}\n")?;
        return Ok(());
    }
    if let Some((name, ratio, lo, _, _)) = rows
        .iter()
        .max_by(|a, b| a.1.ln().abs().total_cmp(&b.1.ln().abs()))
    {
        let uniform = if *lo < 1.0 {
            format!(" It does not separate them uniformly: in one pair MPC's figure is {lo:.3} of ROCMPC's.")
        } else {
            String::new()
        };
        writeln!(md, "\nThe measure that separates them most is the {name} ({ratio:.3}).{uniform} {SCORE_NOTE} The lateral measures are the road frame's lateral acceleration per planning step and its change per step: a curve's own sideways acceleration is not in them. {DOSE_NOTE}\n")?;
    }
    Ok(())
}
