//! SVG figures for reports (plotters' SVG backend, no fonts needed). Every figure is rendered
//! into memory and written atomically, so an interrupted run leaves no half-written SVG.
//!
//! Readable at a glance: legends below the plot, never over the data; tick labels in plain
//! numbers (`10`, `2,500`, `10 M`, not `10.0` or `10000000.0`); bars carry their values; marker
//! labels sit above the plot, inside the figure. Long curves are thinned ([`thin`]) before
//! drawing.

use crate::format::human;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Figure size in pixels, legend excluded.
const SIZE: (u32, u32) = (800, 500);
/// Height of one legend row (px).
const LEGEND_ROW: u32 = 18;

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
    /// Text next to points `(x, y, text)` (e.g. a sweep's thresholds).
    pub labels: Vec<(f64, f64, String)>,
    /// Fixed y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic x axis (all x must be positive).
    pub log_x: bool,
    /// The x axis counts (epochs): only whole ticks are labelled.
    pub x_integer: bool,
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

/// The points of `points` that a polyline needs to stay within `tolerance` of every point
/// (Ramer–Douglas–Peucker; the first and last points are kept).
pub fn thin(points: &[(f64, f64)], tolerance: f64) -> Vec<(f64, f64)> {
    if points.len() < 3 {
        return points.to_vec();
    }
    let mut keep = vec![false; points.len()];
    let (first, last) = (0, points.len() - 1);
    keep[first] = true;
    keep[last] = true;
    let mut stack = vec![(first, last)];
    while let Some((a, b)) = stack.pop() {
        let (far, dist) = (a + 1..b)
            .map(|i| (i, distance(points[i], points[a], points[b])))
            .fold((a, 0.0), |best, d| if d.1 > best.1 { d } else { best });
        if dist > tolerance {
            keep[far] = true;
            stack.push((a, far));
            stack.push((far, b));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(*p))
        .collect()
}

/// Distance from `p` to the segment `a`–`b`.
fn distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((p.0 - a.0 - t * dx).powi(2) + (p.1 - a.1 - t * dy).powi(2)).sqrt()
}

/// The legend's height for `n` entries in two columns.
fn legend_height(n: usize) -> u32 {
    if n == 0 {
        0
    } else {
        n.div_ceil(2) as u32 * LEGEND_ROW + 10
    }
}

/// Draws `entries` (name, colour) in two columns into `area`, below the plot.
fn draw_legend(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    entries: &[(String, RGBColor)],
) -> anyhow::Result<()> {
    let half = SIZE.0 as i32 / 2;
    for (i, (name, col)) in entries.iter().enumerate() {
        let x = 70 + (i as i32 % 2) * (half - 40);
        let y = 5 + (i / 2) as i32 * LEGEND_ROW as i32 + LEGEND_ROW as i32 / 2;
        area.draw(&PathElement::new(
            vec![(x, y), (x + 24, y)],
            col.stroke_width(2),
        ))?;
        let style =
            TextStyle::from(("sans-serif", 14).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw(&Text::new(name.clone(), (x + 30, y), style))?;
    }
    Ok(())
}

/// Renders `chart` to an SVG string.
pub fn render_line_chart(chart: &LineChart) -> anyhow::Result<String> {
    let named = chart.series.len() > 1 || chart.series.iter().any(|s| !s.name.is_empty());
    let entries: Vec<(String, RGBColor)> = if named {
        chart
            .series
            .iter()
            .enumerate()
            .map(|(i, s)| (s.name.clone(), colour(i)))
            .collect()
    } else {
        Vec::new()
    };
    let legend = legend_height(entries.len());
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (SIZE.0, SIZE.1 + legend)).into_drawing_area();
        root.fill(&WHITE)?;
        let (plot_area, legend_area) = root.split_vertically(SIZE.1);
        let points = || chart.series.iter().flat_map(|s| s.points.iter());
        let (x0, x1) = span(
            points()
                .map(|p| p.0)
                .chain(chart.markers.iter().map(|m| m.0)),
        );
        let (y0, y1) = chart.y_range.unwrap_or_else(|| span(points().map(|p| p.1)));
        let mut builder = ChartBuilder::on(&plot_area);
        builder
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65);
        if chart.markers.is_empty() {
            builder.caption(&chart.title, ("sans-serif", 22));
        } else {
            // The title drawn by hand, so that the marker labels fit between it and the plot.
            let style = TextStyle::from(("sans-serif", 22).into_font())
                .pos(Pos::new(HPos::Center, VPos::Top));
            plot_area.draw(&Text::new(
                chart.title.clone(),
                (SIZE.0 as i32 / 2, 15),
                style,
            ))?;
            builder.margin_top(15 + 22 + 36);
        }
        if chart.log_x {
            let lo = points()
                .map(|p| p.0)
                .filter(|x| *x > 0.0)
                .fold(f64::INFINITY, f64::min);
            let lo = if lo.is_finite() { lo } else { 1e-3 };
            let mut c = builder.build_cartesian_2d((lo..x1.max(lo * 10.0)).log_scale(), y0..y1)?;
            draw_lines(&mut c, &plot_area, chart, y0, y1)?;
        } else {
            let mut c = builder.build_cartesian_2d(x0..x1, y0..y1)?;
            draw_lines(&mut c, &plot_area, chart, y0, y1)?;
        }
        draw_legend(&legend_area, &entries)?;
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
    area: &DrawingArea<SVGBackend<'a>, plotters::coord::Shift>,
    chart: &LineChart,
    y0: f64,
    y1: f64,
) -> anyhow::Result<()>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let x_tick = |x: &f64| {
        if chart.x_integer && x.fract().abs() > 1e-9 {
            String::new()
        } else {
            human(*x)
        }
    };
    c.configure_mesh()
        .x_desc(&chart.x_label)
        .y_desc(&chart.y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&x_tick)
        .y_label_formatter(&|y| human(*y))
        .draw()?;
    for (i, s) in chart.series.iter().enumerate() {
        c.draw_series(LineSeries::new(
            s.points.iter().copied(),
            colour(i).stroke_width(2),
        ))?;
    }
    let (x_pixels, _) = c.plotting_area().get_pixel_range();
    for (x, y, text) in &chart.labels {
        // Towards the plot's inside near its right edge, so that no label is cut off.
        let near_right = c.backend_coord(&(*x, *y)).0 > x_pixels.end - 80;
        let anchor = if near_right { HPos::Right } else { HPos::Left };
        let style =
            TextStyle::from(("sans-serif", 13).into_font()).pos(Pos::new(anchor, VPos::Bottom));
        c.draw_series(std::iter::once(Text::new(text.clone(), (*x, *y), style)))?;
    }
    // Marker labels above the plot, alternating between two rows so that near markers do not
    // overlap, anchored towards the middle so that none leaves the figure.
    let (_, y_pixels) = c.plotting_area().get_pixel_range();
    let base = area.get_base_pixel();
    let width = area.dim_in_pixel().0 as i32;
    let mut order: Vec<&(f64, String)> = chart.markers.iter().collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (row, (x, label)) in order.into_iter().enumerate() {
        c.draw_series(LineSeries::new(
            vec![(*x, y0), (*x, y1)],
            BLACK.stroke_width(1),
        ))?;
        let (px, _) = c.backend_coord(&(*x, y1));
        let (px, py) = (
            px - base.0,
            y_pixels.start - base.1 - 4 - (row % 2) as i32 * 15,
        );
        let (anchor, tx) = if px > width / 2 {
            (HPos::Right, px - 2)
        } else {
            (HPos::Left, px + 2)
        };
        let style =
            TextStyle::from(("sans-serif", 13).into_font()).pos(Pos::new(anchor, VPos::Bottom));
        area.draw(&Text::new(label.clone(), (tx, py), style))?;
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

/// A bar chart with one bar per category (and whiskers where given), each bar's value written
/// just above it (or its whisker).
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
        let top = tops.fold(0.0f64, f64::max).max(f64::MIN_POSITIVE);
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
            // Room above the tallest bar for its value, on the log scale.
            let mut c = builder.build_cartesian_2d(x_range, (y_min..top * 3.0).log_scale())?;
            draw_bars(&mut c, chart, y_min, &|v| v * 1.1)?;
        } else {
            let mut c = builder.build_cartesian_2d(x_range, 0.0..top * 1.12)?;
            draw_bars(&mut c, chart, 0.0, &|v| v + top * 0.01)?;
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
    above: &dyn Fn(f64) -> f64,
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
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&label_of)
        .y_label_formatter(&|y| human(*y))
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
        let top = b.range.map_or(b.value, |r| r.1.max(b.value)).max(base);
        let style = TextStyle::from(("sans-serif", 14).into_font())
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        c.draw_series(std::iter::once(Text::new(
            human(b.value),
            (x, above(top)),
            style,
        )))?;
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

    /// The `<text>` elements of `svg`: (x, y, anchor, content).
    fn texts(svg: &str) -> Vec<(i32, i32, String, String)> {
        svg.split("<text")
            .skip(1)
            .map(|t| {
                let attr = |name: &str| {
                    t.split(&format!(" {name}=\""))
                        .nth(1)
                        .map(|r| r[..r.find('"').unwrap()].to_string())
                        .unwrap_or_default()
                };
                let content = t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()]
                    .trim()
                    .to_string();
                let num = |name: &str| attr(name).parse::<f64>().unwrap_or(f64::NAN) as i32;
                (num("x"), num("y"), attr("text-anchor"), content)
            })
            .collect()
    }

    /// Polylines of more than two points (data; axes, ticks and legend keys have two).
    fn curves(svg: &str) -> usize {
        svg.split("<polyline")
            .skip(1)
            .filter(|p| {
                let pts = p.split("points=\"").nth(1).unwrap();
                pts[..pts.find('"').unwrap()].split_whitespace().count() > 2
            })
            .count()
    }

    fn content(svg: &str) -> Vec<String> {
        texts(svg).into_iter().map(|t| t.3).collect()
    }

    #[test]
    fn line_chart_has_its_legend_below_the_plot_and_whole_epoch_ticks() {
        let chart = LineChart {
            title: "Loss".into(),
            x_label: "epoch".into(),
            y_label: "NLL".into(),
            series: ["train", "val"]
                .iter()
                .enumerate()
                .map(|(k, name)| Series {
                    name: (*name).into(),
                    points: (1..=4)
                        .map(|i| (i as f64, (1.0 + k as f64) / i as f64))
                        .collect(),
                })
                .collect(),
            x_integer: true,
            ..Default::default()
        };
        let svg = render_line_chart(&chart).unwrap();
        assert!(
            svg.starts_with("<svg width=\"800\" height=\"528\""),
            "{}",
            &svg[..60]
        );
        let t = texts(&svg);
        for name in ["train", "val"] {
            let (_, y, _, _) = t.iter().find(|t| t.3 == name).unwrap();
            assert!(*y > 500, "legend entry {name} at y = {y}, inside the plot");
        }
        let ticks: Vec<&str> = t
            .iter()
            .map(|t| t.3.as_str())
            .filter(|c| c.parse::<f64>().is_ok())
            .collect();
        for epoch in ["1", "2", "3", "4"] {
            assert!(ticks.contains(&epoch), "no tick {epoch} in {ticks:?}");
        }
        assert!(
            !ticks.iter().any(|c| c.ends_with(".0") || *c == "1.5"),
            "{ticks:?}"
        );
        assert_eq!(curves(&svg), 2);
    }

    #[test]
    fn markers_are_labelled_above_the_plot_inside_the_figure() {
        let chart = LineChart {
            title: "vehicle 13".into(),
            series: vec![Series {
                name: String::new(),
                points: (0..=100).map(|i| (f64::from(i) * 0.1, 0.5)).collect(),
            }],
            markers: vec![(9.9, "t_c (left)".into()), (9.7, "t_s (left)".into())],
            labels: vec![(10.0, 0.5, "δ = 0".into()), (0.0, 0.5, "δ = 2".into())],
            y_range: Some((0.0, 1.0)),
            ..Default::default()
        };
        let svg = render_line_chart(&chart).unwrap();
        let t = texts(&svg);
        let plot_top = t
            .iter()
            .filter(|t| t.3 == "1")
            .map(|t| t.1)
            .next()
            .expect("the y tick 1 marks the plot's top");
        let label = |name: &str| t.iter().find(|t| t.3 == name).cloned().unwrap();
        let (ts, tc) = (label("t_s (left)"), label("t_c (left)"));
        for (x, y, anchor, name) in [&ts, &tc] {
            // Near the right edge: anchored at their end, so the text runs leftwards.
            assert_eq!(anchor, "end", "{name}");
            assert!(*x <= 800 && *x > 400, "{name} at x = {x}");
            assert!(
                *y < plot_top,
                "{name} at y = {y}, the plot starts at {plot_top}"
            );
        }
        assert_ne!(ts.1, tc.1, "near markers are on different rows");
        // Point labels run into the plot at its right edge, away from it elsewhere.
        assert_eq!(label("δ = 0").2, "end");
        assert_eq!(label("δ = 2").2, "start");
    }

    #[test]
    fn bar_chart_writes_each_value_on_its_bar_on_a_linear_axis() {
        let chart = BarChart {
            title: "Energy".into(),
            y_label: "pJ".into(),
            bars: vec![
                Bar {
                    label: "event".into(),
                    value: 8197.29,
                    range: None,
                },
                Bar {
                    label: "dense".into(),
                    value: 8539.2,
                    range: Some((8000.0, 9000.0)),
                },
            ],
            log_y: false,
        };
        let svg = render_bar_chart(&chart).unwrap();
        let c = content(&svg);
        for text in ["Energy", "pJ", "event", "dense", "8,197", "8,539"] {
            assert!(c.contains(&text.to_string()), "missing {text} in {c:?}");
        }
        // Linear: the y axis starts at 0.
        assert!(c.contains(&"0".to_string()), "{c:?}");
        // Background, two bars; a whisker of three black segments 2 px wide.
        assert_eq!(svg.matches("<rect").count(), 3);
        assert_eq!(
            svg.matches("stroke=\"#000000\" stroke-width=\"2\"").count(),
            3
        );
    }

    #[test]
    fn log_bar_ticks_are_plain_numbers() {
        let chart = BarChart {
            bars: [100.0, 1e7]
                .iter()
                .map(|&v| Bar {
                    label: String::new(),
                    value: v,
                    range: None,
                })
                .collect(),
            log_y: true,
            ..Default::default()
        };
        let c = content(&render_bar_chart(&chart).unwrap());
        assert!(c.contains(&"10 M".to_string()), "{c:?}");
        assert!(!c.iter().any(|t| t.contains("10000000")), "{c:?}");
    }

    #[test]
    fn thinning_keeps_the_shape_within_the_tolerance() {
        // A staircase ROC of 40,000 steps, the shape of a real one.
        let n = 40_000;
        let pts: Vec<(f64, f64)> = (0..=n)
            .map(|i| {
                let x = f64::from(i) / f64::from(n);
                (x, x.sqrt() + if i % 2 == 0 { 0.0 } else { 1e-5 })
            })
            .collect();
        let thinned = thin(&pts, 1e-3);
        assert!(thinned.len() < 200, "{} points", thinned.len());
        assert_eq!(
            (thinned[0], *thinned.last().unwrap()),
            (pts[0], pts[n as usize])
        );
        // Every original point lies within the tolerance of the thinned polyline.
        let worst = pts
            .iter()
            .map(|&p| {
                thinned
                    .windows(2)
                    .map(|s| distance(p, s[0], s[1]))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max);
        assert!(worst <= 1e-3, "{worst}");
        // Three collinear points: the middle one goes.
        assert_eq!(
            thin(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)], 1e-9),
            [(0.0, 0.0), (2.0, 2.0)]
        );
        let chart = LineChart {
            series: vec![Series {
                name: "roc".into(),
                points: thinned,
            }],
            ..Default::default()
        };
        assert!(render_line_chart(&chart).unwrap().len() < 100_000);
    }

    #[test]
    fn empty_charts_draw_their_frame_and_title() {
        let line = LineChart {
            title: "nothing yet".into(),
            ..Default::default()
        };
        let svg = render_line_chart(&line).unwrap();
        assert!(content(&svg).contains(&"nothing yet".to_string()));
        assert_eq!(curves(&svg), 0);
        let bars = render_bar_chart(&BarChart::default()).unwrap();
        assert_eq!(bars.matches("<rect").count(), 1, "the background only");
    }
}
