//! The automaton in Graphviz DOT, drawn like the paper's Figures 1 and 3.

use std::fmt::Write as _;

use crate::Compiled;

/// Quotes a string for DOT.
fn dot_quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            _ => out.push(ch),
        }
    }
    out.push('"');
    out
}

/// Off-task self-loops list their events while short; longer lists are written `Σ∖{s_i}`.
const DOT_MAX_LISTED: usize = 4;
const DOT_MAX_LABEL: usize = 40;

/// `tp2p dot`: the automaton in Graphviz DOT, drawn like the paper's Figures 1 and 3: a
/// left-to-right chain `q0 … qn` with an entry arrow to `q0`, `qn` a double circle, progress
/// edges `s_i / p` and off-task self-loops `/ c` (ε loops are the identity and not drawn).
pub fn dot(task: &Compiled) -> String {
    let params = task.params();
    let (p, c) = (params.progress(), params.stationary());
    let names = task.sigma_max_names();
    let n = names.len();
    let mut s = String::new();
    // `write!` to a String cannot fail.
    let _ = writeln!(s, "digraph tp2p {{");
    let _ = writeln!(
        s,
        "  // accepting WFA of sigma_max = {}; p = {p}, c = {c}",
        names.join(" ").replace('\n', " ")
    );
    let _ = writeln!(s, "  rankdir=LR;");
    let _ = writeln!(s, "  node [shape=circle];");
    let _ = writeln!(s, "  start [shape=point, label=\"\"];");
    let _ = writeln!(s, "  start -> q0;");
    for i in 0..=n {
        let shape = if i == n { ", shape=doublecircle" } else { "" };
        let _ = writeln!(s, "  q{i} [label=\"q{i}\"{shape}];");
    }
    for i in 0..=n {
        let current = names.get(i).copied();
        let others: Vec<&str> = task
            .vocabulary()
            .iter()
            .map(String::as_str)
            .filter(|&v| Some(v) != current)
            .collect();
        if let Some(name) = current {
            let label = format!("{name} / {p}");
            let _ = writeln!(s, "  q{i} -> q{} [label={}];", i + 1, dot_quote(&label));
        }
        if others.is_empty() {
            continue;
        }
        let listed = others.join(", ");
        let label = if others.len() <= DOT_MAX_LISTED && listed.chars().count() <= DOT_MAX_LABEL {
            format!("{listed} / {c}")
        } else if let Some(name) = current {
            format!("Σ∖{{{name}}} / {c}")
        } else {
            format!("Σ / {c}")
        };
        let _ = writeln!(s, "  q{i} -> q{i} [label={}];", dot_quote(&label));
    }
    s.push_str("}\n");
    s
}

#[cfg(test)]
mod tests {
    use tp2p_monitor::Params;

    use super::*;

    #[test]
    fn dot_shortens_long_off_task_lists() {
        let extra: Vec<String> = (0..10).map(|i| format!("e{i}")).collect();
        let sigma = ["a".to_owned(), "b".to_owned()];
        let t = crate::compile(&sigma, &extra, Params::paper()).unwrap();
        let d = dot(&t);
        assert!(d.contains("q0 -> q0 [label=\"Σ∖{a} / 0.75\"];"), "{d}");
        assert!(d.contains("q2 -> q2 [label=\"Σ / 0.75\"];"), "{d}");
        assert!(d.contains("q1 -> q2 [label=\"b / 1.25\"];"), "{d}");
    }

    #[test]
    fn dot_quotes_names() {
        assert_eq!(dot_quote("a\"b\\c"), "\"a\\\"b\\\\c\"");
    }
}
