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

/// Colours of the snapshot instants in a path figure, early to late: the host's footprint and
/// every obstacle's at one instant share one.
const SNAPSHOT_COLOURS: [RGBColor; 5] = [
    RGBColor(68, 1, 84),
    RGBColor(59, 82, 139),
    RGBColor(33, 145, 140),
    RGBColor(94, 201, 98),
    RGBColor(200, 170, 20),
];

/// Up to five instants of `run` spread over the time any obstacle is within `near` m of the
/// host along the road (the whole run if none ever is): when the footprints say most.
fn snapshot_times(run: &Run, near: f64) -> Vec<f64> {
    let close: Vec<f64> = run
        .samples
        .iter()
        .filter(|s| s.obstacles.iter().any(|o| (o.0 - s.s).abs() < near))
        .map(|s| s.t)
        .collect();
    let (t0, t1) = match (close.first(), close.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => match (run.samples.first(), run.samples.last()) {
            (Some(a), Some(b)) => (a.t, b.t),
            _ => return Vec::new(),
        },
    };
    let n = SNAPSHOT_COLOURS.len();
    (0..n)
        .map(|i| t0 + (t1 - t0) * i as f64 / (n - 1) as f64)
        .collect()
}

/// The stretch of road a path figure shows: from 60 m before the host's place at the first
/// snapshot (or its start) to 150 m past its place at the last (a run goes on long after its obstacles are behind, and the
/// manoeuvres would be squeezed into the first tenth of the figure).
fn view(runs: &[(&str, &Run)], times: &[f64]) -> (f64, f64) {
    let (lo, hi) = range(runs.iter().flat_map(|(_, r)| r.samples.iter().map(|s| s.s)));
    let at = |t: Option<&f64>, pick: fn(f64, f64) -> f64, start: f64| {
        runs.iter()
            .filter_map(|(_, r)| t.and_then(|&t| sample_at(r, t)))
            .map(|s| s.s)
            .fold(start, pick)
    };
    let first = at(times.first(), f64::min, f64::INFINITY);
    let last = at(times.last(), f64::max, f64::NEG_INFINITY);
    let lo = if first.is_finite() {
        lo.max(first - 60.0)
    } else {
        lo
    };
    let hi = if last.is_finite() {
        hi.min(last + 150.0)
    } else {
        hi
    };
    (lo, hi.max(lo + 1.0))
}

/// The sample of `run` nearest to time `t`.
fn sample_at(run: &Run, t: f64) -> Option<&crate::sim::Sample> {
    run.samples
        .iter()
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
}

/// A footprint in the road frame, centre `(s, d)`, as the rectangle's corners.
fn footprint(s: f64, d: f64, dims: rocmpc_core::Dimensions<f64>) -> [(f64, f64); 2] {
    [
        (s - 0.5 * dims.length, d - 0.5 * dims.width),
        (s + 0.5 * dims.length, d + 0.5 * dims.width),
    ]
}

/// Host paths of several runs in the road frame (`s` along the road, `d` across it from its
/// right edge; a curved road is drawn unrolled, so a 3 m manoeuvre stays visible), with the
/// lane lines, and at up to five instants (one colour per instant) the first run's output box
/// (its lateral bounds over the horizon) and the footprints of its host and of every
/// obstacle, and a marker wherever a run touched another car or
/// fell back. The legend sits beside the chart, never on the data.
pub fn paths(file: &Path, title: &str, sc: &Scenario, runs: &[(&str, &Run)]) -> PlotResult {
    // Named when it cannot be written (plotters' error would not say which file).
    crate::output::create(file)?;
    let root = SVGBackend::new(file, (1200, 440)).into_drawing_area();
    root.fill(&WHITE)?;
    let (plot_area, legend_area) = root.split_horizontally(900);
    let Some((first_name, first)) = runs.first() else {
        root.present()?;
        return Ok(());
    };
    let times = snapshot_times(first, 80.0);
    let (x0, x1) = view(runs, &times);
    let width = sc.road.lanes as f64 * sc.road.lane_width_m;
    let (y0, y1) = (-0.5, width + 0.5);
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(title, ("sans-serif", 17))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let curved = sc.road.curvature_per_m != 0.0;
    chart
        .configure_mesh()
        .x_desc(if curved {
            "s along the road's centre line [m] (curve unrolled)"
        } else {
            "s along the road [m]"
        })
        .y_desc("d across the road [m]")
        .draw()?;
    for lane in 0..=sc.road.lanes {
        let d = lane as f64 * sc.road.lane_width_m;
        if lane == 0 || lane == sc.road.lanes {
            chart.draw_series(LineSeries::new([(x0, d), (x1, d)], BLACK.stroke_width(2)))?;
        } else {
            chart.draw_series(DashedLineSeries::new(
                [(x0, d), (x1, d)],
                10,
                8,
                BLACK.mix(0.5).stroke_width(1),
            ))?;
        }
    }
    let clip = |[(a, b), (c, e)]: [(f64, f64); 2]| {
        (a < x1 && c > x0).then(|| [(a.max(x0), b.max(y0)), (c.min(x1), e.min(y1))])
    };
    // The output box of the plan made at each snapshot instant: its lateral bounds over the
    // horizon, each step's at the middle of its longitudinal range.
    for (i, &t) in times.iter().enumerate() {
        let Some(st) = first
            .steps
            .iter()
            .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
        else {
            continue;
        };
        let (sl, sh, dl, dh) = &st.output_box;
        for bound in [dl, dh] {
            let edge: Vec<(f64, f64)> = (0..sl.len())
                .map(|k| (0.5 * (sl[k] + sh[k]), bound[k].clamp(y0, y1)))
                .filter(|p| p.0 >= x0 && p.0 <= x1)
                .collect();
            chart.draw_series(DashedLineSeries::new(
                edge,
                6,
                4,
                SNAPSHOT_COLOURS[i].stroke_width(2),
            ))?;
        }
    }
    let host_dims = sc.host.size();
    for (i, &t) in times.iter().enumerate() {
        let c = SNAPSHOT_COLOURS[i];
        let Some(s) = sample_at(first, t) else {
            continue;
        };
        for (j, o) in s.obstacles.iter().enumerate() {
            let Some(spec) = sc.obstacles.get(j) else {
                continue;
            };
            if let Some(r) = clip(footprint(o.0, o.1, spec.size())) {
                chart.draw_series([
                    Rectangle::new(r, c.mix(0.45).filled()),
                    Rectangle::new(r, BLACK.stroke_width(1)),
                ])?;
                if i == 0 {
                    chart.draw_series(std::iter::once(Text::new(
                        format!("#{j}"),
                        (r[0].0, r[1].1 + 0.15),
                        ("sans-serif", 12),
                    )))?;
                }
            }
        }
        if let Some(r) = clip(footprint(s.s, s.d, host_dims)) {
            chart.draw_series(std::iter::once(Rectangle::new(r, c.stroke_width(2))))?;
        }
    }
    let mut marks = Vec::new();
    for (i, (name, r)) in runs.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        // Each later run thinner, so a path another coincides with still shows beneath it.
        let w = 2 + 2 * (runs.len() - 1 - i) as u32;
        chart.draw_series(LineSeries::new(
            r.samples
                .iter()
                .filter(|s| s.s >= x0 && s.s <= x1)
                .map(|s| (s.s, s.d)),
            c.stroke_width(w),
        ))?;
        let contacts: Vec<(f64, f64)> = r
            .samples
            .iter()
            .filter(|s| s.clearance <= 0.0)
            .map(|s| (s.s, s.d))
            .collect();
        let fallbacks: Vec<(f64, f64)> = r
            .steps
            .iter()
            .filter(|st| !st.solved)
            .filter_map(|st| sample_at(r, st.t).map(|s| (s.s, s.d)))
            .collect();
        chart.draw_series(
            contacts
                .iter()
                .map(|p| Cross::new(*p, 7, RED.stroke_width(3))),
        )?;
        chart.draw_series(
            fallbacks
                .iter()
                .map(|p| TriangleMarker::new(*p, 7, c.filled())),
        )?;
        marks.push((*name, c, w, contacts.len(), fallbacks.len()));
    }

    // The legend, in its own area.
    let font = ("sans-serif", 14).into_font();
    let mut y = 40;
    let line = |y: i32| vec![(10, y), (40, y)];
    let label =
        |text: String, y: i32| legend_area.draw(&Text::new(text, (48, y - 7), font.clone()));
    for (name, c, w, contacts, fallbacks) in &marks {
        legend_area.draw(&PathElement::new(line(y), c.stroke_width(*w)))?;
        label(format!("{name} (host centre)"), y)?;
        legend_area.draw(&TriangleMarker::new((25, y + 20), 6, c.filled()))?;
        label(format!("fallback steps: {fallbacks}"), y + 20)?;
        legend_area.draw(&Cross::new((25, y + 40), 6, RED.stroke_width(3)))?;
        label(format!("contact: {contacts} samples"), y + 40)?;
        y += 40;
        y += 28;
    }
    let note = [
        format!("at each instant below, {first_name}'s"),
        "output box (dashed: its lateral bounds".into(),
        "over the horizon), host (outline) and".into(),
        "obstacles #j (filled):".into(),
    ];
    for text in note {
        legend_area.draw(&Text::new(text, (10, y - 7), font.clone()))?;
        y += 16;
    }
    y += 6;
    for (i, t) in times.iter().enumerate() {
        legend_area.draw(&Rectangle::new(
            [(10, y - 7), (40, y + 7)],
            SNAPSHOT_COLOURS[i].mix(0.45).filled(),
        ))?;
        label(format!("t = {t:.2} s"), y)?;
        y += 20;
    }
    y += 8;
    legend_area.draw(&PathElement::new(line(y), BLACK.stroke_width(2)))?;
    label("road edge".into(), y)?;
    y += 20;
    legend_area.draw(&PathElement::new(line(y), BLACK.mix(0.5).stroke_width(1)))?;
    label("lane line".into(), y)?;
    root.present()?;
    Ok(())
}

/// Time series of several runs, the legend beside the chart (never on the data), each later
/// line thinner so that one another coincides with still shows beneath it.
pub fn series(
    file: &Path,
    title: &str,
    y_desc: &str,
    lines: &[(String, Vec<(f64, f64)>)],
) -> PlotResult {
    // Named when it cannot be written (plotters' error would not say which file).
    crate::output::create(file)?;
    let root = SVGBackend::new(file, (1200, 380)).into_drawing_area();
    root.fill(&WHITE)?;
    let (plot_area, legend_area) = root.split_horizontally(900);
    let (x0, x1) = range(lines.iter().flat_map(|(_, l)| l.iter().map(|p| p.0)));
    let (y0, y1) = range(lines.iter().flat_map(|(_, l)| l.iter().map(|p| p.1)));
    let pad = 0.05 * (y1 - y0);
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(title, ("sans-serif", 17))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_desc)
        .draw()?;
    let font = ("sans-serif", 14).into_font();
    for (i, (name, l)) in lines.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        let w = 2 + 2 * (lines.len() - 1 - i) as u32;
        chart.draw_series(LineSeries::new(l.iter().copied(), c.stroke_width(w)))?;
        let y = 40 + 22 * i as i32;
        legend_area.draw(&PathElement::new(vec![(10, y), (40, y)], c.stroke_width(w)))?;
        legend_area.draw(&Text::new(name.as_str(), (48, y - 7), font.clone()))?;
    }
    root.present()?;
    Ok(())
}
