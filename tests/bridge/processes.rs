//! The bridge as processes: `rocmpc-perception` and `rocmpc-planner-node` started as child
//! processes over iceoryx2 `ipc` services, watched by this test through its own subscribers.
//!
//! Each test has its own bridge prefix (service names and iceoryx2 files), so parallel tests
//! do not meet, and removes every file its bridge left in `/dev/shm` and iceoryx2's root.
#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]

use rocmpc_shm_bridge::clock::monotonic_ns;
use rocmpc_shm_bridge::frame::{
    Answer, HealthFrame, PlanFrame, Refusal, SensorFrame, FLAG_FRESH, FLAG_LATE,
};
use rocmpc_shm_bridge::node::{NodeSettings, PlannerNode};
use rocmpc_shm_bridge::service::{Bridge, Ipc, ObserverPorts};
use rocmpc_shm_bridge::settings_file::SettingsFile;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const PERIOD_NS: u64 = 25_000_000;
const SCENARIO: &str = "s2-straight-van-80";

/// The node's settings file for [`SCENARIO`]'s host and planner, written once: the node reads
/// a settings file, not a scenario (it does not link the simulator).
fn node_settings() -> &'static str {
    static PATH: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    PATH.get_or_init(|| {
        let sc = rocmpc_host::scenario::resolve(SCENARIO).expect("shipped");
        let file = SettingsFile::of(&rocmpc_host::sim::settings(&sc));
        let path = std::env::temp_dir().join(format!("rocmpc-node-{}.toml", std::process::id()));
        std::fs::write(&path, file.to_toml()).expect("write the node's settings");
        path.display().to_string()
    })
}

/// A child process with its stderr collected line by line.
struct Proc {
    name: &'static str,
    child: Child,
    lines: Arc<Mutex<Vec<String>>>,
}

impl Proc {
    fn start(name: &'static str, exe: &str, args: &[&str]) -> Proc {
        let mut child = Command::new(exe)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("start {name}: {e}"));
        let lines = Arc::new(Mutex::new(Vec::new()));
        let sink = lines.clone();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                sink.lock().unwrap().push(line);
            }
        });
        Proc { name, child, lines }
    }

    fn node(prefix: &str, extra: &[&str]) -> Proc {
        let mut args = vec![
            "--prefix",
            prefix,
            "--settings",
            node_settings(),
            "--health-ms",
            "200",
        ];
        args.extend_from_slice(extra);
        let p = Proc::start(
            "planner node",
            env!("CARGO_BIN_EXE_rocmpc-planner-node"),
            &args,
        );
        p.wait_line("ready", Duration::from_secs(10));
        p
    }

    fn perception(prefix: &str, extra: &[&str]) -> Proc {
        let mut args = vec!["--prefix", prefix, "--scenario", SCENARIO];
        args.extend_from_slice(extra);
        let p = Proc::start("perception", env!("CARGO_BIN_EXE_rocmpc-perception"), &args);
        p.wait_line("publishing", Duration::from_secs(10));
        p
    }

    fn text(&self) -> String {
        self.lines.lock().unwrap().join("\n")
    }

    fn wait_line(&self, needle: &str, timeout: Duration) -> String {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(l) = self
                .lines
                .lock()
                .unwrap()
                .iter()
                .find(|l| l.contains(needle))
            {
                return l.clone();
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!(
            "{}: no line with {needle:?} within {timeout:?}; stderr:\n{}",
            self.name,
            self.text()
        );
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    /// Watch the bridge until this process exits (a publisher's samples go with it).
    fn watch_until_exit(&mut self, obs: &mut Observer, timeout: Duration) -> i32 {
        let end = Instant::now() + timeout;
        while self.alive() && Instant::now() < end {
            obs.watch(Duration::from_millis(20));
        }
        self.exit(Duration::from_secs(1))
    }

    fn signal(&self, sig: rustix::process::Signal) {
        rustix::process::kill_process(rustix::process::Pid::from_child(&self.child), sig).unwrap();
    }

    /// Wait for the exit; its status code.
    fn exit(&mut self, timeout: Duration) -> i32 {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(s) = self.child.try_wait().unwrap() {
                // Let the reader thread take the last lines.
                std::thread::sleep(Duration::from_millis(50));
                return s.code().unwrap_or(-1);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!(
            "{} did not exit within {timeout:?}; stderr:\n{}",
            self.name,
            self.text()
        );
    }
}

impl Proc {
    /// Stop with `sig`: a clean exit (status 0) within a second; the node says so last.
    fn stop(&mut self, sig: rustix::process::Signal) {
        self.signal(sig);
        assert_eq!(self.exit(Duration::from_secs(5)), 0, "{}", self.text());
        if self.name == "planner node" {
            let text = self.text();
            assert!(text.contains("stopped (SIGINT or SIGTERM)"), "{text}");
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What this test sees on the bridge.
struct Observer {
    ports: ObserverPorts,
    _node: iceoryx2::node::Node<Ipc>,
    /// Sensor frames with their publisher, in arrival order.
    sensors: Vec<(u128, SensorFrame)>,
    /// Plans with the time this test received them.
    plans: Vec<(PlanFrame, u64)>,
    health: Option<HealthFrame>,
}

impl Observer {
    fn new(bridge: &Bridge) -> Observer {
        let node = bridge.node("observer").unwrap();
        let ports = bridge.observer_ports(&node).unwrap();
        Observer {
            ports,
            _node: node,
            sensors: Vec::new(),
            plans: Vec::new(),
            health: None,
        }
    }

    fn drain(&mut self) {
        while let Some(s) = self.ports.plans.receive().unwrap() {
            self.plans.push((*s.payload(), monotonic_ns()));
        }
        while let Some(s) = self.ports.sensor.receive().unwrap() {
            self.sensors
                .push((s.header().publisher_id().value(), *s.payload()));
        }
        while let Some(s) = self.ports.health.receive().unwrap() {
            self.health = Some(*s.payload());
        }
    }

    /// Watch until `done` holds or `timeout` passes; whether it held.
    fn watch_until(&mut self, timeout: Duration, done: impl Fn(&Observer) -> bool) -> bool {
        let end = Instant::now() + timeout;
        loop {
            let _ = self
                .ports
                .plan_listener
                .timed_wait(|_| {}, Duration::from_millis(2));
            self.drain();
            if done(self) {
                return true;
            }
            if Instant::now() > end {
                return false;
            }
        }
    }

    fn watch(&mut self, d: Duration) {
        self.watch_until(d, |_| false);
    }

    fn answers(&self) -> impl Iterator<Item = &PlanFrame> {
        self.plans
            .iter()
            .map(|(p, _)| p)
            .filter(|p| p.answer != Answer::DeadlineMissed as u32)
    }
}

/// A bridge of its own for one test; removes its files when done.
struct Scope {
    bridge: Bridge,
}

/// Keep every core busy for as long as this test binary runs, from the first test's start:
/// the bridge must hold on a loaded machine (these tests once passed only on an idle one).
/// One spinning shell per core, each in a session of its own as another program's load
/// would be (the kernel's autogroups share the CPU between sessions: a spinning thread of
/// this process would compete only with this test's processes and be a lighter load). Each
/// spins while this process lives, so none outlives the tests, however they end.
fn load_every_core() {
    static LOAD: std::sync::Once = std::sync::Once::new();
    LOAD.call_once(|| {
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        let spin = format!(
            "while kill -0 {} 2>/dev/null; do :; done",
            std::process::id()
        );
        for _ in 0..cores {
            // Never waited for: each ends when this process does, and init reaps it.
            #[allow(clippy::zombie_processes)]
            Command::new("setsid")
                .args(["sh", "-c", &spin])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("start a CPU hog (setsid, from util-linux)");
        }
    });
}

impl Scope {
    fn new(test: &str) -> Scope {
        load_every_core();
        let prefix = format!("t{}-{test}", std::process::id());
        let bridge = Bridge::new(&prefix).unwrap();
        bridge.remove_files();
        Scope { bridge }
    }

    fn prefix(&self) -> String {
        self.bridge.prefix().to_string()
    }
}

impl Drop for Scope {
    fn drop(&mut self) {
        self.bridge.remove_files();
        if !std::thread::panicking() {
            let left = self.bridge.files();
            assert!(left.is_empty(), "files left behind: {left:?}");
        }
    }
}

/// One row of the README's fault matrix: the fault, how this test injects it, what the node
/// and perception count and answer, and the measured time to the answer. Printed with
/// `--nocapture` (`grep '^| '`), under the load every test here runs with.
fn matrix_row(fault: &str, injected: &str, node: &str, perception: &str, answer: &str) {
    eprintln!("| {fault} | {injected} | {node} | {perception} | {answer} |");
}

/// Time from the sensor frame `sequence` was measured to its answer's arrival here, ms; for
/// a frame whose timestamp is the fault, from the node taking it (`received_ns`), and says
/// so.
fn answer_ms(obs: &Observer, sequence: u64, answer: Answer) -> String {
    obs.plans
        .iter()
        .find(|(p, _)| p.sequence == sequence && p.answer == answer as u32)
        .map_or("none".into(), |(p, got)| {
            let timed =
                p.reason == Refusal::ClockBackwards as u32 || p.answer == Answer::Stale as u32;
            let (from, what) = if timed {
                (p.received_ns, " after the node took it")
            } else {
                (p.sensor_timestamp_ns, "")
            };
            format!("{:.2} ms{what}", got.saturating_sub(from) as f64 * 1e-6)
        })
}

/// Milliseconds between consecutive frames, by their publication stamps.
fn gaps_ms(frames: &[&PlanFrame]) -> Vec<f64> {
    frames
        .windows(2)
        .map(|pair| (pair[1].published_ns - pair[0].published_ns) as f64 * 1e-6)
        .collect()
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    rocmpc_host::sim::nearest_rank(v, p).unwrap_or(f64::NAN)
}

/// Replay what the node saw, in the order it answered, through the same logic in this
/// process; every answer must be the node's, field by field (timing fields aside).
fn assert_replays(obs: &Observer) {
    let frames: BTreeMap<(u64, u64), (u128, SensorFrame)> = obs
        .sensors
        .iter()
        .map(|(src, f)| ((f.sequence, f.timestamp_ns), (*src, *f)))
        .collect();
    let settings = rocmpc_host::sim::settings(&rocmpc_host::scenario::resolve(SCENARIO).unwrap());
    let mut reference = PlannerNode::new(settings, NodeSettings::for_period(PERIOD_NS)).unwrap();
    let mut compared = 0;
    for (got, _) in &obs.plans {
        let mut want = PlanFrame::default();
        if got.answer == Answer::DeadlineMissed as u32 {
            reference.deadline_missed(got.received_ns, &mut want);
        } else {
            let (src, f) = frames
                .get(&(got.sequence, got.sensor_timestamp_ns))
                .unwrap_or_else(|| {
                    panic!("plan for frame {} that this test never saw", got.sequence)
                });
            reference.answer(f, *src, got.received_ns, &mut want);
            compared += 1;
        }
        want.published_ns = got.published_ns;
        want.planning_ns = got.planning_ns;
        want.flags = (want.flags & !FLAG_LATE) | (got.flags & FLAG_LATE);
        assert_eq!(
            *got, want,
            "plan {} differs from the in-process node",
            got.sequence
        );
    }
    eprintln!(
        "replayed {} plans ({compared} answers) in process: identical",
        obs.plans.len()
    );
}

#[test]
fn a_scenario_streams_for_ten_seconds_frame_for_frame() {
    let scope = Scope::new("stream");
    let prefix = scope.prefix();
    let mut node = Proc::node(&prefix, &[]);
    let mut obs = Observer::new(&scope.bridge);
    let frames = 440; // 11 s at 40 Hz, each send up to 4 ms late
    let mut perception = Proc::perception(&prefix, &["--frames", "440", "--jitter-ms", "4"]);
    let code = perception.watch_until_exit(&mut obs, Duration::from_secs(30));
    assert_eq!(code, 0, "{}", perception.text());
    assert!(
        perception.text().contains("sent 440 frames, dropped 0"),
        "{}",
        perception.text()
    );
    obs.watch_until(Duration::from_secs(5), |o| o.answers().count() >= frames);
    obs.watch(Duration::from_millis(300));

    // Every frame this test saw is answered exactly once; none is missing.
    let seqs: Vec<u64> = obs.sensors.iter().map(|(_, f)| f.sequence).collect();
    assert_eq!(
        seqs,
        (0..frames as u64).collect::<Vec<_>>(),
        "sensor frames seen"
    );
    let mut answered = BTreeMap::new();
    for p in obs.answers() {
        *answered.entry(p.sequence).or_insert(0) += 1;
    }
    assert_eq!(answered.len(), frames, "frames answered");
    assert!(answered.values().all(|&n| n == 1), "a frame answered twice");
    let solved = obs
        .answers()
        .filter(|p| p.answer == Answer::Solved as u32)
        .count();
    let steered = obs.answers().filter(|p| p.decision == 1).count();
    assert_eq!(solved, frames, "every frame of the scenario is solved");
    assert!(steered > 0, "the host never steered round the van");
    // The loop closed across the processes kept the host clear of the van in every frame.
    let host = rocmpc_host::scenario::resolve(SCENARIO)
        .unwrap()
        .host
        .size();
    let clearance = obs
        .sensors
        .iter()
        .flat_map(|(_, f)| {
            f.obstacles[..f.obstacle_count as usize]
                .iter()
                .map(move |o| {
                    let gs = (o.s.p - f.ego_s.p).abs() - 0.5 * (o.length + host.length);
                    let gd = (o.d.p - f.ego_d.p).abs() - 0.5 * (o.width + host.width);
                    gs.max(gd)
                })
        })
        .fold(f64::INFINITY, f64::min);
    eprintln!("smallest clearance over the stream: {clearance:.2} m");
    assert!(clearance > 0.0, "the host touched the van: {clearance} m");
    assert_replays(&obs);

    // End-to-end: measured and published by perception, to the plan received here.
    let mut latency: Vec<f64> = obs
        .plans
        .iter()
        .filter(|(p, _)| p.answer != Answer::DeadlineMissed as u32)
        .map(|(p, got)| (got - p.sensor_timestamp_ns) as f64 * 1e-3)
        .collect();
    let (p50, p99, max) = (
        percentile(&mut latency, 0.5),
        percentile(&mut latency, 0.99),
        percentile(&mut latency, 1.0),
    );
    eprintln!("end-to-end latency over {frames} frames: p50 {p50:.0} us, p99 {p99:.0} us, max {max:.0} us");
    assert!(
        p50 < PERIOD_NS as f64 * 1e-3,
        "median latency {p50} us exceeds a period"
    );

    let h = obs.health.expect("health reports");
    assert_eq!(
        (h.received, h.gaps, h.invalid, h.stale),
        (frames as u64, 0, 0, 0)
    );
    let during = obs
        .plans
        .iter()
        .filter(|(p, _)| {
            p.answer == Answer::DeadlineMissed as u32 && p.sequence + 1 < frames as u64
        })
        .count();
    eprintln!(
        "node: deadline misses while streaming {during}, late plans {}",
        h.late
    );
    node.stop(rustix::process::Signal::TERM);
}

#[test]
fn perception_killed_is_noticed_within_two_periods_and_a_new_one_is_picked_up() {
    let scope = Scope::new("kill");
    let prefix = scope.prefix();
    let mut node = Proc::node(&prefix, &[]);
    let mut obs = Observer::new(&scope.bridge);
    let mut first = Proc::perception(&prefix, &[]);
    assert!(obs.watch_until(Duration::from_secs(10), |o| o.answers().count() >= 40));
    first.child.kill().unwrap();
    let killed = monotonic_ns();
    first.child.wait().unwrap();
    assert!(
        obs.watch_until(Duration::from_secs(2), |o| {
            o.plans
                .iter()
                .filter(|(p, _)| {
                    p.answer == Answer::DeadlineMissed as u32 && p.published_ns > killed
                })
                .count()
                >= 4
        }),
        "no safe stops after the kill"
    );
    let last_frame = obs.sensors.last().unwrap().1;
    // The stops that answer the silence after the kill. On a loaded machine a deadline can
    // also be missed while perception still streams; such a stop is earlier than the last
    // frame and is not the one this test times.
    let stops: Vec<&PlanFrame> = obs
        .plans
        .iter()
        .map(|(p, _)| p)
        .filter(|p| {
            p.answer == Answer::DeadlineMissed as u32 && p.published_ns > last_frame.timestamp_ns
        })
        .collect();
    assert!(
        stops.len() >= 4,
        "{} safe stops after the last frame",
        stops.len()
    );
    let detected = stops[0].published_ns;
    let after_frame = (detected - last_frame.timestamp_ns) as f64 * 1e-6;
    let after_kill = detected.saturating_sub(killed) as f64 * 1e-6;
    eprintln!("perception killed: safe stop {after_frame:.1} ms after its last frame ({after_kill:.1} ms after SIGKILL)");
    assert!(
        after_frame <= 2.0 * PERIOD_NS as f64 * 1e-6,
        "noticed after {after_frame} ms"
    );
    for s in &stops {
        assert_eq!(s.sequence, last_frame.sequence);
        assert_eq!(s.decision, 2);
        assert!(s.a_s <= 0.0 && s.a_s.is_finite() && s.a_d.is_finite());
        assert!(s.trajectory.iter().flatten().all(|x| x.is_finite()));
    }
    // The dead perception's files are removed while these stops are answered (the
    // first stop asks for it); the removal must not hold a stop back: none is later than
    // two deadlines after the one before.
    let deadline_ms = NodeSettings::for_period(PERIOD_NS).deadline_ns() as f64 * 1e-6;
    let mut gaps = gaps_ms(&stops);
    let max_gap = percentile(&mut gaps, 1.0);
    eprintln!(
        "perception killed: {} stops, the longest gap between them {max_gap:.1} ms (deadline {deadline_ms:.1} ms)",
        stops.len()
    );
    assert!(
        max_gap < 2.0 * deadline_ms,
        "{max_gap:.1} ms between safe stops while the dead node was removed: {gaps:?}"
    );
    matrix_row(
        "perception killed",
        "SIGKILL",
        &format!("`DeadlineMissed` safe stop every deadline (longest gap {max_gap:.1} ms), the braking ramp continues; the dead node removed (`cleaned_nodes`)"),
        "-",
        &format!("{after_frame:.1} ms after its last frame"),
    );
    // The braking ramp keeps going, never silence.
    assert!(
        stops[3].a_s < stops[0].a_s,
        "{} then {}",
        stops[0].a_s,
        stops[3].a_s
    );
    let health = |o: &Observer| o.health.unwrap_or_default();
    assert!(
        obs.watch_until(Duration::from_secs(2), |o| health(o).cleaned_nodes >= 1),
        "the dead perception was not cleaned up"
    );

    let before = obs.answers().count();
    let second = Proc::perception(&prefix, &["--frames", "80"]);
    assert!(
        obs.watch_until(Duration::from_secs(10), |o| o.answers().count()
            >= before + 80),
        "the new perception's frames were not answered"
    );
    let resumed: Vec<&PlanFrame> = obs.answers().skip(before).collect();
    assert_eq!(resumed[0].sequence, 0, "the new perception counts from 0");
    assert_eq!(resumed[0].answer, Answer::Solved as u32);
    assert_ne!(
        resumed[0].flags & FLAG_FRESH,
        0,
        "the first plan after the stop starts fresh"
    );
    let unsolved: Vec<(u64, u32, u32)> = resumed
        .iter()
        .filter(|p| p.answer != Answer::Solved as u32)
        .map(|p| (p.sequence, p.answer, p.flags))
        .collect();
    assert!(
        unsolved.is_empty(),
        "(sequence, answer, flags) not solved: {unsolved:?}"
    );
    obs.watch(Duration::from_millis(500));
    let h = health(&obs);
    matrix_row(
        "perception restarted",
        "a new process after the kill",
        &format!("a new publisher (`sources` {}), its sequence from 0, first plan `FLAG_FRESH`, every frame solved", h.sources),
        "plans for every frame",
        &answer_ms(&obs, 0, Answer::Solved),
    );
    assert_eq!(h.sources, 2);
    assert_eq!(h.gaps, 0);
    assert!(node.alive());
    assert_replays(&obs);
    drop(second);
    node.stop(rustix::process::Signal::INT);
}

#[test]
fn a_hung_perception_gets_safe_stops_for_as_long_as_it_is_silent() {
    let scope = Scope::new("hung");
    let prefix = scope.prefix();
    let mut node = Proc::node(&prefix, &[]);
    let mut obs = Observer::new(&scope.bridge);
    let mut perception = Proc::perception(&prefix, &["--stop-after", "40"]);
    perception.wait_line("silent", Duration::from_secs(10));
    obs.watch(Duration::from_millis(600));
    // The stops that answer the silence: on a loaded machine a deadline can also be missed
    // while perception still streams, and such a stop is followed by plans again.
    let last_frame = obs.sensors.last().unwrap().1.timestamp_ns;
    let stops: Vec<&PlanFrame> = obs
        .plans
        .iter()
        .map(|(p, _)| p)
        .filter(|p| p.answer == Answer::DeadlineMissed as u32 && p.published_ns > last_frame)
        .collect();
    // 600 ms of silence with a 37.5 ms deadline: a stop every deadline, none skipped. On a
    // loaded machine each stop comes after the deadline plus the node's wake-up latency,
    // so the gaps are judged as a distribution: the median near the deadline, and none
    // as long as two deadlines (a stop skipped).
    let deadline_ms = NodeSettings::for_period(PERIOD_NS).deadline_ns() as f64 * 1e-6;
    assert!(stops.len() >= 10, "{} safe stops in 600 ms", stops.len());
    let mut gaps = gaps_ms(&stops);
    for pair in stops.windows(2) {
        assert!(
            pair[1].a_s <= pair[0].a_s.max(-8.0) + 1e-9,
            "the stop let go"
        );
    }
    let (median, max) = (percentile(&mut gaps, 0.5), percentile(&mut gaps, 1.0));
    matrix_row(
        "perception hung",
        "`--stop-after 40` (alive, silent)",
        &format!("`DeadlineMissed` safe stop every deadline ({} in 600 ms, gap median {median:.1} ms, max {max:.1} ms); nothing cleaned", stops.len()),
        "-",
        &format!("{median:.1} ms between stops"),
    );
    assert!(
        median < 1.25 * deadline_ms,
        "median gap {median:.1} ms between safe stops: {gaps:?}"
    );
    assert!(
        max < 2.0 * deadline_ms,
        "a stop skipped: {max:.1} ms between safe stops: {gaps:?}"
    );
    assert!(perception.alive(), "the hung perception is still there");
    assert_eq!(
        obs.health.unwrap_or_default().cleaned_nodes,
        0,
        "a live node was cleaned"
    );
    perception.stop(rustix::process::Signal::TERM);
    node.stop(rustix::process::Signal::TERM);
}

#[test]
fn a_restarted_planner_node_picks_up_while_perception_keeps_publishing() {
    let scope = Scope::new("restart");
    let prefix = scope.prefix();
    let node = Proc::node(&prefix, &[]);
    let mut obs = Observer::new(&scope.bridge);
    let mut perception = Proc::perception(&prefix, &[]);
    assert!(obs.watch_until(Duration::from_secs(10), |o| o.answers().count() >= 20));
    drop(node); // SIGKILL
    let killed = Instant::now();
    let sensors = obs.sensors.len();
    perception.wait_line("no plan for the last", Duration::from_secs(5));
    let noticed = killed.elapsed().as_secs_f64() * 1e3;
    obs.watch(Duration::from_millis(500));
    assert!(
        obs.sensors.len() >= sensors + 15,
        "perception stopped publishing when the node died"
    );
    assert!(perception.alive());
    // Perception notices: it kept publishing into the void and said nothing before.
    matrix_row(
        "planner node killed",
        "SIGKILL",
        "-",
        "keeps publishing; reports \"no plan for the last 3 frames\", counts frames with no plan",
        &format!("{noticed:.0} ms after the kill (this test polls perception's stderr every 5 ms)"),
    );
    let answered = obs.answers().count();
    let published = obs.plans.len();
    let mut node = Proc::node(&prefix, &[]);
    assert!(
        obs.watch_until(Duration::from_secs(10), |o| o.answers().count()
            >= answered + 40),
        "the restarted node answers nothing"
    );
    // What the new node published first: the plan of a fresh frame, not a stop (stale
    // answers to what perception sent while it started, or a missed deadline before its
    // first frame). Judged on the stream, not on the health counters: on a loaded machine
    // a deadline can also be missed later while perception still streams (a descheduled
    // perception: seen once, `deadline_missed` 1, with callgrind on both cores).
    let opening = &obs.plans[published].0;
    assert_eq!(
        (opening.answer, opening.flags & FLAG_FRESH),
        (Answer::Solved as u32, FLAG_FRESH),
        "the restarted node opened with a stop: {opening:?}"
    );
    let resumed: Vec<&PlanFrame> = obs.answers().skip(answered).collect();
    assert!(
        resumed.iter().all(|p| p.answer == Answer::Solved as u32),
        "a frame of the resumed stream was not planned"
    );
    let first = resumed[0].sequence;
    perception.wait_line("plans resumed after", Duration::from_secs(5));
    obs.watch(Duration::from_millis(300));
    let h = obs.health.unwrap_or_default();
    matrix_row(
        "planner node restarted",
        "a new process while perception publishes",
        &format!("frames sent before it was ready counted unanswered (`skipped_at_start` {}); first plan solved, `FLAG_FRESH`; every frame of the resumed stream planned (`stale` {}, `deadline_missed` {} over the run)", h.skipped_at_start, h.stale, h.deadline_missed),
        "reports \"plans resumed after\"",
        &answer_ms(&obs, first, Answer::Solved),
    );
    perception.stop(rustix::process::Signal::TERM);
    node.stop(rustix::process::Signal::TERM);
}

#[test]
fn corrupted_stale_flooded_and_late_frames_are_counted_and_answered() {
    let scope = Scope::new("faults");
    let prefix = scope.prefix();
    // A budget of 1 ns: every plan is over it (a slow planner).
    let mut node = Proc::node(&prefix, &["--budget-us", "0.001"]);
    let mut obs = Observer::new(&scope.bridge);
    let faults = [
        "20:version",
        "30:count",
        "40:nan",
        "60:clock-back",
        "70:stale",
        "80:duplicate",
        "100:burst",
    ];
    let mut args = vec!["--frames", "160", "--drop-every", "50"];
    for f in &faults {
        args.extend_from_slice(&["--fault", f]);
    }
    let mut perception = Proc::perception(&prefix, &args);
    let code = perception.watch_until_exit(&mut obs, Duration::from_secs(30));
    assert_eq!(code, 0, "{}", perception.text());
    // 160 frames, 3 dropped (49, 99, 149), one duplicated, 50 more in the burst.
    let sent = 160 - 3 + 1 + 50;
    assert!(
        perception
            .text()
            .contains(&format!("sent {sent} frames, dropped 3")),
        "{}",
        perception.text()
    );
    obs.watch_until(Duration::from_secs(5), |o| o.answers().count() >= sent);
    obs.watch(Duration::from_millis(400));
    assert!(node.alive(), "the node died: {}", node.text());

    // Nothing received is lost: every frame seen here has its answer.
    assert_eq!(obs.sensors.len(), sent);
    assert_eq!(obs.answers().count(), sent);
    let answer_of = |seq: u64| -> Vec<(u32, u32)> {
        obs.answers()
            .filter(|p| p.sequence == seq)
            .map(|p| (p.answer, p.reason))
            .collect()
    };
    let refused = |r: Refusal| (Answer::Refused as u32, r as u32);
    assert_eq!(answer_of(20), [refused(Refusal::Version)]);
    assert_eq!(answer_of(30), [refused(Refusal::ObstacleCount)]);
    assert_eq!(answer_of(40), [refused(Refusal::Input)]);
    assert_eq!(answer_of(60), [refused(Refusal::ClockBackwards)]);
    assert_eq!(answer_of(70), [(Answer::Stale as u32, 0)]);
    assert_eq!(
        answer_of(80),
        [(Answer::Solved as u32, 0), refused(Refusal::Sequence)]
    );
    let burst: Vec<_> = (101..=150).flat_map(answer_of).collect();
    assert_eq!(burst.len(), 50);
    assert!(
        burst.iter().all(|a| a.0 == Answer::Solved as u32),
        "{burst:?}"
    );
    let planned = obs
        .answers()
        .filter(|p| p.answer == Answer::Solved as u32)
        .count();
    assert!(obs
        .answers()
        .filter(|p| p.answer == Answer::Solved as u32)
        .all(|p| p.flags & FLAG_LATE != 0));
    assert_replays(&obs);

    let h = obs.health.expect("health");
    let rows: [(&str, &str, String, u64, Answer); 7] = [
        ("layout version", "`--fault 20:version`", format!("`Refused`, `Version`; `invalid` {}", h.invalid), 20, Answer::Refused),
        ("obstacle count", "`--fault 30:count`", "`Refused`, `ObstacleCount`; `invalid`".into(), 30, Answer::Refused),
        ("NaN in a field", "`--fault 40:nan`", "`Refused`, `Input` (the core's validation); `invalid`".into(), 40, Answer::Refused),
        ("clock backwards", "`--fault 60:clock-back`", format!("`Refused`, `ClockBackwards`; `clock_faults` {}", h.clock_faults), 60, Answer::Refused),
        ("stale frame", "`--fault 70:stale` (sent 100 ms after it was measured)", format!("`Stale` safe stop; `stale` {}", h.stale), 70, Answer::Stale),
        ("duplicate frame", "`--fault 80:duplicate`", format!("the first planned, the copy `Refused`, `Sequence`; `out_of_order` {}", h.out_of_order), 80, Answer::Refused),
        ("dropped frames", "`--drop-every 50`", format!("`gaps` {}; the silence answered with `DeadlineMissed` stops (`deadline_missed` {})", h.gaps, h.deadline_missed), 48, Answer::DeadlineMissed),
    ];
    for (fault, injected, node, seq, answer) in rows {
        matrix_row(
            fault,
            injected,
            &format!("{node}; safe stop from the last valid state, the next plan `FLAG_FRESH`"),
            "a plan frame for the frame",
            &answer_ms(&obs, seq, answer),
        );
    }
    matrix_row(
        "flood",
        "`--fault 100:burst` (50 frames at once)",
        &format!("every frame planned; `flood` {}", h.flood),
        "a plan per frame",
        &answer_ms(&obs, 150, Answer::Solved),
    );
    matrix_row(
        "planner over budget",
        "node `--budget-us 0.001`",
        &format!("published, marked `FLAG_LATE`; `late` {}", h.late),
        "a plan per frame",
        &answer_ms(&obs, 10, Answer::Solved),
    );
    assert_eq!(h.received, sent as u64);
    assert_eq!(h.gaps, 3, "dropped frames are gaps");
    assert_eq!(h.invalid, 3);
    assert_eq!(h.clock_faults, 1);
    assert_eq!(h.stale, 1);
    assert_eq!(h.out_of_order, 1);
    assert!(h.flood >= 40, "burst not counted as a flood: {}", h.flood);
    assert_eq!(h.late as usize, planned);
    // Each dropped frame leaves two periods of silence; the lagging frame 100 ms.
    assert!(
        h.deadline_missed >= 4,
        "deadline misses {}",
        h.deadline_missed
    );
    node.stop(rustix::process::Signal::TERM);
}

#[test]
fn a_stopped_and_continued_process_carries_on() {
    // SIGSTOP then SIGCONT interrupts a wait (EINTR); it is no request to end. Both
    // processes ended with exit 0 and "stopped (SIGINT or SIGTERM)" on 4 of 4 and 5 of 6
    // tries, and a supervisor restarting on failure would not have restarted them.
    use rustix::process::Signal;
    let scope = Scope::new("stopcont");
    let prefix = scope.prefix();
    let mut node = Proc::node(&prefix, &[]);
    let mut obs = Observer::new(&scope.bridge);
    let mut perception = Proc::perception(&prefix, &[]);
    assert!(obs.watch_until(Duration::from_secs(10), |o| o.answers().count() >= 10));
    for round in 0..3 {
        for p in [&mut node, &mut perception] {
            p.signal(Signal::STOP);
            std::thread::sleep(Duration::from_millis(200));
            p.signal(Signal::CONT);
            let continued = Instant::now();
            let answered = obs.answers().count();
            let first =
                obs.watch_until(Duration::from_secs(10), |o| o.answers().count() > answered);
            let first_ms = continued.elapsed().as_secs_f64() * 1e3;
            if round == 0 && first {
                let (node_does, perception_does) = if p.name == "planner node" {
                    ("answers the frames it buffered in the pause (those older than the maximum age as `Stale` stops), then plans; exit status unchanged", "plans resume")
                } else {
                    (
                        "`DeadlineMissed` stops during the pause; plans again from the next frame",
                        "resumes publishing; exit status unchanged",
                    )
                };
                matrix_row(
                    &format!("{} stopped and continued", p.name),
                    "SIGSTOP, 200 ms, SIGCONT",
                    node_does,
                    perception_does,
                    &format!("first answer {first_ms:.1} ms after SIGCONT"),
                );
            }
            assert!(
                obs.watch_until(Duration::from_secs(10), |o| o.answers().count()
                    >= answered + 10),
                "round {round}: no answers after {} was continued; stderr:\n{}",
                p.name,
                p.text()
            );
            assert!(
                p.alive(),
                "round {round}: {} ended; stderr:\n{}",
                p.name,
                p.text()
            );
        }
    }
    assert!(
        !node.text().contains("stopped ("),
        "the node reported a stop: {}",
        node.text()
    );
    perception.stop(Signal::TERM);
    node.stop(Signal::INT);
}

#[test]
fn a_settings_file_the_node_cannot_use_is_refused_naming_the_key_or_the_field() {
    // A misspelt limit must not be ignored, and a value the planner refuses must not start
    // a node that then plans with something else: exit 1, saying what is wrong.
    let dir = std::env::temp_dir();
    for (name, text, says) in [
        (
            "misspelt",
            "[planner]\nlateral_accel = 1.5\n",
            "lateral_accel",
        ),
        ("negative", "[planner]\nts_s = -0.25\n", "ts"),
    ] {
        let path = dir.join(format!("rocmpc-node-{name}-{}.toml", std::process::id()));
        std::fs::write(&path, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_rocmpc-planner-node"))
            .args(["--prefix", "unused-bad-settings", "--settings"])
            .arg(&path)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(stderr.contains(says), "{name}: {stderr}");
        let _ = std::fs::remove_file(&path);
    }
}

#[test]
fn a_period_outside_what_the_node_can_keep_is_refused_naming_the_range() {
    // `--period-ms 0.0001` was accepted with a deadline of 0.0 ms; `1e7` was refused with a
    // limit that was not the one checked.
    for bad in ["0.0001", "1e7", "nan", "-25"] {
        let out = Command::new(env!("CARGO_BIN_EXE_rocmpc-planner-node"))
            .args([
                "--prefix",
                "unused-bad-period",
                &format!("--period-ms={bad}"),
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{bad}: {stderr}");
        assert!(
            stderr.contains("--period-ms") && stderr.contains("expected a time in [1, 1000] ms"),
            "{bad}: {stderr}"
        );
    }
}

#[test]
fn a_second_node_or_perception_on_a_prefix_is_refused_naming_the_role() {
    // Two perceptions on one prefix were both accepted (the node alternated between them) and
    // three or four nodes all answered, so perception got several plans per frame. A bridge
    // has one of each: the second is refused, saying which prefix and which role, and the
    // first carries on.
    let scope = Scope::new("topology");
    let prefix = scope.prefix();
    let node = Proc::node(&prefix, &[]);
    let mut obs = Observer::new(&scope.bridge);
    let mut perception = Proc::perception(&prefix, &[]);
    assert!(obs.watch_until(Duration::from_secs(10), |o| o.answers().count() >= 10));
    let args = ["--prefix", prefix.as_str(), "--scenario", SCENARIO];
    let node_args = ["--prefix", prefix.as_str(), "--settings", node_settings()];
    for (mut second, role) in [
        (
            Proc::start(
                "second node",
                env!("CARGO_BIN_EXE_rocmpc-planner-node"),
                &node_args,
            ),
            "a planner node",
        ),
        (
            Proc::start(
                "second perception",
                env!("CARGO_BIN_EXE_rocmpc-perception"),
                &args,
            ),
            "a perception process",
        ),
    ] {
        let code = second.exit(Duration::from_secs(10));
        let text = second.text();
        matrix_row(
            &format!("second {}", second.name.trim_start_matches("second ")),
            "started on a prefix that has one",
            "the first pair runs on, one answer per frame",
            "-",
            &format!("the second refused at start (exit {code}), naming the prefix and the role"),
        );
        assert_ne!(code, 0, "a second {role} was accepted: {text}");
        assert!(
            text.contains(&format!("prefix {prefix:?}")) && text.contains(role),
            "the refusal does not name the prefix and the role: {text}"
        );
    }
    let answered = obs.answers().count();
    assert!(
        obs.watch_until(Duration::from_secs(5), |o| o.answers().count()
            >= answered + 20),
        "the first pair stopped"
    );
    // One answer per frame: no second node answered.
    let mut sequences: Vec<u64> = obs.answers().map(|p| p.sequence).collect();
    let n = sequences.len();
    sequences.sort_unstable();
    sequences.dedup();
    assert_eq!(sequences.len(), n, "a frame was answered twice");
    perception.stop(rustix::process::Signal::TERM);
    drop(node);
}

#[test]
fn mismatched_periods_are_refused_saying_what_differs() {
    // A node at --period-ms 25 and a perception at --period-ms 50 failed with a bare
    // EventOpenError(IncompatibleDeadline); --rate-hz 20 --period-ms 25 was accepted and the
    // node answered the gaps with safe stops (55 for 69 frames).
    let scope = Scope::new("periods");
    let prefix = scope.prefix();
    let node = Proc::node(&prefix, &["--period-ms", "25"]);
    let run = |extra: &[&str]| {
        let mut args = vec!["--prefix", prefix.as_str(), "--scenario", SCENARIO];
        args.extend_from_slice(extra);
        let out = Command::new(env!("CARGO_BIN_EXE_rocmpc-perception"))
            .args(&args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, text) = run(&["--rate-hz", "20", "--period-ms", "50"]);
    matrix_row(
        "mismatched period",
        "perception `--period-ms 50` against a node at 25",
        "runs on",
        "-",
        &format!(
            "perception refused at start (exit {}) with both deadlines",
            code.unwrap_or(-1)
        ),
    );
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains("deadline of 37.5 ms") && text.contains("asks for 75.0 ms"),
        "{text}"
    );
    let (code, text) = run(&["--rate-hz", "20", "--period-ms", "25"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains("--rate-hz 20") && text.contains("misses the deadline of 37.5 ms"),
        "{text}"
    );
    drop(node);
}

#[test]
fn a_clean_exit_leaves_only_the_prefix_counter_and_the_next_node_removes_killed_ones() {
    // Every clean exit left the prefix's management segment (one per prefix, which is
    // iceoryx2's node counter and reused), and the `node.details` of a SIGKILLed node
    // survived every later run.
    use rustix::process::Signal;
    let scope = Scope::new("files");
    let prefix = scope.prefix();
    let names = |b: &Bridge| -> Vec<String> {
        b.files()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    let counter_only = |b: &Bridge| {
        let left = names(b);
        left.len() == 1 && left[0].ends_with(".global_mgmt")
    };
    for _ in 0..2 {
        let mut node = Proc::node(&prefix, &[]);
        let mut perception = Proc::perception(&prefix, &["--frames", "20"]);
        assert_eq!(perception.exit(Duration::from_secs(10)), 0);
        node.stop(Signal::INT);
        assert!(
            counter_only(&scope.bridge),
            "after a clean exit: {:?}",
            names(&scope.bridge)
        );
    }
    // Both killed: everything of theirs stays until a process of the bridge starts.
    let node = Proc::node(&prefix, &[]);
    let perception = Proc::perception(&prefix, &[]);
    drop(perception);
    drop(node);
    assert!(names(&scope.bridge).len() > 1, "SIGKILL left nothing?");
    let mut node = Proc::node(&prefix, &[]);
    node.stop(Signal::INT);
    let last = node.text();
    assert!(
        counter_only(&scope.bridge),
        "after the next node: {:?}",
        names(&scope.bridge)
    );
    // The killed node's two iceoryx2 nodes (the planner's and its cleaner's) and
    // perception's.
    let cleaned: u64 = last
        .rsplit_once("cleaned_nodes=")
        .and_then(|(_, rest)| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no cleaned_nodes in {last}"));
    assert_eq!(cleaned, 3, "the killed nodes were not counted: {last}");
}
