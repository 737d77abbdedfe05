#![allow(clippy::unwrap_used)] // test harness
//! The report of a small run built in code: every table, figure and link is there and the
//! numbers on the page are results.json's (read back from the fixture, not typed here).

mod common;

use soe_report::page::pct;
use soe_report::results::Results;
use soe_report::{AnimOptions, write_report};

/// The text of the first element carrying `data-cell="key"`.
fn cell<'a>(html: &'a str, key: &str) -> &'a str {
    let pat = format!("data-cell=\"{}\">", soe_report::page::esc(key));
    let start = html.find(&pat).unwrap_or_else(|| panic!("no cell {key}")) + pat.len();
    let end = start + html[start..].find('<').unwrap();
    &html[start..end]
}

#[test]
fn the_page_shows_the_runs_numbers_figures_and_animations() {
    let dir = common::fresh("page");
    let scen = common::write_run(&dir, true);
    let summary = write_report(&dir, &AnimOptions::default()).unwrap();
    let html = std::fs::read_to_string(&summary.index).unwrap();
    let r = Results::read(&dir.join("results.json")).unwrap();
    let p = &r.planners[common::PLANNER];

    for row in p.table.iter() {
        for (k, v) in &row.scores {
            assert_eq!(
                cell(&html, &format!("t1/{}/{}/{k}", common::PLANNER, row.kind)),
                pct(*v),
                "{} {k}",
                row.kind
            );
        }
    }
    for row in &r.baselines {
        assert_eq!(
            cell(&html, &format!("t1/baseline/rule-based/{}", "test-nr")),
            pct(row.scores["test-nr"])
        );
    }
    assert_eq!(cell(&html, &format!("lambda/{}", common::PLANNER)), pct(p.stats.lambda));
    let q = &p.stats.pairs[1];
    assert_eq!(
        cell(&html, &format!("theta/{}/{}/{}", common::PLANNER, q.a, q.b)),
        format!("{:+.1}", q.theta * 100.0)
    );
    let ci = q.theta_ci.unwrap();
    assert!(html.contains(&format!("[{}, {}] (95 %)", pct(ci.lo), pct(ci.hi))));
    let fs = &p.failure_sets[0];
    let neither = fs.table.rows.iter().find(|x| x.set == "neither").unwrap();
    assert_eq!(
        cell(&html, &format!("fail/{}/test-nr/neither", common::PLANNER)),
        neither.scenarios.to_string()
    );

    // Figures: the SVGs exist and the page embeds them; the matrix prints its cells.
    for kind in ["matrix", "curves", "n_sweep", "families", "triples", "ablation", "robustness"] {
        let f = format!("fig/{}-{kind}.svg", common::PLANNER);
        assert!(html.contains(&format!("src=\"{f}\"")), "{kind} not on the page");
        let svg = std::fs::read_to_string(dir.join("report").join(&f)).unwrap();
        assert!(svg.starts_with("<svg"), "{kind}");
    }
    let svg = std::fs::read_to_string(dir.join("report/fig/raster-matrix.svg")).unwrap();
    assert!(svg.contains(&format!("{:.1} (single)", p.matrix[0][0] * 100.0)));
    // The --with experiments: their numbers are results.json's.
    let t = p.triples.as_ref().unwrap();
    let best = t.iter().map(|x| x.score).fold(f64::MIN, f64::max);
    assert_eq!(cell(&html, "triples/raster/best"), pct(best));
    let svg = std::fs::read_to_string(dir.join("report/fig/raster-triples.svg")).unwrap();
    assert!(svg.contains(&format!("{:+.1}", t[0].theta * 100.0)));
    assert_eq!(
        cell(&html, "ablation/raster/lambda"),
        pct(p.ablation.as_ref().unwrap().stats.lambda)
    );
    let rb = p.robustness.as_ref().unwrap();
    assert_eq!(cell(&html, "robust/raster/train-val"), pct(rb.test_score_train_val_selected));
    assert_eq!(cell(&html, "robust/raster/val"), pct(rb.test_score_val_selected));
    assert!(!html.contains("Not in this run"), "all three experiments are in this run");
    // The CL-R curve is absent in this run, and the page says so.
    assert!(html.contains("The CL-R curve is absent"));

    // Per-scenario table: a row per scenario and mode, an animation per test scenario and mode.
    let rows = html.matches("<tr data-family=").count();
    assert_eq!(rows, scen.len() * 2);
    assert_eq!(summary.animations, scen.len() * 2);
    for s in &scen {
        for sub in ["", "r/"] {
            let gif = format!("anim/{}/{sub}{}.gif", common::PLANNER, s.id);
            assert!(html.contains(&format!("<a href=\"{gif}\">gif</a>")), "{gif}");
            let bytes = std::fs::read(dir.join("report").join(&gif)).unwrap();
            assert_eq!(&bytes[..6], b"GIF89a");
        }
    }
    // The SoE row's score of one scenario is the CSV's.
    let csv = std::fs::read_to_string(dir.join("scores.csv")).unwrap();
    let line = csv.lines().find(|l| l.contains(common::SOE) && l.contains(",nr,")).unwrap();
    let score: f64 = line.split(',').nth(7).unwrap().parse().unwrap();
    assert!(html.contains(&format!("data-v=\"{score}\">{}</td>", pct(score))));
    // Downloads are copies of the run's files.
    for f in ["results.json", "scores.csv", "timings.json"] {
        assert!(html.contains(&format!("href=\"{f}\" download")));
        assert_eq!(
            std::fs::read(dir.join(f)).unwrap(),
            std::fs::read(dir.join("report").join(f)).unwrap()
        );
    }
    assert!(!html.contains("http://") && !html.contains("https://"), "no network reference");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn without_traces_the_rows_have_no_links_and_a_note_says_why() {
    let dir = common::fresh("notraces");
    common::write_run(&dir, false);
    let summary = write_report(&dir, &AnimOptions::default()).unwrap();
    let html = std::fs::read_to_string(&summary.index).unwrap();
    assert_eq!(summary.animations, 0);
    assert!(!html.contains(">gif</a>"));
    assert!(html.contains("No CL-NR animations for raster: missing"));
    assert!(html.contains("No CL-R animations for raster: missing"));
    assert!(summary.notes.iter().any(|n| n.contains("traces")));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_broken_results_file_is_an_error_naming_it() {
    let dir = common::fresh("broken");
    std::fs::write(dir.join("results.json"), "{\"schema\": \"soe-results\", \"version\": 1")
        .unwrap();
    let e = write_report(&dir, &AnimOptions::default()).unwrap_err().to_string();
    assert!(e.contains("results.json") && e.contains("cannot parse"), "{e}");
    std::fs::write(dir.join("results.json"), "{\"schema\": \"other\", \"version\": 2}").unwrap();
    let e = write_report(&dir, &AnimOptions::default()).unwrap_err().to_string();
    assert!(e.contains("results.json") && e.contains("version 1"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
