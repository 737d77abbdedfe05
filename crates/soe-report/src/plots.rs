//! The report's figures as SVG strings (plotters' SVG backend): the m x m matrix and the
//! per-family scores as coloured grids, the per-epoch open-loop vs closed-loop curves and the
//! n sweep. SVG keeps the page sharp at any zoom and its numbers searchable.

use crate::ReportError;
use crate::results::{RunResult as Run, SweepRow as SweepPoint};
use plotters::coord::types::{RangedCoordf64, RangedCoordu32};
use plotters::prelude::*;

/// The epoch-curve and n-sweep charts: integer x (epoch, n), score on y.
type LineChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordu32, RangedCoordf64>>;

/// A labelled line (with a dot per point when `dots`) and its legend entry.
fn labelled_line(
    chart: &mut LineChart<'_, '_>,
    pts: Vec<(u32, f64)>,
    label: &str,
    colour: RGBColor,
    width: u32,
    dots: bool,
) -> Result<(), String> {
    chart
        .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(width)))
        .map_err(|x| x.to_string())?
        .label(label)
        .legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(width))
        });
    if dots {
        chart
            .draw_series(pts.iter().map(|&(x, y)| Circle::new((x, y), 3, colour.filled())))
            .map_err(|x| x.to_string())?;
    }
    Ok(())
}

/// The legend box, styled alike on every chart.
fn legend<'a>(chart: &mut LineChart<'a, 'a>, position: SeriesLabelPosition) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 11))
        .draw()
        .map_err(|x| x.to_string())
}

fn err(what: &str) -> impl Fn(String) -> ReportError + '_ {
    move |reason| ReportError::Draw { path: format!("{what}.svg"), reason }
}

/// A colour between `lo` and `hi` at `t` in [0, 1].
fn lerp(lo: RGBColor, hi: RGBColor, t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let f = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * t).round() as u8;
    RGBColor(f(lo.0, hi.0), f(lo.1, hi.1), f(lo.2, hi.2))
}

const NEG: RGBColor = RGBColor(202, 0, 32);
const POS: RGBColor = RGBColor(5, 113, 176);
const MID: RGBColor = RGBColor(247, 247, 247);

/// Diverging colour of `d` on a scale symmetric to `max_abs`: red below 0, blue above.
pub fn diverging(d: f64, max_abs: f64) -> (u8, u8, u8) {
    let t = if max_abs > 0.0 { d / max_abs } else { 0.0 };
    let c = if t < 0.0 { lerp(MID, NEG, -t) } else { lerp(MID, POS, t) };
    (c.0, c.1, c.2)
}

/// Black or white, whichever contrasts more with `fill` (WCAG relative luminance): the text on
/// a dark heatmap cell is white.
pub fn text_on(fill: RGBColor) -> RGBColor {
    let lin = |c: u8| {
        let c = f64::from(c) / 255.0;
        if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
    };
    let l = 0.2126 * lin(fill.0) + 0.7152 * lin(fill.1) + 0.0722 * lin(fill.2);
    // Contrast with black (l + 0.05) / 0.05 against white 1.05 / (l + 0.05).
    if (l + 0.05) / 0.05 >= 1.05 / (l + 0.05) { BLACK } else { WHITE }
}

/// A curve: legend label, colour and the value it takes of a record.
type Series<'a, T, V> = (&'a str, RGBColor, fn(&T) -> V);

/// A labelled grid of coloured cells with a text per cell.
struct Grid<'a> {
    title: &'a str,
    row_title: &'a str,
    col_title: &'a str,
    rows: &'a [String],
    cols: &'a [String],
    fill: &'a dyn Fn(usize, usize) -> Option<RGBColor>,
    text: &'a dyn Fn(usize, usize) -> String,
}

fn grid_svg(g: &Grid<'_>, what: &str) -> Result<String, ReportError> {
    let cell_w = 74i32;
    let cell_h = 30i32;
    let left = 12 + 7 * g.rows.iter().map(|r| r.len()).max().unwrap_or(4).max(4) as i32;
    let top = 64i32;
    let w = (left + cell_w * g.cols.len() as i32 + 16) as u32;
    let h = (top + cell_h * g.rows.len() as i32 + 16) as u32;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<std::io::Error>| x.to_string();
        let draw = || -> Result<(), String> {
            root.fill(&WHITE).map_err(e)?;
            let big = ("sans-serif", 15).into_font().color(&BLACK);
            let small = ("sans-serif", 12).into_font().color(&BLACK);
            root.draw_text(g.title, &big, (8, 6)).map_err(e)?;
            root.draw_text(g.col_title, &small, (left, 26)).map_err(e)?;
            root.draw_text(g.row_title, &small, (8, top - 16)).map_err(e)?;
            for (j, c) in g.cols.iter().enumerate() {
                let x = left + j as i32 * cell_w;
                let label: String = c.chars().take(11).collect();
                root.draw_text(&label, &small, (x + 3, top - 16)).map_err(e)?;
            }
            for (i, r) in g.rows.iter().enumerate() {
                let y = top + i as i32 * cell_h;
                root.draw_text(r, &small, (8, y + 9)).map_err(e)?;
                for j in 0..g.cols.len() {
                    let x = left + j as i32 * cell_w;
                    let rect = [(x, y), (x + cell_w - 2, y + cell_h - 2)];
                    let fill = (g.fill)(i, j).unwrap_or(RGBColor(220, 220, 220));
                    root.draw(&Rectangle::new(rect, fill.filled())).map_err(e)?;
                    let font = ("sans-serif", 12).into_font().color(&text_on(fill));
                    root.draw_text(&(g.text)(i, j), &font, (x + 6, y + 9)).map_err(e)?;
                }
            }
            root.present().map_err(e)
        };
        draw().map_err(err(what))?;
    }
    Ok(out)
}

/// The m x m matrix (x100), each cell coloured by its difference to the mean of the diagonal
/// (blue: better than the average single model, red: worse); the diagonal is outlined by
/// its own label "(single)".
pub fn matrix_heatmap(
    title: &str,
    models: &[String],
    matrix: &[Vec<f64>],
) -> Result<String, ReportError> {
    let m = models.len();
    let diag_mean = if m == 0 { 0.0 } else { (0..m).map(|i| matrix[i][i]).sum::<f64>() / m as f64 };
    let max_abs = matrix.iter().flatten().map(|v| (v - diag_mean).abs()).fold(0.0, f64::max);
    let fill = |i: usize, j: usize| {
        let (r, g, b) = diverging(matrix[i][j] - diag_mean, max_abs);
        Some(RGBColor(r, g, b))
    };
    let text = |i: usize, j: usize| {
        let v = matrix[i][j] * 100.0;
        let d = (matrix[i][j] - diag_mean) * 100.0;
        if i == j { format!("{v:.1} (single)") } else { format!("{v:.1} ({d:+.1})") }
    };
    let t = format!("{title}: mean of the diagonal {:.1}", diag_mean * 100.0);
    grid_svg(
        &Grid {
            title: &t,
            row_title: "a \u{2193}",
            col_title: "b \u{2192} (a plans n-1 of every n calls, b one)",
            rows: models,
            cols: models,
            fill: &fill,
            text: &text,
        },
        "matrix",
    )
}

/// Mean score (x100) per scenario family (rows) and model (columns), white 0 to blue 100.
pub fn family_heatmap(
    title: &str,
    models: &[String],
    families: &[String],
    score: &dyn Fn(&str, &str) -> Option<f64>,
) -> Result<String, ReportError> {
    let fill = |i: usize, j: usize| score(&models[j], &families[i]).map(|v| lerp(MID, POS, v));
    let text = |i: usize, j: usize| {
        score(&models[j], &families[i]).map_or("-".to_string(), |v| format!("{:.1}", v * 100.0))
    };
    grid_svg(
        &Grid {
            title,
            row_title: "family",
            col_title: "model",
            rows: families,
            cols: models,
            fill: &fill,
            text: &text,
        },
        "families",
    )
}

/// Per-epoch curves of each run: open-loop score and the closed-loop scores (selection mode,
/// and the other mode where the curves stage ran), one panel per run.
pub fn epoch_curves(
    title: &str,
    runs: &[Run],
    select_label: &str,
    other_label: &str,
) -> Result<String, ReportError> {
    let panel = (300u32, 240u32);
    let mut out = String::new();
    {
        let n = runs.len().max(1) as u32;
        let root =
            SVGBackend::with_string(&mut out, (panel.0 * n, panel.1 + 30)).into_drawing_area();
        let e = |x: String| ReportError::Draw { path: "curves.svg".into(), reason: x };
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        root.draw_text(title, &("sans-serif", 15).into_font().color(&BLACK), (8, 6))
            .map_err(|x| e(x.to_string()))?;
        let body = root.margin(30, 0, 0, 0);
        let areas = body.split_evenly((1, n as usize));
        for (run, area) in runs.iter().zip(&areas) {
            let max_epoch = run.epochs.iter().map(|p| p.epoch as u32).max().unwrap_or(1).max(2);
            let mut chart = ChartBuilder::on(area)
                .caption(format!("seed {} (selected {})", run.seed, run.best), ("sans-serif", 12))
                .margin(6)
                .x_label_area_size(26)
                .y_label_area_size(34)
                .build_cartesian_2d(1u32..max_epoch, 0f64..100f64)
                .map_err(|x| e(x.to_string()))?;
            chart
                .configure_mesh()
                .x_desc("epoch")
                .x_labels(max_epoch as usize)
                .y_labels(6)
                .light_line_style(WHITE)
                .label_style(("sans-serif", 11))
                .draw()
                .map_err(|x| e(x.to_string()))?;
            let series: [Series<'_, crate::results::EpochRow, Option<f64>>; 5] = [
                ("open loop (OLS)", RGBColor(27, 158, 119), |p| Some(p.val_ols)),
                (select_label, RGBColor(5, 113, 176), |p| Some(p.cl_select)),
                (other_label, RGBColor(202, 0, 32), |p| p.cl_other),
                ("val CL-NR", RGBColor(117, 112, 179), |p| p.val_nr),
                ("val CL-R", RGBColor(230, 120, 0), |p| p.val_r),
            ];
            for (label, colour, get) in series {
                let pts: Vec<(u32, f64)> = run
                    .epochs
                    .iter()
                    .filter_map(|p| {
                        get(p).filter(|v| v.is_finite()).map(|v| (p.epoch as u32, v * 100.0))
                    })
                    .collect();
                if pts.is_empty() {
                    continue;
                }
                labelled_line(&mut chart, pts, label, colour, 2, true).map_err(e)?;
            }
            legend(&mut chart, SeriesLabelPosition::LowerRight).map_err(e)?;
        }
        root.present().map_err(|x| e(x.to_string()))?;
    }
    Ok(out)
}

/// The chosen pair's score and theta against the period n, with the two experts' own scores.
pub fn n_sweep(
    title: &str,
    points: &[SweepPoint],
    expert_a: Option<f64>,
    expert_b: Option<f64>,
) -> Result<String, ReportError> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (520, 300)).into_drawing_area();
        let e = |x: String| ReportError::Draw { path: "n_sweep.svg".into(), reason: x };
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        let lo_n = points.iter().map(|p| p.n as u32).min().unwrap_or(1);
        let hi_n = points.iter().map(|p| p.n as u32).max().unwrap_or(2).max(lo_n + 1);
        let vals = points
            .iter()
            .flat_map(|p| [p.score, p.theta])
            .chain(expert_a)
            .chain(expert_b)
            .map(|v| v * 100.0);
        let (ymin, ymax) = vals.fold((0.0f64, 10.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let pad = (ymax - ymin) * 0.08 + 1.0;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 14))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(lo_n..hi_n, (ymin - pad)..(ymax + pad))
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("period n (a plans n-1 of every n calls)")
            .y_desc("score x100")
            .x_labels((hi_n - lo_n + 1) as usize)
            .light_line_style(WHITE)
            .label_style(("sans-serif", 11))
            .draw()
            .map_err(|x| e(x.to_string()))?;
        let series: [Series<'_, SweepPoint, f64>; 2] = [
            ("SoE score", RGBColor(5, 113, 176), |p| p.score * 100.0),
            ("theta", RGBColor(202, 0, 32), |p| p.theta * 100.0),
        ];
        for (label, colour, get) in series {
            let pts: Vec<(u32, f64)> = points.iter().map(|p| (p.n as u32, get(p))).collect();
            labelled_line(&mut chart, pts, label, colour, 2, true).map_err(e)?;
        }
        for (label, colour, v) in [
            ("expert a alone", RGBColor(230, 97, 1), expert_a),
            ("expert b alone", RGBColor(94, 60, 153), expert_b),
        ] {
            let Some(v) = v else { continue };
            let flat = vec![(lo_n, v * 100.0), (hi_n, v * 100.0)];
            labelled_line(&mut chart, flat, label, colour, 1, false).map_err(e)?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight).map_err(e)?;
        root.present().map_err(|x| e(x.to_string()))?;
    }
    Ok(out)
}

/// Horizontal bars, one per labelled value (x100), blue above zero and red below, each with
/// its value printed; `note` goes under the title.
pub fn bars(title: &str, note: &str, rows: &[(String, f64)]) -> Result<String, ReportError> {
    let row_h = 22i32;
    let left = 12 + 7 * rows.iter().map(|r| r.0.len()).max().unwrap_or(4).max(4) as i32;
    let bar_w = 300i32;
    let top = 52i32;
    let (w, h) = ((left + bar_w + 90) as u32, (top + row_h * rows.len() as i32 + 12) as u32);
    let lo = rows.iter().map(|r| r.1).fold(0.0f64, f64::min);
    let hi = rows.iter().map(|r| r.1).fold(0.0f64, f64::max);
    let span = (hi - lo).max(1e-9);
    let x_of = |v: f64| left + ((v - lo) / span * f64::from(bar_w)).round() as i32;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<std::io::Error>| x.to_string();
        let draw = || -> Result<(), String> {
            root.fill(&WHITE).map_err(e)?;
            let small = ("sans-serif", 12).into_font().color(&BLACK);
            root.draw_text(title, &("sans-serif", 15).into_font().color(&BLACK), (8, 6))
                .map_err(e)?;
            root.draw_text(note, &small.color(&RGBColor(85, 85, 85)), (8, 28)).map_err(e)?;
            let zero = x_of(0.0);
            for (i, (label, v)) in rows.iter().enumerate() {
                let y = top + i as i32 * row_h;
                root.draw_text(label, &small, (8, y + 4)).map_err(e)?;
                let x = x_of(*v);
                let colour = if *v < 0.0 { NEG } else { POS };
                let rect = [(zero.min(x), y), (zero.max(x).max(zero.min(x) + 1), y + row_h - 6)];
                root.draw(&Rectangle::new(rect, colour.filled())).map_err(e)?;
                let text = format!("{:+.1}", v * 100.0);
                root.draw_text(&text, &small, (left + bar_w + 8, y + 4)).map_err(e)?;
            }
            root.draw(&PathElement::new(
                vec![(zero, top - 4), (zero, top + row_h * rows.len() as i32)],
                BLACK.stroke_width(1),
            ))
            .map_err(e)?;
            root.present().map_err(e)
        };
        draw().map_err(err("bars"))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_on_dark_cells_is_white() {
        assert_eq!(text_on(POS), WHITE);
        assert_eq!(text_on(NEG), WHITE);
        assert_eq!(text_on(MID), BLACK);
        assert_eq!(text_on(lerp(MID, POS, 0.2)), BLACK);
        // The darkest cell of a heatmap gets white text in the SVG.
        let names = vec!["m0".to_string(), "m1".to_string()];
        let svg = matrix_heatmap("t", &names, &[vec![0.2, 0.5], vec![0.1, 0.4]]).unwrap();
        let cell = svg.split("50.0 (+20.0)").next().unwrap();
        let tag = &cell[cell.rfind("<text").unwrap()..];
        assert!(tag.contains("#FFFFFF") || tag.contains("rgb(255,255,255)"), "{tag}");
    }

    #[test]
    fn bars_print_every_value_with_its_sign() {
        let rows = vec![("x,y,z".to_string(), 0.012), ("y,z,x".to_string(), -0.034)];
        let svg = bars("triples", "theta x100", &rows).unwrap();
        assert!(svg.contains("+1.2") && svg.contains("-3.4") && svg.contains("y,z,x"));
        let (r, g, b) = (NEG.0, NEG.1, NEG.2);
        assert!(
            svg.contains(&format!("#{r:02X}{g:02X}{b:02X}"))
                || svg.contains(&format!("rgb({r},{g},{b})")),
            "{svg}"
        );
    }

    #[test]
    fn heatmap_prints_each_cell_and_colours_by_the_diagonal_mean() {
        let names = vec!["m0".to_string(), "m1".to_string()];
        let m = vec![vec![0.2, 0.5], vec![0.1, 0.4]];
        let svg = matrix_heatmap("t", &names, &m).unwrap();
        assert!(svg.starts_with("<svg"));
        // Diagonal mean 0.3: the cell 0.5 is +20.0, the cell 0.1 is -20.0, the strongest of each sign.
        assert!(svg.contains("50.0 (+20.0)") && svg.contains("10.0 (-20.0)"));
        assert!(svg.contains("mean of the diagonal 30.0"));
        let (r, g, b) = diverging(0.2, 0.2);
        assert!(
            svg.contains(&format!("#{r:02X}{g:02X}{b:02X}"))
                || svg.contains(&format!("rgb({r},{g},{b})")),
            "{svg}"
        );
    }

    #[test]
    fn curves_and_sweep_draw_what_is_there() {
        use crate::results::EpochRow as Epoch;
        let runs = vec![Run {
            seed: 3,
            best: "x-s3e2".into(),
            epochs: (1..=3)
                .map(|k| Epoch {
                    epoch: k,
                    train_loss: 1.0,
                    val_loss: 1.0,
                    val_ade: 1.0,
                    val_ols: 0.1 * k as f64,
                    cl_select: 0.2,
                    cl_other: None,
                    val_nr: None,
                    val_r: None,
                })
                .collect(),
        }];
        let svg = epoch_curves("c", &runs, "CL-NR", "CL-R").unwrap();
        assert!(svg.contains("seed 3 (selected x-s3e2)") && svg.contains("CL-NR"));
        assert!(!svg.contains("CL-R"), "an absent curve gets no legend entry");
        let pts: Vec<SweepPoint> =
            (2..5).map(|n| SweepPoint { n, score: 0.3, theta: -0.01, lambda: None }).collect();
        let svg = n_sweep("s", &pts, Some(0.31), None).unwrap();
        assert!(svg.contains("expert a alone") && !svg.contains("expert b alone"));
    }
}
