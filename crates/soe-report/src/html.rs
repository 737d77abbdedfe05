//! The pieces of HTML that every section of the page uses: escaping, score formatting, the
//! figure tag and the list of assets it links.

use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Escapes text for HTML content and attribute values.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// A score in [0, 1] as the tables print it (x100, one decimal).
pub fn pct(v: f64) -> String {
    format!("{:.1}", v * 100.0)
}

/// What the page links besides the tables: figure files and animations, relative to the page.
#[derive(Debug, Clone, Default)]
pub struct Assets {
    /// planner -> figure kind ("matrix", "curves", "n_sweep", "families") -> file.
    pub figures: BTreeMap<String, BTreeMap<String, String>>,
    /// planner -> (split, mode, scenario) -> animation file.
    pub animations: BTreeMap<String, BTreeMap<(String, String, String), String>>,
    /// Visible notes: what is absent and why (missing traces, skipped stages).
    pub notes: Vec<String>,
    /// Downloads: (label, file).
    pub downloads: Vec<(String, String)>,
}

/// An `<img>` of the planner's figure `kind` with its caption, when it was drawn.
pub(crate) fn figure(h: &mut String, assets: &Assets, planner: &str, kind: &str, caption: &str) {
    if let Some(f) = assets.figures.get(planner).and_then(|m| m.get(kind)) {
        let _ = writeln!(
            h,
            "<figure><img class=\"fig\" data-fig=\"{}/{}\" src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
            esc(planner),
            esc(kind),
            esc(f),
            esc(caption),
            esc(caption)
        );
    }
}
