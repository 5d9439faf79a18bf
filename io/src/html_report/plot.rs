//! The figure kinds of the HTML reports, each rendered as one SVG string by `plotters`' SVG
//! backend (text as SVG `<text>` elements: no font files at build or run time). The data come
//! in display units with their axis labels; these functions only draw.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

/// A drawing area on an SVG string.
type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The colours of series and layers, in order (cycled).
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
    RGBColor(127, 127, 127),
];

const FONT: &str = "sans-serif";

/// The `k`-th colour of the palette.
pub(crate) fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Draws with `draw` on a white `size` (px) SVG and returns the SVG text; an error of the
/// drawing as its message.
fn render(size: (u32, u32), draw: impl FnOnce(&Area<'_>) -> DrawResult) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// `[lo, hi]` of the finite `values` widened by `pad` of the span (a degenerate or empty span
/// becomes ±1 around its value).
pub(crate) fn span(values: impl IntoIterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let d = hi - lo;
    if d <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let h = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - h, hi + h);
    }
    (lo - pad * d, hi + pad * d)
}

/// The largest of 1, 2, 5 × 10ⁿ not above `v` (> 0); 1 for anything else.
pub(crate) fn round_down_125(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    let e = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * e)
        .find(|&c| c <= v * (1.0 + 1e-12))
        .unwrap_or(e)
}

/// Residual vectors over an image frame.
pub(crate) struct FrameVectors<'a> {
    pub title: &'a str,
    /// Frame width and height (mm); positions relative to the frame centre, x right, y up.
    pub frame_mm: [f64; 2],
    /// `(position, vector)` (mm; vectors drawn ×`scale`).
    pub vectors: &'a [([f64; 2], [f64; 2])],
    pub scale: f64,
    /// The scale arrow: its length (mm, before scaling) and label.
    pub arrow_mm: f64,
    pub arrow_label: &'a str,
    pub size: (u32, u32),
}

/// The residual vectors over the frame (frame outline, one line per vector from its point,
/// the point dotted, a scale arrow below the frame).
pub(crate) fn frame_vectors(f: &FrameVectors<'_>) -> Result<String, String> {
    let [w, h] = f.frame_mm;
    let small = f.size.0 < 500;
    render(f.size, |root| {
        let mut chart = frame_chart(root, f.title, f.frame_mm, -0.62, small)?;
        let blue = colour(0);
        chart.draw_series(f.vectors.iter().map(|&([x, y], [vx, vy])| {
            PathElement::new(
                vec![(x, y), (x + f.scale * vx, y + f.scale * vy)],
                blue.stroke_width(1),
            )
        }))?;
        chart.draw_series(
            f.vectors
                .iter()
                .map(|&([x, y], _)| Circle::new((x, y), 1, blue.filled())),
        )?;
        // The scale arrow below the frame, from its left corner.
        let (x0, y0) = (-0.5 * w, -0.57 * h);
        let x1 = x0 + f.scale * f.arrow_mm;
        let red = colour(1);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x0, y0), (x1, y0)],
            red.stroke_width(2),
        )))?;
        let tip = 0.012 * w;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x1 - tip, y0 + tip), (x1, y0), (x1 - tip, y0 - tip)],
            red.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            f.arrow_label.to_string(),
            (x1 + 0.02 * w, y0 + 0.015 * h),
            (FONT, if small { 10 } else { 13 }).into_font().color(&red),
        )))?;
        Ok(())
    })
}

/// A chart of an image frame `[w, h]` (mm, centred, x right, y up) from y = `bottom`·h to
/// 0.55·h, its axes and the frame outline; `small` for the per-image figures.
fn frame_chart<'a, 'b>(
    root: &'a Area<'b>,
    title: &str,
    [w, h]: [f64; 2],
    bottom: f64,
    small: bool,
) -> Result<FrameChart<'a, 'b>, Box<dyn std::error::Error>> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, if small { 13 } else { 18 }))
        .margin(8)
        .x_label_area_size(if small { 28 } else { 40 })
        .y_label_area_size(if small { 40 } else { 55 })
        .build_cartesian_2d(-0.55 * w..0.55 * w, bottom * h..0.55 * h)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(if small { 3 } else { 7 })
        .y_labels(if small { 3 } else { 7 })
        .x_desc("x (mm)")
        .y_desc("y (mm)")
        .label_style((FONT, if small { 10 } else { 13 }))
        .draw()?;
    let corners = [
        (-0.5 * w, -0.5 * h),
        (0.5 * w, -0.5 * h),
        (0.5 * w, 0.5 * h),
        (-0.5 * w, 0.5 * h),
        (-0.5 * w, -0.5 * h),
    ];
    chart.draw_series(std::iter::once(PathElement::new(corners.to_vec(), BLACK)))?;
    Ok(chart)
}

/// A chart titled `title` on the ranges `x`, `y` with labelled axes `(x_desc, y_desc)` and a
/// grid of the major ticks.
fn axes_chart<'a, 'b>(
    root: &'a Area<'b>,
    title: &str,
    (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
    (x_desc, y_desc): (&str, &str),
) -> Result<Chart2d<'a, 'b>, Box<dyn std::error::Error>> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 13))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    Ok(chart)
}

/// A chart on f64 axes.
type Chart2d<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type FrameChart<'a, 'b> = Chart2d<'a, 'b>;

/// The legend of `chart` at `position`.
fn legend<'a, 'b: 'a>(chart: &mut Chart2d<'a, 'b>, position: SeriesLabelPosition) -> DrawResult {
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()?;
    Ok(())
}

/// Points over an image frame, one colour per group (e.g. per image).
pub(crate) fn frame_points(
    title: &str,
    frame_mm: [f64; 2],
    groups: &[Vec<[f64; 2]>],
    size: (u32, u32),
) -> Result<String, String> {
    render(size, |root| {
        let mut chart = frame_chart(root, title, frame_mm, -0.55, false)?;
        for (k, g) in groups.iter().enumerate() {
            let c = colour(k);
            chart.draw_series(
                g.iter()
                    .map(|&[x, y]| Circle::new((x, y), 2, c.mix(0.7).filled())),
            )?;
        }
        Ok(())
    })
}

/// One curve of a [`Curves`] chart, with an optional ± band.
pub(crate) struct Curve<'a> {
    pub label: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
    /// Half-width of a band around `y` (same units), drawn shaded.
    pub band: Option<&'a [f64]>,
}

/// A line chart; `shaded` x intervals are drawn as grey bands (e.g. GNSS outages).
pub(crate) struct Curves<'a> {
    pub title: &'a str,
    pub x_desc: &'a str,
    pub y_desc: &'a str,
    pub curves: &'a [Curve<'a>],
    pub shaded: &'a [(f64, f64)],
    pub shaded_label: &'a str,
    pub size: (u32, u32),
}

/// Draws a [`Curves`] chart with a legend.
pub(crate) fn curves(c: &Curves<'_>) -> Result<String, String> {
    let xs = c.curves.iter().flat_map(|k| k.x.iter().copied());
    let (x0, x1) = span(xs, 0.0);
    let ys = c.curves.iter().flat_map(|k| {
        let band = k.band.unwrap_or(&[]);
        k.y.iter().enumerate().flat_map(move |(i, &y)| {
            let b = band.get(i).copied().unwrap_or(0.0);
            [y - b, y + b]
        })
    });
    let (y0, mut y1) = span(ys.chain([0.0]), 0.05);
    // Room for the legend above the curves.
    y1 += 0.25 * (y1 - y0);
    render(c.size, |root| {
        let mut chart = axes_chart(root, c.title, (x0..x1, y0..y1), (c.x_desc, c.y_desc))?;
        let grey = RGBColor(200, 200, 200);
        for (k, &(a, b)) in c.shaded.iter().enumerate() {
            let s = chart.draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                grey.mix(0.6).filled(),
            )))?;
            if k == 0 {
                s.label(c.shaded_label).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 16, y + 5)], grey.filled())
                });
            }
        }
        for (k, curve) in c.curves.iter().enumerate() {
            let col = colour(k);
            if let Some(band) = curve.band {
                let upper = curve
                    .x
                    .iter()
                    .zip(curve.y)
                    .zip(band)
                    .map(|((&x, &y), &b)| (x, y + b));
                let lower: Vec<(f64, f64)> = curve
                    .x
                    .iter()
                    .zip(curve.y)
                    .zip(band)
                    .map(|((&x, &y), &b)| (x, y - b))
                    .collect();
                let outline: Vec<(f64, f64)> = upper.chain(lower.into_iter().rev()).collect();
                chart.draw_series(std::iter::once(Polygon::new(
                    outline,
                    col.mix(0.2).filled(),
                )))?;
            }
            chart
                .draw_series(LineSeries::new(
                    curve.x.iter().copied().zip(curve.y.iter().copied()),
                    col.stroke_width(2),
                ))?
                .label(curve.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], col.stroke_width(2))
                });
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        Ok(())
    })
}

/// A correlation heat map: `names` on both axes, `matrix[i][j]` in [−1, 1] (blue −1, white 0,
/// red +1), each cell labelled with its value.
pub(crate) fn heat_map(title: &str, names: &[&str], matrix: &[Vec<f64>]) -> Result<String, String> {
    let n = names.len().max(1);
    let cell = (480 / n).clamp(28, 64) as i32;
    let (left, top) = (60i32, 44i32);
    let side = cell * n as i32;
    let size = ((left + side + 20) as u32, (top + side + 50) as u32);
    render(size, |root| {
        root.draw(&Text::new(
            title.to_string(),
            (left, 8),
            (FONT, 18).into_font(),
        ))?;
        for (i, row) in matrix.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                let v = if v.is_finite() {
                    v.clamp(-1.0, 1.0)
                } else {
                    0.0
                };
                let t = v.abs();
                let mix = |full: u8| (255.0 - t * (255.0 - full as f64)) as u8;
                let fill = if v >= 0.0 {
                    RGBColor(mix(200), mix(30), mix(30))
                } else {
                    RGBColor(mix(30), mix(80), mix(200))
                };
                let (x, y) = (left + j as i32 * cell, top + i as i32 * cell);
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell, y + cell)],
                    fill.filled(),
                ))?;
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell, y + cell)],
                    RGBColor(220, 220, 220),
                ))?;
                let ink = if t > 0.6 { WHITE } else { BLACK };
                root.draw(&Text::new(
                    if v.abs() < 0.005 {
                        " 0.00".to_string()
                    } else {
                        format!("{v:+.2}")
                    },
                    (x + 3, y + cell / 2 - 5),
                    (FONT, 11).into_font().color(&ink),
                ))?;
            }
        }
        for (k, name) in names.iter().enumerate() {
            let c = k as i32 * cell + cell / 2;
            root.draw(&Text::new(
                name.to_string(),
                (left - 40, top + c - 6),
                (FONT, 13),
            ))?;
            root.draw(&Text::new(
                name.to_string(),
                (left + c - 8, top + side + 8),
                (FONT, 13),
            ))?;
        }
        root.draw(&Text::new(
            "colour: blue −1, white 0, red +1".to_string(),
            (left, top + side + 30),
            (FONT, 12),
        ))?;
        Ok(())
    })
}

/// One series of a [`Bars`] chart: a value per category, an optional σ error bar.
pub(crate) struct BarSeries<'a> {
    pub label: &'a str,
    pub values: &'a [f64],
    pub sigma: Option<&'a [f64]>,
}

/// A grouped bar chart over categories.
pub(crate) struct Bars<'a> {
    pub title: &'a str,
    pub x_desc: &'a str,
    pub y_desc: &'a str,
    pub categories: &'a [String],
    pub series: &'a [BarSeries<'a>],
    pub size: (u32, u32),
}

/// Draws a [`Bars`] chart: category `k` at x = k, its series side by side; the category names
/// as x labels when they fit, else every few.
pub(crate) fn bars(b: &Bars<'_>) -> Result<String, String> {
    let n = b.categories.len().max(1);
    let m = b.series.len().max(1);
    let ys = b.series.iter().flat_map(|s| {
        let sig = s.sigma.unwrap_or(&[]);
        s.values.iter().enumerate().flat_map(move |(i, &v)| {
            let e = sig.get(i).copied().unwrap_or(0.0);
            [v - e, v + e]
        })
    });
    let (y0, mut y1) = span(ys.chain([0.0]), 0.08);
    if m > 1 {
        // Room for the legend above the bars.
        y1 += 0.3 * (y1 - y0);
    }
    let categories = b.categories;
    render(b.size, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(b.title, (FONT, 18))
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, y0..y1)?;
        let label_every = n.div_ceil(20).max(1);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.min(20) + 1)
            .x_label_formatter(&|x| {
                let k = x.round();
                if (x - k).abs() > 1e-6 || k < 0.0 {
                    return String::new();
                }
                let k = k as usize;
                match categories.get(k) {
                    Some(c) if k % label_every == 0 => c.clone(),
                    _ => String::new(),
                }
            })
            .x_desc(b.x_desc)
            .y_desc(b.y_desc)
            .label_style((FONT, 12))
            .draw()?;
        let width = 0.8 / m as f64;
        for (j, s) in b.series.iter().enumerate() {
            let col = colour(j);
            let left = |k: usize| k as f64 - 0.4 + j as f64 * width;
            chart
                .draw_series(s.values.iter().enumerate().map(|(k, &v)| {
                    let v = if v.is_finite() { v } else { 0.0 };
                    Rectangle::new([(left(k), 0.0), (left(k) + width, v)], col.filled())
                }))?
                .label(s.label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], col.filled()));
            if let Some(sigma) = s.sigma {
                chart.draw_series(s.values.iter().zip(sigma).enumerate().map(
                    |(k, (&v, &e))| {
                        let x = left(k) + 0.5 * width;
                        PathElement::new(vec![(x, v - e), (x, v + e)], BLACK.stroke_width(2))
                    },
                ))?;
            }
        }
        if b.series.len() > 1 {
            legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    })
}

/// The marker of a [`PlanLayer`].
#[derive(Clone, Copy)]
pub(crate) enum Marker {
    Dot,
    Triangle,
    Square,
    /// The points joined by a line, no marker.
    Line,
}

/// One layer of a plan view: points, their σ ellipse semi-axes (σ of x and y, before the
/// view's scale factor) when known.
pub(crate) struct PlanLayer<'a> {
    pub label: &'a str,
    pub marker: Marker,
    pub points: &'a [[f64; 2]],
    pub sigma: &'a [Option<[f64; 2]>],
}

/// A plan view with equal scales on both axes.
pub(crate) struct Plan<'a> {
    pub title: &'a str,
    pub x_desc: &'a str,
    pub y_desc: &'a str,
    pub layers: &'a [PlanLayer<'a>],
    /// σ ellipses are drawn with semi-axes `ellipse_scale · σ`.
    pub ellipse_scale: f64,
    /// Highlighted segments of a line layer (index ranges into its points), e.g. outages.
    pub highlight: &'a [(usize, usize)],
    pub highlight_label: &'a str,
    pub size: (u32, u32),
}

/// Draws a [`Plan`]: axes ranges widened so that one metre is as long on both axes.
pub(crate) fn plan(p: &Plan<'_>) -> Result<String, String> {
    let all = || p.layers.iter().flat_map(|l| l.points.iter());
    let (mut x0, mut x1) = span(all().map(|q| q[0]), 0.06);
    let (mut y0, mut y1) = span(all().map(|q| q[1]), 0.06);
    // Plot area about (size − label areas − margins).
    let (pw, ph) = (p.size.0 as f64 - 100.0, p.size.1 as f64 - 90.0);
    let per_px = ((x1 - x0) / pw).max((y1 - y0) / ph);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    (x0, x1) = (cx - 0.5 * per_px * pw, cx + 0.5 * per_px * pw);
    (y0, y1) = (cy - 0.5 * per_px * ph, cy + 0.5 * per_px * ph);
    render(p.size, |root| {
        let mut chart = axes_chart(root, p.title, (x0..x1, y0..y1), (p.x_desc, p.y_desc))?;
        for (k, layer) in p.layers.iter().enumerate() {
            let col = colour(k);
            let pts = layer.points.iter().map(|q| (q[0], q[1]));
            let legend_col = col;
            let series = match layer.marker {
                Marker::Line => chart.draw_series(LineSeries::new(pts, col.stroke_width(2)))?,
                Marker::Dot => chart.draw_series(pts.map(|q| Circle::new(q, 2, col.filled())))?,
                Marker::Triangle => {
                    chart.draw_series(pts.map(|q| TriangleMarker::new(q, 5, col.filled())))?
                }
                Marker::Square => chart.draw_series(pts.map(|(x, y)| {
                    EmptyElement::at((x, y)) + Rectangle::new([(-4, -4), (4, 4)], col.filled())
                }))?,
            };
            series.label(layer.label).legend(move |(x, y)| {
                Rectangle::new([(x, y - 4), (x + 12, y + 4)], legend_col.filled())
            });
            let ellipses = layer.points.iter().zip(layer.sigma).filter_map(|(q, s)| {
                let [sx, sy] = (*s)?;
                let (a, b) = (p.ellipse_scale * sx, p.ellipse_scale * sy);
                let outline: Vec<(f64, f64)> = (0..=36)
                    .map(|i| {
                        let t = i as f64 * std::f64::consts::TAU / 36.0;
                        (q[0] + a * t.cos(), q[1] + b * t.sin())
                    })
                    .collect();
                Some(PathElement::new(outline, col.stroke_width(1)))
            });
            chart.draw_series(ellipses)?;
            if matches!(layer.marker, Marker::Line) {
                let red = RGBColor(214, 39, 40);
                for (h, &(a, b)) in p.highlight.iter().enumerate() {
                    let seg = layer.points[a.min(layer.points.len())..b.min(layer.points.len())]
                        .iter()
                        .map(|q| (q[0], q[1]));
                    let s = chart.draw_series(LineSeries::new(seg, red.stroke_width(4)))?;
                    if h == 0 {
                        s.label(p.highlight_label).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 16, y)], red.stroke_width(4))
                        });
                    }
                }
            }
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_down_picks_one_two_five() {
        assert_eq!(round_down_125(0.0037), 0.002);
        assert_eq!(round_down_125(7.0), 5.0);
        assert_eq!(round_down_125(1.0), 1.0);
        assert_eq!(round_down_125(19.9), 10.0);
        assert_eq!(round_down_125(f64::NAN), 1.0);
    }

    #[test]
    fn spans_of_degenerate_data_are_widened() {
        assert_eq!(span([], 0.1), (-1.0, 1.0));
        assert_eq!(span([2.0, 2.0], 0.1), (1.8, 2.2));
        assert_eq!(span([0.0, 10.0, f64::NAN], 0.1), (-1.0, 11.0));
    }

    /// Every figure kind renders to an SVG with its title as text (no font files needed).
    #[test]
    fn figures_render_as_svg_text() {
        let v = [([0.0, 0.0], [0.01, -0.02])];
        let svg = frame_vectors(&FrameVectors {
            title: "vectors",
            frame_mm: [10.0, 8.0],
            vectors: &v,
            scale: 100.0,
            arrow_mm: 0.01,
            arrow_label: "1 px",
            size: (400, 300),
        })
        .unwrap();
        // plotters writes each text on a line of its own inside its <text> element.
        assert!(svg.starts_with("<svg") && svg.contains("\nvectors\n") && svg.contains("\n1 px\n"));
        let x = [0.0, 1.0, 2.0];
        let svg = curves(&Curves {
            title: "curves",
            x_desc: "r (mm)",
            y_desc: "Δr (µm)",
            curves: &[Curve {
                label: "Δr",
                x: &x,
                y: &x,
                band: Some(&x),
            }],
            shaded: &[(0.5, 1.0)],
            shaded_label: "gap",
            size: (500, 300),
        })
        .unwrap();
        assert!(svg.contains("<polygon") && svg.contains("\nr (mm)\n"));
        let svg = heat_map("ρ", &["c", "xp"], &[vec![1.0, -0.5], vec![-0.5, 1.0]]).unwrap();
        assert!(svg.contains("\n-0.50\n") && svg.contains("\n+1.00\n"));
    }
}
