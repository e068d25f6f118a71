//! The `rocmpc` command: list the shipped scenarios, simulate one, rebuild the paper's
//! report, cross-check the solver against Clarabel.

use clap::{Parser, Subcommand};
use rocmpc_host::plant::PlantKind;
use rocmpc_host::sim::{self, Controller, Options};
use rocmpc_host::{crosscheck, output, report, scenario, traffic_report};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "rocmpc",
    version,
    about = "ROCMPC obstacle-avoidance planner: simulation, report, cross-check"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Controllers {
    Rocmpc,
    Mpc,
    Both,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Plants {
    Linear,
    Bicycle,
    Both,
}

impl Controllers {
    fn list(self) -> Vec<Controller> {
        match self {
            Controllers::Rocmpc => vec![Controller::Rocmpc],
            Controllers::Mpc => vec![Controller::Mpc],
            Controllers::Both => vec![Controller::Rocmpc, Controller::Mpc],
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// List the shipped scenarios.
    Scenarios,
    /// Run one scenario (a shipped name or a TOML file). Exits 1 when a run collides, misses
    /// its `[expect]` (as `report` checks) or fails the cross-check, saying which; 2 on an
    /// error.
    Simulate {
        /// Scenario name or path.
        scenario: String,
        /// Controller(s).
        #[arg(long, value_enum, default_value = "both")]
        controller: Controllers,
        /// Plant.
        #[arg(long, value_enum, default_value = "linear")]
        plant: PlantKind,
        /// Output directory for CSV, summary.json and plots.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Re-solve every ROCMPC QP with Clarabel and report the worst deviation.
        #[arg(long)]
        crosscheck: bool,
    },
    /// Run the paper's whole set and write report.md, plots and summary.json.
    Report {
        /// Output directory.
        #[arg(long, default_value = "out/report")]
        out: PathBuf,
    },
    /// Recorded traffic: insert the ego in place of each recorded car of each CommonRoad file
    /// in turn and drive it with the planners; writes summary.json, traffic.md, traces of
    /// at-fault collisions and a plot per scenario.
    Traffic {
        /// CommonRoad files (.xml or .xml.gz).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out/traffic")]
        out: PathBuf,
        /// Controller(s).
        #[arg(long, value_enum, default_value = "both")]
        controller: Controllers,
        /// Plant(s).
        #[arg(long, value_enum, default_value = "both")]
        plant: Plants,
        /// Run only shard K of N (K/N, 1-based), for array jobs.
        #[arg(long, default_value = "1/1", value_parser = rocmpc_host::traffic_report::parse_shard)]
        shard: (usize, usize),
        /// How the planners predict the recorded vehicles.
        #[arg(long, value_enum, default_value = "constant-velocity")]
        forecast: rocmpc_host::traffic::Forecasting,
    },
    /// Replay a trace written by `traffic` through a fresh planner and print each step's
    /// status, sides and control.
    Replay {
        /// The trace (JSON).
        trace: PathBuf,
        /// Controller (default: the trace's).
        #[arg(long, value_enum)]
        controller: Option<Controllers>,
    },
    /// Solve QPs from the shipped scenarios and perturbations with both solvers; non-zero
    /// exit when any case is outside tolerance.
    Crosscheck {
        /// Random perturbation cases, solved after every QP of every shipped scenario (those
        /// are always solved, so `--cases 0` still checks them).
        #[arg(long, default_value_t = 2000)]
        cases: usize,
        /// Seed of the perturbations.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Write every QP with both answers as JSON here.
        #[arg(long)]
        dump: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("rocmpc: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, Box<dyn std::error::Error>> {
    match cli.command {
        Command::Scenarios => {
            for (path, sc) in scenario::shipped()? {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                // The family as a file writes it (`cut-in`, not `cutin`).
                let family = serde_json::to_value(sc.family)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default();
                println!("{stem:<26} {family:<11} {}", sc.description);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Simulate {
            scenario: name,
            controller,
            plant,
            out,
            crosscheck,
        } => {
            let sc = scenario::resolve(&name)?;
            let controllers = controller.list();
            let mut summaries = Vec::new();
            let mut failed = false;
            for c in controllers {
                let opt = Options {
                    controller: c,
                    plant,
                    crosscheck,
                    keep_qps: false,
                };
                let r = sim::run(&sc, opt)?;
                println!("{}", output::one_line(&r.summary));
                if let Some(x) = &r.summary.crosscheck {
                    failed |= x.failures > 0;
                }
                // What `report` checks, so a script can rely on the exit status.
                let mut problems = report::meets_expectations(&sc, &r.summary);
                if r.summary.collision && !problems.iter().any(|p| p == "collision") {
                    problems.push("collision".to_string());
                }
                if !problems.is_empty() {
                    eprintln!(
                        "rocmpc simulate: {} {:?} {:?}: {}",
                        sc.name,
                        c,
                        plant,
                        problems.join(", ")
                    );
                    failed = true;
                }
                if let Some(dir) = &out {
                    output::write_run(dir, &sc, &r)?;
                }
                summaries.push(r.summary);
            }
            if let Some(dir) = &out {
                output::write_json(&dir.join("summary.json"), &summaries)?;
                println!("wrote {}", dir.display());
            }
            Ok(if failed {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            })
        }
        Command::Report { out } => {
            report::write(&out)?;
            println!("wrote {}", out.join("report.md").display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Traffic {
            files,
            out,
            controller,
            plant,
            shard,
            forecast,
        } => {
            let opt = traffic_report::Options {
                controllers: controller.list(),
                plants: match plant {
                    Plants::Linear => vec![PlantKind::Linear],
                    Plants::Bicycle => vec![PlantKind::Bicycle],
                    Plants::Both => vec![PlantKind::Linear, PlantKind::Bicycle],
                },
                shard,
                forecasting: forecast,
            };
            let batch = traffic_report::run_batch(&files, &opt);
            for u in &batch.unreadable {
                eprintln!("rocmpc traffic: not run: {}: {}", u.file, u.error);
            }
            let totals = traffic_report::write(&out, &batch, &opt)?;
            print!("{}", traffic_report::totals_table(&totals));
            println!("wrote {}", out.join("traffic.md").display());
            Ok(if batch.recordings.is_empty() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            })
        }
        Command::Replay { trace, controller } => {
            let text = std::fs::read_to_string(&trace)?;
            let tr: rocmpc_host::traffic::Trace =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", trace.display()))?;
            let c = match controller {
                Some(Controllers::Mpc) => Controller::Mpc,
                Some(_) => Controller::Rocmpc,
                None => tr.controller,
            };
            for r in rocmpc_host::traffic::replay(&tr, c)? {
                let e = r.record.ego;
                print!(
                    "step {:>3} t {:>6.2} ego s {:>7.2} v {:>5.2} d {:>5.2} vd {:>5.2} | recorded {:<24}",
                    r.record.step, r.record.time, e[0], e[1], e[2], e[3], r.record.status
                );
                match r.plan {
                    Ok(p) => {
                        print!(
                            " | now {:<24} u ({:>5.2}, {:>5.2}) sides",
                            format!("{:?}", p.status).to_lowercase(),
                            p.control.a_s,
                            p.control.a_d
                        );
                        for (id, side) in &p.sides {
                            print!(" {id}:{side:?}");
                        }
                        println!();
                    }
                    Err(err) => println!(" | refused: {err}"),
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Crosscheck { cases, seed, dump } => {
            eprintln!(
                "crosscheck: every QP of the shipped scenarios (ROCMPC, both plants), then {cases} random cases"
            );
            let ok = crosscheck::run(cases, seed, dump.as_deref())?;
            Ok(if ok {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            })
        }
    }
}
