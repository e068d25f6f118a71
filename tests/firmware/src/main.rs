//! The f32 ROCMPC planner as Cortex-M4F firmware: no allocator, no std. It drives the
//! planner's own model through a canned scenario (scenario 1, a stationary van 150 m ahead of
//! a host at 80 km/h) and prints every plan's control and status over semihosting, as the bits
//! of the f32 values so the host can compare them exactly. Then it reports the deepest stack
//! use of one planning call, measured by painting the stack. Its panic handler is
//! `panic-never`: the image links only because no panic is reachable.
//!
//! Then it replays the scenes of `frames.bin` in QEMU's working directory, if there is one
//! (semihosting file reads, one fixed-size record per scene, `frame.rs`): the shipped
//! scenarios' closed loops and the searched scenes, written by `tests/firmware_qemu.rs`,
//! each planned by an f32 planner of the counts harness's capacity (8 obstacles), a fresh
//! one where the record says so.
//!
//! A record flagged [`frame::SOLVES`] first has the two axis QPs its scene's call would solve
//! first ([`Rocmpc::problems`]) solved from an empty working set, each timed: `solve <group>
//! <index> <axis> <changes> <solved> ticks <ticks>`, so the host can tell the cost of an
//! active-set change on the image from the rest of a call.
//!
//! Each plan line also carries the SysTick ticks the call took. Under QEMU's `-icount`
//! virtual time advances by a fixed amount per instruction, so ticks are instructions times
//! a constant, which the image measures first on `cortex_m::asm::delay` (a loop of known
//! length: `2 (n + 1)` instructions for `delay(n)`) and prints as the calibration line.
#![no_std]
#![no_main]

use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln, nr, syscall};
use panic_never as _;
use rocmpc_core::solver::{SolveStatus, WorkingSet};
use rocmpc_core::{
    AxisState, EgoState, Obstacle, PlanStatus, Planner, Road, Rocmpc, Scene, Settings, Target,
    VehicleClass,
};

mod frame;

const STEPS: usize = 120;
const PAINT: u32 = 0xDEAD_BEEF;
/// Bytes of stack below the caller painted before each call.
const PAINT_BYTES: usize = 96 * 1024;
/// `delay` argument of the calibration: 2 (n + 1) = 4,000,000 instructions.
const CALIBRATION: u32 = 1_999_999;
/// SysTick is a 24-bit down-counter.
const SYST_MASK: u32 = 0x00FF_FFFF;

/// Ticks from SysTick reading `from` to reading `to` (fewer than 2^24 apart).
fn ticks(from: u32, to: u32) -> u32 {
    from.wrapping_sub(to) & SYST_MASK
}

static mut PLANNER: Option<Rocmpc<f32, 20, 4>> = None;
static mut REPLAY: Option<Rocmpc<f32, 20, { frame::CAPACITY }>> = None;

/// One planning call, never inlined into `main`: inlined, the planner's locals sat in
/// `main`'s frame, above the stack pointer the measurement starts from, and were not counted
/// (the planning call measured 7756 B while its own frame alone was 7.6 kB).
#[inline(never)]
fn plan_once<const M: usize>(
    planner: &mut Rocmpc<f32, 20, M>,
    scene: &Scene<'_, f32>,
) -> Result<rocmpc_core::Plan<f32, 20, M>, rocmpc_core::planner::InputError> {
    planner.plan(scene)
}

/// The two axis QPs `planner` would solve first for `scene`, each solved from an empty
/// working set and timed (`solve` lines), before the call plans it.
#[inline(never)]
fn solve_first_qps<const M: usize>(
    planner: &Rocmpc<f32, 20, M>,
    scene: &Scene<'_, f32>,
    g: char,
    index: u32,
) {
    let Ok(problems) = planner.problems(scene) else {
        hprintln!("solve {} {} none", g, index);
        return;
    };
    let (lon, lat) = planner.axes();
    let settings = &planner.settings().solver;
    for (name, axis, qp) in [("lat", lat, &problems.lat), ("lon", lon, &problems.lon)] {
        let mut ws = WorkingSet::default();
        let t0 = SYST::get_current();
        let sol = axis.solve(qp, &mut ws, settings);
        let took = ticks(t0, SYST::get_current());
        hprintln!(
            "solve {} {} {} {} {} ticks {}",
            g,
            index,
            name,
            sol.iterations,
            u8::from(sol.status == SolveStatus::Solved),
            took
        );
    }
}

/// Plan every record of `frames.bin`, printing `replay <group> <index> <a_s bits> <a_d
/// bits> <status> ticks <ticks>` per call (`error` for a refused scene). False when a
/// record cannot be read or decoded; `replay none` when there is no file.
fn replay() -> bool {
    let name = b"frames.bin\0";
    // SAFETY: semihosting OPEN reads the NUL-terminated name and its length.
    let fd = unsafe { syscall!(OPEN, name.as_ptr(), nr::open::R_BINARY, name.len() - 1) };
    if fd as isize == -1 {
        hprintln!("replay none");
        return true;
    }
    // SAFETY: single-threaded, no interrupts use it.
    let slot = unsafe { &mut *core::ptr::addr_of_mut!(REPLAY) };
    let mut record = [0u8; frame::RECORD];
    let mut obstacles = [Obstacle::default(); frame::CAPACITY];
    let mut index = 0u32;
    let ok = loop {
        // SAFETY: semihosting READ writes at most `RECORD` bytes into `record`, and returns
        // how many it did not.
        let left = unsafe { syscall!(READ, fd, record.as_mut_ptr(), frame::RECORD) };
        if left == frame::RECORD {
            break true;
        }
        let Some(d) = (left == 0)
            .then(|| frame::decode(&record, &mut obstacles))
            .flatten()
        else {
            hprintln!("replay bad record {}", index);
            break false;
        };
        // A fresh planner from the record's settings where a scenario starts, as the counts
        // harness builds one per scenario; the test's host planner is built alike.
        if d.fresh || slot.is_none() {
            *slot = Rocmpc::new(d.settings).ok();
        }
        let Some(planner) = slot.as_mut() else {
            hprintln!("replay settings refused {}", index);
            break false;
        };
        let scene = d.scene(&obstacles);
        let g = d.group.letter();
        if d.solves {
            solve_first_qps(planner, &scene, g, index);
        }
        let t0 = SYST::get_current();
        let plan = plan_once(planner, &scene);
        let took = ticks(t0, SYST::get_current());
        match plan {
            Ok(plan) => hprintln!(
                "replay {} {} {:08x} {:08x} {} ticks {}",
                g,
                index,
                plan.control.a_s.to_bits(),
                plan.control.a_d.to_bits(),
                u8::from(plan.status != PlanStatus::Solved),
                took
            ),
            Err(_) => hprintln!("replay {} {} error ticks {}", g, index, took),
        }
        index += 1;
    };
    // SAFETY: closes the handle OPEN returned.
    unsafe { syscall!(CLOSE, fd) };
    ok
}

#[inline(never)]
fn paint() -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let bottom = sp - PAINT_BYTES;
    let mut p = bottom;
    while p < sp - 64 {
        // SAFETY: the region below the current stack pointer is unused stack (RAM is 4 MiB,
        // the image uses far less), and nothing else runs.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    bottom
}

fn used(bottom: usize, top: usize) -> usize {
    let mut p = bottom;
    // SAFETY: reads back the region painted by `paint`.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    top - p
}

#[entry]
fn main() -> ! {
    let settings = Settings::<f32>::paper();
    // The planner state lives in a static, as firmware would place it: not on the stack.
    // SAFETY: single-threaded, no interrupts use it.
    let planner = unsafe {
        let slot = &mut *core::ptr::addr_of_mut!(PLANNER);
        *slot = Rocmpc::new(settings).ok();
        match slot.as_mut() {
            Some(p) => p,
            None => {
                hprintln!("settings refused");
                debug::exit(debug::EXIT_FAILURE);
                loop {
                    cortex_m::asm::wfi();
                }
            }
        }
    };
    hprintln!(
        "state f32 N20 M4 {}",
        core::mem::size_of::<Rocmpc<f32, 20, 4>>()
    );
    hprintln!(
        "state f32 N20 M8 {}",
        core::mem::size_of::<Rocmpc<f32, 20, 8>>()
    );
    hprintln!(
        "state f32 N30 M4 {}",
        core::mem::size_of::<Rocmpc<f32, 30, 4>>()
    );
    hprintln!(
        "state f32 N30 M8 {}",
        core::mem::size_of::<Rocmpc<f32, 30, 8>>()
    );
    hprintln!(
        "state f64 N20 M4 {}",
        core::mem::size_of::<Rocmpc<f64, 20, 4>>()
    );
    hprintln!(
        "state f64 N20 M8 {}",
        core::mem::size_of::<Rocmpc<f64, 20, 8>>()
    );
    hprintln!(
        "state f64 N30 M4 {}",
        core::mem::size_of::<Rocmpc<f64, 30, 4>>()
    );
    hprintln!(
        "state f64 N30 M8 {}",
        core::mem::size_of::<Rocmpc<f64, 30, 8>>()
    );
    let Some(mut core) = cortex_m::Peripherals::take() else {
        hprintln!("no core peripherals");
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    };
    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(SYST_MASK);
    core.SYST.clear_current();
    core.SYST.enable_counter();
    let t0 = SYST::get_current();
    cortex_m::asm::delay(CALIBRATION);
    let t1 = SYST::get_current();
    hprintln!(
        "calibration {} instructions {} ticks",
        2 * (u64::from(CALIBRATION) + 1),
        ticks(t0, t1)
    );
    let road = Road {
        lanes: 2,
        lane_width: 3.0,
        curvature: 0.0,
        curvature_ahead: Default::default(),
    };
    let target = Target {
        lane: 0,
        speed: 80.0 / 3.6,
    };
    let mut ego = EgoState {
        s: AxisState {
            p: 0.0,
            v: 80.0 / 3.6,
        },
        d: AxisState { p: 1.5, v: 0.0 },
    };
    let obstacles = [Obstacle {
        id: 0,
        size: VehicleClass::Van.dimensions(),
        s: AxisState { p: 150.0, v: 0.0 },
        d: AxisState { p: 1.5, v: 0.0 },
    }];
    let mut deepest = 0usize;
    for step in 0..STEPS {
        let scene = Scene {
            // The model's 250 ms step, on an integer clock.
            time_ns: step as u64 * 250_000_000,
            ego,
            road,
            target,
            obstacles: &obstacles,
        };
        let top = cortex_m::register::msp::read() as usize;
        let bottom = paint();
        let t0 = SYST::get_current();
        let plan = plan_once(planner, &scene);
        let took = ticks(t0, SYST::get_current());
        deepest = deepest.max(used(bottom, top));
        match plan {
            Ok(plan) => {
                let status = if plan.status == PlanStatus::Solved {
                    0
                } else {
                    1
                };
                hprintln!(
                    "plan {} {:08x} {:08x} {} ticks {}",
                    step,
                    plan.control.a_s.to_bits(),
                    plan.control.a_d.to_bits(),
                    status,
                    took
                );
                ego = ego.step(plan.control, settings.ts);
            }
            Err(_) => {
                hprintln!("plan {} error", step);
                debug::exit(debug::EXIT_FAILURE);
            }
        }
    }
    hprintln!("stack {} bytes", deepest);
    if !replay() {
        debug::exit(debug::EXIT_FAILURE);
    }
    hprintln!("done");
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}
