//! `cargo xtask render`: a bird's-eye PNG at one time or a GIF of the whole run.

use anyhow::{Context, Result, bail};
use clap::Args;
use soe_report::{RenderOptions, render_gif, render_png};
use soe_scenario::io;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The scenario file.
    #[arg(long)]
    pub scenario: PathBuf,
    /// A SimLog of that scenario; without it the expert log is drawn.
    #[arg(long)]
    pub simlog: Option<PathBuf>,
    /// Time after t0 in seconds (PNG only).
    #[arg(long, default_value_t = 0.0)]
    pub t: f64,
    /// Output .png (one frame) or .gif (the whole run).
    #[arg(long)]
    pub out: PathBuf,
    /// Scale in pixels per metre.
    #[arg(long, default_value_t = 8.0)]
    pub px_per_m: f64,
    /// Image size in pixels (square).
    #[arg(long, default_value_t = 800)]
    pub size: u32,
}

pub fn run(a: &RenderArgs) -> Result<()> {
    let scenario = io::load_scenario(&a.scenario)?;
    let log = a.simlog.as_deref().map(io::load_simlog).transpose()?;
    if let (Some(l), Some(p)) = (&log, &a.simlog)
        && l.scenario_id != scenario.id
    {
        bail!("{}: SimLog is of scenario '{}', not '{}'", p.display(), l.scenario_id, scenario.id);
    }
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
    }
    let opts = RenderOptions {
        width_px: a.size,
        height_px: a.size,
        px_per_m: a.px_per_m,
        ..RenderOptions::default()
    };
    match a.out.extension().and_then(|e| e.to_str()) {
        Some("png") => render_png(&scenario, log.as_ref(), a.t, &a.out, &opts)?,
        Some("gif") => render_gif(&scenario, log.as_ref(), &a.out, &opts)?,
        _ => bail!("{}: the output must end in .png or .gif", a.out.display()),
    }
    println!("wrote {}", a.out.display());
    Ok(())
}
