"""Headless Chromium plays the recorder's videos: every `video` of a rollouts file reaches
readyState 4, plays (its clock moves), has the size PyAV decodes and the duration frames / fps.

    python python/tests/check_chromium_play.py ROLLOUTS.jsonl [--chromium chromium] [--max 4]

A page next to the rollouts file loads the videos with file:// and writes what it saw into the
DOM; `chromium --headless=new --dump-dom` prints it. Exit 1 on any video that fails.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

PAGE = """<html><body><pre id="r">pending</pre><script>
const names = %s, out = [];
function finish() { if (out.length == names.length) document.getElementById("r").textContent = JSON.stringify(out); }
for (const n of names) {
  const v = document.createElement("video"); v.muted = true; v.preload = "auto"; v.src = n;
  v.addEventListener("error", () => { out.push({name: n, error: v.error.code}); finish(); });
  v.addEventListener("canplaythrough", () => v.play().then(() => setTimeout(() => {
    out.push({name: n, ready: v.readyState, w: v.videoWidth, h: v.videoHeight, duration: v.duration,
              t: v.currentTime, error: v.error && v.error.code}); finish(); }, 300)), {once: true});
  document.body.appendChild(v);
}
</script></body></html>"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rollouts", type=Path)
    ap.add_argument("--chromium", default="chromium")
    ap.add_argument("--max", type=int, default=4, help="videos to check (the first ones)")
    a = ap.parse_args()
    import av  # the expected size and frame count come from PyAV's decoding

    rows = [json.loads(x) for x in a.rollouts.read_text().splitlines()]
    rows = [r for r in rows if "video" in r][: a.max]
    if not rows:
        print(f"{a.rollouts}: no rollout has a video", file=sys.stderr)
        return 1
    folder = a.rollouts.resolve().parent
    with tempfile.NamedTemporaryFile("w", suffix=".html", dir=folder, delete=False) as f:
        f.write(PAGE % json.dumps([r["video"] for r in rows]))
        page = Path(f.name)
    try:
        run = subprocess.run(
            [a.chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--allow-file-access-from-files",
             "--autoplay-policy=no-user-gesture-required", "--virtual-time-budget=15000", "--dump-dom",
             page.as_uri()], capture_output=True, text=True, timeout=120)
    finally:
        page.unlink()
    text = run.stdout.split('<pre id="r">', 1)[-1].split("</pre>", 1)[0]
    try:
        seen = {s["name"]: s for s in json.loads(text)}
    except ValueError:
        print(f"chromium did not report (exit {run.returncode}): {text[:200]!r}", file=sys.stderr)
        return 1
    bad = 0
    for r in rows:
        with av.open(str(folder / r["video"])) as c:
            frames = [f for f in c.decode(video=0)]
        w, h = frames[0].width, frames[0].height
        s = seen.get(r["video"], {})
        want = len(frames) / r["fps"]
        ok = (s.get("ready") == 4 and s.get("error") is None and s.get("w") == w and s.get("h") == h
              and abs(s.get("duration", 0) - want) < 0.15 and s.get("t", 0) > 0)
        bad += not ok
        print(f"{'ok ' if ok else 'BAD'} {r['video']}: chromium {s} | PyAV {len(frames)} frames {w}x{h}, "
              f"{want:.2f} s at {r['fps']} fps")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
