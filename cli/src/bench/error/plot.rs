//! Error against time on log–log axes, one curve per variant, as a PNG (plotters, with the
//! Hack font its crate embeds, so no system font is needed).

use super::Curve;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

const FONT: &str = "hack";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font; a failure would show as missing labels.
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::HACK_REGULAR,
        );
    });
}

const COLOURS: [RGBColor; 12] = [
    RGBColor(0, 0, 0),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(0, 0, 128),
];

/// Curve `i`'s colour and dash (on, gap in pixels; None: solid): the palette's colours
/// solid, then dashed, then dotted, so no two curves of a plot look alike (the markers
/// change with them: circles, triangles, crosses).
fn look(i: usize) -> (RGBColor, Option<(u32, u32)>) {
    let dash = match i / COLOURS.len() {
        0 => None,
        1 => Some((9, 5)),
        _ => Some((3, 4)),
    };
    (COLOURS[i % COLOURS.len()], dash)
}

/// A log axis's label: only at 1, 2 and 5 times a power of ten (the others crowd into
/// each other near the decade's end); the grid lines stay.
fn log_label(v: f64) -> String {
    let m = v / 10f64.powf(v.log10().floor());
    if [1.0, 2.0, 5.0, 10.0]
        .iter()
        .any(|k| (m - k).abs() < 1e-6 * k)
    {
        crate::figures::two_digits(v)
    } else {
        String::new()
    }
}

/// The bounds of the positive values, widened by a margin on the log scale.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !(lo <= hi) {
        return 1e-3..1.0;
    }
    let (lo, hi) = if lo == hi {
        (lo / 2.0, hi * 2.0)
    } else {
        (lo, hi)
    };
    lo / 1.3..hi * 1.3
}

/// Writes the plot of `curves` for `title` to `path`.
pub fn error_vs_time(path: &Path, title: &str, curves: &[Curve]) -> Result<(), String> {
    register_font();
    let points = || curves.iter().flat_map(|c| c.points.iter());
    let x = log_range(points().map(|p| p.seconds));
    let y = log_range(points().map(|p| p.cmp.relative_rmse));
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x.log_scale(), y.log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_labels(10)
        .y_labels(10)
        .x_label_formatter(&|v| log_label(*v))
        .y_label_formatter(&|v| log_label(*v))
        .light_line_style(RGBColor(238, 238, 238))
        .x_desc("render time, s")
        .y_desc("relative RMSE")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(e)?;
    for (i, c) in curves.iter().enumerate() {
        let (colour, dash) = look(i);
        let style = ShapeStyle::from(colour).stroke_width(2);
        let data: Vec<(f64, f64)> = c
            .points
            .iter()
            .filter(|p| p.cmp.relative_rmse > 0.0)
            .map(|p| (p.seconds, p.cmp.relative_rmse))
            .collect();
        // The legend's sample: two strokes, apart by the dash's gap.
        let (on, gap) = dash.unwrap_or((10, 0));
        let (end, start) = (on.min(10) as i32, (on.min(10) + gap) as i32);
        let legend = move |at: (i32, i32)| {
            EmptyElement::at(at)
                + PathElement::new(vec![(0, 0), (end, 0)], style)
                + PathElement::new(vec![(start, 0), (20.max(start + 3), 0)], style)
        };
        let series = match dash {
            None => chart.draw_series(LineSeries::new(data.clone(), style)),
            Some((on, gap)) => {
                chart.draw_series(DashedLineSeries::new(data.clone(), on, gap, style))
            }
        };
        series
            .map_err(e)?
            .label(c.variant.name.clone())
            .legend(legend);
        let marks = data.into_iter();
        match i / COLOURS.len() {
            0 => chart.draw_series(marks.map(|p| Circle::new(p, 3, colour.filled()))),
            1 => chart.draw_series(marks.map(|p| TriangleMarker::new(p, 4, colour.filled()))),
            _ => chart.draw_series(marks.map(|p| Cross::new(p, 3, style))),
        }
        .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{log_label, look};

    #[test]
    fn log_axes_label_one_two_five() {
        let shown: Vec<String> = [0.01, 0.02, 0.03, 0.05, 0.07, 0.09, 0.1, 0.2, 4.0, 50.0]
            .map(log_label)
            .into_iter()
            .filter(|s| !s.is_empty())
            .collect();
        assert_eq!(shown, ["0.01", "0.02", "0.05", "0.1", "0.2", "50"]);
    }

    #[test]
    fn no_two_of_36_curves_look_alike() {
        let looks: Vec<_> = (0..36).map(look).collect();
        for (i, a) in looks.iter().enumerate() {
            for b in &looks[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }
}
