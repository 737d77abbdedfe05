//! The experiments behind `--with` (on in the paper profile), drawn when results.json has
//! them: three experts under round robin (`triples`), the same-run ablation (`ablation`: the
//! m best epochs of one training run instead of m seeds) and selection robustness
//! (`robustness`: the pair chosen on train-val against the pair chosen on val, both on val).

use crate::html::{Assets, esc, figure, pct};
use crate::results::PlannerResults;
use crate::{ReportError, plots};
use std::fmt::Write as _;

/// The figures of the experiments present: (kind, SVG).
pub fn figures(name: &str, p: &PlannerResults) -> Result<Vec<(&'static str, String)>, ReportError> {
    let mut out = Vec::new();
    if let Some(t) = p.triples.as_ref().filter(|t| !t.is_empty()) {
        let mut rows: Vec<(String, f64)> =
            t.iter().map(|x| (x.experts.join(", "), x.theta)).collect();
        rows.sort_by(|a, b| b.1.total_cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        let svg = plots::bars(
            &format!("{name}: three experts under round robin"),
            "theta = score of the triple - best of its three experts, x100, selection split",
            &rows,
        )?;
        out.push(("triples", svg));
    }
    if let Some(a) = &p.ablation {
        let title = format!("{name}: same-run ablation");
        out.push(("ablation", plots::matrix_heatmap(&title, &a.names, &a.matrix)?));
    }
    if let Some(r) = &p.robustness {
        let title = format!("{name}: train-val matrix");
        let svg = plots::matrix_heatmap(&title, &r.train_val_names, &r.train_val_matrix)?;
        out.push(("robustness", svg));
    }
    Ok(out)
}

/// The page section of the experiments present (nothing when none ran: the page's note at
/// the top names them).
pub fn section(h: &mut String, name: &str, p: &PlannerResults, assets: &Assets) {
    let best_pair = p.pairs_best().map(|q| q.score);
    if let Some(t) = p.triples.as_ref().filter(|t| !t.is_empty()) {
        h.push_str("<h3>Three experts under round robin</h3>\n");
        figure(
            h,
            assets,
            name,
            "triples",
            "Every ordered triple of the m models under round robin on the selection split: its theta over the best of its three experts.",
        );
        let best = t.iter().max_by(|a, b| a.score.total_cmp(&b.score));
        if let Some(b) = best {
            let _ = writeln!(
                h,
                "<p class=\"stat\">Best triple <code>{}</code>: score <span data-cell=\"triples/{}/best\">{}</span>, theta {:+.1}; the chosen pair scores {} ({} triples).</p>",
                esc(&b.experts.join(", ")),
                esc(name),
                pct(b.score),
                b.theta * 100.0,
                best_pair.map_or_else(|| "–".to_string(), pct),
                t.len()
            );
        }
    }
    if let Some(a) = &p.ablation {
        h.push_str("<h3>Same-run ablation</h3>\n");
        figure(
            h,
            assets,
            name,
            "ablation",
            "The m best epochs of the first training run as the m experts (one seed instead of m), selection split; colour as in the matrix above.",
        );
        let pair = a.stats.pairs.get(a.stats.best);
        let _ = writeln!(
            h,
            "<p class=\"stat\">lambda = <span data-cell=\"ablation/{}/lambda\">{}</span> with the epochs of one run against {} with m seeds; its best pair theta = {}.</p>",
            esc(name),
            pct(a.stats.lambda),
            pct(p.stats.lambda),
            pair.map_or_else(|| "–".to_string(), |q| format!("{:+.1}", q.theta * 100.0))
        );
    }
    if let Some(r) = &p.robustness {
        h.push_str("<h3>Selection robustness</h3>\n");
        let _ = writeln!(
            h,
            "<table class=\"robust\"><thead><tr><th>pair chosen on</th><th>pair</th><th>score on train-val</th><th>score on val</th></tr></thead><tbody>\n\
             <tr><td>train-val</td><td><code>{}</code>, <code>{}</code></td><td class=\"num\">{}</td><td class=\"num\" data-cell=\"robust/{}/train-val\">{}</td></tr>\n\
             <tr><td>val (best case)</td><td><code>{}</code>, <code>{}</code></td><td class=\"num\">–</td><td class=\"num\" data-cell=\"robust/{}/val\">{}</td></tr>\n</tbody></table>",
            esc(&r.train_val_choice.0),
            esc(&r.train_val_choice.1),
            pct(r.train_val_score),
            esc(name),
            pct(r.test_score_train_val_selected),
            esc(&r.val_choice.0),
            esc(&r.val_choice.1),
            esc(name),
            pct(r.test_score_val_selected)
        );
        let _ = writeln!(
            h,
            "<p class=\"caption\">What choosing the pair on held-out scenarios of the training distribution costs on val: {:+.1} points against the pair chosen on val itself.</p>",
            (r.test_score_train_val_selected - r.test_score_val_selected) * 100.0
        );
        figure(
            h,
            assets,
            name,
            "robustness",
            "The matrix of the models selected on train-val, on train-val.",
        );
    }
}
