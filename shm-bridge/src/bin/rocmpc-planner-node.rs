//! `rocmpc-planner-node`: plans every sensor frame perception publishes and publishes the
//! plan, with deadline monitoring.
//!
//! One WaitSet drives the process: perception's notifications with the deadline attached
//! (a missed deadline is answered with the safe stop and triggers the removal of dead
//! iceoryx2 nodes, so a perception killed with SIGKILL leaves nothing behind), and a
//! one-second interval for the health report (health topic and a line on stderr).

use clap::Parser;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use rocmpc_shm_bridge::clock::monotonic_ns;
use rocmpc_shm_bridge::frame::{HealthFrame, PlanFrame};
use rocmpc_shm_bridge::node::{NodeSettings, PlannerNode};
use rocmpc_shm_bridge::service::{Bridge, Ipc, NodePorts};
use std::process::ExitCode;
use std::time::Duration;

/// Plan sensor frames into plan frames.
#[derive(Parser, Debug)]
#[command(version)]
struct Args {
    /// Bridge prefix; perception must use the same.
    #[arg(long, default_value = "rocmpc")]
    prefix: String,
    /// Perception's period, ms (the deadline is 1.5 periods).
    #[arg(long, default_value_t = 25.0)]
    period_ms: f64,
    /// Planner settings from this scenario's `[host]` and `[planner]` (default: the paper's
    /// settings for a passenger car).
    #[arg(long)]
    scenario: Option<String>,
    /// A frame older than this is stale, ms (default: two periods).
    #[arg(long)]
    max_age_ms: Option<f64>,
    /// Planning budget, us (default: a tenth of the period).
    #[arg(long)]
    budget_us: Option<f64>,
    /// Health report interval, ms.
    #[arg(long, default_value_t = 1000)]
    health_ms: u64,
}

fn main() -> ExitCode {
    set_log_level_from_env_or(LogLevel::Error);
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rocmpc-planner-node: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A time given in `unit` (`ns_per_unit` ns each) as ns, within `[lo, hi]` of that unit (a
/// sub-microsecond period gave a deadline of 0.0 ms; the message names the range checked).
fn time_in(x: f64, name: &str, (lo, hi): (f64, f64), unit: (&str, f64)) -> Result<u64, String> {
    if x.is_finite() && (lo..=hi).contains(&x) {
        Ok((x * unit.1).round() as u64)
    } else {
        Err(format!(
            "{name} {x}: expected a time in [{lo}, {hi}] {}",
            unit.0
        ))
    }
}

const MS: (&str, f64) = ("ms", 1e6);
const US: (&str, f64) = ("us", 1e3);

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    // Perception rates of 1 to 1000 Hz; a frame may be up to a minute old; a plan may take
    // from 1 ns (a test that makes every plan late) to a second.
    let period = time_in(args.period_ms, "--period-ms", (1.0, 1000.0), MS)?;
    let mut settings = NodeSettings::for_period(period);
    if let Some(ms) = args.max_age_ms {
        settings.max_age_ns = time_in(ms, "--max-age-ms", (0.001, 60_000.0), MS)?;
    }
    if let Some(us) = args.budget_us {
        settings.budget_ns = time_in(us, "--budget-us", (0.001, 1e6), US)?;
    }
    if args.health_ms == 0 {
        return Err("--health-ms 0: expected >= 1".into());
    }
    let planner_settings = match &args.scenario {
        Some(s) => rocmpc_host::sim::settings(&rocmpc_host::scenario::resolve(s)?),
        None => rocmpc_core::Settings::paper(),
    };
    let mut logic = PlannerNode::new(planner_settings, settings)?;
    let deadline = Duration::from_nanos(settings.deadline_ns());
    let bridge = Bridge::new(&args.prefix)?;
    let node = bridge.node("rocmpc-planner-node")?;
    logic.cleaned(node.try_cleanup_dead_nodes().cleanups);
    let ports = bridge.node_ports(&node, deadline)?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Ipc>()
        .map_err(|e| format!("create waitset: {e:?}"))?;
    let frames = waitset
        .attach_deadline(&ports.listener, deadline)
        .map_err(|e| format!("attach the deadline: {e:?}"))?;
    let tick = waitset
        .attach_interval(Duration::from_millis(args.health_ms))
        .map_err(|e| format!("attach the health interval: {e:?}"))?;
    eprintln!(
        "rocmpc-planner-node: ready on {}/rocmpc/sensor, deadline {:.1} ms, max age {:.1} ms, budget {:.1} us",
        args.prefix,
        deadline.as_secs_f64() * 1e3,
        settings.max_age_ns as f64 * 1e-6,
        settings.budget_ns as f64 * 1e-3
    );
    let mut failure: Option<String> = None;
    let mut on_event = |id: WaitSetAttachmentId<Ipc>| {
        let step = if id.has_event_from(&frames) {
            // Consume the notifications, then every frame that is there (a notification may
            // stand for several frames, or arrive before its frame is visible).
            let _ = ports.listener.try_wait(|_| {});
            drain(&ports, &mut logic).map(|_| ())
        } else if id.has_missed_deadline(&frames) {
            match drain(&ports, &mut logic) {
                Ok(0) if logic.awaiting_first_frame() => Ok(()),
                Ok(0) => {
                    let r = publish(&ports, |out| logic.deadline_missed(monotonic_ns(), out));
                    logic.cleaned(node.try_cleanup_dead_nodes().cleanups);
                    r
                }
                other => other.map(|_| ()),
            }
        } else if id.has_event_from(&tick) {
            report(&ports, &logic.health(monotonic_ns()), "")
        } else {
            Ok(())
        };
        match step {
            Ok(()) => CallbackProgression::Continue,
            Err(e) => {
                failure = Some(e);
                CallbackProgression::Stop
            }
        }
    };
    // iceoryx2 reports any signal that interrupts the wait as `Interrupt`: SIGINT, but also
    // the SIGCONT after a SIGSTOP (EINTR), which is no request to end. The next wait begins
    // by checking for a termination request (SIGINT or SIGTERM), so an interrupt is waited
    // on again and only a real request ends the loop. Bound: one more wait per interrupting
    // signal.
    let result = loop {
        let r = waitset
            .wait_and_process(&mut on_event)
            .map_err(|e| format!("waitset: {e:?}"))?;
        if r != WaitSetRunResult::Interrupt {
            break r;
        }
    };
    if let Some(e) = failure {
        return Err(e.into());
    }
    let why = match result {
        WaitSetRunResult::TerminationRequest => "SIGINT or SIGTERM",
        _ => "stop",
    };
    report(&ports, &logic.health(monotonic_ns()), why)?;
    Ok(())
}

/// Answer every frame waiting in the subscriber; how many.
fn drain(ports: &NodePorts, logic: &mut PlannerNode) -> Result<usize, String> {
    let mut n = 0;
    loop {
        let sample = match ports.sensor.receive() {
            Ok(Some(s)) => s,
            Ok(None) => return Ok(n),
            Err(e) => return Err(format!("receive a sensor frame: {e:?}")),
        };
        let now = monotonic_ns();
        let source = sample.header().publisher_id().value();
        publish(ports, |out| {
            logic.answer(sample.payload(), source, now, out)
        })?;
        n += 1;
    }
}

/// Loan a plan sample, let `fill` write it in place, stamp and send it.
fn publish(ports: &NodePorts, fill: impl FnOnce(&mut PlanFrame)) -> Result<(), String> {
    let mut sample = ports
        .plans
        .loan()
        .map_err(|e| format!("loan a plan sample: {e:?}"))?;
    let out = sample.payload_mut();
    fill(out);
    out.published_ns = monotonic_ns();
    sample.send().map_err(|e| format!("send a plan: {e:?}"))?;
    // Consumers wait on this instead of polling.
    let _ = ports.plan_notifier.notify();
    Ok(())
}

fn report(ports: &NodePorts, h: &HealthFrame, end: &str) -> Result<(), String> {
    let mut sample = ports
        .health
        .loan()
        .map_err(|e| format!("loan a health sample: {e:?}"))?;
    *sample.payload_mut() = *h;
    sample.send().map_err(|e| format!("send health: {e:?}"))?;
    eprintln!(
        "rocmpc-planner-node: {}received={} published={} gaps={} out_of_order={} flood={} late={} stale={} invalid={} clock_faults={} deadline_missed={} sources={} safe_stops={} cleaned_nodes={} planning_p50_us={:.1} planning_max_us={:.1}",
        if end.is_empty() { String::new() } else { format!("stopped ({end}) ") },
        h.received, h.published, h.gaps, h.out_of_order, h.flood, h.late, h.stale, h.invalid,
        h.clock_faults, h.deadline_missed, h.sources, h.safe_stops, h.cleaned_nodes,
        h.planning_p50_ns as f64 * 1e-3, h.planning_max_ns as f64 * 1e-3
    );
    Ok(())
}
