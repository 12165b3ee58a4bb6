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
        .x_label_formatter(&|v| crate::figures::two_digits(*v))
        .y_label_formatter(&|v| crate::figures::two_digits(*v))
        .light_line_style(RGBColor(238, 238, 238))
        .x_desc("render time, s")
        .y_desc("relative RMSE")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(e)?;
    for (i, c) in curves.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let style = ShapeStyle::from(colour).stroke_width(2);
        let data: Vec<(f64, f64)> = c
            .points
            .iter()
            .filter(|p| p.cmp.relative_rmse > 0.0)
            .map(|p| (p.seconds, p.cmp.relative_rmse))
            .collect();
        chart
            .draw_series(LineSeries::new(data.clone(), style))
            .map_err(e)?
            .label(c.variant.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        chart
            .draw_series(data.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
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
