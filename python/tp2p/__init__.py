"""tp2p: temporal preferences to policy.

A few human preferences between behaviours → a Bradley–Terry ranking of their words of events
(:func:`infer`) → sigma_max, the top word → its task file (:class:`TaskFile`) → a monitor
(:class:`Monitor`) that scores what a robot does and shapes a learner's reward
(:class:`RewardShaper`). :mod:`tp2p.gym` has the warehouse case study as a Gymnasium
environment and :class:`tp2p.gym.TaskMonitor`, a wrapper for any environment;
:mod:`tp2p.ipc` talks to the ``tp2p monitor`` daemon (needs ``iceoryx2``).

>>> import tp2p
>>> task = tp2p.TaskFile.compile(["pickup_box", "open_door"], p=1.25, c=0.75)
>>> m = task.monitor()
>>> [m.step(e).kind for e in ["pickup_box", "pickup_box", None, "open_door"]]
['advanced', 'deviated', 'epsilon', 'advanced']
>>> m.score  # the paper's Example 2: 1.25 · 0.75 · 1.25
1.171875
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Iterable, List, Optional, Sequence, Union

from tp2p._tp2p import (
    STAGE_NAMES,
    WAREHOUSE_EVENTS,
    WAREHOUSE_TASK,
    Monitor,
    Reward,
    RewardShaper,
    Step,
    TaskFile,
    __version__,
    infer_ranking,
)

__all__ = [
    "InferResult",
    "Monitor",
    "Reward",
    "RewardShaper",
    "STAGE_NAMES",
    "Step",
    "TaskFile",
    "WAREHOUSE_EVENTS",
    "WAREHOUSE_TASK",
    "__version__",
    "infer",
    "pipeline",
]


@dataclass(frozen=True)
class RankedItem:
    """One behaviour of the ranking."""

    rank: int
    item: int
    word: List[str]
    score: float
    se: Optional[float]
    wins: float
    losses: float


@dataclass(frozen=True)
class InferResult:
    """What ``tp2p infer`` reports. ``report`` is exactly the CLI's ``--json`` object."""

    sigma_max: List[str]
    ranking: List[RankedItem]
    p_best: Optional[float]
    margin: Optional[float]
    warnings: List[str]
    report: dict = field(repr=False)
    _inference: Any = field(default=None, repr=False, compare=False)

    def compile(self, p: float = 1.25, c: float = 0.75, events: Optional[Sequence[str]] = None) -> TaskFile:
        """sigma_max as a task file; the vocabulary is every event of the dataset, then
        ``events`` (``tp2p compile PREFS``'s ``task_from_ranking``, in Rust)."""
        if self._inference is None:
            raise ValueError("this InferResult was not made by tp2p.infer; it has no dataset to compile")
        return self._inference.compile(p=p, c=c, events=events)


Judgment = Union[dict, Sequence[Any]]


def _judgments_text(judgments: Iterable[Judgment]) -> str:
    lines = []
    for i, j in enumerate(judgments):
        if isinstance(j, dict):
            row = j
        elif isinstance(j, (list, tuple)) and len(j) in (2, 3):
            row = {"preferred": list(j[0]), "rejected": list(j[1])}
            if len(j) == 3:
                row["tie"] = bool(j[2])
        else:
            raise ValueError(
                f"judgments[{i}]: expected a dict or a (preferred, rejected[, tie]) tuple"
            )
        lines.append(json.dumps(row))
    return "\n".join(lines) + "\n"


def infer(
    data: Union[str, os.PathLike, bytes, Iterable[Judgment]],
    method: str = "map",
    alpha: Optional[float] = None,
    *,
    format: Optional[str] = None,
    skip_invalid: bool = False,
    model: str = "bt",
    gold: Optional[Union[str, os.PathLike]] = None,
    gold_min: Optional[float] = None,
    gold_policy: str = "drop",
) -> InferResult:
    """Fits Bradley–Terry to a preference dataset and ranks its words (paper Sec. 4.1).

    ``data`` is a path (``.jsonl`` or ``.csv``), the bytes of such a file, or judgments: dicts
    with ``preferred``/``rejected`` lists of event names (and optional ``tie``, ``annotator``,
    ``time_s``, ``id``), or ``(preferred, rejected[, tie])`` tuples; errors name
    ``<judgments>:LINE`` with line ``i + 1`` for ``judgments[i]``. ``method`` is ``"map"``
    (default, alpha 0.5) or ``"mm"``. ``model`` is ``"bt"`` (default) or ``"crowd-bt"`` (one
    reliability per annotator, fitted jointly; ``report["annotators"]`` lists them). ``gold`` is
    a file of gold questions (a preference dataset whose answers are known): each annotator's
    accuracy on them goes into ``report["annotators"]``, and with ``gold_min`` those below it are
    dropped (``gold_policy="drop"``) or down-weighted (``"weight"``) before the fit, as
    ``tp2p infer --gold FILE --gold-min ACC --gold-policy drop|weight`` (docs/crowd.md). The
    numbers are those of ``tp2p infer --json``.
    """
    kw = dict(
        format=format,
        method=method,
        alpha=alpha,
        skip_invalid=skip_invalid,
        model=model,
        gold=None if gold is None else os.fspath(gold),
        gold_min=gold_min,
        gold_policy=gold_policy,
    )
    if isinstance(data, (str, os.PathLike)):
        inference = infer_ranking(path=os.fspath(data), **kw)
    elif isinstance(data, (bytes, bytearray)):
        try:
            decoded = bytes(data).decode("utf-8")
        except UnicodeDecodeError as e:
            raise ValueError(f"<bytes>: not UTF-8 ({e})") from None
        inference = infer_ranking(text=decoded, source="<bytes>", **kw)
    else:
        inference = infer_ranking(text=_judgments_text(data), source="<judgments>", **kw)
    return _result(inference)


def _result(inference: Any) -> InferResult:
    report = inference.report()
    s = report["summary"]
    words = report["words"]
    ranking = []
    for i in s["ranking"]:
        it = s["items"][i]
        ranking.append(
            RankedItem(
                rank=it["rank"],
                item=i,
                word=words[i],
                score=it["score"],
                se=it.get("se"),
                wins=it["wins"],
                losses=it["losses"],
            )
        )
    top = s["top"]
    return InferResult(
        sigma_max=report["sigma_max"],
        ranking=ranking,
        p_best=top.get("p_best"),
        margin=top.get("margin"),
        warnings=[w["message"] for w in report["warnings"]],
        report=report,
        _inference=inference,
    )


from tp2p import gym  # noqa: E402  (registers tp2p/Warehouse-v0)
from tp2p import pipeline  # noqa: E402
