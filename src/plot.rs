//! SVG figures for reports (plotters' SVG backend, no fonts needed). Every figure is rendered
//! into memory and written atomically, so an interrupted run leaves no half-written SVG.

use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;
use std::path::Path;

/// Figure size in pixels.
const SIZE: (u32, u32) = (800, 500);

/// The colour of series `i` (a fixed, colour-blind-friendly cycle).
fn colour(i: usize) -> RGBColor {
    const PALETTE: [RGBColor; 6] = [
        RGBColor(0, 114, 178),
        RGBColor(213, 94, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(230, 159, 0),
        RGBColor(86, 180, 233),
    ];
    PALETTE[i % PALETTE.len()]
}

/// One named polyline of a line chart.
#[derive(Debug, Clone)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// A line chart: title, axis labels, series, and optional vertical markers `(x, label)`
/// (e.g. the moment of a lane change).
#[derive(Debug, Clone, Default)]
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub markers: Vec<(f64, String)>,
    /// Fixed y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic x axis (all x must be positive).
    pub log_x: bool,
}

/// The range spanned by `values`, widened when empty or degenerate.
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        (0.0, 1.0)
    } else if lo == hi {
        (lo - 0.5, hi + 0.5)
    } else {
        let pad = (hi - lo) * 0.05;
        (lo - pad, hi + pad)
    }
}

/// Renders `chart` to an SVG string.
pub fn render_line_chart(chart: &LineChart) -> anyhow::Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let points = || chart.series.iter().flat_map(|s| s.points.iter());
        let (x0, x1) = span(
            points()
                .map(|p| p.0)
                .chain(chart.markers.iter().map(|m| m.0)),
        );
        let (y0, y1) = chart.y_range.unwrap_or_else(|| span(points().map(|p| p.1)));
        let mut builder = ChartBuilder::on(&root);
        builder
            .caption(&chart.title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65);
        if chart.log_x {
            let lo = points()
                .map(|p| p.0)
                .filter(|x| *x > 0.0)
                .fold(f64::INFINITY, f64::min);
            let lo = if lo.is_finite() { lo } else { 1e-3 };
            let mut c = builder.build_cartesian_2d((lo..x1.max(lo * 10.0)).log_scale(), y0..y1)?;
            draw_lines(&mut c, chart, y0, y1)?;
        } else {
            let mut c = builder.build_cartesian_2d(x0..x1, y0..y1)?;
            draw_lines(&mut c, chart, y0, y1)?;
        }
        root.present()?;
    }
    Ok(svg)
}

fn draw_lines<'a, X>(
    c: &mut ChartContext<
        'a,
        SVGBackend<'a>,
        Cartesian2d<X, plotters::coord::types::RangedCoordf64>,
    >,
    chart: &LineChart,
    y0: f64,
    y1: f64,
) -> anyhow::Result<()>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    c.configure_mesh()
        .x_desc(&chart.x_label)
        .y_desc(&chart.y_label)
        .draw()?;
    for (i, s) in chart.series.iter().enumerate() {
        let col = colour(i);
        c.draw_series(LineSeries::new(
            s.points.iter().copied(),
            col.stroke_width(2),
        ))?
        .label(&s.name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
    }
    for (x, label) in &chart.markers {
        c.draw_series(LineSeries::new(
            vec![(*x, y0), (*x, y1)],
            BLACK.stroke_width(1),
        ))?;
        c.draw_series(std::iter::once(Text::new(
            label.clone(),
            (*x, y1),
            ("sans-serif", 14),
        )))?;
    }
    if chart.series.len() > 1 || chart.series.iter().any(|s| !s.name.is_empty()) {
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}

/// A bar of a bar chart: a value with an optional `(min, max)` whisker.
#[derive(Debug, Clone)]
pub struct Bar {
    pub label: String,
    pub value: f64,
    pub range: Option<(f64, f64)>,
}

/// A bar chart with one bar per category (and whiskers where given).
#[derive(Debug, Clone, Default)]
pub struct BarChart {
    pub title: String,
    pub y_label: String,
    pub bars: Vec<Bar>,
    /// Logarithmic y axis (all values must be positive).
    pub log_y: bool,
}

/// Renders `chart` to an SVG string: bar `i` is centred at x = i, labelled below.
pub fn render_bar_chart(chart: &BarChart) -> anyhow::Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let x_range = -0.6..(chart.bars.len().max(1) as f64 - 0.4);
        let tops = chart
            .bars
            .iter()
            .map(|b| b.range.map_or(b.value, |r| r.1.max(b.value)));
        let y_max = tops.fold(0.0f64, f64::max).max(f64::MIN_POSITIVE) * 1.1;
        let mut builder = ChartBuilder::on(&root);
        builder
            .caption(&chart.title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(75);
        if chart.log_y {
            let y_min = chart
                .bars
                .iter()
                .flat_map(|b| [Some(b.value), b.range.map(|r| r.0)])
                .flatten()
                .filter(|v| *v > 0.0)
                .fold(f64::INFINITY, f64::min);
            let y_min = if y_min.is_finite() { y_min / 2.0 } else { 1e-3 };
            let mut c = builder.build_cartesian_2d(x_range, (y_min..y_max).log_scale())?;
            draw_bars(&mut c, chart, y_min)?;
        } else {
            let mut c = builder.build_cartesian_2d(x_range, 0.0..y_max)?;
            draw_bars(&mut c, chart, 0.0)?;
        }
        root.present()?;
    }
    Ok(svg)
}

type F64Coord = plotters::coord::types::RangedCoordf64;

fn draw_bars<'a, Y>(
    c: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<F64Coord, Y>>,
    chart: &BarChart,
    base: f64,
) -> anyhow::Result<()>
where
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let label_of = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-9 && i >= 0.0 {
            chart
                .bars
                .get(i as usize)
                .map(|b| b.label.clone())
                .unwrap_or_default()
        } else {
            String::new()
        }
    };
    c.configure_mesh()
        .disable_x_mesh()
        .x_labels(chart.bars.len().max(1) * 2 + 1)
        .x_label_formatter(&label_of)
        .y_desc(&chart.y_label)
        .draw()?;
    for (i, b) in chart.bars.iter().enumerate() {
        let x = i as f64;
        c.draw_series(std::iter::once(Rectangle::new(
            [(x - 0.35, base), (x + 0.35, b.value.max(base))],
            colour(i).filled(),
        )))?;
        if let Some((lo, hi)) = b.range {
            let whisker = vec![
                vec![(x, lo.max(base)), (x, hi)],
                vec![(x - 0.1, lo.max(base)), (x + 0.1, lo.max(base))],
                vec![(x - 0.1, hi), (x + 0.1, hi)],
            ];
            c.draw_series(
                whisker
                    .into_iter()
                    .map(|p| PathElement::new(p, BLACK.stroke_width(2))),
            )?;
        }
    }
    Ok(())
}

/// Writes an SVG string to `path` atomically.
pub fn write_svg(path: &Path, svg: &str) -> anyhow::Result<()> {
    crate::output::write_text(path, svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_chart_holds_its_series_and_markers() {
        let chart = LineChart {
            title: "Loss".into(),
            x_label: "epoch".into(),
            y_label: "NLL".into(),
            series: vec![
                Series {
                    name: "train".into(),
                    points: (0..10)
                        .map(|i| (i as f64, 1.0 / (1.0 + i as f64)))
                        .collect(),
                },
                Series {
                    name: "val".into(),
                    points: (0..10)
                        .map(|i| (i as f64, 1.2 / (1.0 + i as f64)))
                        .collect(),
                },
            ],
            markers: vec![(4.0, "t_c".into())],
            ..Default::default()
        };
        let svg = render_line_chart(&chart).unwrap();
        assert!(svg.starts_with("<svg"));
        for text in ["Loss", "epoch", "train", "val", "t_c"] {
            assert!(svg.contains(text), "missing {text}");
        }
        assert!(svg.matches("<polyline").count() >= 2);
    }

    #[test]
    fn bar_chart_draws_one_rect_per_bar_and_whiskers() {
        let chart = BarChart {
            title: "Seconds per epoch".into(),
            y_label: "s".into(),
            bars: vec![
                Bar {
                    label: "snn".into(),
                    value: 0.5,
                    range: Some((0.4, 0.7)),
                },
                Bar {
                    label: "lstm".into(),
                    value: 20.0,
                    range: None,
                },
            ],
            log_y: true,
        };
        let svg = render_bar_chart(&chart).unwrap();
        assert!(svg.contains("snn") && svg.contains("lstm"));
        let filled = svg.matches("<rect").count();
        assert!(filled >= 3, "background + 2 bars, got {filled}");
    }

    #[test]
    fn empty_chart_renders() {
        assert!(render_line_chart(&LineChart::default()).is_ok());
        assert!(render_bar_chart(&BarChart::default()).is_ok());
    }
}
