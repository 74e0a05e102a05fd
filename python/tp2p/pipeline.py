"""Algorithm 1, lines 2–4, on any rollouts file: questions, answers, Bradley–Terry, sigma_max.

:func:`run` is the Rust library ``tp2p-pipeline`` (``learn_from_files``): it reads the
candidate behaviours (a ``tp2p-rollout`` file), opens the answer file (or resumes it: every
answer already there counts), lets a simulated human answer ``tp2p label``'s questions until
the session stops (``simulate``: one of B-Pref's presets, judging each rollout by its hidden
return) and ranks the answers as ``tp2p infer`` does; ``sigma_max`` is compiled as
``tp2p compile PREFS`` does. Without ``simulate`` the file's answers (a person's, from
``tp2p label``) are used as they are.

>>> import tp2p
>>> r = tp2p.pipeline.run("tp2p-demo/rollouts.jsonl", "prefs.jsonl", simulate="oracle")  # doctest: +SKIP
>>> r.sigma_max, r.task  # doctest: +SKIP
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import List, Optional, Union

from tp2p._tp2p import TaskFile, learn_from_files

PRESETS = ("oracle", "noisy", "mistake", "skip", "equal")
"""The simulated humans (B-Pref's scripted teachers), as ``tp2p label --simulate`` names them."""

STRATEGIES = ("random", "top2", "infogain", "thompson", "auto")
"""Pair selection, as ``tp2p label --strategy`` names it."""


@dataclass(frozen=True)
class PipelineResult:
    """What the answers say the task is."""

    sigma_max: List[str]
    """The top word of the ranking ([] without answers)."""
    p_best: Optional[float]
    """P(sigma_max is the best word)."""
    task: Optional[TaskFile]
    """sigma_max compiled (None without answers, or when sigma_max is the empty word)."""
    inference: Optional["tp2p.InferResult"]  # noqa: F821
    """The ranking, as :func:`tp2p.infer` returns it (None without answers)."""
    asked: int
    """Questions in the answer file (judgments and can't-tells)."""
    answered: int
    """Judgments (preferences and ties)."""
    skipped: int
    """Can't-tell answers."""
    stop: Optional[str]
    """Why the session stopped asking: "confident", "budget" or None."""
    answers: str
    """The answer file (a preference dataset that ``tp2p infer`` reads)."""


def run(
    rollouts: Union[str, os.PathLike],
    answers: Union[str, os.PathLike],
    *,
    simulate: Optional[str] = None,
    strategy: str = "auto",
    budget: int = 15,
    stop_at: float = 0.9,
    seed: int = 0,
    p: float = 1.25,
    c: float = 0.75,
    method: str = "map",
    alpha: Optional[float] = None,
) -> PipelineResult:
    """Asks, ranks and compiles (see the module docs). Errors name the file and line:
    ``OSError`` for a file that cannot be read, ``ValueError`` for bad content or arguments."""
    from tp2p import _result

    r = learn_from_files(
        os.fspath(rollouts),
        os.fspath(answers),
        simulate=simulate,
        strategy=strategy,
        budget=budget,
        stop_at=stop_at,
        seed=seed,
        p=p,
        c=c,
        method=method,
        alpha=alpha,
    )
    inference = _result(r.inference) if r.inference is not None else None
    return PipelineResult(
        sigma_max=inference.sigma_max if inference is not None else [],
        p_best=inference.p_best if inference is not None else None,
        task=r.task,
        inference=inference,
        asked=r.asked,
        answered=r.answered,
        skipped=r.skipped,
        stop=r.stop,
        answers=r.answers,
    )
