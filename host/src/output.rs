//! What a run writes: the trajectory as CSV, `summary.json`, and its plots.

use crate::plot;
use crate::scenario::Scenario;
use crate::sim::{Run, Summary};
use std::path::Path;

/// One line for the terminal.
pub fn one_line(s: &Summary) -> String {
    // No obstacle, no clearance: a dash, not NaN.
    let clearance = if s.min_clearance_m.is_finite() {
        format!("{:>6.2}", s.min_clearance_m)
    } else {
        format!("{:>6}", "-")
    };
    let left = s
        .left_road_at_step
        .map_or(String::new(), |k| format!("  LEFT THE ROAD at step {k}"));
    format!(
        "{:<24} {:<6} {:<7} collision {:<3} clearance {clearance} m  comfort {:>5.2} (paper {:>5.2})  {:<6} fallback {:>3}  step p50 {:>7.1} us  max {:>8.1} us{left}",
        s.scenario,
        format!("{:?}", s.controller).to_lowercase(),
        format!("{:?}", s.plant).to_lowercase(),
        if s.collision { "YES" } else { "no" },
        s.comfort_score,
        s.comfort_score_paper,
        s.decision,
        s.fallback_steps,
        s.solve_us.p50,
        s.solve_us.max,
    )
}

/// A file or directory of the output that could not be written, named.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {source}", path.display())]
pub struct OutputError {
    /// The file or directory.
    pub path: std::path::PathBuf,
    /// Why.
    pub source: std::io::Error,
}

/// `std::fs::create_dir_all`, naming `dir` when it fails.
///
/// # Errors
/// [`OutputError`].
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError {
        path: dir.into(),
        source,
    })
}

/// `std::fs::write`, naming `path` when it fails.
///
/// # Errors
/// [`OutputError`].
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), OutputError> {
    std::fs::write(path, bytes).map_err(|source| OutputError {
        path: path.into(),
        source,
    })
}

/// `std::fs::File::create`, naming `path` when it fails.
///
/// # Errors
/// [`OutputError`].
pub fn create(path: &Path) -> Result<std::fs::File, OutputError> {
    std::fs::File::create(path).map_err(|source| OutputError {
        path: path.into(),
        source,
    })
}

/// Write JSON.
///
/// # Errors
/// I/O or serialisation errors.
pub fn write_json<T: serde::Serialize>(
    path: &Path,
    value: &T,
) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(dir) = path.parent() {
        create_dir(dir)?;
    }
    write(path, serde_json::to_string_pretty(value)?)?;
    Ok(())
}

/// File stem of a run.
pub fn stem(s: &Summary) -> String {
    format!(
        "{}-{}-{}",
        s.scenario,
        format!("{:?}", s.controller).to_lowercase(),
        format!("{:?}", s.plant).to_lowercase()
    )
}

/// Write the trajectory CSV and the run's plots into `dir`.
///
/// # Errors
/// I/O and plotting errors.
pub fn write_run(dir: &Path, sc: &Scenario, r: &Run) -> Result<(), Box<dyn std::error::Error>> {
    create_dir(dir)?;
    let stem = stem(&r.summary);
    let mut w = csv::Writer::from_writer(create(&dir.join(format!("{stem}.csv")))?);
    let n_obs = r.samples.first().map_or(0, |s| s.obstacles.len());
    let mut header: Vec<String> = [
        "t",
        "s",
        "d",
        "vs",
        "vd",
        "x",
        "y",
        "ax",
        "ay",
        "az",
        "a_w",
        "score",
        "a_w_paper",
        "score_paper",
        "decision",
        "status",
        "solve_us",
        "clearance",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for i in 0..n_obs {
        for f in ["s", "d", "x", "y"] {
            header.push(format!("obstacle{i}_{f}"));
        }
    }
    w.write_record(&header)?;
    for s in &r.samples {
        let mut row: Vec<String> = [s.t, s.s, s.d, s.vs, s.vd, s.x, s.y, s.ax, s.ay, s.az, s.a_w]
            .iter()
            .map(|v| format!("{v:.6}"))
            .collect();
        row.push(s.score.to_string());
        row.push(format!("{:.6}", s.a_w_paper));
        row.push(s.score_paper.to_string());
        row.push(s.decision.to_string());
        row.push(s.status.to_string());
        row.push(format!("{:.3}", s.solve_us));
        row.push(format!("{:.4}", s.clearance));
        for o in &s.obstacles {
            for v in [o.0, o.1, o.2, o.3] {
                row.push(format!("{v:.4}"));
            }
        }
        w.write_record(&row)?;
    }
    w.flush()?;
    let title = format!("{} ({})", sc.name, stem);
    let controller = r.summary.controller.to_string();
    plot::paths(
        &dir.join(format!("{stem}-path.svg")),
        &format!(
            "{}: {controller}, {} plant, road frame",
            sc.name, r.summary.plant
        ),
        sc,
        &[(&controller, r)],
    )?;
    plot::series(
        &dir.join(format!("{stem}-lateral-velocity.svg")),
        &format!("lateral velocity, {title}"),
        "v_d [m/s]",
        &[(
            stem.clone(),
            r.samples.iter().map(|s| (s.t, s.vd)).collect(),
        )],
    )?;
    plot::series(
        &dir.join(format!("{stem}-comfort.svg")),
        &format!("comfort, {title}"),
        "a_w [m/s^2]",
        &[
            (
                "a_w, ISO 2631-1 filters, 1 s running r.m.s.".to_string(),
                r.samples.iter().map(|s| (s.t, s.a_w)).collect(),
            ),
            (
                "a_w, paper's constant weights".to_string(),
                r.samples.iter().map(|s| (s.t, s.a_w_paper)).collect(),
            ),
        ],
    )?;
    Ok(())
}
