//! The clock every process stamps frames with.
//!
//! `CLOCK_MONOTONIC` is one clock for every process on the machine and never jumps with NTP,
//! so a frame's age is `now - timestamp_ns` across process boundaries.

/// Monotonic time, ns.
pub fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    // tv_sec and tv_nsec are non-negative for CLOCK_MONOTONIC.
    (t.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(t.tv_nsec as u64)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_clock_does_not_go_backwards() {
        let a = super::monotonic_ns();
        let b = super::monotonic_ns();
        assert!(a > 0 && b >= a);
    }
}
