//! The cross-check driver (placeholder until written).
use std::path::Path;
/// Run the cross-check.
///
/// # Errors
/// Always, for now.
pub fn run(
    _cases: usize,
    _seed: u64,
    _dump: Option<&Path>,
) -> Result<bool, Box<dyn std::error::Error>> {
    Err("crosscheck: not yet".into())
}
