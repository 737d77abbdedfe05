//! Side-by-side bird's-eye animations: one scenario under expert a, expert b and SoE in one
//! GIF, every plan coloured by the expert that produced it (the paper's qualitative figure).
//!
//! Small panels and a frame every few iterations keep the report stage cheap: the default
//! profile animates 112 test scenarios for each of two planners.

use crate::birdseye::{draw_label, draw_log_step, expert_path};
use crate::{RenderOptions, ReportError};
use plotters::prelude::*;
use soe_scenario::{Scenario, SimLog};
use std::path::Path;

/// Size and pace of the animations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimOptions {
    /// Width and height of one panel, px.
    pub panel_px: u32,
    /// Scale, px per metre.
    pub px_per_m: f64,
    /// Draw every `stride`-th iteration.
    pub stride: usize,
    /// Delay between frames, ms.
    pub frame_delay_ms: u32,
}

impl Default for AnimOptions {
    fn default() -> Self {
        // 10 Hz logs at stride 5: 2 frames a second of simulated time, shown in real time.
        Self { panel_px: 200, px_per_m: 3.0, stride: 5, frame_delay_ms: 500 }
    }
}

/// One panel: a label and the log it shows.
#[derive(Debug, Clone, Copy)]
pub struct Panel<'a> {
    /// Short label drawn in the panel's corner (capitals, '-' and '/').
    pub label: &'a str,
    /// The run; plans without an expert index are coloured as `default_expert`.
    pub log: &'a SimLog,
    /// The expert colour of a single planner's plans (0 for expert a, 1 for expert b).
    pub default_expert: Option<u8>,
}

/// A fixed 256-colour palette (a 6 x 6 x 6 cube and 40 greys) and a 15-bit RGB -> index table.
/// Per-frame colour quantisation (NeuQuant, plotters' GIF path) took three quarters of the
/// report's time; the renders use few colours, and the nearest cube colour is close enough.
fn palette() -> &'static (Vec<u8>, Vec<u8>) {
    static PALETTE: std::sync::OnceLock<(Vec<u8>, Vec<u8>)> = std::sync::OnceLock::new();
    PALETTE.get_or_init(|| {
        let mut pal = Vec::with_capacity(768);
        for r in 0..6u8 {
            for g in 0..6u8 {
                for b in 0..6u8 {
                    pal.extend([r * 51, g * 51, b * 51]);
                }
            }
        }
        for k in 0..40u32 {
            let v = (k * 255 / 39) as u8;
            pal.extend([v, v, v]);
        }
        let colours: Vec<[i32; 3]> = pal
            .chunks_exact(3)
            .map(|c| [i32::from(c[0]), i32::from(c[1]), i32::from(c[2])])
            .collect();
        let lut = (0..1usize << 15)
            .map(|key| {
                let q = |shift: usize| ((((key >> shift) & 31) << 3) | 4) as i32;
                let (r, g, b) = (q(10), q(5), q(0));
                let mut best = (i32::MAX, 0u8);
                for (i, c) in colours.iter().enumerate() {
                    let d = (c[0] - r).pow(2) + (c[1] - g).pow(2) + (c[2] - b).pow(2);
                    if d < best.0 {
                        best = (d, i as u8);
                    }
                }
                best.1
            })
            .collect();
        (pal, lut)
    })
}

/// Writes the panels side by side as one animated GIF (to a temporary name, then renamed).
/// The animation lasts as long as the longest run; a run that ended stays on its last step,
/// marked "END".
pub fn render_side_by_side(
    scenario: &Scenario,
    panels: &[Panel<'_>],
    out: &Path,
    opts: &AnimOptions,
) -> Result<(), ReportError> {
    let derr = |reason: String| ReportError::Draw { path: out.display().to_string(), reason };
    if panels.is_empty() {
        return Err(derr("no panel to draw".into()));
    }
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = out.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let logs: Vec<SimLog> = panels
        .iter()
        .map(|p| {
            let mut log = p.log.clone();
            for s in &mut log.steps {
                s.expert_index = s.expert_index.or(p.default_expert);
            }
            log
        })
        .collect();
    let n = logs.iter().map(|l| l.steps.len()).max().unwrap_or(0);
    let size = opts.panel_px;
    let ropts = RenderOptions {
        width_px: size,
        height_px: size,
        px_per_m: opts.px_per_m,
        stride: opts.stride,
        frame_delay_ms: opts.frame_delay_ms,
    };
    let path = expert_path(scenario);
    let (w, h) = (size * panels.len() as u32, size);
    let result = (|| -> Result<(), String> {
        let file = std::fs::File::create(&tmp).map_err(|e| e.to_string())?;
        let (pal, lut) = palette();
        let mut enc = gif::Encoder::new(std::io::BufWriter::new(file), w as u16, h as u16, pal)
            .map_err(|e| e.to_string())?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(|e| e.to_string())?;
        let mut rgb = vec![255u8; (w * h * 3) as usize];
        for it in (0..n).step_by(opts.stride.max(1)) {
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                let areas = root.split_evenly((1, panels.len()));
                for ((area, log), panel) in areas.iter().zip(&logs).zip(panels) {
                    draw_log_step(area, scenario, log, it, &path, &ropts)?;
                    draw_label(area, panel.label, 6, 6, 2, BLACK)?;
                    if it >= log.steps.len() {
                        draw_label(area, "END", 6, size as i32 - 22, 2, RGBColor(200, 0, 0))?;
                    }
                    area.draw(&Rectangle::new(
                        [(0, 0), (size as i32 - 1, size as i32 - 1)],
                        BLACK.stroke_width(1),
                    ))
                    .map_err(|e| e.to_string())?;
                }
                root.present().map_err(|e| e.to_string())?;
            }
            let indexed: Vec<u8> = rgb
                .chunks_exact(3)
                .map(|c| {
                    lut[(usize::from(c[0] >> 3) << 10)
                        | (usize::from(c[1] >> 3) << 5)
                        | usize::from(c[2] >> 3)]
                })
                .collect();
            let mut frame = gif::Frame::from_indexed_pixels(w as u16, h as u16, indexed, None);
            frame.delay = (opts.frame_delay_ms / 10).min(u32::from(u16::MAX)) as u16;
            enc.write_frame(&frame).map_err(|e| e.to_string())?;
        }
        let mut out = enc.into_inner().map_err(|e| e.to_string())?;
        std::io::Write::flush(&mut out).map_err(|e| e.to_string())?;
        Ok(())
    })();
    match result {
        Ok(()) => std::fs::rename(&tmp, out).map_err(|e| derr(format!("rename: {e}"))),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(derr(e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use soe_planners::{IdmPlanner, LogReplayPlanner};
    use soe_scenario::{AgentMode, builder};
    use soe_sim::{SimConfig, simulate};

    #[test]
    fn three_panels_make_one_gif_with_a_frame_per_stride() {
        let s = builder::busy_road_scenario(3);
        let cfg = SimConfig::nuplan(AgentMode::NonReactive);
        let a = simulate(&s, &mut IdmPlanner::default(), &cfg);
        let b = simulate(&s, &mut LogReplayPlanner, &cfg);
        let mut short = b.clone();
        short.steps.truncate(10);
        let dir = std::env::temp_dir().join(format!("soe-anim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("x.gif");
        let panels = [
            Panel { label: "A", log: &a, default_expert: Some(0) },
            Panel { label: "B", log: &b, default_expert: Some(1) },
            Panel { label: "SOE", log: &short, default_expert: None },
        ];
        let opts = AnimOptions { stride: 10, ..AnimOptions::default() };
        render_side_by_side(&s, &panels, &out, &opts).unwrap();
        let mut dec = gif::DecodeOptions::new();
        dec.set_color_output(gif::ColorOutput::Indexed);
        let mut d = dec.read_info(std::fs::File::open(&out).unwrap()).unwrap();
        assert_eq!((d.width() as u32, d.height() as u32), (3 * opts.panel_px, opts.panel_px));
        let mut frames = 0;
        while d.read_next_frame().unwrap().is_some() {
            frames += 1;
        }
        assert_eq!(frames, a.steps.len().max(b.steps.len()).div_ceil(10));
        assert!(
            !dir.read_dir().unwrap().any(|e| e
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains("tmp"))
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
