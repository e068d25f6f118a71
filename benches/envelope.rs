//! The bound of a planning call at its budget of active-set changes, as an envelope of what
//! was counted: written once for the counts harness (host, callgrind) and the Cortex-M4 test
//! (`tests/firmware_qemu.rs`, QEMU `-icount`).

/// Of cold solves `solves` and planning calls `calls`, each `(active-set changes,
/// instructions)`: `(per change, rest)`. A change costs at most the most a cold solve took
/// per change beyond the costliest solve that took none, and the rest is the largest
/// remainder of a call after its changes at that cost. Every counted call is then within
/// `rest + per change x its changes`, and a call at a budget of `b` changes within `rest + b
/// x per change` where it is like those counted: an envelope, not a proof (a change costs
/// more with a larger working set, so a fitted mean would not bound it).
pub fn envelope(solves: &[(u16, u64)], calls: &[(u16, u64)]) -> (f64, f64) {
    let none = solves
        .iter()
        .filter(|s| s.0 == 0)
        .map(|s| s.1)
        .max()
        .unwrap_or(0) as f64;
    let per_change = solves
        .iter()
        .filter(|s| s.0 > 0)
        .map(|&(changes, n)| (n as f64 - none) / f64::from(changes))
        .fold(0.0, f64::max);
    let rest = calls
        .iter()
        .map(|&(changes, n)| n as f64 - per_change * f64::from(changes))
        .fold(0.0, f64::max);
    (per_change, rest)
}
