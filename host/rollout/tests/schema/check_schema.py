#!/usr/bin/env python3
"""Checks docs/rollout.schema.json (JSON Schema draft 2020-12, with the `jsonschema` package)
against the Rust reader's verdicts, and validates rollouts files written by tp2p's writers.

  check_schema.py --cases           the hand-written lines in this folder: good.jsonl valid,
                                    bad.jsonl invalid, semantic.jsonl valid (the reader refuses
                                    them by rules a schema cannot state; host/rollout/tests/schema.rs)
  check_schema.py --samples FILE    generated lines with the Rust reader's verdict
                                    (TP2P_ROLLOUT_SAMPLES=FILE cargo test -p tp2p-rollout --test schema):
                                    the schema must agree on every line not marked semantic
  check_schema.py FILE...           every line of these rollouts files (tp2p demo's, the Python
                                    recorder's) must be a valid tp2p-rollout/2 line

Exit status 1 with the first disagreement per check printed.
"""

import argparse
import json
import os
import sys

import jsonschema

HERE = os.path.dirname(os.path.abspath(__file__))
SCHEMA = os.path.join(HERE, "..", "..", "..", "..", "docs", "rollout.schema.json")


def validator():
    with open(SCHEMA) as f:
        schema = json.load(f)
    cls = jsonschema.validators.validator_for(schema)
    assert cls is jsonschema.Draft202012Validator, cls
    cls.check_schema(schema)
    return cls(schema, format_checker=cls.FORMAT_CHECKER)


def errors(v, text):
    """The schema's complaints about one line of text (not JSON: one complaint)."""
    try:
        instance = json.loads(text)
    except json.JSONDecodeError as e:
        return [f"not JSON: {e}"]
    return [f"{'/'.join(map(str, e.absolute_path)) or '.'}: {e.message}" for e in v.iter_errors(instance)]


def line_text(case):
    line = case["line"]
    return line if isinstance(line, str) else json.dumps(line)


def check_cases(v):
    bad = 0
    for name, want_valid in (("good", True), ("bad", False), ("semantic", True)):
        before = bad
        with open(os.path.join(HERE, name + ".jsonl")) as f:
            cases = [json.loads(line) for line in f if line.strip()]
        for c in cases:
            errs = errors(v, line_text(c))
            if (not errs) != want_valid:
                bad += 1
                print(f"{name}.jsonl: {c['why']!r}: schema says {'valid' if not errs else errs}, want {'valid' if want_valid else 'invalid'}")
        if bad == before:
            print(f"{name}.jsonl: {len(cases)} lines, the schema gives the expected verdict")
    return bad


def check_samples(v, path):
    bad = n = semantic = 0
    with open(path) as f:
        for line in f:
            s = json.loads(line)
            n += 1
            errs = errors(v, s["line"])
            if s["semantic"]:
                semantic += 1
                assert not s["rust"], s
                if errs:
                    bad += 1
                    print(f"semantic sample is not schema-valid: {s['line']}: {errs}")
            elif (not errs) != s["rust"]:
                bad += 1
                print(f"disagree: Rust {'reads' if s['rust'] else 'refuses'} it, the schema {errs or 'accepts it'}: {s['line']}")
    print(f"{path}: {n} generated lines, {semantic} refused only by the reader's extra rules; schema and reader disagree on {bad}")
    return bad


def check_files(v, paths):
    bad = 0
    for path in paths:
        n = 0
        with open(path) as f:
            for i, line in enumerate(f, 1):
                if not line.strip():
                    continue
                n += 1
                errs = errors(v, line)
                if errs:
                    bad += 1
                    print(f"{path}:{i}: {errs[0]}")
                    break
        print(f"{path}: {n} lines valid tp2p-rollout/2" if not bad else f"{path}: invalid")
    return bad


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", action="store_true")
    ap.add_argument("--samples")
    ap.add_argument("files", nargs="*")
    a = ap.parse_args()
    v = validator()
    bad = 0
    if a.cases:
        bad += check_cases(v)
    if a.samples:
        bad += check_samples(v, a.samples)
    bad += check_files(v, a.files)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
