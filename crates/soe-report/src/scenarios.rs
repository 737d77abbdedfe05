//! The per-scenario table of one planner: expert a, expert b and SoE side by side for every
//! scenario, split and mode of scores.csv, sortable and filterable (family, split and mode,
//! "SoE and expert a differ"), each row linking its animation where there is one.

use crate::html::{Assets, esc, pct};
use crate::results::{PlannerResults, ScoreCsvRow as ScoreRow};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

/// Scores closer than this are the same (scores.csv prints shortest round-trip floats).
const SAME: f64 = 1e-9;

/// One scenario under the three policies.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ScenarioRow {
    /// Split.
    pub split: String,
    /// Mode ("nr" or "r").
    pub mode: String,
    /// Scenario id.
    pub scenario: String,
    /// Family.
    pub family: String,
    /// Score of expert a.
    pub a: Option<f64>,
    /// Score of expert b.
    pub b: Option<f64>,
    /// Score of SoE.
    pub soe: Option<f64>,
}

impl ScenarioRow {
    /// Whether SoE and expert a scored differently (a missing score counts as different).
    pub fn differ(&self) -> bool {
        match (self.soe, self.a) {
            (Some(s), Some(a)) => (s - a).abs() > SAME,
            _ => true,
        }
    }
}

/// Joins the scores.csv rows of the planner's SoE, expert a and expert b by scenario.
pub fn rows(name: &str, p: &PlannerResults, scores: &[ScoreRow]) -> Vec<ScenarioRow> {
    let roles = [p.role("expert a"), p.role("expert b"), p.role("soe")];
    let mut by: BTreeMap<(String, String, String), ScenarioRow> = BTreeMap::new();
    for s in scores.iter().filter(|s| s.planner == name) {
        let Some(role) = roles.iter().position(|r| *r == Some(s.policy.as_str())) else {
            continue;
        };
        let row =
            by.entry((s.split.clone(), s.mode.clone(), s.scenario.clone())).or_insert_with(|| {
                ScenarioRow {
                    split: s.split.clone(),
                    mode: s.mode.clone(),
                    scenario: s.scenario.clone(),
                    family: s.family.clone(),
                    ..ScenarioRow::default()
                }
            });
        let slot = match role {
            0 => &mut row.a,
            1 => &mut row.b,
            _ => &mut row.soe,
        };
        *slot = Some(s.score);
    }
    by.into_values().collect()
}

fn score_cell(v: Option<f64>) -> String {
    match v {
        Some(v) => format!("<td class=\"num\" data-v=\"{v}\">{}</td>", pct(v)),
        None => "<td class=\"num\" data-v=\"-1\">–</td>".to_string(),
    }
}

/// Writes the planner's scenario section: the qualitative examples (the animations where SoE
/// and a differ most), the key of the plan colours, the filters and the table.
pub fn scenario_table(
    h: &mut String,
    name: &str,
    p: &PlannerResults,
    scores: &[ScoreRow],
    assets: &Assets,
) {
    let rows = rows(name, p, scores);
    let anims = assets.animations.get(name);
    let anim_of = |r: &ScenarioRow| {
        anims.and_then(|m| m.get(&(r.split.clone(), r.mode.clone(), r.scenario.clone())))
    };
    let _ = writeln!(h, "<h3>Per scenario</h3>");
    let (ca, cb) =
        (crate::birdseye::expert_colour(Some(0)), crate::birdseye::expert_colour(Some(1)));
    let _ = writeln!(
        h,
        "<p>Animations (CL-NR and CL-R, where the reactive agents are IDM's): expert a | expert b | SoE, the plan coloured by the expert that produced it: \
         <span class=\"swatch\" style=\"background:rgb({},{},{})\"></span>a = <code>{}</code>, \
         <span class=\"swatch\" style=\"background:rgb({},{},{})\"></span>b = <code>{}</code>; ego blue, \
         agents grey (vehicles), red (pedestrians), brown (bicycles), the expert log's path grey.</p>",
        ca.0,
        ca.1,
        ca.2,
        esc(p.role("expert a").unwrap_or("?")),
        cb.0,
        cb.1,
        cb.2,
        esc(p.role("expert b").unwrap_or("?"))
    );
    let mut examples: Vec<(&ScenarioRow, f64, &String)> = rows
        .iter()
        .filter_map(|r| {
            let f = anim_of(r)?;
            Some((r, (r.soe? - r.a?).abs(), f))
        })
        .filter(|(_, d, _)| *d > SAME)
        .collect();
    examples.sort_by(|x, y| y.1.total_cmp(&x.1).then_with(|| x.0.scenario.cmp(&y.0.scenario)));
    if !examples.is_empty() {
        h.push_str("<div class=\"gifs\">");
        for (r, _, f) in examples.iter().take(2) {
            let _ = write!(
                h,
                "<figure><img loading=\"lazy\" src=\"{}\" alt=\"{}\"><figcaption><code>{}</code> (CL-{}): a {}, b {}, SoE {}</figcaption></figure>",
                esc(f),
                esc(&r.scenario),
                esc(&r.scenario),
                esc(&r.mode.to_uppercase()),
                r.a.map_or("–".into(), pct),
                r.b.map_or("–".into(), pct),
                r.soe.map_or("–".into(), pct)
            );
        }
        h.push_str("</div>\n");
    }
    let families: BTreeSet<&str> = rows.iter().map(|r| r.family.as_str()).collect();
    let sms: BTreeSet<String> = rows.iter().map(|r| format!("{}-{}", r.split, r.mode)).collect();
    let _ = write!(
        h,
        "<div class=\"scenarios\" data-planner=\"{}\"><div class=\"filters\">",
        esc(name)
    );
    h.push_str("<label>family <select class=\"fam\"><option value=\"\">all</option>");
    for f in &families {
        let _ = write!(h, "<option>{}</option>", esc(f));
    }
    h.push_str("</select></label><label>split and mode <select class=\"sm\"><option value=\"\">all</option>");
    for s in &sms {
        let _ = write!(h, "<option>{}</option>", esc(s));
    }
    h.push_str("</select></label><label><input type=\"checkbox\" class=\"diff\"> only where SoE and expert a differ</label> <span class=\"count\"></span></div>\n");
    let _ = writeln!(
        h,
        "<table class=\"scen\" id=\"scen-{}\"><thead><tr><th>split</th><th>mode</th><th>scenario</th><th>family</th><th>a</th><th>b</th><th>SoE</th><th>SoE - a</th><th>animation</th></tr></thead><tbody>",
        esc(name)
    );
    for r in &rows {
        let d = match (r.soe, r.a) {
            (Some(s), Some(a)) => {
                format!("<td class=\"num\" data-v=\"{}\">{:+.1}</td>", s - a, (s - a) * 100.0)
            }
            _ => "<td class=\"num\" data-v=\"0\">–</td>".to_string(),
        };
        let link =
            anim_of(r).map_or_else(String::new, |f| format!("<a href=\"{}\">gif</a>", esc(f)));
        let _ = writeln!(
            h,
            "<tr data-family=\"{}\" data-sm=\"{}-{}\" data-differ=\"{}\"><td>{}</td><td>{}</td><td><code>{}</code></td><td>{}</td>{}{}{}{}<td>{}</td></tr>",
            esc(&r.family),
            esc(&r.split),
            esc(&r.mode),
            u8::from(r.differ()),
            esc(&r.split),
            esc(&r.mode),
            esc(&r.scenario),
            esc(&r.family),
            score_cell(r.a),
            score_cell(r.b),
            score_cell(r.soe),
            d,
            link
        );
    }
    h.push_str("</tbody></table></div>\n");
}
