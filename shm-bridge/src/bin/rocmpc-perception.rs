//! `rocmpc-perception`: replays a scenario in real time as sensor frames over iceoryx2.
//!
//! Every frame is loaned from the publisher, measured in place and sent, then the event
//! service is notified (the node's deadline runs on those notifications). Plans coming back
//! close the loop: the simulated host applies the newest one.

use clap::Parser;
use rand::{RngExt, SeedableRng};
use rocmpc_shm_bridge::clock::monotonic_ns;
use rocmpc_shm_bridge::frame::SensorFrame;
use rocmpc_shm_bridge::node::NodeSettings;
use rocmpc_shm_bridge::service::{sleep_until, Bridge};
use rocmpc_shm_bridge::world::{corrupt, Fault, FaultKind, World, BURST};
use std::process::ExitCode;
use std::time::Duration;

/// Frames sent without a plan coming back after which the planner counts as lost: the node
/// answers every frame, and a missed deadline (1.5 periods) too, so three frames without any
/// plan is not scheduling noise.
const LOST_AFTER_FRAMES: u64 = 3;

/// Replay a scenario as sensor frames.
#[derive(Parser, Debug)]
#[command(version)]
struct Args {
    /// Shipped scenario name (as `rocmpc scenarios` lists) or a TOML file.
    #[arg(long, default_value = "s2-straight-van-80")]
    scenario: String,
    /// Bridge prefix (service names and iceoryx2 files); the node must use the same.
    #[arg(long, default_value = "rocmpc")]
    prefix: String,
    /// Frames per second.
    #[arg(long, default_value_t = 40.0)]
    rate_hz: f64,
    /// The node's nominal period, ms (sets the event service deadline; the node must use
    /// the same). Defaults to the period of `--rate-hz`.
    #[arg(long)]
    period_ms: Option<f64>,
    /// Publish this many frames, then exit (0: until SIGINT or SIGTERM).
    #[arg(long, default_value_t = 0)]
    frames: u64,
    /// Publish this many frames, then stay alive without publishing (a hung sensor).
    #[arg(long)]
    stop_after: Option<u64>,
    /// Skip sending every K-th frame (its sequence number is used up: the node sees a gap).
    #[arg(long)]
    drop_every: Option<u64>,
    /// Delay each send by a uniform random 0..J ms.
    #[arg(long, default_value_t = 0.0)]
    jitter_ms: f64,
    /// Seed of the jitter.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Inject a fault: FRAME:KIND, KIND one of version, count, nan, clock-back, stale,
    /// duplicate, burst. Repeatable.
    #[arg(long)]
    fault: Vec<Fault>,
}

fn main() -> ExitCode {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rocmpc-perception: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    if !(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 100_000.0) {
        return Err(format!("--rate-hz {}: expected 0 < rate <= 100000", args.rate_hz).into());
    }
    if !(args.jitter_ms.is_finite() && args.jitter_ms >= 0.0) {
        return Err(format!("--jitter-ms {}: expected >= 0", args.jitter_ms).into());
    }
    if args.drop_every == Some(0) {
        return Err("--drop-every 0: expected >= 1".into());
    }
    let scenario = rocmpc_host::scenario::resolve(&args.scenario)?;
    let period_ns = (1e9 / args.rate_hz) as u64;
    let nominal_ns = args.period_ms.map_or(period_ns, |ms| (ms * 1e6) as u64);
    let deadline_ns = NodeSettings::for_period(nominal_ns).deadline_ns();
    // A rate slower than the deadline makes the node answer every frame's gap with a safe
    // stop (--rate-hz 20 against --period-ms 25 was 55 stops for 69 frames).
    if period_ns > deadline_ns {
        return Err(format!(
            "--rate-hz {} (a frame every {:.1} ms) misses the deadline of {:.1} ms that --period-ms {} sets: expected a rate of at least {:.1} Hz, or the same period on both sides",
            args.rate_hz,
            period_ns as f64 * 1e-6,
            deadline_ns as f64 * 1e-6,
            nominal_ns as f64 * 1e-6,
            1e9 / deadline_ns as f64
        )
        .into());
    }
    let deadline = Duration::from_nanos(deadline_ns);
    let bridge = Bridge::new(&args.prefix)?;
    let node = bridge.node("rocmpc-perception")?;
    // A perception restarted after a crash clears what its predecessor left.
    let cleaned = node.try_cleanup_dead_nodes();
    let ports = bridge.perception_ports(&node, deadline)?;
    let mut world = World::new(scenario);
    let mut rng = rand::rngs::StdRng::seed_from_u64(args.seed);
    let start = monotonic_ns();
    let mut last_timestamp = 0;
    let (mut sent, mut dropped) = (0u64, 0u64);
    // Plans seen, and frames sent since the last one: a planner that stops answering is
    // reported (once per loss, and when plans resume), and the total is printed at exit.
    let (mut plans, mut since_plan, mut lost, mut unanswered) = (0u64, 0u64, false, 0u64);
    let mut sequence = 0u64;
    let mut last_cleanup = start;
    eprintln!(
        "rocmpc-perception: publishing {} at {} Hz on {}/rocmpc/sensor (removed {} dead nodes)",
        args.scenario, args.rate_hz, args.prefix, cleaned.cleanups
    );
    let limit = args.stop_after.unwrap_or(args.frames);
    let mut frame = 0u64;
    let outcome = loop {
        if limit > 0 && frame >= limit {
            break Ok(());
        }
        let jitter = if args.jitter_ms > 0.0 {
            (rng.random::<f64>() * args.jitter_ms * 1e6) as u64
        } else {
            0
        };
        let due = start + frame * period_ns + jitter;
        let now = monotonic_ns();
        if due > now {
            if let Err(e) = sleep_until(&node, due) {
                break Err(e);
            }
        }
        while let Ok(Some(plan)) = ports.plans.receive() {
            world.apply(plan.payload());
            plans += 1;
            if lost {
                eprintln!("rocmpc-perception: plans resumed after {since_plan} frames without one");
                lost = false;
            }
            since_plan = 0;
        }
        if since_plan >= LOST_AFTER_FRAMES {
            unanswered += 1;
            if !lost {
                eprintln!(
                    "rocmpc-perception: no plan for the last {since_plan} frames: is the planner node on {}/rocmpc running?",
                    args.prefix
                );
                lost = true;
            }
        }
        let fault = args.fault.iter().find(|f| f.frame == frame).map(|f| f.kind);
        let drop = args.drop_every.is_some_and(|k| (frame + 1) % k == 0);
        let now = monotonic_ns();
        world.advance_to((now - start) as f64 * 1e-9);
        if drop {
            dropped += 1;
        } else {
            let mut timestamp = now.max(last_timestamp + 1);
            match fault {
                Some(FaultKind::ClockBack) => {
                    timestamp = last_timestamp.saturating_sub(100_000_000)
                }
                Some(FaultKind::Stale) => {
                    // Measured now, sent 100 ms later: a perception pipeline that lagged.
                    if let Err(e) = sleep_until(&node, monotonic_ns() + 100_000_000) {
                        break Err(e);
                    }
                }
                _ => {}
            }
            let copies = match fault {
                Some(FaultKind::Duplicate) => 2,
                _ => 1,
            };
            for _ in 0..copies {
                send(&ports, &world, sequence, timestamp, fault)?;
                sent += 1;
            }
            since_plan += 1;
            if fault != Some(FaultKind::ClockBack) {
                last_timestamp = timestamp;
            }
            if fault == Some(FaultKind::Burst) {
                for _ in 0..BURST {
                    sequence += 1;
                    last_timestamp = monotonic_ns().max(last_timestamp + 1);
                    send(&ports, &world, sequence, last_timestamp, None)?;
                    sent += 1;
                }
            }
        }
        sequence += 1;
        frame += 1;
        if now - last_cleanup > 1_000_000_000 {
            // A planner node that died leaves a subscriber that fills up; remove it.
            node.try_cleanup_dead_nodes();
            last_cleanup = now;
        }
    };
    eprintln!(
        "rocmpc-perception: sent {sent} frames, dropped {dropped}, last sequence {}, plans received {plans}, frames sent with no plan for {LOST_AFTER_FRAMES} frames {unanswered}",
        sequence.saturating_sub(1)
    );
    if outcome.is_ok() && args.stop_after.is_some() {
        eprintln!("rocmpc-perception: silent until SIGINT or SIGTERM");
        // Returns only on a termination request.
        let _ = sleep_until(&node, u64::MAX);
    }
    // A termination request ends the process cleanly: iceoryx2 removes its resources on drop.
    Ok(())
}

fn send(
    ports: &rocmpc_shm_bridge::service::PerceptionPorts,
    world: &World,
    sequence: u64,
    timestamp: u64,
    fault: Option<FaultKind>,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut sample = ports
        .sensor
        .loan()
        .map_err(|e| format!("loan a sensor sample: {e:?}"))?;
    let f: &mut SensorFrame = sample.payload_mut();
    world.measure(sequence, timestamp, f);
    if let Some(kind) = fault {
        corrupt(kind, f);
    }
    sample
        .send()
        .map_err(|e| format!("send a sensor frame: {e:?}"))?;
    // A late notification still reaches the node; only the deadline contract was broken,
    // and the node is the one that acts on that.
    let _ = ports.notifier.notify();
    Ok(())
}
