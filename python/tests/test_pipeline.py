"""tp2p.pipeline.run: the Rust pipeline on a rollouts file, checked against the CLI (tp2p label
--simulate writes the same answer file, tp2p infer ranks it, tp2p compile compiles it)."""

from __future__ import annotations

import subprocess

import pytest

import tp2p


@pytest.fixture()
def rollouts(tp2p_bin, tmp_path):
    subprocess.run([tp2p_bin, "demo", "--seed", "3", "--out", str(tmp_path / "demo"), "--json"],
                   check=True, capture_output=True)
    return tmp_path / "demo" / "rollouts.jsonl"


def test_simulated_answers_equal_tp2p_label_and_compile_as_the_cli(tp2p_bin, rollouts, tmp_path):
    answers = tmp_path / "prefs.jsonl"
    r = tp2p.pipeline.run(rollouts, answers, simulate="oracle", strategy="auto", seed=5)
    assert r.answers == str(answers)
    assert 0 < r.asked <= 15 and r.asked == r.answered + r.skipped
    assert r.sigma_max == tp2p.WAREHOUSE_TASK
    # The same session through the CLI writes the same file.
    cli = tmp_path / "cli.jsonl"
    subprocess.run([tp2p_bin, "label", str(rollouts), "--out", str(cli), "--simulate", "oracle",
                    "--seed", "5"], check=True, capture_output=True)
    assert cli.read_bytes() == answers.read_bytes()
    # Ranked as tp2p.infer ranks the file, compiled as tp2p compile compiles it.
    assert r.inference.report == tp2p.infer(answers).report
    out = tmp_path / "cli.wfa"
    subprocess.run([tp2p_bin, "compile", str(answers), "-o", str(out)], check=True,
                   capture_output=True)
    assert r.task.to_bytes() == out.read_bytes()
    assert r.inference.compile().to_bytes() == out.read_bytes()
    # Resuming without an answerer uses the file as it is and appends nothing.
    size = answers.stat().st_size
    again = tp2p.pipeline.run(rollouts, answers)
    assert (again.sigma_max, again.asked) == (r.sigma_max, r.asked)
    assert answers.stat().st_size == size


def test_bad_arguments_and_files_are_named(rollouts, tmp_path):
    with pytest.raises(ValueError, match="simulate \"sage\": expected one of oracle"):
        tp2p.pipeline.run(rollouts, tmp_path / "a.jsonl", simulate="sage")
    with pytest.raises(ValueError, match="strategy"):
        tp2p.pipeline.run(rollouts, tmp_path / "a.jsonl", strategy="best")
    with pytest.raises(OSError, match="missing.jsonl"):
        tp2p.pipeline.run(tmp_path / "missing.jsonl", tmp_path / "a.jsonl")
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"format": 1}\n')
    with pytest.raises(ValueError, match="bad.jsonl:1"):
        tp2p.pipeline.run(bad, tmp_path / "a.jsonl")
    # Without answers there is nothing to rank.
    empty = tp2p.pipeline.run(rollouts, tmp_path / "none.jsonl")
    assert (empty.sigma_max, empty.task, empty.inference, empty.asked) == ([], None, None, 0)


def test_infer_result_compile_is_the_rust_compiler():
    r = tp2p.infer([(["a", "b"], ["c"]), (["c"], [])])
    task = r.compile(events=["z"])
    assert task.sigma_max == r.sigma_max == ["a", "b"]
    # sigma_max first, then every event of the dataset in order, then the extras.
    assert task.vocabulary == ["a", "b", "c", "z"]
