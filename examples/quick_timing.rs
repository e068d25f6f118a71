use rocmpc::model::*;
use rocmpc::planner::*;
use std::time::Instant;

fn main() {
    let road = Road {
        lanes: 2,
        lane_width: 3.0,
        curvature: 0.0,
    };
    let target = Target {
        lane: 0,
        speed: 22.2,
    };
    for enumerated in [false, true] {
        for nobs in [1usize, 3] {
            let mut p: Box<dyn Planner<f64, 20, 4>> = if enumerated {
                Box::new(EnumeratedMpc::<f64, 20, 4>::new(Settings::paper()).unwrap())
            } else {
                Box::new(Rocmpc::<f64, 20, 4>::new(Settings::paper()).unwrap())
            };
            let mut ego = EgoState {
                s: AxisState { p: 0.0, v: 22.2 },
                d: AxisState { p: 1.5, v: 0.0 },
            };
            let mut obs = vec![];
            for i in 0..nobs {
                obs.push(Obstacle {
                    id: i as u32,
                    size: VehicleClass::Van.dimensions(),
                    s: AxisState {
                        p: 80.0 + 60.0 * i as f64,
                        v: 10.0,
                    },
                    d: AxisState {
                        p: if i % 2 == 0 { 1.5 } else { 4.5 },
                        v: 0.0,
                    },
                });
            }
            let mut times = vec![];
            let mut fb = 0;
            let mut its = 0;
            for step in 0..180 {
                let scene = Scene {
                    time: step as f64 * 0.25,
                    ego,
                    road,
                    target,
                    obstacles: &obs,
                };
                let t0 = Instant::now();
                let plan = p.plan(&scene).unwrap();
                times.push(t0.elapsed().as_nanos() as f64 / 1000.0);
                if plan.status != PlanStatus::Solved {
                    fb += 1;
                }
                its = its.max(plan.stats.max_iterations);
                ego = ego.step(plan.control, 0.25);
                for o in obs.iter_mut() {
                    o.s.p += o.s.v * 0.25;
                }
            }
            times.sort_by(|a, b| a.partial_cmp(b).unwrap());
            println!("enum={enumerated} obs={nobs} p50 {:.2} us max {:.2} us fallbacks {fb} max_it {its}", times[90], times[179]);
        }
    }
}
