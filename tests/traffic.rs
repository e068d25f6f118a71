//! Recorded traffic: the CommonRoad reader on small files of our own, the road frame against
//! hand-computed cases, the replay of a recorded track, the responsibility classifier on
//! constructed collisions, and the benchmark on `../shared/traffic/` where it is present.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use rocmpc_core::{AxisState, Dimensions, EgoState, Obstacle};
use rocmpc_host::commonroad::{CommonRoad, ReadError};
use rocmpc_host::plant::PlantKind;
use rocmpc_host::road_frame::RoadFrame;
use rocmpc_host::sim::Controller;
use rocmpc_host::traffic::{self, classify, CollisionKind, EgoSample, Forecasting, Recording};
use rocmpc_host::traffic_report::{self, Options};
use std::fmt::Write as _;
use std::path::PathBuf;

/// A lanelet from its bounds' points.
fn lanelet(id: u64, left: &[(f64, f64)], right: &[(f64, f64)], links: &str) -> String {
    let bound = |pts: &[(f64, f64)]| {
        pts.iter().fold(String::new(), |mut s, (x, y)| {
            let _ = write!(s, "<point><x>{x}</x><y>{y}</y></point>");
            s
        })
    };
    format!(
        "<lanelet id=\"{id}\"><leftBound>{}</leftBound><rightBound>{}</rightBound>{links}</lanelet>",
        bound(left),
        bound(right)
    )
}

/// A dynamic obstacle (2020a) with states `(step, x, y, orientation, v)`.
fn obstacle(id: u64, kind: &str, states: &[(u32, f64, f64, f64, f64)]) -> String {
    let state = |tag: &str, (t, x, y, o, v): (u32, f64, f64, f64, f64)| {
        format!(
            "<{tag}><position><point><x>{x}</x><y>{y}</y></point></position><orientation><exact>{o}</exact></orientation><time><exact>{t}</exact></time><velocity><exact>{v}</exact></velocity></{tag}>"
        )
    };
    let mut traj = String::new();
    for s in &states[1..] {
        traj.push_str(&state("state", *s));
    }
    format!(
        "<dynamicObstacle id=\"{id}\"><type>{kind}</type><shape><rectangle><length>4.5</length><width>1.8</width></rectangle></shape>{}<trajectory>{traj}</trajectory></dynamicObstacle>",
        state("initialState", states[0])
    )
}

fn file(body: &str) -> String {
    format!("<?xml version=\"1.0\"?><commonRoad timeStepSize=\"0.1\" commonRoadVersion=\"2020a\" benchmarkID=\"TEST_1\">{body}</commonRoad>")
}

/// A straight two-lane road along +x from x = 0 to 200, each lane two lanelets of 100 m
/// linked by successors; the left edge at y = 3.5, lanes 3.5 m wide.
fn two_lane_road() -> String {
    let xs = |a: f64, b: f64, y: f64| vec![(a, y), (0.5 * (a + b), y), (b, y)];
    [
        lanelet(
            1,
            &xs(0.0, 100.0, 3.5),
            &xs(0.0, 100.0, 0.0),
            "<successor ref=\"3\"/><adjacentRight ref=\"2\" drivingDir=\"same\"/>",
        ),
        lanelet(
            2,
            &xs(0.0, 100.0, 0.0),
            &xs(0.0, 100.0, -3.5),
            "<successor ref=\"4\"/><adjacentLeft ref=\"1\" drivingDir=\"same\"/>",
        ),
        lanelet(
            3,
            &xs(100.0, 200.0, 3.5),
            &xs(100.0, 200.0, 0.0),
            "<predecessor ref=\"1\"/><adjacentRight ref=\"4\" drivingDir=\"same\"/>",
        ),
        lanelet(
            4,
            &xs(100.0, 200.0, 0.0),
            &xs(100.0, 200.0, -3.5),
            "<predecessor ref=\"2\"/><adjacentLeft ref=\"3\" drivingDir=\"same\"/>",
        ),
    ]
    .concat()
}

/// Cars at the lane centres (y = 1.75 and -1.75), heading +x.
fn traffic_at_centres() -> String {
    let car = |id, y: f64, v: f64| {
        let states: Vec<_> = (0..40u32)
            .map(|k| (k, 10.0 + v * 0.1 * f64::from(k), y, 0.0, v))
            .collect();
        obstacle(id, "car", &states)
    };
    [
        car(10, -1.75, 20.0),
        car(11, 1.75, 25.0),
        car(12, -1.75, 15.0),
    ]
    .concat()
}

#[test]
fn reader_follows_successors_and_the_frame_matches_a_hand_computed_road() {
    let text = file(&(two_lane_road() + &traffic_at_centres()));
    let cr = CommonRoad::parse(&text, "t.xml", "t").unwrap();
    assert_eq!(cr.name, "TEST_1");
    assert_eq!(cr.dt, 0.1);
    assert_eq!(cr.lanelets.len(), 4);
    assert_eq!(cr.obstacles.len(), 3);
    assert_eq!(cr.obstacles[0].states.len(), 40);
    let frame = RoadFrame::new(&cr).unwrap();
    assert_eq!(frame.lanes, 2);
    // The chain runs 1 -> 3: 200 m of reference line.
    assert!((frame.length() - 200.0).abs() < 1.0, "{}", frame.length());
    assert!(
        (frame.lane_width - 3.5).abs() < 1e-9,
        "{}",
        frame.lane_width
    );
    assert!(frame.shift.abs() < 1e-9, "{}", frame.shift);
    assert!(frame.max_abs_curvature() < 1e-9);
    // Left edge y = 3.5 is d = 7; y = -1.75 is the right lane's centre d = 1.75.
    let (s, d) = frame.project(50.0, -1.75);
    assert!(
        (s - 50.0).abs() < 1e-9 && (d - 1.75).abs() < 1e-9,
        "{s} {d}"
    );
    let (s, d) = frame.project(150.0, 3.0);
    assert!(
        (s - 150.0).abs() < 1e-9 && (d - 6.5).abs() < 1e-9,
        "{s} {d}"
    );
    // 20 m/s at 0.1 rad to the road.
    let (vs, vd) = frame.velocity(50.0, 0.0, 0.1, 20.0);
    assert!((vs - 20.0 * 0.1f64.cos()).abs() < 1e-9 && (vd - 20.0 * 0.1f64.sin()).abs() < 1e-9);
}

#[test]
fn registration_recovers_an_offset_map() {
    // The same traffic with the map drawn 0.6 m too far left (as NGSIM's OpenStreetMap
    // lanelets are off the tracks).
    let shifted = two_lane_road()
        .replace("<y>3.5</y>", "<y>4.1</y>")
        .replace("<y>0</y>", "<y>0.6</y>")
        .replace("<y>-3.5</y>", "<y>-2.9</y>");
    let cr = CommonRoad::parse(&file(&(shifted + &traffic_at_centres())), "t.xml", "t").unwrap();
    let frame = RoadFrame::new(&cr).unwrap();
    let (_, d) = frame.project(50.0, -1.75);
    assert!(
        (d - 1.75).abs() < 0.03,
        "registered d {d}, shift {}",
        frame.shift
    );
    assert!(frame.registration_rms < 0.03, "{}", frame.registration_rms);
}

#[test]
fn a_curved_chain_has_the_curvature_of_its_arc() {
    // Two lanes along an arc of radius 200 m turning left, 120 m long.
    let r = 200.0;
    let arc = |radius: f64| -> Vec<(f64, f64)> {
        (0..=24)
            .map(|i| {
                let th = f64::from(i) * 5.0 / r;
                (radius * th.sin(), r - radius * th.cos())
            })
            .collect()
    };
    let road = [
        lanelet(
            1,
            &arc(r - 3.5),
            &arc(r),
            "<adjacentRight ref=\"2\" drivingDir=\"same\"/>",
        ),
        lanelet(
            2,
            &arc(r),
            &arc(r + 3.5),
            "<adjacentLeft ref=\"1\" drivingDir=\"same\"/>",
        ),
    ]
    .concat();
    let cr = CommonRoad::parse(&file(&road), "t.xml", "t").unwrap();
    let frame = RoadFrame::new(&cr).unwrap();
    assert_eq!(frame.lanes, 2);
    assert!(
        (frame.lane_width - 3.5).abs() < 0.01,
        "{}",
        frame.lane_width
    );
    // The reference is the left edge, radius 196.5 m.
    let k = frame.curvature_at(60.0);
    assert!((k - 1.0 / 196.5).abs() < 0.02 / 196.5, "curvature {k}");
}

#[test]
fn bad_files_get_errors_naming_the_file_and_the_element() {
    let gap = obstacle(
        7,
        "car",
        &[
            (0, 1.0, 0.0, 0.0, 10.0),
            (1, 2.0, 0.0, 0.0, 10.0),
            (3, 4.0, 0.0, 0.0, 10.0),
        ],
    );
    let e = CommonRoad::parse(&file(&(two_lane_road() + &gap)), "gap.xml", "gap").unwrap_err();
    assert!(
        matches!(
            e,
            ReadError::TrackGap {
                obstacle: 7,
                from: 1,
                to: 3,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string().contains("gap.xml") && e.to_string().contains("obstacle 7"),
        "{e}"
    );

    let e = CommonRoad::parse(
        "<commonRoad timeStepSize=\"0.1\"><lanelet",
        "broken.xml",
        "b",
    )
    .unwrap_err();
    assert!(
        matches!(e, ReadError::Xml { .. }) && e.to_string().contains("broken.xml"),
        "{e}"
    );

    let dangling = two_lane_road().replace("<successor ref=\"3\"/>", "<successor ref=\"99\"/>");
    let e = CommonRoad::parse(&file(&dangling), "dangling.xml", "d").unwrap_err();
    assert!(
        matches!(
            e,
            ReadError::MissingLanelet {
                from: 1,
                reference: 99,
                link: "successor",
                ..
            }
        ),
        "{e}"
    );

    let e = CommonRoad::parse(
        &file(&two_lane_road().replace("<x>50</x>", "<x>fifty</x>")),
        "nan.xml",
        "n",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("lanelet 1/leftBound/point/x") && e.to_string().contains("fifty"),
        "{e}"
    );

    // Traffic driving against every lanelet: no same-direction chain.
    let against: String = [obstacle(
        1,
        "car",
        &[
            (0, 50.0, -1.75, std::f64::consts::PI, 20.0),
            (1, 48.0, -1.75, std::f64::consts::PI, 20.0),
        ],
    )]
    .concat();
    let cr = CommonRoad::parse(&file(&(two_lane_road() + &against)), "against.xml", "a").unwrap();
    let e = RoadFrame::new(&cr).unwrap_err();
    assert!(
        e.to_string()
            .contains("no chain of same-direction lanelets"),
        "{e}"
    );
}

#[test]
fn uncertain_positions_and_interval_values_read_as_their_middle() {
    // CommonRoad 2018b: obstacles under <obstacle> with a role, positions as rectangles.
    let o = "<obstacle id=\"5\"><role>dynamic</role><type>car</type><shape><rectangle><length>4</length><width>2</width></rectangle></shape>\
        <initialState><position><rectangle><length>0.5</length><width>0.3</width><orientation>0</orientation><center><x>12.5</x><y>-1.5</y></center></rectangle></position>\
        <orientation><intervalStart>0.0</intervalStart><intervalEnd>0.02</intervalEnd></orientation><time><exact>0</exact></time>\
        <velocity><intervalStart>19</intervalStart><intervalEnd>21</intervalEnd></velocity></initialState></obstacle>";
    let cr = CommonRoad::parse(&file(&(two_lane_road() + o)), "t.xml", "t").unwrap();
    let s = cr.obstacles[0].states[0];
    assert_eq!((s.x, s.y, s.velocity), (12.5, -1.5, 20.0));
    assert!((s.orientation - 0.01).abs() < 1e-12);
}

#[test]
fn a_recorded_obstacle_replays_its_track_exactly() {
    let cr = CommonRoad::parse(
        &file(&(two_lane_road() + &traffic_at_centres())),
        "t.xml",
        "t",
    )
    .unwrap();
    let rec = Recording::new(&cr, "t.xml").unwrap();
    let tr = &rec.tracks[0];
    for (k, (s, d)) in tr.states.iter().enumerate() {
        let o = tr.at(tr.t0 + k as f64 * tr.dt).unwrap();
        assert!(
            (o.s.p - s.p).abs() < 1e-9 && (o.d.p - d.p).abs() < 1e-9,
            "step {k}"
        );
        assert!((o.s.v - s.v).abs() < 1e-9);
    }
    // Between recorded steps: linear interpolation; outside the track: absent.
    let mid = tr.at(tr.t0 + 0.05).unwrap();
    assert!((mid.s.p - 0.5 * (tr.states[0].0.p + tr.states[1].0.p)).abs() < 1e-9);
    assert!(tr.at(tr.end() + 0.01).is_none() && tr.at(tr.t0 - 0.01).is_none());
    // Cars with a track of at least 1 s, 2 s before the end, on the road: all three.
    assert_eq!(rec.insertions(), vec![0, 1, 2]);
}

fn sample(t: f64, s: f64, d: f64, vs: f64, vd: f64, hard: bool, required: bool) -> EgoSample {
    EgoSample {
        t,
        s,
        d,
        vs,
        vd,
        ax: if hard { -5.0 } else { 0.0 },
        ay: 0.0,
        hard_braking: hard,
        required,
    }
}

fn other(s: f64, vs: f64, d: f64, vd: f64) -> Obstacle<f64> {
    Obstacle {
        id: 9,
        size: Dimensions {
            length: 4.5,
            width: 1.8,
        },
        s: AxisState { p: s, v: vs },
        d: AxisState { p: d, v: vd },
    }
}

/// A history of 4 s at 40 Hz holding `d`, braking hard (and whether required) in its last
/// second when `hard`.
fn history(d: f64, hard: bool, required: bool) -> Vec<EgoSample> {
    (0..160)
        .map(|i| {
            let t = f64::from(i) * 0.025;
            sample(t, 20.0 * t, d, 20.0, 0.0, hard && t > 3.0, required)
        })
        .collect()
}

#[test]
fn the_classifier_tells_who_answers_for_each_kind_of_contact() {
    let host = Dimensions {
        length: 4.3,
        width: 1.67,
    };
    let w = 3.5;
    let end = history(1.75, false, false);
    let at = end.last().unwrap().s;
    // Into the back of a vehicle ahead in the lane.
    let k = classify(&end, &host, &other(at + 4.3, 10.0, 1.75, 0.0), w);
    assert_eq!(k, CollisionKind::RanIntoVehicleAhead);
    assert!(k.at_fault());
    // Hit from behind while holding the lane, no hard braking.
    let k = classify(&end, &host, &other(at - 4.3, 25.0, 1.75, 0.0), w);
    assert_eq!(k, CollisionKind::RearEnded);
    assert!(!k.at_fault());
    // Hit from behind after braking hard with nothing requiring it.
    let braked = history(1.75, true, false);
    let k = classify(&braked, &host, &other(at - 4.3, 25.0, 1.75, 0.0), w);
    assert_eq!(k, CollisionKind::BrakedWithoutReason);
    // ... and with a vehicle ahead requiring it: not at fault.
    let required = history(1.75, true, true);
    assert_eq!(
        classify(&required, &host, &other(at - 4.3, 25.0, 1.75, 0.0), w),
        CollisionKind::RearEnded
    );
    // Moved into the left lane within the last 3 s and hit from behind there.
    let mut cut: Vec<EgoSample> = history(1.75, false, false);
    for (i, x) in cut.iter_mut().enumerate().skip(80) {
        x.d = (1.75 + 3.5 * (i - 80) as f64 / 60.0).min(5.25);
    }
    let k = classify(&cut, &host, &other(at - 4.3, 25.0, 5.25, 0.0), w);
    assert_eq!(k, CollisionKind::CutIn);
    // Side by side: the ego's own lateral motion closes the gap.
    let mut drift = history(1.75, false, false);
    drift.last_mut().unwrap().vd = 0.8;
    let k = classify(&drift, &host, &other(at + 0.5, 20.0, 1.75 + 1.7, 0.0), w);
    assert_eq!(k, CollisionKind::Sideswiped);
    // ... or the other vehicle's.
    let k = classify(&end, &host, &other(at + 0.5, 20.0, 1.75 + 1.7, -0.8), w);
    assert_eq!(k, CollisionKind::StruckFromSide);
    assert!(!k.at_fault());
}

#[test]
fn demand_ahead_counts_a_braking_lead() {
    let host = Dimensions {
        length: 4.3,
        width: 1.67,
    };
    let ego = EgoState {
        s: AxisState { p: 0.0, v: 14.0 },
        d: AxisState { p: 1.75, v: 0.0 },
    };
    // Same speed, 15 m bumper gap: nothing required at constant speed ...
    let lead = other(15.0 + 4.4, 14.0, 1.75, 0.0);
    let (need, headway) = traffic::demand_ahead(&ego, &host, &[(lead, 0.0)]);
    assert!(need < 1e-9);
    assert!((headway - 15.0 / 14.0).abs() < 1e-6);
    // ... but braking at 6 m/s^2 it asks for 14^2 / (2 (14 + 14^2 / 12)) = 3.24 m/s^2.
    let (need, _) = traffic::demand_ahead(&ego, &host, &[(lead, -6.0)]);
    assert!(
        (need - 196.0 / (2.0 * (14.0 + 196.0 / 12.0))).abs() < 1e-6,
        "{need}"
    );
    // A vehicle in the next lane asks for nothing.
    let beside = other(10.0, 0.0, 5.25, 0.0);
    assert_eq!(traffic::demand_ahead(&ego, &host, &[(beside, 0.0)]).0, 0.0);
}

/// `../shared/traffic/`, beside the repository.
fn shared_traffic() -> Option<Vec<PathBuf>> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/traffic");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".xml.gz"))
        .collect();
    files.sort();
    (!files.is_empty()).then_some(files)
}

fn need_shared() -> Option<Vec<PathBuf>> {
    let files = shared_traffic();
    if files.is_none() {
        // CI always has shared/ beside the clone: there a missing directory is a failure.
        assert!(
            std::env::var_os("CI").is_none(),
            "../shared/traffic/ is missing in CI"
        );
        eprintln!(
            "SKIPPED: ../shared/traffic/ not found (recorded traffic is not in the repository)"
        );
    }
    files
}

#[test]
fn the_batch_is_deterministic_whatever_the_number_of_threads_and_shards_partition_it() {
    let Some(files) = need_shared() else { return };
    let files: Vec<PathBuf> = files
        .into_iter()
        .filter(|f| f.to_string_lossy().contains("US101-3"))
        .collect();
    let opt = |shard| Options {
        controllers: vec![Controller::Rocmpc],
        plants: vec![PlantKind::Linear],
        shard,
        forecasting: Forecasting::ConstantVelocity,
    };
    let key = |b: &traffic_report::Batch| -> Vec<String> {
        b.runs
            .iter()
            .map(|r| {
                format!(
                    "{} {} {} {} {:?} {:.12} {:?}",
                    r.scenario,
                    r.replaced,
                    r.steps,
                    r.fallback_steps,
                    r.collision.as_ref().map(|c| c.kind),
                    r.min_clearance_m,
                    r.distance_m
                )
            })
            .collect()
    };
    let in_pool = |threads, shard| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| traffic_report::run_batch(&files, &opt(shard)))
    };
    let one = in_pool(1, (1, 1));
    let two = in_pool(2, (1, 1));
    assert!(one.unreadable.is_empty(), "{:?}", one.unreadable);
    assert!(one.runs.len() >= 10, "{} runs", one.runs.len());
    assert_eq!(key(&one), key(&two));
    let mut sharded = key(&in_pool(2, (1, 3)));
    sharded.extend(key(&in_pool(2, (2, 3))));
    sharded.extend(key(&in_pool(2, (3, 3))));
    sharded.sort();
    let mut all = key(&one);
    all.sort();
    assert_eq!(sharded, all);
}

/// Issue 13's acceptance on recorded traffic: ROCMPC is never at fault, on either plant, and
/// falls back in under 0.5 % of its steps.
#[test]
fn rocmpc_is_never_at_fault_in_recorded_traffic() {
    let Some(files) = need_shared() else { return };
    let opt = Options {
        controllers: vec![Controller::Rocmpc],
        plants: vec![PlantKind::Linear, PlantKind::Bicycle],
        shard: (1, 1),
        forecasting: Forecasting::ConstantVelocity,
    };
    let batch = traffic_report::run_batch(&files, &opt);
    assert!(batch.unreadable.is_empty(), "{:?}", batch.unreadable);
    assert!(batch.runs.len() >= 150, "{} runs", batch.runs.len());
    let faults: Vec<String> = batch
        .runs
        .iter()
        .filter(|r| r.collision.as_ref().is_some_and(|c| c.at_fault))
        .map(|r| {
            format!(
                "{} car {} {:?}: {:?}",
                r.scenario, r.replaced, r.plant, r.collision
            )
        })
        .collect();
    assert!(faults.is_empty(), "at-fault collisions: {faults:#?}");
    for r in &batch.runs {
        assert!(
            r.refused.is_none(),
            "{} car {}: {:?}",
            r.scenario,
            r.replaced,
            r.refused
        );
    }
    let runs: Vec<&traffic::TrafficRun> = batch.runs.iter().collect();
    for plant in [PlantKind::Linear, PlantKind::Bicycle] {
        let t = traffic_report::totals(&runs, Controller::Rocmpc, plant);
        // Issue 13's acceptance: fallback steps under 0.5 % of steps.
        let share = t.fallback_steps as f64 / t.steps as f64;
        assert!(
            share < 0.005,
            "{plant:?}: fallback in {} of {} steps ({:.2} %)",
            t.fallback_steps,
            t.steps,
            100.0 * share
        );
        // Braking harder than 3 m/s^2 that nothing ahead required: the acceptance asks for
        // none, on both plants.
        assert!(
            t.runs_braking_unrequired == 0 && t.hard_braking_unrequired_s == 0.0,
            "{plant:?}: unrequired hard braking in {} runs, {:.2} s",
            t.runs_braking_unrequired,
            t.hard_braking_unrequired_s
        );
    }
}

/// Issue 15: what a better predictor would be worth. Given each vehicle's recorded future as
/// its forecast (the ideal prediction: the replayed vehicles do not react), ROCMPC is still
/// never at fault, and no prediction error is left to fall back on: it falls back in fewer
/// steps than with its own constant velocity, on both plants.
#[test]
fn the_recorded_future_as_forecast_leaves_rocmpc_fewer_fallbacks_and_no_fault() {
    let Some(files) = need_shared() else { return };
    let batch = |forecasting| {
        let opt = Options {
            controllers: vec![Controller::Rocmpc],
            plants: vec![PlantKind::Linear, PlantKind::Bicycle],
            shard: (1, 1),
            forecasting,
        };
        traffic_report::run_batch(&files, &opt)
    };
    let (cv, ideal) = (
        batch(Forecasting::ConstantVelocity),
        batch(Forecasting::Recorded),
    );
    assert!(ideal.runs.len() >= 150, "{} runs", ideal.runs.len());
    let faults: Vec<String> = ideal
        .runs
        .iter()
        .filter(|r| r.collision.as_ref().is_some_and(|c| c.at_fault))
        .map(|r| format!("{} car {} {:?}", r.scenario, r.replaced, r.plant))
        .collect();
    assert!(
        faults.is_empty(),
        "at fault with the recorded future: {faults:?}"
    );
    let (cv_runs, ideal_runs): (Vec<_>, Vec<_>) =
        (cv.runs.iter().collect(), ideal.runs.iter().collect());
    for plant in [PlantKind::Linear, PlantKind::Bicycle] {
        let a = traffic_report::totals(&cv_runs, Controller::Rocmpc, plant);
        let b = traffic_report::totals(&ideal_runs, Controller::Rocmpc, plant);
        assert!(
            b.fallback_steps < a.fallback_steps,
            "{plant:?}: {} fallback steps with the recorded future, {} at constant velocity",
            b.fallback_steps,
            a.fallback_steps
        );
        assert_eq!(b.runs_braking_unrequired, 0, "{plant:?}");
    }
}

/// Traces are for the runs a planning engineer would open (an at-fault collision, braking
/// that nothing required, a fallback, an emergency stop), one each, and for no other.
#[test]
fn every_run_worth_reading_gets_a_trace_and_no_other() {
    let Some(files) = need_shared() else { return };
    let opt = Options {
        controllers: vec![Controller::Rocmpc],
        plants: vec![PlantKind::Linear],
        shard: (1, 1),
        forecasting: Forecasting::ConstantVelocity,
    };
    let batch = traffic_report::run_batch(&files, &opt);
    let dir = std::env::temp_dir().join(format!("rocmpc-traces-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    traffic_report::write(&dir, &batch, &opt).unwrap();
    let worth: Vec<String> = batch
        .runs
        .iter()
        .filter(|r| {
            r.collision.as_ref().is_some_and(|c| c.at_fault)
                || r.hard_braking_unrequired_s > 0.0
                || r.fallback_steps > 0
                || r.max_abs_longitudinal_accel > traffic_report::EMERGENCY_BRAKING
        })
        .map(|r| format!("{}-{}-rocmpc-linear.json", r.scenario, r.replaced))
        .collect();
    let mut written: Vec<String> = std::fs::read_dir(dir.join("traces"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    written.sort();
    let mut want = worth.clone();
    want.sort();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(written, want);
    // The emergency stops in recorded US-101-3 (cars 394 and 405, inserted close behind
    // leads braking hard) are among them, though the braking was required.
    assert!(
        batch.runs.iter().any(
            |r| r.max_abs_longitudinal_accel > traffic_report::EMERGENCY_BRAKING
                && r.fallback_steps == 0
                && r.hard_braking_unrequired_s == 0.0
        ),
        "no run braked beyond {} m/s^2 for a reason: the test shows nothing new",
        traffic_report::EMERGENCY_BRAKING
    );
}
