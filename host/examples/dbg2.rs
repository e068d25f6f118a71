use rocmpc_core::planner::*;
use rocmpc_core::*;
fn main() {
    let set = Settings::<f64>::paper();
    let ts = set.ts;
    // reproduce RNG of robustness test
    struct Rng(u64);
    impl Rng { fn unit(&mut self) -> f64 { self.0 ^= self.0 >> 12; self.0 ^= self.0 << 25; self.0 ^= self.0 >> 27; (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 } fn range(&mut self, a: f64, b: f64) -> f64 { a + (b - a) * self.unit() } }
    let mut rng = Rng(0x5DEECE66D);
    let want: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let enumerated = std::env::args().nth(2).as_deref() == Some("mpc");
    for case in 0..=want {
        let lanes = if case % 2 == 0 { 2 } else { 3 };
        let r = Road { lanes, lane_width: 3.0, curvature: 0.0 };
        let lane = (rng.unit() * lanes as f64) as u8;
        let speed = rng.range(15.0, 30.0);
        let e0 = EgoState { s: AxisState { p: 0.0, v: speed }, d: AxisState { p: r.lane_centre(lane), v: 0.0 } };
        let n_obs = 1 + (rng.unit() * 4.0) as usize;
        let obs: Vec<Obstacle<f64>> = (0..n_obs).map(|i| {
            let ol = (rng.unit() * lanes as f64) as u8;
            let s = rng.range(30.0, 200.0); let v = rng.range(0.0, speed);
            Obstacle { id: i as u32, size: [VehicleClass::PassengerCar, VehicleClass::Sedan, VehicleClass::Van][i % 3].dimensions(), s: AxisState { p: s, v }, d: AxisState { p: r.lane_centre(ol), v: 0.0 } }
        }).collect();
        if case != want { continue; }
        println!("lane {lane} speed {speed:.2} obs {:?}", obs.iter().map(|o| (o.s.p, o.s.v, o.d.p)).collect::<Vec<_>>());
        let mut p: Box<dyn Planner<f64, 20, 8>> = if enumerated { Box::new(EnumeratedMpc::<f64, 20, 8>::new(set).unwrap()) } else { Box::new(Rocmpc::<f64, 20, 8>::new(set).unwrap()) };
        let mut e = e0;
        for k in 0..60 {
            let t = k as f64 * ts;
            let now: Vec<_> = obs.iter().map(|o| { let mut m = *o; m.s.p += m.s.v * t; m }).collect();
            let sc = Scene { time: t, ego: e, road: r, target: Target { lane, speed }, obstacles: &now };
            match p.plan(&sc) {
                Ok(plan) => {
                    println!("{k:2} s {:6.1} v {:5.2} d {:5.2} vd {:5.2} {:?} u ({:5.2},{:5.2}) {:?} gaps {:?}", e.s.p, e.s.v, e.d.p, e.d.v, plan.status, plan.control.a_s, plan.control.a_d, plan.sides, now.iter().map(|o| ((o.s.p - e.s.p) * 10.0).round() / 10.0).collect::<Vec<_>>());
                    e = e.step(plan.control, ts); e.s.v = e.s.v.max(0.0);
                }
                Err(err) => { println!("{k} {err}"); break; }
            }
        }
    }
}
