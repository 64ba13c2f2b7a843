//! The reproduction's SVG figures: top views with grid nodes, oblique 3-D views, line charts.
//!
//! Views are drawn in the NED frame with east (`y`) to the right and north (`x`) up; the 3-D view
//! plots height above the water, `-z`, upwards. Obstacles are drawn where they meet the water
//! plane (top view) or as wireframes of their above-water half (3-D view, eq 1).

use plotters::coord::Shift;
use plotters::prelude::*;
use rescue_core::obstacle::Superquadric;
use rescue_core::Vec3;

/// A drawing failure (plotters' message).
#[derive(Debug, thiserror::Error)]
#[error("drawing {figure}: {message}")]
pub struct DrawError {
    /// Which figure.
    pub figure: String,
    /// What went wrong.
    pub message: String,
}

fn err(figure: &str) -> impl Fn(String) -> DrawError + '_ {
    move |message| DrawError {
        figure: figure.into(),
        message,
    }
}

/// Colours of the figures' series, in order of use.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(214, 39, 40),  // red
    RGBColor(31, 119, 180), // blue
    RGBColor(44, 160, 44),  // green
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// What to draw on a top view, besides the obstacles.
#[derive(Clone, Debug)]
pub enum Layer {
    /// Dots at node positions (e.g. closed and open A* nodes).
    Dots {
        /// Legend label (empty: no legend entry).
        label: String,
        /// Points, NED m.
        points: Vec<Vec3>,
        /// Colour.
        color: RGBColor,
        /// Radius in pixels.
        radius: u32,
    },
    /// A polyline (a path).
    Line {
        /// Legend label.
        label: String,
        /// Points, NED m.
        points: Vec<Vec3>,
        /// Colour.
        color: RGBColor,
        /// Stroke width in pixels.
        width: u32,
    },
    /// Start/goal markers.
    Marks {
        /// Points, NED m.
        points: Vec<Vec3>,
    },
}

/// A horizontal window, NED m: `x` north, `y` east.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    /// Southern edge (min x), m.
    pub x_min: f64,
    /// Northern edge (max x), m.
    pub x_max: f64,
    /// Western edge (min y), m.
    pub y_min: f64,
    /// Eastern edge (max y), m.
    pub y_max: f64,
}

impl Window {
    /// The window holding every point, with `margin` m on each side.
    pub fn around<'a>(points: impl IntoIterator<Item = &'a Vec3>, margin: f64) -> Self {
        let mut w = Window {
            x_min: f64::INFINITY,
            x_max: f64::NEG_INFINITY,
            y_min: f64::INFINITY,
            y_max: f64::NEG_INFINITY,
        };
        for p in points {
            w.x_min = w.x_min.min(p.x);
            w.x_max = w.x_max.max(p.x);
            w.y_min = w.y_min.min(p.y);
            w.y_max = w.y_max.max(p.y);
        }
        if !w.x_min.is_finite() {
            return Window {
                x_min: -1.0,
                x_max: 1.0,
                y_min: -1.0,
                y_max: 1.0,
            };
        }
        Window {
            x_min: w.x_min - margin,
            x_max: w.x_max + margin,
            y_min: w.y_min - margin,
            y_max: w.y_max + margin,
        }
    }
}

/// The outline of `o`'s cross-section with the plane `z` in plot coordinates (east, north), or
/// `None` if it misses the plane.
pub fn section_outline(o: &Superquadric, z: f64, n: usize) -> Option<Vec<(f64, f64)>> {
    let section = o.cross_section(z)?;
    Some(
        section
            .outline(n.max(8))
            .iter()
            .map(|p| (p[1], p[0]))
            .collect(),
    )
}

/// Maps an error of the lead's [`crate::plot`] helpers.
pub fn plot_err(figure: &str) -> impl Fn(String) -> DrawError + '_ {
    err(figure)
}

/// An SVG canvas of `size` pixels, drawn by `draw` and presented, as SVG text; `title` names the
/// figure in an error.
fn svg(
    title: &str,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<String, DrawError> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        draw(&root).map_err(err(title))?;
        root.present().map_err(|e| err(title)(e.to_string()))?;
    }
    Ok(text)
}

/// A top view (east right, north up) of the obstacles at `z = 0` and the layers, as SVG text.
pub fn top_view(
    title: &str,
    window: Window,
    obstacles: &[Superquadric],
    layers: &[Layer],
) -> Result<String, DrawError> {
    let size = {
        // square metres: size the canvas to the window's aspect ratio
        let (w, h) = (window.y_max - window.y_min, window.x_max - window.x_min);
        let px = 640.0;
        let (cw, ch) = if w >= h {
            (px, (px * h / w).max(200.0))
        } else {
            ((px * w / h).max(200.0), px)
        };
        (cw as u32 + 90, ch as u32 + 70)
    };
    svg(title, size, |root| {
        draw_top(root, title, window, obstacles, layers)
    })
}

fn draw_top(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    window: Window,
    obstacles: &[Superquadric],
    layers: &[Layer],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(window.y_min..window.y_max, window.x_min..window.x_max)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("y (east), m")
        .y_desc("x (north), m")
        .draw()
        .map_err(e)?;
    let grey = RGBColor(190, 190, 190);
    chart
        .draw_series(obstacles.iter().filter_map(|o| {
            section_outline(o, 0.0, 96).map(|pts| Polygon::new(pts, grey.mix(0.8).filled()))
        }))
        .map_err(e)?;
    let mut legend = false;
    for layer in layers {
        match layer {
            Layer::Dots {
                label,
                points,
                color,
                radius,
            } => {
                let c = *color;
                let r = *radius;
                let s = chart
                    .draw_series(
                        points
                            .iter()
                            .map(move |p| Circle::new((p.y, p.x), r, c.filled())),
                    )
                    .map_err(e)?;
                if !label.is_empty() {
                    legend = true;
                    s.label(label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
                }
            }
            Layer::Line {
                label,
                points,
                color,
                width,
            } => {
                let c = *color;
                let style = c.stroke_width(*width);
                let s = chart
                    .draw_series(LineSeries::new(points.iter().map(|p| (p.y, p.x)), style))
                    .map_err(e)?;
                if !label.is_empty() {
                    legend = true;
                    s.label(label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
                    });
                }
            }
            Layer::Marks { points } => {
                chart
                    .draw_series(
                        points
                            .iter()
                            .map(|p| TriangleMarker::new((p.y, p.x), 7, BLACK.filled())),
                    )
                    .map_err(e)?;
            }
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// An oblique 3-D view: obstacle wireframes (above-water half, eq 1) and paths, as SVG text.
///
/// Plot axes: east (`y`) across, height `-z` up, north (`x`) into the picture.
pub fn oblique_view(
    title: &str,
    window: Window,
    height: f64,
    obstacles: &[Superquadric],
    paths: &[(String, Vec<Vec3>, RGBColor)],
) -> Result<String, DrawError> {
    svg(title, (720, 640), |root| {
        let (top, bottom) = root.split_vertically(610);
        draw_oblique(&top, title, window, height, obstacles, paths)?;
        bottom
            .draw(&Text::new(
                "axes: east y (m) across, height above water −z (m) up, north x (m) into the \
                 picture",
                (12, 8),
                ("sans-serif", 13),
            ))
            .map_err(|e| e.to_string())
    })
}

fn draw_oblique(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    window: Window,
    height: f64,
    obstacles: &[Superquadric],
    paths: &[(String, Vec<Vec3>, RGBColor)],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .build_cartesian_3d(
            window.y_min..window.y_max,
            0.0..height.max(1.0),
            window.x_min..window.x_max,
        )
        .map_err(e)?;
    chart.with_projection(|mut pb| {
        pb.yaw = 0.6;
        pb.pitch = 0.45;
        pb.scale = 0.85;
        pb.into_matrix()
    });
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.08))
        .max_light_lines(3)
        .draw()
        .map_err(e)?;
    let clip = |p: &Vec3| {
        (
            p.y.clamp(window.y_min, window.y_max),
            (-p.z).clamp(0.0, height.max(1.0)),
            p.x.clamp(window.x_min, window.x_max),
        )
    };
    let grey = RGBColor(120, 120, 120).mix(0.5);
    for o in obstacles {
        for line in wireframe(o, 12, 6, 24) {
            chart
                .draw_series(LineSeries::new(line.iter().map(clip), grey))
                .map_err(e)?;
        }
    }
    for (label, pts, color) in paths {
        let c = *color;
        chart
            .draw_series(LineSeries::new(pts.iter().map(clip), c.stroke_width(2)))
            .map_err(e)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
    }
    if !paths.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// Meridians and parallels of the above-water half of `o` (the parametric surface of eq 1 with
/// `v ∈ [-π/2, 0]`, which is `z ≤ z0`, up in NED).
pub fn wireframe(o: &Superquadric, meridians: usize, parallels: usize, n: usize) -> Vec<Vec<Vec3>> {
    use std::f64::consts::{FRAC_PI_2, TAU};
    let mut lines = Vec::new();
    for m in 0..meridians {
        let u = TAU * m as f64 / meridians as f64;
        lines.push(
            (0..=n)
                .map(|k| o.surface(u, -FRAC_PI_2 * k as f64 / n as f64))
                .collect(),
        );
    }
    for p in 0..parallels {
        let v = -FRAC_PI_2 * p as f64 / parallels as f64;
        lines.push(
            (0..=2 * n)
                .map(|k| o.surface(TAU * k as f64 / (2 * n) as f64, v))
                .collect(),
        );
    }
    lines
}

/// One series of a line chart.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// `(x, y)` points; non-finite `y` values are skipped.
    pub points: Vec<(f64, f64)>,
    /// Optional `(low, high)` whisker per point, same order as `points`.
    pub whiskers: Option<Vec<(f64, f64)>>,
    /// Colour.
    pub color: RGBColor,
    /// Draw markers at the points.
    pub markers: bool,
}

/// A line chart of the series (with optional whiskers), as SVG text.
pub fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<String, DrawError> {
    svg(title, (720, 440), |root| {
        draw_lines(root, title, x_label, y_label, series)
    })
}

fn draw_lines(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let finite = |v: f64| v.is_finite();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for (i, (x, y)) in s.points.iter().enumerate() {
            if !(finite(*x) && finite(*y)) {
                continue;
            }
            x0 = x0.min(*x);
            x1 = x1.max(*x);
            let (lo, hi) = s
                .whiskers
                .as_ref()
                .and_then(|w| w.get(i).copied())
                .unwrap_or((*y, *y));
            y0 = y0.min(lo.min(*y));
            y1 = y1.max(hi.max(*y));
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    let pad = ((y1 - y0) * 0.08).max(1e-9);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .light_line_style(BLACK.mix(0.06))
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(e)?;
    for s in series {
        let c = s.color;
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| finite(*x) && finite(*y))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(e)?
            .label(s.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
        if s.markers {
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 3, c.filled())))
                .map_err(e)?;
        }
        if let Some(w) = &s.whiskers {
            chart
                .draw_series(
                    s.points
                        .iter()
                        .zip(w)
                        .filter(|((x, _), (lo, hi))| finite(*x) && finite(*lo) && finite(*hi))
                        .map(|((x, _), (lo, hi))| {
                            PathElement::new(vec![(*x, *lo), (*x, *hi)], c.stroke_width(1))
                        }),
                )
                .map_err(e)?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(e)?;
    Ok(())
}

/// Fig 12: the ideal thrust per slot (red, held over each slot) and the fitted constant-thrust
/// levels (blue bars), N, against time from 0 with slot length `slot` s; `quantum` (N) is the
/// level step, drawn as the y grid.
pub fn thrust_fit_chart(
    title: &str,
    slot: f64,
    ideal: &[f64],
    fitted: &[f64],
    quantum: f64,
) -> Result<String, DrawError> {
    svg(title, (1000, 380), |root| {
        draw_fit(root, title, slot, ideal, fitted, quantum)
    })
}

fn draw_fit(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    slot: f64,
    ideal: &[f64],
    fitted: &[f64],
    quantum: f64,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let t_end = (ideal.len().max(fitted.len()).max(1)) as f64 * slot;
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for v in ideal.iter().chain(fitted).filter(|v| v.is_finite()) {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    let pad = ((hi - lo) * 0.06).max(quantum.abs().max(1e-6));
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
        .map_err(e)?;
    chart
        .configure_mesh()
        .light_line_style(BLACK.mix(0.05))
        .x_desc("t, s")
        .y_desc("thrust, N")
        .draw()
        .map_err(e)?;
    let blue = RGBColor(31, 119, 180);
    chart
        .draw_series(
            fitted
                .iter()
                .enumerate()
                .filter(|(_, f)| **f != 0.0)
                .map(|(j, f)| {
                    let t = j as f64 * slot;
                    Rectangle::new([(t, 0.0), (t + slot, *f)], blue.mix(0.55).filled())
                }),
        )
        .map_err(e)?
        .label("constant-thrust fit")
        .legend(move |(x, y)| {
            Rectangle::new([(x, y - 5), (x + 18, y + 5)], blue.mix(0.55).filled())
        });
    let red = RGBColor(214, 39, 40);
    let mut curve = Vec::with_capacity(2 * ideal.len());
    for (j, f) in ideal.iter().enumerate() {
        curve.push((j as f64 * slot, *f));
        curve.push(((j + 1) as f64 * slot, *f));
    }
    chart
        .draw_series(LineSeries::new(curve, red.stroke_width(2)))
        .map_err(e)?
        .label("ideal thrust F*")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], red.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn section_of_a_sphere_is_a_circle_and_misses_are_none() {
        let s = Superquadric {
            label: "s".into(),
            center: Vec3::new(1.0, 2.0, 0.0),
            axes: Vec3::new(3.0, 3.0, 3.0),
            exponents: Vec3::new(1.0, 1.0, 1.0),
        };
        for (y, x) in section_outline(&s, 0.0, 32).unwrap() {
            assert!(((x - 1.0).hypot(y - 2.0) - 3.0).abs() < 1e-9);
        }
        assert!(section_outline(&s, -3.5, 32).is_none());
        for line in wireframe(&s, 4, 3, 8) {
            for p in line {
                assert!((s.value(&p) - 1.0).abs() < 1e-9 && p.z <= 1e-12);
            }
        }
    }

    #[test]
    fn figures_are_svg() {
        let s = Superquadric {
            label: "s".into(),
            center: Vec3::new(5.0, 5.0, 0.0),
            axes: Vec3::new(2.0, 2.0, 2.0),
            exponents: Vec3::new(1.0, 1.0, 1.0),
        };
        let path = vec![Vec3::zeros(), Vec3::new(10.0, 10.0, 0.0)];
        let w = Window::around(&path, 1.0);
        let a = top_view(
            "t",
            w,
            std::slice::from_ref(&s),
            &[Layer::Line {
                label: "p".into(),
                points: path.clone(),
                color: PALETTE[0],
                width: 2,
            }],
        )
        .unwrap();
        assert!(a.starts_with("<svg") && a.contains("</svg>"));
        let b = oblique_view("o", w, 3.0, &[s], &[("p".into(), path, PALETTE[1])]).unwrap();
        assert!(b.contains("<polyline") || b.contains("<path"));
        let c = line_chart(
            "l",
            "x",
            "y",
            &[Series {
                label: "a".into(),
                points: vec![(0.0, 1.0), (1.0, f64::INFINITY), (2.0, 3.0)],
                whiskers: Some(vec![(0.5, 1.5), (0.0, 0.0), (2.0, 4.0)]),
                color: PALETTE[2],
                markers: true,
            }],
        )
        .unwrap();
        assert!(c.contains("</svg>"));
    }
}
