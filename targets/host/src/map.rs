//! `map.svg`: a top-down view of one trial (plotters, SVG, with an embedded font so no system
//! font library is needed): the true vines and posts, the observations, the confirmed trunks
//! with their spread, the fitted row line, the generated waypoints, and the robot's true and
//! estimated paths, with a legend and a metre grid. A multi-trial run adds a histogram of the
//! waypoint errors of all trials.

use crate::report::Report;
use crate::scenario::ObjectKind;
use crate::sim::Trial;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

/// Registers the embedded font (Hack, from `epaint_default_fonts`, MIT/OFL) as plotters'
/// sans-serif, once.
fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::HACK_REGULAR,
        );
    });
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The chart of a top view: metres on both axes.
type TopView<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The confirmed trunks `(x, y, spread)`, metres: a ring whose radius grows with the spread.
fn draw_trunks(
    chart: &mut TopView<'_, '_>,
    trunks: impl Iterator<Item = (f64, f64, f64)>,
) -> DrawResult {
    let trunk_c = RGBColor(30, 80, 200);
    chart
        .draw_series(trunks.map(|(x, y, spread)| {
            Circle::new(
                (x, y),
                3 + (spread * 200.0).min(12.0) as i32,
                trunk_c.stroke_width(2),
            )
        }))?
        .label("confirmed trunks (radius: spread)")
        .legend(move |(x, y)| Circle::new((x, y), 5, trunk_c.stroke_width(2)));
    Ok(())
}

/// The fitted row line through `o` along the unit `d`, `l` metres either way.
fn draw_row(
    chart: &mut TopView<'_, '_>,
    (ox, oy): (f64, f64),
    (dx, dy): (f64, f64),
    l: f64,
) -> DrawResult {
    let row_c = RGBColor(200, 60, 160);
    chart
        .draw_series(LineSeries::new(
            [(ox - dx * l, oy - dy * l), (ox + dx * l, oy + dy * l)],
            row_c.stroke_width(1),
        ))?
        .label("fitted row line")
        .legend(move |(x, y)| PathElement::new([(x - 8, y), (x + 8, y)], row_c));
    Ok(())
}

/// The goals' red.
const GOAL_C: RGBColor = RGBColor(220, 30, 30);

/// The goals sent, metres: red crosses.
fn draw_goals(chart: &mut TopView<'_, '_>, goals: impl Iterator<Item = (f64, f64)>) -> DrawResult {
    chart
        .draw_series(goals.map(|g| Cross::new(g, 6, GOAL_C.stroke_width(2))))?
        .label("waypoints")
        .legend(move |(x, y)| Cross::new((x, y), 5, GOAL_C.stroke_width(2)));
    Ok(())
}

/// The odometry's path, metres (orange, `width` px), as `label`.
fn draw_odometry(
    chart: &mut TopView<'_, '_>,
    path: impl Iterator<Item = (f64, f64)>,
    label: &str,
    width: u32,
) -> DrawResult {
    let odom_c = RGBColor(240, 140, 0);
    chart
        .draw_series(LineSeries::new(path, odom_c.stroke_width(width)))?
        .label(label)
        .legend(move |(x, y)| PathElement::new([(x - 8, y), (x + 8, y)], odom_c));
    Ok(())
}

/// The legend box.
fn draw_legend<'a, 'b: 'a>(chart: &mut TopView<'a, 'b>) -> DrawResult {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()?;
    Ok(())
}

/// Draws `trial` (and, for several trials, the error histogram of `report`) into `path`.
pub fn draw(
    path: &Path,
    trial: &Trial,
    report: &Report,
    all_waypoint_errors: &[f64],
) -> DrawResult {
    register_font();
    let histogram = report.trials > 1;
    let (w, h) = (1200u32, if histogram { 900 } else { 640 });
    let root = SVGBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = if histogram {
        root.split_vertically(620)
    } else {
        (root.clone(), root.clone())
    };

    // Bounds: everything in view, with a margin.
    let xs = trial
        .truth
        .things
        .iter()
        .map(|t| t.x)
        .chain(trial.path_true.iter().map(|p| p.0));
    let ys = trial
        .truth
        .things
        .iter()
        .map(|t| t.y)
        .chain(trial.path_true.iter().map(|p| p.1));
    let (x0, x1) = xs.fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    let (y0, y1) = ys.fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    // Scenario coordinates are within ±10 km (`scenario::limits`); the clamp keeps the axes
    // finite whatever a path did, since plotters' tick search does not end on a range of 1e308.
    let bound = |v: f64| {
        if v.is_finite() {
            v.clamp(-1e5, 1e5)
        } else {
            0.0
        }
    };
    let (x0, x1, y0, y1) = (
        bound(x0 - 1.0),
        bound(x1 + 1.0),
        bound(y0 - 1.0),
        bound(y1 + 1.0),
    );
    let (x1, y1) = (x1.max(x0 + 1.0), y1.max(y0 + 1.0));

    let mut chart = ChartBuilder::on(&top)
        .caption(
            format!(
                "{} ({} method), trial 0: top view",
                report.scenario, report.method
            ),
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;

    let obs_c = RGBColor(190, 190, 220);
    chart
        .draw_series(
            trial
                .observations
                .iter()
                .map(|p| Circle::new(*p, 1, obs_c.filled())),
        )?
        .label("observations")
        .legend(move |(x, y)| Circle::new((x, y), 2, obs_c.filled()));
    let vine_c = RGBColor(30, 140, 50);
    chart
        .draw_series(
            trial
                .truth
                .things
                .iter()
                .filter(|t| t.kind != ObjectKind::Post)
                .map(|t| Circle::new((t.x, t.y), 5, vine_c.filled())),
        )?
        .label("true vines")
        .legend(move |(x, y)| Circle::new((x, y), 5, vine_c.filled()));
    let post_c = RGBColor(120, 120, 120);
    chart
        .draw_series(
            trial
                .truth
                .things
                .iter()
                .filter(|t| t.kind == ObjectKind::Post)
                .map(|t| {
                    Rectangle::new(
                        [(t.x - 0.05, t.y - 0.05), (t.x + 0.05, t.y + 0.05)],
                        post_c.filled(),
                    )
                }),
        )?
        .label("posts")
        .legend(move |(x, y)| Rectangle::new([(x - 4, y - 4), (x + 4, y + 4)], post_c.filled()));
    draw_trunks(
        &mut chart,
        trial.trunks.iter().map(|&(x, y, spread, _)| (x, y, spread)),
    )?;
    if let Some((o, d)) = trial.row {
        draw_row(&mut chart, o, d, (x1 - x0).max(y1 - y0))?;
    }
    draw_goals(&mut chart, trial.goals.iter().map(|g| g.goal.xy()))?;
    chart
        .draw_series(LineSeries::new(
            trial.path_true.iter().copied(),
            BLACK.stroke_width(2),
        ))?
        .label("true path")
        .legend(|(x, y)| PathElement::new([(x - 8, y), (x + 8, y)], BLACK.stroke_width(2)));
    draw_odometry(
        &mut chart,
        trial.path_odom.iter().copied(),
        "estimated path (odometry)",
        1,
    )?;
    draw_legend(&mut chart)?;

    if histogram && !all_waypoint_errors.is_empty() {
        let bin_cm = 0.5f64;
        let max_cm = all_waypoint_errors.iter().copied().fold(0.0, f64::max) * 100.0;
        let bins = ((max_cm / bin_cm).ceil() as usize).clamp(1, 200);
        let mut counts = vec![0u32; bins];
        for e in all_waypoint_errors {
            let b = ((e * 100.0 / bin_cm) as usize).min(bins - 1);
            counts[b] += 1;
        }
        let top_count = counts.iter().copied().max().unwrap_or(1);
        let mut hc = ChartBuilder::on(&bottom)
            .caption(
                format!("waypoint error over {} trials", report.trials),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..(bins as f64 * bin_cm), 0u32..top_count + 1)?;
        hc.configure_mesh()
            .x_desc("waypoint error [cm]")
            .y_desc("goals")
            .draw()?;
        hc.draw_series(counts.iter().enumerate().map(|(i, c)| {
            Rectangle::new(
                [(i as f64 * bin_cm, 0), ((i + 1) as f64 * bin_cm, *c)],
                GOAL_C.mix(0.7).filled(),
            )
        }))?;
    }
    root.present()?;
    Ok(())
}

/// `vinepilot bag`'s `map.svg`: the same top view without ground truth: the recorded path,
/// the confirmed trunks, the row line and the goals, in `odom`.
pub fn draw_bag(path: &Path, r: &vinepilot_rosbag::summary::BagReport) -> DrawResult {
    register_font();
    let root = SVGBackend::new(path, (1200, 640)).into_drawing_area();
    root.fill(&WHITE)?;
    let pts = r
        .path_m
        .iter()
        .map(|p| (f64::from(p[0]), f64::from(p[1])))
        .chain(
            r.trunks
                .iter()
                .map(|t| (f64::from(t.x_m), f64::from(t.y_m))),
        )
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (x0, x1, y0, y1) = pts.fold(
        (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
        |(a, b, c, d), (x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
    );
    let (x0, x1, y0, y1) = if x0 <= x1 {
        (
            (x0 - 1.0).max(-1e5),
            (x1 + 1.0).min(1e5),
            (y0 - 1.0).max(-1e5),
            (y1 + 1.0).min(1e5),
        )
    } else {
        (-1.0, 1.0, -1.0, 1.0)
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "vinepilot bag: top view in odom (no ground truth)",
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1.max(x0 + 1.0), y0..y1.max(y0 + 1.0))?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    draw_trunks(
        &mut chart,
        r.trunks
            .iter()
            .map(|t| (f64::from(t.x_m), f64::from(t.y_m), f64::from(t.spread_m))),
    )?;
    if let Some([ox, oy, dx, dy]) = r.row {
        let (o, d) = (
            (f64::from(ox), f64::from(oy)),
            (f64::from(dx), f64::from(dy)),
        );
        draw_row(&mut chart, o, d, (x1 - x0).max(y1 - y0))?;
    }
    draw_goals(
        &mut chart,
        r.goals.iter().map(|g| (f64::from(g.x_m), f64::from(g.y_m))),
    )?;
    draw_odometry(
        &mut chart,
        r.path_m.iter().map(|p| (f64::from(p[0]), f64::from(p[1]))),
        "recorded path (odometry)",
        2,
    )?;
    draw_legend(&mut chart)?;
    root.present()?;
    Ok(())
}
