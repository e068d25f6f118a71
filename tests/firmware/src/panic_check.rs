//! Links only if a planning call of ROCMPC (f32 and f64) and enumerated MPC (f32) has no
//! reachable panic: the panic
//! handler is `panic-never`'s, which refers to an undefined symbol, so any panic path left
//! after optimisation is a link error. The scene is read through volatile loads so that the
//! optimiser cannot fold the call away.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use panic_never as _;
use rocmpc_core::{
    AxisState, EgoState, EnumeratedMpc, Obstacle, Planner, Road, Rocmpc, Scene, Settings, Target,
    VehicleClass,
};

static mut PLANNER: Option<Rocmpc<f32, 20, 4>> = None;
static mut BASELINE: Option<EnumeratedMpc<f32, 20, 4>> = None;
static mut DOUBLE: Option<Rocmpc<f64, 20, 4>> = None;
static mut INPUT: [f32; 8] = [0.0, 22.0, 1.5, 0.0, 150.0, 0.0, 1.5, 0.0];
static mut OUTPUT: [f32; 2] = [0.0; 2];

/// Settings refused: nothing to run; wait for a debugger without spinning the core.
fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

#[entry]
fn main() -> ! {
    // SAFETY: single-threaded, no interrupts; statics accessed only here.
    let planner = unsafe {
        let slot = &mut *core::ptr::addr_of_mut!(PLANNER);
        *slot = Rocmpc::new(Settings::paper()).ok();
        slot.as_mut()
    };
    let Some(planner) = planner else { halt() };
    // SAFETY: as above.
    let baseline = unsafe {
        let slot = &mut *core::ptr::addr_of_mut!(BASELINE);
        *slot = EnumeratedMpc::new(Settings::paper()).ok();
        slot.as_mut()
    };
    let Some(baseline) = baseline else { halt() };
    // SAFETY: as above.
    let double = unsafe {
        let slot = &mut *core::ptr::addr_of_mut!(DOUBLE);
        *slot = Rocmpc::new(Settings::paper()).ok();
        slot.as_mut()
    };
    let Some(double) = double else { halt() };
    let mut t = 0u64;
    loop {
        // SAFETY: volatile reads of a static array, in bounds.
        let x = |i: usize| unsafe {
            core::ptr::read_volatile(core::ptr::addr_of!(INPUT).cast::<f32>().add(i))
        };
        let obstacles = [Obstacle {
            id: 0,
            size: VehicleClass::Van.dimensions(),
            s: AxisState { p: x(4), v: x(5) },
            d: AxisState { p: x(6), v: x(7) },
        }];
        let scene = Scene {
            time_ns: t,
            ego: EgoState {
                s: AxisState { p: x(0), v: x(1) },
                d: AxisState { p: x(2), v: x(3) },
            },
            road: Road {
                lanes: 2,
                lane_width: 3.0,
                curvature: 0.0,
                curvature_ahead: Default::default(),
            },
            target: Target {
                lane: 0,
                speed: 22.0,
            },
            obstacles: &obstacles,
        };
        let o64 = [Obstacle {
            id: 0,
            size: VehicleClass::Van.dimensions(),
            s: AxisState {
                p: f64::from(x(4)),
                v: f64::from(x(5)),
            },
            d: AxisState {
                p: f64::from(x(6)),
                v: f64::from(x(7)),
            },
        }];
        let scene64 = Scene {
            time_ns: t,
            ego: EgoState {
                s: AxisState {
                    p: f64::from(x(0)),
                    v: f64::from(x(1)),
                },
                d: AxisState {
                    p: f64::from(x(2)),
                    v: f64::from(x(3)),
                },
            },
            road: Road {
                lanes: 2,
                lane_width: 3.0,
                curvature: 0.0,
                curvature_ahead: Default::default(),
            },
            target: Target {
                lane: 0,
                speed: 22.0,
            },
            obstacles: &o64,
        };
        if let Ok(plan) = double.plan(&scene64) {
            // SAFETY: volatile write to a static array, in bounds.
            unsafe {
                core::ptr::write_volatile(
                    core::ptr::addr_of_mut!(OUTPUT).cast::<f32>(),
                    plan.control.a_s as f32,
                )
            };
        }
        if let Ok(plan) = baseline.plan(&scene) {
            // SAFETY: volatile write to a static array, in bounds.
            unsafe {
                core::ptr::write_volatile(
                    core::ptr::addr_of_mut!(OUTPUT).cast::<f32>(),
                    plan.control.a_s,
                )
            };
        }
        if let Ok(plan) = planner.plan(&scene) {
            // SAFETY: volatile writes to a static array, in bounds.
            unsafe {
                core::ptr::write_volatile(
                    core::ptr::addr_of_mut!(OUTPUT).cast::<f32>(),
                    plan.control.a_s,
                );
                core::ptr::write_volatile(
                    core::ptr::addr_of_mut!(OUTPUT).cast::<f32>().add(1),
                    plan.control.a_d,
                );
            }
        }
        t += 250_000_000;
    }
}
