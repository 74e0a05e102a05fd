"""tp2p.infer gives the numbers of `tp2p infer --json` (the CLI is the reference), and bad data
raises ValueError naming the line."""

from __future__ import annotations

import json
import subprocess

import pytest

import tp2p
from conftest import DATA


def cli_json(tp2p_bin, path, *args):
    out = subprocess.run(
        [tp2p_bin, "infer", str(path), "--json", *args], check=True, capture_output=True, text=True
    )
    return json.loads(out.stdout)


@pytest.mark.parametrize(
    "name, method, alpha",
    [
        ("warehouse_prefs.jsonl", "map", None),
        ("warehouse_prefs.csv", "map", None),
        ("warehouse_prefs.jsonl", "mm", 0.1),
        ("warehouse_prefs.jsonl", "map", 2.0),
        ("warehouse_prefs.jsonl", "MAP", None),
        ("paper_example2.jsonl", "map", None),
    ],
)
def test_infer_equals_the_cli_json(tp2p_bin, name, method, alpha):
    path = DATA / name
    args = ["--method", method] + ([] if alpha is None else ["--alpha", str(alpha)])
    expected = cli_json(tp2p_bin, path, *args)
    got = tp2p.infer(str(path), method=method, alpha=alpha)
    assert got.report == expected
    assert got.sigma_max == expected["sigma_max"]
    assert got.p_best == expected["summary"]["top"]["p_best"]
    assert got.warnings == [w["message"] for w in expected["warnings"]]
    assert [r.item for r in got.ranking] == expected["summary"]["ranking"]


def test_crowd_bt_equals_the_cli_json(tp2p_bin):
    # The crowd case of issue 21: bt misses the task, crowd-bt finds it and the backwards
    # annotator's low reliability.
    path = DATA / "crowd_prefs.jsonl"
    expected = cli_json(tp2p_bin, path, "--model", "crowd-bt")
    got = tp2p.infer(str(path), model="crowd-bt")
    assert got.report == expected
    assert " ".join(got.sigma_max) == "pickup_key open_door close_door drop_key pickup_box"
    eta = {a["annotator"]: a["reliability"] for a in got.report["annotators"]}
    assert eta["cy"] < min(eta["ann"], eta["bob"])
    assert tp2p.infer(str(path)).report["model"] == "bt"
    with pytest.raises(ValueError, match="model"):
        tp2p.infer(str(path), model="crowd")


@pytest.mark.parametrize("policy", ["drop", "weight"])
def test_gold_screen_equals_the_cli_json(tp2p_bin, policy):
    # Gold questions (issue 21): plain bt is wrong on gold_prefs.jsonl; the screen drops (or
    # weights to zero) the backwards annotator cy and bt finds the task, as `tp2p infer --gold`.
    path, gold = DATA / "gold_prefs.jsonl", DATA / "crowd_gold.jsonl"
    task = "pickup_key open_door close_door drop_key pickup_box"
    args = ("--gold", str(gold), "--gold-min", "0.6", "--gold-policy", policy)
    expected = cli_json(tp2p_bin, path, *args)
    got = tp2p.infer(path, gold=gold, gold_min=0.6, gold_policy=policy)
    assert got.report == expected
    assert " ".join(got.sigma_max) == task
    assert " ".join(tp2p.infer(path).sigma_max) != task
    scored = tp2p.infer(path, gold=gold)
    assert scored.report == cli_json(tp2p_bin, path, "--gold", str(gold))
    acc = {a["annotator"]: a["gold"]["accuracy"] for a in scored.report["annotators"]}
    assert acc["cy"] < 0.2 < 0.9 < min(acc["ann"], acc["bob"])
    with pytest.raises(ValueError, match="gold_policy"):
        tp2p.infer(path, gold=gold, gold_min=0.6, gold_policy="keep")
    with pytest.raises(ValueError, match="gold_min"):
        tp2p.infer(path, gold_min=0.6)
    with pytest.raises(ValueError, match="gold_min"):
        tp2p.infer(path, gold=gold, gold_min=1.5)
    with pytest.raises(OSError):
        tp2p.infer(path, gold=DATA / "missing_gold.jsonl")


def test_skipped_lines_equal_the_cli_json(tp2p_bin, tmp_path):
    # The skipped-lines warning is the library's text; only the CLI's human table adds a hint.
    path = tmp_path / "bad.jsonl"
    good = (DATA / "warehouse_prefs.jsonl").read_text()
    path.write_text(good + '{"preferred": ["a"]}\nnot json\n')
    expected = cli_json(tp2p_bin, path, "--skip-invalid")
    got = tp2p.infer(path, skip_invalid=True)
    assert got.report == expected
    assert "2 invalid line(s) were skipped" in got.warnings
    with pytest.raises(ValueError):
        tp2p.infer(path)


def test_compiled_sigma_max_equals_the_cli_compiler(tp2p_bin, tmp_path):
    path = DATA / "warehouse_prefs.jsonl"
    out = tmp_path / "cli.wfa"
    subprocess.run(
        [tp2p_bin, "compile", str(path), "--events", "pickup_ball", "-o", str(out)],
        check=True, capture_output=True,
    )
    assert tp2p.infer(path).compile(events=["pickup_ball"]).to_bytes() == out.read_bytes()


def test_example2_sigma_max_and_compile():
    r = tp2p.infer(DATA / "paper_example2.jsonl")
    assert r.sigma_max == ["pickup_box", "open_door"]
    task = r.compile()
    assert task.sigma_max == r.sigma_max
    assert task.score(["pickup_box", "pickup_box", "open_door"]) == 1.171875


def test_judgments_in_memory_equal_the_file():
    path = DATA / "warehouse_prefs.jsonl"
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    from_file = tp2p.infer(path).report
    from_rows = tp2p.infer(rows).report
    from_bytes = tp2p.infer(path.read_bytes()).report
    for rep in (from_rows, from_bytes):
        for k in ("summary", "fit", "sigma_max", "words", "identifiability", "warnings"):
            assert rep[k] == from_file[k], k
    tuples = [(r["preferred"], r["rejected"], r.get("tie", False)) for r in rows]
    assert tp2p.infer(tuples).sigma_max == from_file["sigma_max"]


@pytest.mark.parametrize(
    "data, kw, words",
    [
        ([{"preferred": ["a"], "rejected": []}, {"preferred": ["a"]}], {}, ["<judgments>:2", "rejected"]),
        ([{"preferred": ["a"], "rejected": ["a"]}], {}, ["<judgments>:1"]),
        ([{"preferred": ["a b"], "rejected": []}], {}, ["<judgments>:1"]),
        ([{"preferred": ["a"], "rejected": [], "color": 1}], {}, ["<judgments>:1", "color"]),
        ([], {}, ["no judgments"]),
        ([42], {}, ["judgments[0]"]),
        ([(["a"], [])], {"method": "newton"}, ["method", "newton"]),
        ([(["a"], [])], {"alpha": -1.0}, ["alpha"]),
        ([(["a"], [])], {"format": "xml"}, ["format", "xml"]),
        (b"\xff\xfe", {}, ["<bytes>", "UTF-8"]),
    ],
)
def test_bad_data_raises_value_error_naming_the_line(data, kw, words):
    with pytest.raises(ValueError) as e:
        tp2p.infer(data, **kw)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(OSError):
        tp2p.infer(tmp_path / "missing.jsonl")
