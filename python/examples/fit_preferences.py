"""Notebook-style: fit a preference file, look at the ranking, compile sigma_max, score words.

    python python/examples/fit_preferences.py [examples/data/warehouse_prefs.jsonl]

Each `# %%` cell runs as is in Jupyter or VS Code.
"""

# %% Fit Bradley-Terry to the judgments (the numbers of `tp2p infer --json`)
import sys
import tempfile
from pathlib import Path

import tp2p

path = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "examples" / "data" / "warehouse_prefs.jsonl"
result = tp2p.infer(path)  # method="map", alpha=0.5 by default
print(f"{path.name}: {result.report['n_judgments']} judgments over {len(result.ranking)} behaviours")

# %% The ranking, best first
for r in result.ranking[:6]:
    se = "-" if r.se is None else f"{r.se:.2f}"
    print(f"{r.rank:>3}  {r.score:+.3f} ± {se:<5} {' '.join(r.word) or '(empty)'}")

# %% sigma_max, and how far to trust it
print("sigma_max =", " ".join(result.sigma_max))
print(f"P(best) = {result.p_best:.2f}, margin to the runner-up = {result.margin:.3f}")
for w in result.warnings:
    print("warning:", w)

# %% Compile sigma_max into a task file; the vocabulary is every event of the dataset
task = result.compile(p=1.25, c=0.75)
print(task)
out = Path(tempfile.mkdtemp()) / "task.wfa"
task.save(out)
print(f"wrote {out} ({len(task.to_bytes())} bytes); `tp2p inspect {out}` reads it")

# %% Score a few behaviours with the monitor
for word in (result.sigma_max, result.sigma_max[:3], ["open_door", "pickup_key"]):
    m = task.monitor()
    kinds = m.run(word)
    print(f"{' '.join(word):<52} score {m.score:.4f}  progress {m.progress}/{len(m)}  {kinds}")

# %% Judgments can also be given in memory
mine = [(["pickup_box", "open_door"], ["open_door"]), (["pickup_box", "open_door"], ["pickup_box"])]
print("in-memory sigma_max:", tp2p.infer(mine).sigma_max)
