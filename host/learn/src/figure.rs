//! The study's figure, like the paper's Fig. 4: environment return per episode against frames
//! (mean over seeds, band from the lowest to the highest seed), training success rate, and the
//! shaped return (what the learner was paid) in a panel of its own.

use std::path::Path;

use plotters::prelude::*;

use crate::LearnError;
use crate::ppo::Progress;
use crate::product::Arm;
use crate::study::Study;

/// (frames, mean, min, max) of a metric over the seeds at one log point.
type Band = (f64, f64, f64, f64);

/// Per log point of `arm`: the band of `metric` over the seeds.
fn bands(study: &Study, arm: Arm, metric: fn(&Progress) -> f64) -> Vec<Band> {
    let logs: Vec<&[Progress]> = study
        .runs
        .iter()
        .filter(|r| r.arm == arm)
        .map(|r| r.log.as_slice())
        .collect();
    let n = logs.iter().map(|l| l.len()).min().unwrap_or(0);
    (0..n)
        .map(|i| {
            let xs: Vec<f64> = logs.iter().map(|l| metric(&l[i])).collect();
            let mean = xs.iter().sum::<f64>() / xs.len() as f64;
            let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (logs[0][i].frames as f64, mean, lo, hi)
        })
        .collect()
}

type Metric = (&'static str, fn(&Progress) -> f64);

/// The paper's claim: the WFA arm converged in under 800k frames.
const PAPER_FRAMES: f64 = 800_000.0;

const PANELS: [Metric; 3] = [
    ("environment return per episode (last 100)", |p| {
        p.env_return
    }),
    ("training success rate (last 100)", |p| p.success),
    (
        "shaped return per episode (last 100): what the learner is paid",
        |p| p.shaped_return,
    ),
];

fn figure_error(path: &Path, e: &impl std::fmt::Display) -> LearnError {
    LearnError::Figure {
        path: path.to_owned(),
        message: e.to_string(),
    }
}

/// Draws the study's curves into an SVG file at `path`.
///
/// # Errors
/// [`LearnError::Figure`] if plotting or writing fails.
pub fn draw(study: &Study, path: &Path) -> Result<(), LearnError> {
    let root = SVGBackend::new(path, (900, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| figure_error(path, &e))?;
    let x_max = study.spec.base.frames as f64;
    for (panel, (area, (title, metric))) in root.split_evenly((3, 1)).iter().zip(PANELS).enumerate()
    {
        let series: Vec<(Arm, Vec<Band>)> = study
            .spec
            .arms
            .iter()
            .map(|&a| (a, bands(study, a, metric)))
            .collect();
        let lo = series
            .iter()
            .flat_map(|(_, b)| b.iter().map(|p| p.2))
            .fold(0.0, f64::min);
        let hi = series
            .iter()
            .flat_map(|(_, b)| b.iter().map(|p| p.3))
            .fold(1.0, f64::max);
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..x_max, lo..hi * 1.05)
            .map_err(|e| figure_error(path, &e))?;
        chart
            .configure_mesh()
            .x_desc("frames")
            .x_label_formatter(&|x| format!("{:.0}k", x / 1000.0))
            .x_labels(11)
            .draw()
            .map_err(|e| figure_error(path, &e))?;
        if x_max > PAPER_FRAMES {
            chart
                .draw_series(LineSeries::new(
                    [(PAPER_FRAMES, lo), (PAPER_FRAMES, hi * 1.05)],
                    BLACK.mix(0.8).stroke_width(2),
                ))
                .map_err(|e| figure_error(path, &e))?
                .label("800k: the paper's convergence bound")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.8).stroke_width(2))
                });
        }
        for (i, (arm, band)) in series.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let mut poly: Vec<(f64, f64)> = band.iter().map(|p| (p.0, p.3)).collect();
            poly.extend(band.iter().rev().map(|p| (p.0, p.2)));
            chart
                .draw_series(std::iter::once(Polygon::new(poly, color.mix(0.2).filled())))
                .map_err(|e| figure_error(path, &e))?;
            chart
                .draw_series(LineSeries::new(
                    band.iter().map(|p| (p.0, p.1)),
                    color.stroke_width(2),
                ))
                .map_err(|e| figure_error(path, &e))?
                .label(arm.name())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        if panel > 0 {
            // One legend serves all three panels (same colours).
            continue;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::MiddleRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| figure_error(path, &e))?;
    }
    root.present().map_err(|e| figure_error(path, &e))
}
