//! The paper's sample-case figure: for one test vehicle's lane change, the probability of the
//! true direction from each model over time (SNN blue, LSTM red, ESN yellow, as in the paper)
//! with the horizon band `[t_s − H, t_c)`, `t_s` and `t_c` marked, beside a top-down scene of
//! the same interval (the driver's frame: longitudinal position right, lateral position up =
//! left): lane markings, the vehicle's trajectory and the surrounding vehicles'.
//!
//! The interval is `[t_s − H − 2 s, t_c + 1 s]`. The curves are the models' probabilities on the
//! vehicle's windows (those the extraction labels; dropped windows leave gaps), at each window's
//! `end_frame`. *Surrounding vehicles*: trajectories of the same recording that come within
//! 60 m longitudinally and 8 m laterally (two lanes; the other carriageway is farther) of the
//! vehicle at a common frame of the interval. Markings lie midway between the lane centres
//! seen in the scene, and half a lane beyond the outer ones.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use spikelane_datasets::lanechange::LaneChange;
use spikelane_datasets::track::Trajectory;
use spikelane_datasets::{Label, N_CLASSES, Window};
use spikelane_models::Dataset;
use std::collections::HashMap;

/// The paper's colours: SNN blue, LSTM red, ESN yellow.
fn model_colour(kind: &str) -> RGBColor {
    match kind {
        "snn" => RGBColor(0, 90, 200),
        "lstm" => RGBColor(215, 25, 28),
        "esn" => RGBColor(230, 175, 0),
        _ => RGBColor(90, 90, 90),
    }
}

/// One sample case, ready to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleCase {
    pub source: String,
    pub vehicle: String,
    pub direction: Label,
    /// `t_s`, `t_c` (s, recording clock) and the horizon `H` (s).
    pub t_s: f64,
    pub t_c: f64,
    pub horizon_s: f64,
    /// Per model kind, `(t, p(direction))` at its windows' end frames.
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
    /// `(t, lon, lat)` of the vehicle over the interval.
    pub ego: Vec<(f64, f64, f64)>,
    /// `(lon, lat)` polylines of the surrounding vehicles over the interval.
    pub others: Vec<Vec<(f64, f64)>>,
    /// Lateral positions of the lane markings (m).
    pub markings: Vec<f64>,
}

/// The interval drawn around a change: `[t_s − H − 2 s, t_c + 1 s]`.
fn interval(c: &LaneChange, rate: f64, horizon_s: f64) -> (i64, i64) {
    let from = c.start_frame as f64 - (horizon_s + 2.0) * rate;
    (from.floor() as i64, c.cross_frame + rate.ceil() as i64)
}

/// The case of change `c`: the probabilities `probs` (per model kind, `probs[i * 3 + k]` for
/// row `i` of `set`, the windows `windows[set.index]`) and the recording's `trajectories`
/// (which must hold `c`'s vehicle with longitudinal positions); `None` otherwise.
pub fn build(
    c: &LaneChange,
    horizon_s: f64,
    windows: &[Window],
    set: &Dataset,
    probs: &[(String, &[f32])],
    trajectories: &[Trajectory],
) -> Option<SampleCase> {
    let ego = trajectories
        .iter()
        .find(|t| t.source == c.source && t.vehicle == c.vehicle)?;
    let rate = ego.frame_rate;
    let (from, to) = interval(c, rate, horizon_s);
    let in_interval = |f: i64| f >= from && f <= to;
    let ego_pts: Vec<(f64, f64, f64)> = ego
        .frames
        .iter()
        .filter(|s| in_interval(s.frame))
        .filter_map(|s| Some((s.frame as f64 / rate, s.lon?, s.lat)))
        .collect();
    if ego_pts.is_empty() {
        return None;
    }
    let by_frame: HashMap<i64, (f64, f64)> = ego
        .frames
        .iter()
        .filter_map(|s| Some((s.frame, (s.lon?, s.lat))))
        .collect();
    let mut centres: Vec<f64> = ego.frames.iter().map(|s| s.lane_centre).collect();
    let mut others = Vec::new();
    for t in trajectories
        .iter()
        .filter(|t| t.source == c.source && t.vehicle != c.vehicle)
    {
        let near = t.frames.iter().filter(|s| in_interval(s.frame)).any(|s| {
            let (Some(lon), Some(&(elon, elat))) = (s.lon, by_frame.get(&s.frame)) else {
                return false;
            };
            (lon - elon).abs() < 60.0 && (s.lat - elat).abs() < 8.0
        });
        if near {
            let pts: Vec<(f64, f64)> = t
                .frames
                .iter()
                .filter(|s| in_interval(s.frame))
                .filter_map(|s| Some((s.lon?, s.lat)))
                .collect();
            centres.extend(t.frames.iter().map(|s| s.lane_centre));
            others.push(pts);
        }
    }
    let d = c.direction.index();
    let rows: Vec<usize> = (0..set.len())
        .filter(|&r| {
            let w = &windows[set.index[r]];
            w.source == c.source && w.vehicle == c.vehicle && in_interval(w.end_frame)
        })
        .collect();
    let curves = probs
        .iter()
        .map(|(kind, p)| {
            let mut pts: Vec<(f64, f64)> = rows
                .iter()
                .map(|&r| {
                    let t = windows[set.index[r]].end_frame as f64 / rate;
                    (t, f64::from(p[r * N_CLASSES + d]))
                })
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            (kind.clone(), pts)
        })
        .collect();
    Some(SampleCase {
        source: c.source.clone(),
        vehicle: c.vehicle.clone(),
        direction: c.direction,
        t_s: c.start_frame as f64 / rate,
        t_c: c.cross_frame as f64 / rate,
        horizon_s,
        curves,
        ego: ego_pts,
        others,
        markings: markings(&mut centres),
    })
}

/// Markings midway between distinct lane centres (to 1 cm) and half a lane beyond the outer
/// ones.
fn markings(centres: &mut Vec<f64>) -> Vec<f64> {
    centres.sort_by(f64::total_cmp);
    centres.dedup_by(|a, b| (*a - *b).abs() < 0.01);
    match centres.len() {
        0 => Vec::new(),
        1 => vec![centres[0] - 1.875, centres[0] + 1.875],
        n => {
            let mid: Vec<f64> = centres.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
            let first = centres[0] - (mid[0] - centres[0]);
            let last = centres[n - 1] + (centres[n - 1] - mid[n - 2]);
            std::iter::once(first)
                .chain(mid)
                .chain(std::iter::once(last))
                .collect()
        }
    }
}

/// Draws `case` as an SVG: the probabilities on the left, the scene on the right.
pub fn render(case: &SampleCase) -> anyhow::Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1400, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(720);
        draw_probabilities(&left, case)?;
        draw_scene(&right, case)?;
        root.present()?;
    }
    Ok(svg)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

fn draw_probabilities(area: &Area<'_>, case: &SampleCase) -> anyhow::Result<()> {
    let t0 = case.t_s - case.horizon_s - 2.0 - case.t_c;
    let (x0, x1) = (t0, 1.0);
    let title = format!(
        "vehicle {} ({}), change {}: p({})",
        case.vehicle,
        case.source,
        case.direction.name(),
        case.direction.name()
    );
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(20)
        .margin_top(10)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, 0.0..1.12)?;
    c.configure_mesh()
        .x_desc("time relative to the crossing t_c (s)")
        .y_desc("probability of the true direction")
        .light_line_style(TRANSPARENT)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .y_labels(6)
        .y_label_formatter(&|y| {
            if *y <= 1.0 {
                format!("{y:.1}")
            } else {
                String::new()
            }
        })
        .draw()?;
    // The horizon band [t_s − H, t_c).
    let band = (case.t_s - case.horizon_s - case.t_c).max(x0);
    c.draw_series(std::iter::once(Rectangle::new(
        [(band, 0.0), (0.0, 1.0)],
        RGBColor(225, 225, 225).filled(),
    )))?;
    for (kind, pts) in &case.curves {
        let col = model_colour(kind);
        let shifted: Vec<(f64, f64)> = pts.iter().map(|(t, p)| (t - case.t_c, *p)).collect();
        // Break the line where windows are missing (more than 0.35 s apart).
        for seg in shifted.chunk_by(|a, b| b.0 - a.0 <= 0.35) {
            c.draw_series(LineSeries::new(seg.iter().copied(), col.stroke_width(2)))?;
        }
        c.draw_series(std::iter::once(PathElement::new(vec![], col)))?
            .label(kind.to_uppercase())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(3)));
    }
    let marks = [
        (band, "t_s − H", 1.0),
        (case.t_s - case.t_c, "t_s", 1.0),
        (0.0, "t_c", -1.0),
    ];
    // Labels towards the plot's inside (left of t_c, right of the others), on two rows.
    for (i, (x, label, side)) in marks.into_iter().enumerate() {
        let anchor = if side > 0.0 { HPos::Left } else { HPos::Right };
        c.draw_series(LineSeries::new(
            vec![(x, 0.0), (x, 1.0)],
            BLACK.stroke_width(1),
        ))?;
        let style =
            TextStyle::from(("sans-serif", 14).into_font()).pos(Pos::new(anchor, VPos::Bottom));
        let y = 1.02 + 0.05 * (i % 2) as f64;
        let dx = 0.05 * side;
        c.draw_series(std::iter::once(Text::new(
            label.to_string(),
            (x + dx, y),
            style,
        )))?;
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

fn draw_scene(area: &Area<'_>, case: &SampleCase) -> anyhow::Result<()> {
    let lon0 = case
        .ego
        .iter()
        .min_by(|a, b| (a.0 - case.t_c).abs().total_cmp(&(b.0 - case.t_c).abs()))
        .map_or(0.0, |p| p.1);
    let all = || {
        case.ego
            .iter()
            .map(|p| (p.1, p.2))
            .chain(case.others.iter().flatten().copied())
    };
    let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
    for (lon, _) in all() {
        x0 = x0.min(lon - lon0);
        x1 = x1.max(lon - lon0);
    }
    let lat = case.markings.iter().copied().chain(all().map(|p| p.1));
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for y in lat {
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let pad = 0.05 * (x1 - x0).max(1.0);
    let mut c = ChartBuilder::on(area)
        .caption(
            "top-down scene (driver's frame, left is up)",
            ("sans-serif", 20),
        )
        .margin(20)
        .margin_top(10)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), (y0 - 0.5)..(y1 + 0.5))?;
    c.configure_mesh()
        .x_desc("longitudinal position, 0 at the crossing (m)")
        .y_desc("lateral position (m)")
        .light_line_style(TRANSPARENT)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .draw()?;
    for &m in &case.markings {
        c.draw_series(DashedLineSeries::new(
            vec![(x0 - pad, m), (x1 + pad, m)],
            10,
            8,
            RGBColor(60, 60, 60).stroke_width(1),
        ))?;
    }
    let grey = RGBColor(150, 150, 150);
    for (i, o) in case.others.iter().enumerate() {
        let s = c.draw_series(LineSeries::new(
            o.iter().map(|(x, y)| (x - lon0, *y)),
            grey.stroke_width(2),
        ))?;
        if i == 0 {
            s.label("surrounding vehicles").legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2))
            });
        }
    }
    let ego = RGBColor(0, 0, 0);
    c.draw_series(LineSeries::new(
        case.ego.iter().map(|p| (p.1 - lon0, p.2)),
        ego.stroke_width(3),
    ))?
    .label(format!("vehicle {}", case.vehicle))
    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], ego.stroke_width(3)));
    for (t, name) in [(case.t_s, "t_s"), (case.t_c, "t_c")] {
        if let Some(p) = case
            .ego
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        {
            let at = (p.1 - lon0, p.2);
            let style = TextStyle::from(("sans-serif", 14).into_font())
                .pos(Pos::new(HPos::Right, VPos::Bottom));
            let dot = EmptyElement::at(at)
                + Circle::new((0, 0), 5, RGBColor(215, 25, 28).filled())
                + Text::new(name.to_string(), (-6, -6), style);
            c.draw_series(std::iter::once(dot))?;
        }
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markings_lie_between_the_lanes_and_half_a_lane_outside() {
        let mut c = vec![7.5, 3.75, 3.75, 0.0, 7.505];
        assert_eq!(markings(&mut c), vec![-1.875, 1.875, 5.625, 9.375]);
        assert_eq!(markings(&mut vec![2.0]), vec![0.125, 3.875]);
    }
}
