//! `tp2p infer`, `compile`, `inspect`, `score` and `dot`: parse, call the libraries, print.

use std::fmt::Display;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::Serialize;
use tp2p_bt::{FitError, FitParams, GoldCheck, RankError, Ranking, SummaryOptions};
use tp2p_monitor::{ParamError, Params};
use tp2p_prefs::{Dataset, Gold, ReadOptions, Screen, word_text};
use tp2p_task::{Compiled, compile as compile_task, read_task, task_from_ranking, write_atomic};

use crate::cli::{
    CompileArgs, DatasetArgs, DotArgs, FitArgs, InferArgs, InspectArgs, ScoreArgs, WeightArgs,
};
use crate::exit::{Output, Usage};
use crate::render;

/// Writes `text` to `out`.
pub(crate) fn print(out: &mut dyn Write, text: &dyn Display) -> anyhow::Result<()> {
    write!(out, "{text}").map_err(Output)?;
    Ok(())
}

/// Writes one line to `w` (stdout or stderr).
pub(crate) fn line(w: &mut dyn Write, text: &dyn Display) -> anyhow::Result<()> {
    writeln!(w, "{text}").map_err(Output)?;
    Ok(())
}

/// Prints `value` as pretty JSON.
pub(crate) fn print_json(out: &mut dyn Write, value: &impl Serialize) -> anyhow::Result<()> {
    let s = serde_json::to_string_pretty(value).context("cannot produce JSON output")?;
    line(out, &s)
}

/// Prints `value` as JSON with `--json`, else as its human table.
pub(crate) fn emit(
    out: &mut dyn Write,
    json: bool,
    value: &(impl Serialize + Display),
) -> anyhow::Result<()> {
    if json {
        print_json(out, value)
    } else {
        print(out, value)
    }
}

/// Validated fit parameters (default tolerance and iteration cap).
fn fit_params(args: &FitArgs) -> anyhow::Result<FitParams> {
    let d = FitParams::default();
    FitParams::new(args.method, args.alpha, d.tol, d.max_iter)
        .map_err(|e| RankError::Fit(FitError::Params(e)).into())
}

/// Reads the dataset at `path` and reports lines skipped with `--skip-invalid` on `err`.
fn read_dataset(args: &DatasetArgs, path: &Path, err: &mut dyn Write) -> anyhow::Result<Dataset> {
    let opts = ReadOptions {
        format: args.format,
        skip_invalid: args.skip_invalid,
    };
    let dataset = Dataset::read_path(path, &opts)?;
    for s in dataset.skipped() {
        let at = format!("{}:{}:{}", dataset.source(), s.line, s.column);
        line(err, &format_args!("skipped {at}: {}", s.reason))?;
    }
    Ok(dataset)
}

/// `p` and `c` from the flags, naming the flag a bad value came from.
pub(crate) fn params(w: &WeightArgs) -> anyhow::Result<Params> {
    Params::new(w.progress, w.stationary).map_err(|source| match source {
        ParamError::Stationary => {
            anyhow::Error::new(source).context(format!("invalid --stationary {}", w.stationary))
        }
        _ => anyhow::Error::new(source).context(format!("invalid --progress {}", w.progress)),
    })
}

/// Splits a comma-separated list of event names; `what` names the list in errors.
fn parse_names(arg: &str, what: &str) -> anyhow::Result<Vec<String>> {
    let names: Vec<String> = arg.split(',').map(|s| s.trim().to_owned()).collect();
    if let Some(i) = names.iter().position(String::is_empty) {
        return Err(Usage(format!("event name {} of the {what} is empty", i + 1)).into());
    }
    Ok(names)
}

/// Ranks `dataset` with `--model` and the default summary options.
fn rank(dataset: &Dataset, fit: &FitArgs) -> anyhow::Result<Ranking> {
    Ok(tp2p_bt::rank_with(
        dataset,
        fit.model,
        &fit_params(fit)?,
        &SummaryOptions::default(),
    )?)
}

/// `tp2p infer PREFS`: the ranking with its uncertainty.
pub(crate) fn infer(a: &InferArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    fit_params(&a.fit)?;
    let screen = a
        .gold
        .gold_min
        .map(|m| Screen::new(m, a.gold.gold_policy))
        .transpose()
        .map_err(|e| anyhow::Error::new(e).context("invalid --gold-min"))?;
    let dataset = read_dataset(&a.dataset, &a.prefs, err)?;
    let gold = a.gold.gold.as_deref().map(Gold::read_path).transpose()?;
    let ranking = match &gold {
        Some(gold) => tp2p_bt::rank_checked(
            &dataset,
            a.fit.model,
            &fit_params(&a.fit)?,
            &SummaryOptions::default(),
            Some(&GoldCheck { gold, screen }),
        )?,
        None => rank(&dataset, &a.fit)?,
    };
    if a.json {
        return print_json(out, &ranking);
    }
    print(out, &render::RankingTable::new(&ranking, a.top))
}

/// `sigma_max` of a dataset, compiled; says what was learned and warns on `err`.
fn compile_from_prefs(
    a: &CompileArgs,
    prefs: &Path,
    params: Params,
    extra: &[String],
    err: &mut dyn Write,
) -> anyhow::Result<Compiled> {
    fit_params(&a.fit)?;
    let dataset = read_dataset(&a.dataset, prefs, err)?;
    let ranking = rank(&dataset, &a.fit)?;
    let task = task_from_ranking(&dataset, &ranking.sigma_max, params, extra)?;
    let p_best = ranking
        .summary
        .top
        .p_best
        .map_or_else(String::new, |p| format!(" (P(best) = {p:.2})"));
    let word = word_text(&ranking.sigma_max);
    line(
        err,
        &format_args!("sigma_max from {}: {word}{p_best}", dataset.source()),
    )?;
    for w in &ranking.warnings {
        line(err, &format_args!("warning: {}", render::warning(w)))?;
    }
    Ok(task)
}

/// `tp2p compile`: builds the task, warns if firmware would refuse it, writes it atomically.
pub(crate) fn compile(
    a: &CompileArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> anyhow::Result<()> {
    let inputs: Vec<&Path> = a.prefs.iter().map(PathBuf::as_path).collect();
    tp2p_task::check_not_input(&a.output, &inputs)?;
    let params = params(&a.weights)?;
    let extra = match &a.events {
        Some(list) => parse_names(list, "--events list")?,
        None => Vec::new(),
    };
    let task = match (&a.sequence, &a.prefs) {
        (Some(seq), _) if seq.trim().is_empty() => {
            return Err(tp2p_task::CompileError::EmptySequence.into());
        }
        (Some(seq), _) => compile_task(&parse_names(seq, "sequence")?, &extra, params)?,
        (None, Some(prefs)) => compile_from_prefs(a, prefs, params, &extra, err)?,
        (None, None) => return Err(Usage("give PREFS or --sequence".into()).into()),
    };
    if let Some(w) = task.capacity_warning() {
        line(err, &format_args!("warning: {w}"))?;
    }
    let size = task.write(&a.output, &inputs)?;
    let summary = task.summary(Some(&a.output), size);
    if a.json {
        return print_json(out, &summary);
    }
    let names: Vec<&str> = summary.sigma_max.iter().map(|e| e.name.as_str()).collect();
    line(
        out,
        &format_args!(
            "wrote {} ({size} bytes): sigma_max = {} ({} events, {} states), p = {}, c = {}, \
             max score {}",
            a.output.display(),
            names.join(" → "),
            summary.n_events,
            summary.n_states,
            summary.progress,
            summary.stationary,
            summary.max_score
        ),
    )
}

/// `tp2p inspect`.
pub(crate) fn inspect(a: &InspectArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let loaded = read_task(&a.task)?;
    emit(
        out,
        a.json,
        &loaded.task.summary(Some(&a.task), loaded.size),
    )
}

/// `tp2p score`.
pub(crate) fn score(a: &ScoreArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let loaded = read_task(&a.task)?;
    let mut report = loaded.task.score(&a.events, a.unknown)?;
    report.path = Some(a.task.display().to_string());
    emit(out, a.json, &report)
}

/// `tp2p dot`.
pub(crate) fn dot(a: &DotArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let loaded = read_task(&a.task)?;
    let text = tp2p_task::dot(&loaded.task);
    match &a.output {
        Some(path) => Ok(write_atomic(path, text.as_bytes(), &[a.task.as_path()])?),
        None => print(out, &text),
    }
}
