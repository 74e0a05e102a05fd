//! The operator's view of a session (issue 21): who answered how much, Crowd-BT's reliability
//! `η` on the answers so far (Chen et al., 2013; `tp2p_bt`'s crowd model), agreement with the
//! consensus and the accuracy on gold questions ([`tp2p_prefs::gold`]). Served by the page
//! server at `GET /operator` (HTML) and `GET /api/annotators` (JSON), behind the session's
//! token like every other route.

use std::fmt::Write as _;

use tp2p_bt::AnnotatorSummary;

use crate::session::Status;

/// `text` safe inside HTML text and attribute values (annotator names come from clients).
/// Hand-written: five characters, not worth a dependency.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

fn percent(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), |x| format!("{:.0}%", 100.0 * x))
}

/// The operator page: the session's status and one row per annotator (it reloads every 5 s).
pub fn operator_html(status: &Status, annotators: &[AnnotatorSummary]) -> String {
    let mut rows = String::new();
    for a in annotators {
        let name = a.annotator.as_deref().unwrap_or("(no annotator)");
        let eta = a
            .reliability
            .map_or_else(|| "-".to_owned(), |e| format!("{e:.2}"));
        let gold = a.gold.as_ref().map_or_else(
            || "-".to_owned(),
            |g| format!("{} of {}", percent(g.accuracy), g.n),
        );
        let _ = write!(
            rows,
            "<tr><td>{}</td><td>{}</td><td>{eta}</td><td>{}</td><td>{gold}</td></tr>",
            escape(name),
            a.n,
            percent(a.agreement)
        );
    }
    let leader = escape(&tp2p_prefs::word_text(&status.leader));
    format!(
        "<!doctype html><html><head><meta charset=\"utf-8\"><meta http-equiv=\"refresh\" \
         content=\"5\"><title>tp2p label: annotators</title><style>body{{font-family:sans-serif}}\
         td,th{{padding:2px 10px;text-align:right}}td:first-child{{text-align:left}}</style>\
         </head><body><h1>Annotators</h1><p>{} answers, {} skipped, of {}; sigma_max candidate: \
         {leader} (P(best) {:.2})</p><table><thead><tr><th>annotator</th><th>answers</th>\
         <th>&eta; (crowd-bt)</th><th>agreement</th><th>gold accuracy</th></tr></thead>\
         <tbody>{rows}</tbody></table></body></html>",
        status.answered, status.skipped, status.budget, status.p_best
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_escaped() {
        assert_eq!(
            escape("<img src=x onerror='a&b'>\""),
            "&lt;img src=x onerror=&#39;a&amp;b&#39;&gt;&quot;"
        );
    }
}
