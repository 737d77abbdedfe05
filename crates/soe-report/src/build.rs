//! Writes `runs/P/report/`: reads the run's files, draws the figures and animations, copies
//! the downloads and writes `index.html` last (every file to a temporary name, then renamed),
//! so that an existing index.html never links a half-written asset.

use crate::anim::{AnimOptions, Panel, render_side_by_side};
use crate::page::{self, Assets};
use crate::results::{self, Results};
use crate::trace::TraceSet;
use crate::{ReportError, plots};
use rayon::prelude::*;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The roles of the trace files, in panel order, and their labels.
pub const ROLES: [(&str, &str); 3] = [("a", "A"), ("b", "B"), ("soe", "SOE")];

/// The agent modes animated and the suffix of their trace files (`a.json`, `a-r.json`).
pub const MODES: [(&str, &str); 2] = [("nr", ""), ("r", "-r")];

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSummary {
    /// The page.
    pub index: PathBuf,
    /// SVG figures written.
    pub figures: usize,
    /// Animations written.
    pub animations: usize,
    /// The notes shown on the page (what is absent and why).
    pub notes: Vec<String>,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ReportError + '_ {
    move |e| ReportError::Io { path: path.display().to_string(), reason: e.to_string() }
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    soe_scenario::write_atomic(path, bytes).map_err(io_err(path))
}

/// One animation to draw.
struct Job {
    planner: String,
    split: String,
    mode: &'static str,
    scenario: String,
    traces: [crate::Trace; 3],
    out: PathBuf,
    rel: String,
}

/// Reads `run_dir/traces/<planner>/{a,b,soe}<suffix>.json` (`mode`'s runs) and lists the
/// scenarios all three hold; a missing folder or file is a note, a malformed file an error.
fn animation_jobs(
    run_dir: &Path,
    out_dir: &Path,
    planner: &str,
    p: &results::PlannerResults,
    (mode, suffix): (&'static str, &str),
    notes: &mut Vec<String>,
) -> Result<Vec<Job>, ReportError> {
    let dir = run_dir.join("traces").join(planner);
    let files: Vec<PathBuf> =
        ROLES.iter().map(|(r, _)| dir.join(format!("{r}{suffix}.json"))).collect();
    let missing: Vec<String> =
        files.iter().filter(|f| !f.is_file()).map(|f| f.display().to_string()).collect();
    if !missing.is_empty() {
        notes.push(format!(
            "No CL-{} animations for {planner}: missing {} (the pipeline writes them at its test stage); those per-scenario rows have no animation links.",
            mode.to_uppercase(),
            missing.join(", ")
        ));
        return Ok(Vec::new());
    }
    let mut sets = Vec::with_capacity(3);
    for (f, (role, _)) in files.iter().zip(ROLES) {
        let set = TraceSet::read(f)?;
        let expected = match role {
            "a" => p.role("expert a"),
            "b" => p.role("expert b"),
            _ => p.role("soe"),
        };
        if expected.is_some_and(|e| e != set.policy) {
            notes.push(format!(
                "{}: policy {} is not the {role} of results.json ({}); animated anyway.",
                f.display(),
                set.policy,
                expected.unwrap_or("?")
            ));
        }
        sets.push(set);
    }
    let split = sets[0].split.clone();
    if sets.iter().any(|s| s.split != split) {
        return Err(ReportError::Invalid(format!(
            "{}: the trace files of {planner} cover different splits",
            dir.display()
        )));
    }
    let mut jobs = Vec::new();
    let rel_dir =
        if mode == "nr" { format!("anim/{planner}") } else { format!("anim/{planner}/{mode}") };
    for t in &sets[2].traces {
        let find =
            |k: usize| sets[k].traces.iter().find(|x| x.scenario_id == t.scenario_id).cloned();
        let (Some(a), Some(b)) = (find(0), find(1)) else { continue };
        let file = format!("{}.gif", t.scenario_id);
        jobs.push(Job {
            planner: planner.to_string(),
            split: split.clone(),
            mode,
            scenario: t.scenario_id.clone(),
            traces: [a, b, t.clone()],
            out: out_dir.join(&rel_dir).join(&file),
            rel: format!("{rel_dir}/{file}"),
        });
    }
    Ok(jobs)
}

fn draw_job(run_dir: &Path, job: &Job, opts: &AnimOptions) -> Result<(), ReportError> {
    let path = run_dir.join("data").join(&job.split).join(format!("{}.ron", job.scenario));
    let scenario = soe_scenario::load_scenario(&path)
        .map_err(|e| ReportError::Invalid(format!("animation of {}: {e}", job.scenario)))?;
    let logs = job.traces.iter().map(|t| t.to_log(&scenario)).collect::<Result<Vec<_>, _>>()?;
    let panels: Vec<Panel<'_>> = logs
        .iter()
        .zip(ROLES)
        .enumerate()
        .map(|(i, (log, (_, label)))| Panel {
            label,
            log,
            default_expert: (i < 2).then_some(i as u8),
        })
        .collect();
    render_side_by_side(&scenario, &panels, &job.out, opts)
}

/// Writes the report of the pipeline run in `run_dir` to `run_dir/report/` and returns what
/// it wrote. `results.json` is required; `scores.csv`, `timings.json` and `traces/` are shown
/// when present, their absence noted on the page.
pub fn write_report(run_dir: &Path, anim: &AnimOptions) -> Result<ReportSummary, ReportError> {
    let out = run_dir.join("report");
    let results_path = run_dir.join("results.json");
    let res = Results::read(&results_path)?;
    let mut notes = Vec::new();
    let mut assets = Assets::default();
    let scores_path = run_dir.join("scores.csv");
    let scores = if scores_path.is_file() {
        results::read_scores(&scores_path)?
    } else {
        notes.push(format!("{} is missing: no per-scenario tables.", scores_path.display()));
        Vec::new()
    };
    let timings_path = run_dir.join("timings.json");
    let timings = if timings_path.is_file() {
        results::read_timings(&timings_path)?
    } else {
        notes.push(format!("{} is missing: no planner times.", timings_path.display()));
        Default::default()
    };
    std::fs::create_dir_all(&out).map_err(io_err(&out))?;
    for (src, name) in [
        (&results_path, "results.json"),
        (&scores_path, "scores.csv"),
        (&timings_path, "timings.json"),
    ] {
        if src.is_file() {
            let bytes = std::fs::read(src).map_err(io_err(src))?;
            write(&out.join(name), &bytes)?;
            assets.downloads.push((name.to_string(), name.to_string()));
        }
    }
    let absent: Vec<&str> = res
        .planners
        .values()
        .next()
        .map(|p| {
            [
                ("triples", p.triples.is_none()),
                ("ablation", p.ablation.is_none()),
                ("robustness", p.robustness.is_none()),
            ]
            .into_iter()
            .filter_map(|(n, a)| a.then_some(n))
            .collect()
        })
        .unwrap_or_default();
    if !absent.is_empty() {
        notes.push(format!(
            "Not in this run: {} (stages behind --with, on in the paper profile).",
            absent.join(", ")
        ));
    }
    let mut figures = 0;
    let mut jobs = Vec::new();
    for (name, p) in &res.planners {
        let fig_dir = out.join("fig");
        let mut put = |kind: &str, svg: String| -> Result<(), ReportError> {
            let file = format!("fig/{name}-{kind}.svg");
            write(&fig_dir.join(format!("{name}-{kind}.svg")), svg.as_bytes())?;
            assets.figures.entry(name.clone()).or_default().insert(kind.to_string(), file);
            figures += 1;
            Ok(())
        };
        put("matrix", plots::matrix_heatmap(name, &p.models, &p.matrix)?)?;
        let sel = format!("{} CL-{}", p.select_split, p.select_mode.to_uppercase());
        let other =
            format!("{} CL-{}", p.select_split, if p.select_mode == "nr" { "R" } else { "NR" });
        put(
            "curves",
            plots::epoch_curves(&format!("{name}: per-epoch scores x100"), &p.runs, &sel, &other)?,
        )?;
        if !p.n_sweep.is_empty() {
            let best = p.pairs_best();
            let diag = |i: usize| p.matrix.get(i).and_then(|r| r.get(i)).copied();
            let (a, b) = (best.and_then(|q| diag(q.a)), best.and_then(|q| diag(q.b)));
            put(
                "n_sweep",
                plots::n_sweep(&format!("{name}: chosen pair under Period(n)"), &p.n_sweep, a, b)?,
            )?;
        }
        if !p.per_family.is_empty() {
            let families: Vec<String> = p
                .per_family
                .values()
                .flat_map(|m| m.keys().cloned())
                .collect::<BTreeSet<_>>()
                .into_iter()
                .collect();
            let score = |m: &str, f: &str| p.per_family.get(m).and_then(|x| x.get(f)).copied();
            put(
                "families",
                plots::family_heatmap(
                    &format!("{name}: per family, selection split"),
                    &p.models,
                    &families,
                    &score,
                )?,
            )?;
        }
        for (kind, svg) in crate::experiments::figures(name, p)? {
            put(kind, svg)?;
        }
        for m in MODES {
            jobs.extend(animation_jobs(run_dir, &out, name, p, m, &mut notes)?);
        }
    }
    let anim_dir = out.join("anim");
    if anim_dir.exists() {
        std::fs::remove_dir_all(&anim_dir).map_err(io_err(&anim_dir))?;
    }
    for j in &jobs {
        if let Some(d) = j.out.parent() {
            std::fs::create_dir_all(d).map_err(io_err(d))?;
        }
    }
    jobs.par_iter().map(|j| draw_job(run_dir, j, anim)).collect::<Result<Vec<()>, _>>()?;
    for j in &jobs {
        assets
            .animations
            .entry(j.planner.clone())
            .or_default()
            .insert((j.split.clone(), j.mode.to_string(), j.scenario.clone()), j.rel.clone());
    }
    assets.notes = notes.clone();
    let html = page::render(&res, &scores, &timings, &assets);
    let index = out.join("index.html");
    write(&index, html.as_bytes())?;
    Ok(ReportSummary { index, figures, animations: jobs.len(), notes })
}
