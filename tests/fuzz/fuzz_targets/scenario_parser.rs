//! The scenario parser on arbitrary text: a scenario or a `ScenarioError`, never a panic; an
//! accepted scenario satisfies the checks its fields document.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rocmpc_host::scenario::Scenario;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Scenario::parse(text, "fuzz.toml") {
        Ok(sc) => {
            assert!(sc.steps > 0);
            assert!(sc.host.lane < sc.road.lanes);
            assert!(sc.obstacles.iter().all(|o| o.lane < sc.road.lanes));
            assert!(sc.road.lane_width_m.is_finite());
        }
        Err(e) => {
            assert!(e.to_string().starts_with("fuzz.toml"));
        }
    }
});
