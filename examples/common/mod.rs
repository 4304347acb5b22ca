//! What the paper-system examples share: the `--out DIR` and `quick`
//! arguments, and line plots written as SVG when the `plot` feature is on.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// Command-line options of an example: `[quick] [--out DIR]`.
#[derive(Debug)]
pub(crate) struct Options {
    /// Shorter runs for CI.
    pub(crate) quick: bool,
    /// Where plots go (default `target/phalanx-plots`).
    pub(crate) out: PathBuf,
}

impl Options {
    pub(crate) fn from_args() -> Self {
        let args: Vec<String> = std::env::args().skip(1).collect();
        let out = args
            .iter()
            .position(|a| a == "--out")
            .and_then(|i| args.get(i + 1))
            .map_or_else(|| PathBuf::from("target/phalanx-plots"), PathBuf::from);
        Self {
            quick: args.iter().any(|a| a == "quick"),
            out,
        }
    }
}

/// One named series of `(x, y)` points.
#[derive(Debug)]
pub(crate) struct Series<'a> {
    pub(crate) name: &'a str,
    pub(crate) points: Vec<(f64, f64)>,
}

/// A line chart: `file` in `dir`, axis labels with their units.
#[derive(Debug)]
pub(crate) struct Chart<'a> {
    pub(crate) title: &'a str,
    pub(crate) x_label: &'a str,
    pub(crate) y_label: &'a str,
    pub(crate) series: Vec<Series<'a>>,
    /// Draw points instead of lines (for maps).
    pub(crate) points: bool,
}

fn bounds(series: &[Series<'_>]) -> ((f64, f64), (f64, f64)) {
    let all = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in all {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let pad = |a: f64, b: f64| {
        let p = if b > a { 0.05 * (b - a) } else { 1.0 };
        (a - p, b + p)
    };
    (pad(x0, x1), pad(y0, y1))
}

/// Writes `chart` to `dir/file` as SVG and returns the path, or says why
/// not (no `plot` feature).
#[cfg(feature = "plot")]
pub(crate) fn write_svg(
    dir: &Path,
    file: &str,
    chart: &Chart<'_>,
) -> Result<PathBuf, Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    std::fs::create_dir_all(dir)?;
    let path = dir.join(file);
    let ((x0, x1), (y0, y1)) = bounds(&chart.series);
    {
        let root = SVGBackend::new(&path, (800, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut c = ChartBuilder::on(&root)
            .caption(chart.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        c.configure_mesh()
            .x_desc(chart.x_label)
            .y_desc(chart.y_label)
            .draw()?;
        for (k, s) in chart.series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            if chart.points {
                c.draw_series(s.points.iter().map(|&p| Circle::new(p, 1, color.filled())))?
                    .label(s.name)
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
            } else {
                c.draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(2),
                ))?
                .label(s.name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    Ok(path)
}

#[cfg(not(feature = "plot"))]
pub(crate) fn write_svg(
    _dir: &Path,
    _file: &str,
    _chart: &Chart<'_>,
) -> Result<PathBuf, Box<dyn std::error::Error>> {
    Err("plots need the `plot` feature: cargo run --release --features plot --example ...".into())
}

/// Writes a chart and prints where (or why not).
pub(crate) fn plot(options: &Options, file: &str, chart: &Chart<'_>) {
    match write_svg(&options.out, file, chart) {
        Ok(path) => println!("  wrote {}", path.display()),
        Err(e) => println!("  (no plot: {e})"),
    }
}

/// Deterministic noise for synthetic signals, from the shared seeded
/// generator.
#[derive(Debug)]
pub(crate) struct Noise(phalanx::math::SplitMix64);

impl Noise {
    pub(crate) fn new(seed: u64) -> Self {
        Self(phalanx::math::SplitMix64::new(seed))
    }

    /// Uniform in [−1, 1).
    pub(crate) fn next(&mut self) -> f64 {
        self.0.symmetric()
    }
}
