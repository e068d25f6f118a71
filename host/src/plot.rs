//! Plots as SVG files, drawn with plotters.

use crate::scenario::Scenario;
use crate::sim::Run;
use plotters::prelude::*;
use std::path::Path;

/// Plot errors carry plotters' message.
pub type PlotResult = Result<(), Box<dyn std::error::Error>>;

const COLOURS: [RGBColor; 4] = [
    RGBColor(0, 90, 181),
    RGBColor(220, 50, 32),
    RGBColor(0, 150, 70),
    RGBColor(120, 60, 160),
];

fn range(xs: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in xs.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        return (lo - 1.0, hi + 1.0);
    }
    (lo, hi)
}

/// Host paths of several runs with the obstacles' paths, the lane lines and (for the first
/// run) the output boxes of every eighth planning step. `cartesian` draws x-y (curved roads),
/// otherwise s-d.
pub fn paths(
    file: &Path,
    title: &str,
    sc: &Scenario,
    runs: &[(&str, &Run)],
    cartesian: bool,
) -> PlotResult {
    // Named when it cannot be written (plotters' error would not say which file).
    crate::output::create(file)?;
    let root = SVGBackend::new(file, (1100, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let pick = |s: &crate::sim::Sample| if cartesian { (s.x, s.y) } else { (s.s, s.d) };
    let (x0, x1) = range(
        runs.iter()
            .flat_map(|(_, r)| r.samples.iter().map(|s| pick(s).0)),
    );
    let width = sc.road.lanes as f64 * sc.road.lane_width_m;
    let (y0, y1) = if cartesian {
        let (a, b) = range(
            runs.iter()
                .flat_map(|(_, r)| r.samples.iter().map(|s| pick(s).1)),
        );
        (a - width, b + width)
    } else {
        (-0.5, width + 0.5)
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(if cartesian { "x [m]" } else { "s [m]" })
        .y_desc(if cartesian { "y [m]" } else { "d [m]" })
        .draw()?;
    let frame = crate::geometry::Frame {
        k: sc.road.curvature_per_m,
    };
    // Road edges and lane lines.
    for lane in 0..=sc.road.lanes {
        let d = lane as f64 * sc.road.lane_width_m;
        let line: Vec<(f64, f64)> = if cartesian {
            (0..200)
                .map(|i| {
                    frame.to_xy(
                        x0.min(0.0) + (i as f64 / 199.0) * (x1 - x0.min(0.0)) * 1.05,
                        d,
                    )
                })
                .collect()
        } else {
            vec![(x0, d), (x1, d)]
        };
        let style = if lane == 0 || lane == sc.road.lanes {
            BLACK.stroke_width(2)
        } else {
            BLACK.mix(0.4).stroke_width(1)
        };
        chart.draw_series(LineSeries::new(line, style))?;
    }
    if let Some((_, first)) = runs.first() {
        if !cartesian {
            for st in first.steps.iter().step_by(8) {
                let (sl, sh, dl, dh) = &st.output_box;
                for k in (0..sl.len()).step_by(4) {
                    if sl[k] > x1 || sh[k] < x0 {
                        continue;
                    }
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [
                            (sl[k].max(x0), dl[k].max(y0)),
                            (sh[k].min(x1), dh[k].min(y1)),
                        ],
                        COLOURS[0].mix(0.15).stroke_width(1),
                    )))?;
                }
            }
        }
        // Obstacle paths, sampled every 0.5 s.
        let n_obs = first.samples.first().map_or(0, |s| s.obstacles.len());
        for i in 0..n_obs {
            let pts: Vec<(f64, f64)> = first
                .samples
                .iter()
                .step_by(20)
                .map(|s| {
                    let o = s.obstacles[i];
                    if cartesian {
                        (o.2, o.3)
                    } else {
                        (o.0, o.1)
                    }
                })
                .filter(|(x, _)| *x >= x0 && *x <= x1)
                .collect();
            chart
                .draw_series(
                    pts.iter()
                        .map(|p| Circle::new(*p, 3, BLACK.mix(0.6).filled())),
                )?
                .label(format!("obstacle {i} (every 0.5 s)"))
                .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.mix(0.6).filled()));
        }
    }
    for (i, (name, r)) in runs.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(
                r.samples.iter().map(pick),
                c.stroke_width(2),
            ))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Time series of several runs.
pub fn series(
    file: &Path,
    title: &str,
    y_desc: &str,
    lines: &[(String, Vec<(f64, f64)>)],
) -> PlotResult {
    // Named when it cannot be written (plotters' error would not say which file).
    crate::output::create(file)?;
    let root = SVGBackend::new(file, (1000, 380)).into_drawing_area();
    root.fill(&WHITE)?;
    let (x0, x1) = range(lines.iter().flat_map(|(_, l)| l.iter().map(|p| p.0)));
    let (y0, y1) = range(lines.iter().flat_map(|(_, l)| l.iter().map(|p| p.1)));
    let pad = 0.05 * (y1 - y0);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_desc)
        .draw()?;
    for (i, (name, l)) in lines.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(l.iter().copied(), c.stroke_width(2)))?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}
