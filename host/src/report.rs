//! The report (placeholder until written).
use std::path::Path;
/// Write the report.
///
/// # Errors
/// Always, for now.
pub fn write(_out: &Path) -> Result<(), Box<dyn std::error::Error>> {
    Err("report: not yet".into())
}
