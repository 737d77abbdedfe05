//! The HTML of the report: one self-contained page (inline CSS and a little inline JS, no
//! network), every number formatted from the run's files. Cells that tests and readers look
//! up carry a `data-cell` key, e.g. `t1/raster/soe/test-nr`.

use crate::html::figure;
pub use crate::html::{Assets, esc, pct};
use crate::results::{PlannerResults, Results, ScoreCsvRow as ScoreRow, TableRow, Timings};
use std::fmt::Write as _;

/// A mean that may be undefined (NaN: an empty set) as a dash.
fn opt_pct(v: f64) -> String {
    if v.is_finite() { pct(v) } else { "–".to_string() }
}

/// Builds the page.
pub fn render(
    results: &Results,
    scores: &[ScoreRow],
    timings: &Timings,
    assets: &Assets,
) -> String {
    let mut h = String::new();
    let title = format!("soe report: profile {}", results.profile);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src 'self' file:; \
         style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\
         <title>{}</title><style>{CSS}</style></head><body>\n<h1>{}</h1>\n",
        esc(&title),
        esc(&title)
    );
    let c = &results.config;
    let _ = writeln!(
        h,
        "<p id=\"meta\">world <code>{}</code> ({}); {} seeds per planner; selection on <b>{}</b> in \
         CL-{}; SoE period {}; reported on {}. Scores are nuPlan CLS x100.</p>",
        esc(&results.world_hash),
        esc(&results.generator_version),
        c.seeds,
        esc(&c.select_split),
        mode_label(&c.select_mode),
        c.period,
        esc(&c.test_splits.join(", "))
    );
    if !assets.downloads.is_empty() {
        h.push_str("<p id=\"downloads\">Download: ");
        for (i, (label, file)) in assets.downloads.iter().enumerate() {
            let sep = if i > 0 { " · " } else { "" };
            let _ = write!(h, "{sep}<a href=\"{}\" download>{}</a>", esc(file), esc(label));
        }
        h.push_str("</p>\n");
    }
    for n in &assets.notes {
        let _ = writeln!(h, "<p class=\"note\">{}</p>", esc(n));
    }
    h.push_str("<nav>");
    h.push_str("<a href=\"#table1\">Table 1</a>");
    for p in results.planners.keys() {
        let _ = write!(h, " · <a href=\"#{0}\">{0}</a>", esc(p));
    }
    h.push_str("</nav>\n");
    table1(&mut h, results, timings);
    for (name, p) in &results.planners {
        planner_section(&mut h, name, p, results, scores, assets);
    }
    let _ = write!(h, "<script>{JS}</script>\n</body></html>\n");
    h
}

fn mode_label(m: &str) -> &'static str {
    match m {
        "nr" => "NR",
        "r" => "R",
        _ => "?",
    }
}

/// "test-nr" -> "test CL-NR".
fn key_label(k: &str) -> String {
    match k.rsplit_once('-') {
        Some((split, mode)) => format!("{split} CL-{}", mode_label(mode)),
        None => k.to_string(),
    }
}

fn table1(h: &mut String, r: &Results, timings: &Timings) {
    let mut keys: Vec<&String> = r
        .planners
        .values()
        .flat_map(|p| p.table.iter())
        .chain(&r.baselines)
        .flat_map(|row| row.scores.keys())
        .collect();
    keys.sort();
    keys.dedup();
    h.push_str("<section id=\"table1\"><h2>Table 1: closed-loop scores</h2>\n<table class=\"t1\"><thead><tr><th>planner</th><th>row</th><th>policy</th>");
    for k in &keys {
        let _ = write!(h, "<th>{}</th>", esc(&key_label(k)));
    }
    h.push_str("<th>ms/step</th></tr></thead><tbody>\n");
    let mut row = |group: &str, tkey: &str, t: &TableRow| {
        let ms = timings.get(tkey).and_then(|m| m.get(&t.planner)).copied().flatten();
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td><code>{}</code></td>",
            esc(group),
            esc(&t.kind),
            esc(&t.planner)
        );
        for k in &keys {
            let cell = format!("t1/{group}/{}/{k}", t.kind);
            let v = t.scores.get(*k).copied().unwrap_or(f64::NAN);
            let _ = write!(h, "<td class=\"num\" data-cell=\"{}\">{}</td>", esc(&cell), opt_pct(v));
        }
        let ms = ms.map_or_else(|| "–".to_string(), |v| format!("{v:.2}"));
        let _ = writeln!(h, "<td class=\"num\">{ms}</td></tr>");
    };
    for (name, p) in &r.planners {
        for t in &p.table {
            row(name, name, t);
        }
    }
    for t in &r.baselines {
        row("baseline", "baselines", t);
    }
    h.push_str("</tbody></table>\n<p class=\"caption\">Mean CLS x100 per split and agent mode; the SoE and its experts were chosen on the selection split, never on these. ms/step: planner wall time per scenario-step (batched), from timings.json.</p></section>\n");
}

fn interval(ci: Option<crate::results::Interval>) -> String {
    ci.map_or_else(String::new, |c| {
        format!(" [{}, {}] ({:.0} %)", pct(c.lo), pct(c.hi), c.level * 100.0)
    })
}

fn planner_section(
    h: &mut String,
    name: &str,
    p: &PlannerResults,
    r: &Results,
    scores: &[ScoreRow],
    assets: &Assets,
) {
    let _ = writeln!(h, "<section id=\"{0}\"><h2>{0}</h2>", esc(name));
    let _ = writeln!(
        h,
        "<p>Selected models (best closed-loop epoch per run on {} CL-{}): {}. Chosen SoE: <code>{}</code>; single best: <code>{}</code>.</p>",
        esc(&p.select_split),
        mode_label(&p.select_mode),
        p.models.iter().map(|m| format!("<code>{}</code>", esc(m))).collect::<Vec<_>>().join(", "),
        esc(&p.chosen),
        esc(&p.single_best)
    );
    h.push_str("<h3>The m x m matrix</h3>\n");
    figure(
        h,
        assets,
        name,
        "matrix",
        "Mean score x100 on the selection split; row a plans n-1 of every n calls, column b one; colour: difference to the mean of the diagonal (the single models).",
    );
    let _ = writeln!(
        h,
        "<p class=\"stat\">lambda = <span data-cell=\"lambda/{}\">{}</span>{}: mean of the SoE policies minus mean of the experts.</p>",
        esc(name),
        pct(p.stats.lambda),
        interval(p.stats.lambda_ci)
    );
    h.push_str("<table class=\"pairs\"><thead><tr><th>a</th><th>b</th><th>SoE score</th><th>theta</th><th>theta interval</th></tr></thead><tbody>\n");
    for (i, q) in p.stats.pairs.iter().enumerate() {
        let cls = if i == p.stats.best { " class=\"best\"" } else { "" };
        let theta = format!("{:+.1}", q.theta * 100.0);
        let _ = writeln!(
            h,
            "<tr{cls}><td><code>{}</code></td><td><code>{}</code></td><td class=\"num\">{}</td><td class=\"num\" data-cell=\"theta/{}/{}/{}\">{}</td><td>{}</td></tr>",
            esc(&p.models[q.a]),
            esc(&p.models[q.b]),
            pct(q.score),
            esc(name),
            q.a,
            q.b,
            theta,
            interval(q.theta_ci).trim()
        );
    }
    h.push_str("</tbody></table>\n<p class=\"caption\">theta(a, b) = f(SoE(a, b)) - max(f(a), f(b)), x100, with paired bootstrap intervals over scenarios; the chosen pair is highlighted.</p>\n");
    if let Some(t) = &p.stats.best_vs_better_expert {
        let better = p.models.get(p.stats.better_expert).map_or("?", |s| s);
        let _ = writeln!(
            h,
            "<p class=\"stat\">Chosen pair against its better expert <code>{}</code> on {} scenarios: mean difference {:+.1}{}, wins/losses/ties {}/{}/{}, sign-flip p = {:.3}.</p>",
            esc(better),
            t.n,
            t.mean_diff * 100.0,
            interval(Some(t.ci)),
            t.wins,
            t.losses,
            t.ties,
            t.p_value
        );
    }
    if let Some(t) = &p.transfer {
        transfer(h, name, p, t);
    }
    h.push_str("<h3>Open loop against closed loop, per epoch</h3>\n");
    figure(
        h,
        assets,
        name,
        "curves",
        "Per run and epoch: open-loop score (train-val samples) and closed-loop scores, x100.",
    );
    let other_present = p.runs.iter().flat_map(|r| &r.epochs).any(|e| e.cl_other.is_some());
    if !other_present {
        let other = if p.select_mode == "nr" { "CL-R" } else { "CL-NR" };
        let _ = writeln!(
            h,
            "<p class=\"note\">The {other} curve is absent: the curves stage did not run (config.curve_seeds = {}; enable it with <code>--with curves</code>). Only the selection mode CL-{} has per-epoch closed-loop scores.</p>",
            r.config.curve_seeds,
            mode_label(&p.select_mode)
        );
    }
    if !p.runs.iter().flat_map(|r| &r.epochs).any(|e| e.val_nr.is_some()) {
        let _ = writeln!(
            h,
            "<p class=\"note\">No per-epoch CL-NR/CL-R curves on <code>val</code>: the val-curves stage did not run (enable it with <code>--with val-curves</code>).</p>"
        );
    }
    h.push_str("<h3>Period sweep</h3>\n");
    if p.n_sweep.is_empty() {
        h.push_str("<p class=\"note\">No n sweep in this run.</p>\n");
    } else {
        figure(
            h,
            assets,
            name,
            "n_sweep",
            "The chosen pair under Period(n) on the selection split, with the experts' own scores.",
        );
    }
    h.push_str("<h3>Scores per scenario family</h3>\n");
    figure(
        h,
        assets,
        name,
        "families",
        "Mean score x100 of each of the m selected models per family, selection split.",
    );
    crate::experiments::section(h, name, p, assets);
    seed_overlap(h, p);
    failure_sets(h, name, p);
    crate::scenarios::scenario_table(h, name, p, scores, assets);
    h.push_str("</section>\n");
}

/// Does the choice made on the selection split hold on held-out scenarios?
fn transfer(h: &mut String, name: &str, p: &PlannerResults, heldout: &crate::results::Transfer) {
    let t = &heldout.result;
    let rho =
        if t.spearman.is_finite() { format!("{:+.2}", t.spearman) } else { "undefined".into() };
    let _ = writeln!(
        h,
        "<h3>Selection transfer to {split}</h3>\n<p class=\"stat\">Spearman rank correlation of theta on {sel} against theta on {split} over the {n} ordered pairs: <span data-cell=\"transfer/{name}\">{rho}</span>. The chosen pair: theta {a:+.1} on {sel}, {b:+.1} on {split}.</p>",
        split = esc(&heldout.split),
        sel = esc(&p.select_split),
        n = t.pairs.len(),
        name = esc(name),
        a = 100.0 * t.chosen_theta_select,
        b = 100.0 * t.chosen_theta_heldout,
    );
    h.push_str("<table class=\"pairs\"><thead><tr><th>a</th><th>b</th>");
    let _ = writeln!(
        h,
        "<th>theta on {}</th><th>theta on {}</th></tr></thead><tbody>",
        esc(&p.select_split),
        esc(&heldout.split)
    );
    for ((a, b), (x, y)) in t.pairs.iter().zip(t.theta_select.iter().zip(&t.theta_heldout)) {
        let model = |i: &usize| p.models.get(*i).map_or("?", |s| s.as_str());
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td><code>{}</code></td><td class=\"num\">{:+.1}</td><td class=\"num\">{:+.1}</td></tr>",
            esc(model(a)),
            esc(model(b)),
            100.0 * x,
            100.0 * y
        );
    }
    h.push_str("</tbody></table>\n");
}

fn seed_overlap(h: &mut String, p: &PlannerResults) {
    if p.seed_failure_overlap.is_empty() {
        return;
    }
    h.push_str(
        "<h3>Failure overlap of the m models</h3>\n<table class=\"overlap\"><thead><tr><th></th>",
    );
    for m in &p.models {
        let _ = write!(h, "<th><code>{}</code></th>", esc(m));
    }
    h.push_str("</tr></thead><tbody>\n");
    for (i, row) in p.seed_failure_overlap.iter().enumerate() {
        let name = p.models.get(i).map_or("?", |s| s);
        let _ = write!(h, "<tr><th><code>{}</code></th>", esc(name));
        for v in row {
            let _ = write!(h, "<td class=\"num\">{v:.2}</td>");
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table><p class=\"caption\">Jaccard overlap of the scenarios each pair of models fails (selection split): low overlap is what SoE can exploit.</p>\n");
}

fn failure_sets(h: &mut String, name: &str, p: &PlannerResults) {
    if p.failure_sets.is_empty() {
        return;
    }
    let a = p.role("expert a").unwrap_or("a");
    let b = p.role("expert b").unwrap_or("b");
    let _ = writeln!(
        h,
        "<h3>Failure sets</h3>\n<p>Scenarios split by which expert fails (a = <code>{}</code>, b = <code>{}</code>); a failure is a failed simulation, an at-fault collision or leaving the drivable area.</p>",
        esc(a),
        esc(b)
    );
    h.push_str("<table class=\"failures\"><thead><tr><th>split</th><th>mode</th><th>set</th><th>scenarios</th><th>SoE fails</th><th>mean a</th><th>mean b</th><th>mean SoE</th></tr></thead><tbody>\n");
    for fs in &p.failure_sets {
        for row in &fs.table.rows {
            let key = format!("fail/{name}/{}-{}/{}", fs.split, fs.mode, row.set);
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>CL-{}</td><td>{}</td><td class=\"num\" data-cell=\"{}\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
                esc(&fs.split),
                mode_label(&fs.mode),
                esc(&row.set),
                esc(&key),
                row.scenarios,
                row.soe_fails,
                opt_pct(row.mean_a),
                opt_pct(row.mean_b),
                opt_pct(row.mean_soe),
            );
        }
    }
    h.push_str("</tbody></table>\n");
}

const CSS: &str = "body{font:14px/1.4 system-ui,sans-serif;margin:1.5em auto;max-width:1200px;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:.5em 0}th,td{border:1px solid #ccc;padding:2px 6px}\
th{background:#f2f2f2}td.num{text-align:right;font-variant-numeric:tabular-nums}\
tr.best td{background:#e3eefa;font-weight:600}.note{background:#fff6dd;border-left:4px solid #e0b000;padding:4px 8px}\
.caption{color:#555;font-size:12px}figure{margin:.5em 0}img.fig{max-width:100%;border:1px solid #ddd}\
table.scen th{cursor:pointer;user-select:none}table.scen th.asc::after{content:' \\25B2'}table.scen th.desc::after{content:' \\25BC'}\
.filters{margin:.4em 0}.filters label{margin-right:1em}code{font-size:12px}\
.swatch{display:inline-block;width:14px;height:4px;vertical-align:middle;margin:0 3px}.gifs img{margin:4px;border:1px solid #ccc}";

/// Sorting and filtering of the per-scenario tables; sets `data-report-ready` on `<body>`
/// when done, so a headless browser can tell that the script ran.
const JS: &str = r#"
(function(){
  window.addEventListener('error', function(){ document.body.setAttribute('data-report-error','1'); });
  document.querySelectorAll('table.scen').forEach(function(t){
    var body = t.tBodies[0];
    var root = t.closest('.scenarios');
    var fam = root.querySelector('select.fam'), sm = root.querySelector('select.sm');
    var diff = root.querySelector('input.diff'), count = root.querySelector('.count');
    function apply(){
      var n = 0;
      Array.prototype.forEach.call(body.rows, function(r){
        var ok = (!fam.value || r.dataset.family === fam.value) && (!sm.value || r.dataset.sm === sm.value)
          && (!diff.checked || r.dataset.differ === '1');
        r.style.display = ok ? '' : 'none';
        if (ok) n++;
      });
      count.textContent = n + ' of ' + body.rows.length + ' rows';
      t.setAttribute('data-shown', String(n));
    }
    [fam, sm, diff].forEach(function(el){ el.addEventListener('change', apply); });
    Array.prototype.forEach.call(t.tHead.rows[0].cells, function(th, col){
      th.addEventListener('click', function(){
        var asc = !th.classList.contains('asc');
        Array.prototype.forEach.call(t.tHead.rows[0].cells, function(c){ c.classList.remove('asc','desc'); });
        th.classList.add(asc ? 'asc' : 'desc');
        var rows = Array.prototype.slice.call(body.rows);
        rows.sort(function(a, b){
          var x = a.cells[col].dataset.v, y = b.cells[col].dataset.v, r;
          if (x !== undefined && y !== undefined) { r = parseFloat(x) - parseFloat(y); }
          else { r = a.cells[col].textContent.localeCompare(b.cells[col].textContent); }
          return asc ? r : -r;
        });
        rows.forEach(function(r){ body.appendChild(r); });
      });
    });
    apply();
  });
  window.addEventListener('load', function(){
    var ok = 0, bad = 0;
    document.querySelectorAll('img.fig').forEach(function(i){ if (i.complete && i.naturalWidth > 0) ok++; else bad++; });
    document.body.setAttribute('data-figures-loaded', String(ok));
    document.body.setAttribute('data-figures-broken', String(bad));
  });
  document.body.setAttribute('data-report-ready', '1');
})();
"#;
