//! `rocmpc-planner-node`: plans every sensor frame perception publishes and publishes the
//! plan, with deadline monitoring.
//!
//! One WaitSet drives the process: perception's notifications with the deadline attached
//! (a missed deadline is answered with the safe stop and asks the cleaner thread to remove
//! dead iceoryx2 nodes, so a perception killed with SIGKILL leaves nothing behind), and a
//! one-second interval for the health report (health topic and a line on stderr).

use clap::Parser;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use rocmpc_shm_bridge::clock::monotonic_ns;
use rocmpc_shm_bridge::frame::{HealthFrame, PlanFrame};
use rocmpc_shm_bridge::node::{NodeSettings, PlannerNode};
use rocmpc_shm_bridge::service::{Bridge, Ipc, NodePorts};
use rocmpc_shm_bridge::settings_file::SettingsFile;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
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
    /// Planner settings file (TOML: `[host]` length_m, width_m; `[planner]` ts_s,
    /// lateral_accel_limit, ttc_threshold_s, overlap_threshold); default: the paper's
    /// settings for a passenger car.
    #[arg(long)]
    settings: Option<std::path::PathBuf>,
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

/// Removes what dead iceoryx2 nodes left (a perception killed with SIGKILL) on a thread of
/// its own, through a node of its own: one removal took 18-70 ms, and the answer to a missed
/// deadline must not wait for it. The answering thread only asks (an unpark: no allocation,
/// no lock) and takes the count at the health report.
struct Cleaner {
    thread: JoinHandle<()>,
    cleaned: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
}

impl Cleaner {
    fn start(bridge: &Bridge) -> Result<Cleaner, String> {
        let cleaned = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready, started) = std::sync::mpsc::sync_channel(1);
        let (bridge, count, end) = (bridge.clone(), cleaned.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("cleaner".into())
            .spawn(move || {
                // An iceoryx2 ipc node stays on the thread that made it.
                let node = match bridge.node("rocmpc-planner-node-cleaner") {
                    Ok(n) => n,
                    Err(e) => {
                        let _ = ready.send(Err(e.to_string()));
                        return;
                    }
                };
                let pass = || {
                    count.fetch_add(node.try_cleanup_dead_nodes().cleanups, Ordering::Relaxed);
                };
                pass();
                let _ = ready.send(Ok(()));
                // Bound: one pass per request (a park may also end spuriously: one more
                // pass, harmless); ends when asked.
                loop {
                    std::thread::park();
                    if end.load(Ordering::Acquire) {
                        return;
                    }
                    pass();
                }
            })
            .map_err(|e| format!("start the cleaner thread: {e}"))?;
        started
            .recv()
            .map_err(|_| "the cleaner thread ended at start".to_string())??;
        Ok(Cleaner {
            thread,
            cleaned,
            stop,
        })
    }

    /// Ask for a pass; returns at once.
    fn request(&self) {
        self.thread.thread().unpark();
    }

    /// Dead nodes removed since the last call.
    fn take(&self) -> u64 {
        self.cleaned.swap(0, Ordering::Relaxed)
    }

    /// End the thread; the dead nodes it removed since the last [`Cleaner::take`].
    fn join(self) -> u64 {
        self.stop.store(true, Ordering::Release);
        self.thread.thread().unpark();
        let cleaned = self.cleaned;
        let _ = self.thread.join();
        cleaned.swap(0, Ordering::Relaxed)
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
    let planner_settings = match &args.settings {
        Some(path) => SettingsFile::read(path)?.settings(),
        None => rocmpc_core::Settings::paper(),
    };
    let mut logic = PlannerNode::new(planner_settings, settings)?;
    let deadline = Duration::from_nanos(settings.deadline_ns());
    let bridge = Bridge::new(&args.prefix)?;
    let node = bridge.node("rocmpc-planner-node")?;
    // Its first pass is done before the ports open: what a node killed before this one
    // left is gone before the services are joined.
    let cleaner = Cleaner::start(&bridge)?;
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
    // What perception sent while this node was starting was sent to nobody: answered now,
    // those frames are older than the maximum age, and a node that has just started would
    // open with stale safe stops. They are counted, not answered; the next frame is.
    logic.skipped_at_start(discard(&ports)?);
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
                    cleaner.request();
                    r
                }
                other => other.map(|_| ()),
            }
        } else if id.has_event_from(&tick) {
            logic.cleaned(cleaner.take());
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
    logic.cleaned(cleaner.join());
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

/// Take every frame waiting in the subscriber without answering it; how many.
fn discard(ports: &NodePorts) -> Result<u64, String> {
    let mut n = 0;
    // Bound: the subscriber's buffer (`service::BUFFER`) plus what arrives meanwhile, at
    // perception's rate against a loop of a few microseconds per frame.
    while ports
        .sensor
        .receive()
        .map_err(|e| format!("receive a sensor frame: {e:?}"))?
        .is_some()
    {
        n += 1;
    }
    Ok(n)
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
        "rocmpc-planner-node: {}received={} published={} gaps={} out_of_order={} flood={} late={} stale={} invalid={} clock_faults={} deadline_missed={} sources={} safe_stops={} cleaned_nodes={} skipped_at_start={} planning_p50_us={:.1} planning_max_us={:.1} slack_p50_ms={:.2} slack_p01_ms={:.2} slack_window_min_ms={:.2} slack_min_ms={:.2}",
        if end.is_empty() { String::new() } else { format!("stopped ({end}) ") },
        h.received, h.published, h.gaps, h.out_of_order, h.flood, h.late, h.stale, h.invalid,
        h.clock_faults, h.deadline_missed, h.sources, h.safe_stops, h.cleaned_nodes,
        h.skipped_at_start, h.planning_p50_ns as f64 * 1e-3, h.planning_max_ns as f64 * 1e-3,
        h.slack_p50_ns as f64 * 1e-6, h.slack_p01_ns as f64 * 1e-6,
        h.slack_window_min_ns as f64 * 1e-6, h.slack_min_ns as f64 * 1e-6
    );
    Ok(())
}
