//! The accuracy-per-bin bar chart (the seed paper's Fig. 8), as PNG.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::metrics::{summarize_labels, LabelSummary, ScenarioReport, BINS};
use crate::EvalError;

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The bundled font is valid; if registration failed anyway, drawing
        // text fails below and the error is reported then.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),  // clear: blue
    RGBColor(255, 127, 14),  // difficult: orange
    RGBColor(44, 160, 44),   // crosswind: green
    RGBColor(148, 103, 189), // others
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

fn colour_of(label: &str, k: usize) -> RGBColor {
    match label {
        "clear" => COLOURS[0],
        "difficult" => COLOURS[1],
        "crosswind" => COLOURS[2],
        _ => COLOURS[3 + k % 3],
    }
}

fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> EvalError + '_ {
    move |e| EvalError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Draws one panel: groups A–D and "all", one bar per label.
fn panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    labels: &[LabelSummary],
    class: bool,
    path: &Path,
) -> Result<(), EvalError> {
    let title = if class {
        "Class accuracy (detected = visible)"
    } else {
        "Located accuracy (IoU \u{2265} 0.5)"
    };
    let groups = BINS.len() + 1;
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FAMILY, 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(52)
        .build_cartesian_2d(0.0f64..groups as f64, 0.0f64..110.0f64)
        .map_err(plot_err(path))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_labels(12)
        .max_light_lines(0)
        .y_desc("accuracy, %")
        .y_label_formatter(&|v| {
            if *v <= 100.0 {
                format!("{v:.0}")
            } else {
                String::new()
            }
        })
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 15))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(WHITE)
        .draw()
        .map_err(plot_err(path))?;

    let n = labels.len().max(1) as f64;
    let group_w = 0.8;
    let bar_w = group_w / n;
    for (k, l) in labels.iter().enumerate() {
        let colour = colour_of(&l.label, k);
        let cells: Vec<_> = l.bins.iter().chain(std::iter::once(&l.all)).collect();
        for (g, b) in cells.iter().enumerate() {
            let acc = if class {
                b.class_accuracy
            } else {
                b.located_accuracy
            };
            let x0 = g as f64 + 0.1 + k as f64 * bar_w;
            let x1 = x0 + bar_w * 0.92;
            match acc {
                Some(a) => {
                    let v = 100.0 * a;
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x0, 0.0), (x1, v)],
                            colour.filled(),
                        )))
                        .map_err(plot_err(path))?;
                    let (px, py) = chart.backend_coord(&(0.5 * (x0 + x1), v));
                    let text = format!("{v:.0}");
                    let style = TextStyle::from((FAMILY, 12).into_font()).color(&BLACK).pos(
                        plotters::style::text_anchor::Pos::new(
                            plotters::style::text_anchor::HPos::Center,
                            plotters::style::text_anchor::VPos::Bottom,
                        ),
                    );
                    root.draw(&Text::new(text, (px, py - 2), style))
                        .map_err(plot_err(path))?;
                }
                None => {
                    // No frames in this bin: a grey "n/a" at the base.
                    let (px, py) = chart.backend_coord(&(0.5 * (x0 + x1), 0.0));
                    let style = TextStyle::from((FAMILY, 11).into_font())
                        .color(&RGBColor(150, 150, 150))
                        .pos(plotters::style::text_anchor::Pos::new(
                            plotters::style::text_anchor::HPos::Center,
                            plotters::style::text_anchor::VPos::Bottom,
                        ));
                    root.draw(&Text::new("n/a", (px, py - 2), style))
                        .map_err(plot_err(path))?;
                }
            }
        }
    }
    // Group names under the axis.
    let names = BINS
        .iter()
        .map(|b| b.title())
        .chain(std::iter::once("all frames".to_string()));
    for (g, name) in names.enumerate() {
        let (px, py) = chart.backend_coord(&(g as f64 + 0.5, 0.0));
        let style = TextStyle::from((FAMILY, 14).into_font()).color(&BLACK).pos(
            plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Top,
            ),
        );
        root.draw(&Text::new(name, (px, py + 8), style))
            .map_err(plot_err(path))?;
    }
    Ok(())
}

/// Writes a PNG bar chart of class and located accuracy per distance bin,
/// one bar per scenario label (frames pooled per label), like the seed
/// paper's Fig. 8.
pub fn plot_accuracy(path: &Path, reports: &[ScenarioReport]) -> Result<(), EvalError> {
    register_font();
    let labels = summarize_labels(reports);
    let (w, h) = (1200u32, 520u32);
    {
        let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err(path))?;
        let (top, body) = root.split_vertically(44);
        // Legend across the top.
        let centre_left = plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        );
        top.draw(&Text::new(
            "Accuracy per distance bin",
            (20, 23),
            TextStyle::from((FAMILY, 18).into_font()).pos(centre_left),
        ))
        .map_err(plot_err(path))?;
        let mut x = 280i32;
        let names: Vec<String> = labels
            .iter()
            .map(|l| {
                let frames = l.all.counts.frames;
                if l.scenarios == 1 {
                    format!("{} ({frames} frames)", l.label)
                } else {
                    format!("{} ({} scenarios, {frames} frames)", l.label, l.scenarios)
                }
            })
            .collect();
        // Entries as wide as their text (measured with the font); a legend that
        // would run past the right edge gets a smaller font.
        // An entry: the swatch and its gap, the text, the space before the next.
        let entry_w = |n: &str, style: &TextStyle| -> i32 {
            let tw = top
                .estimate_text_size(n, style)
                .map_or(9 * n.chars().count() as i32, |(tw, _)| tw as i32);
            28 + tw + 24
        };
        let room = w as i32 - x - 10;
        let at16 = TextStyle::from((FAMILY, 16).into_font());
        let size = match names.iter().map(|n| entry_w(n, &at16)).sum::<i32>() {
            need if need > room && need > 0 => (16.0 * room as f64 / need as f64).max(9.0),
            _ => 16.0,
        };
        let style = TextStyle::from((FAMILY, size).into_font()).pos(centre_left);
        for (k, (l, name)) in labels.iter().zip(&names).enumerate() {
            let c = colour_of(&l.label, k);
            top.draw(&Rectangle::new([(x, 14), (x + 18, 32)], c.filled()))
                .map_err(plot_err(path))?;
            top.draw(&Text::new(name.clone(), (x + 28, 23), style.clone()))
                .map_err(plot_err(path))?;
            x += entry_w(name, &style);
        }
        let halves = body.split_evenly((1, 2));
        for (i, half) in halves.iter().enumerate() {
            panel(half, &root, &labels, i == 0, path)?;
        }
        root.present().map_err(plot_err(path))?;
    }
    Ok(())
}
