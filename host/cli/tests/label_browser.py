#!/usr/bin/env python3
"""Drives the labelling page in a real headless Chromium over W3C WebDriver (plain HTTP, only
the standard library): answers by click and by key, undoes, reloads, and checks the answer file
line by line; also checks that requests without the token or with a foreign Host header get 403.

Then tp2p-rollout/2 files of another environment: two videos encoded with PyAV (WebM/VP9 and
MP4/H.264, flat colours that say which frame is shown) play, pause, step and replay on the page's
one clock, each showing the clock's frame, with each event marked under its side when the clock
passes its time; then image frames beside a rollout with no media.

Usage: label_browser.py TP2P_BINARY [--screenshot PNG]   (runs `TP2P_BINARY label ...`)
       label_browser.py TP2P_BINARY --recorded ROLLOUTS   (only: two videos of the recorder's file)
Needs `chromium` and `chromedriver` (Debian: chromium, chromium-driver) on PATH, and PyAV and
NumPy in the Python running it (.ci/run: .venv-record).
"""

import argparse
import base64
import http.client
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
ROLLOUTS = os.path.join(HERE, "fixtures", "label", "rollouts.jsonl")
ARROW_LEFT, ARROW_RIGHT, ARROW_DOWN = "\ue012", "\ue014", "\ue015"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Driver:
    def __init__(self, port):
        self.base = f"http://127.0.0.1:{port}"
        caps = {"capabilities": {"alwaysMatch": {"browserName": "chrome", "goog:chromeOptions": {
            "binary": "/usr/bin/chromium",
            "args": ["--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,820"]}}}}
        self.sid = self.call("POST", "/session", caps)["sessionId"]

    def call(self, method, path, body=None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.base + path, data=data, method=method,
                                     headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=60) as r:
            return json.load(r)["value"]

    def s(self, method, path, body=None):
        return self.call(method, f"/session/{self.sid}{path}", body)

    def go(self, url):
        self.s("POST", "/url", {"url": url})

    def find(self, css):
        v = self.s("POST", "/element", {"using": "css selector", "value": css})
        return next(iter(v.values()))

    def text(self, css):
        return self.s("GET", f"/element/{self.find(css)}/text")

    def click(self, css):
        self.s("POST", f"/element/{self.find(css)}/click", {})

    def key(self, k):
        self.s("POST", "/actions", {"actions": [{"type": "key", "id": "kb", "actions": [
            {"type": "keyDown", "value": k}, {"type": "keyUp", "value": k}]}]})

    def script(self, js):
        return self.s("POST", "/execute/sync", {"script": js, "args": []})

    def script_async(self, js, *args):
        return self.s("POST", "/execute/async", {"script": js, "args": list(args)})

    def screenshot(self, path):
        with open(path, "wb") as f:
            f.write(base64.b64decode(self.s("GET", "/screenshot")))

    def quit(self):
        self.call("DELETE", f"/session/{self.sid}")


def wait(what, f, timeout=20):
    end = time.time() + timeout
    while time.time() < end:
        v = f()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def lines(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def shown(d):
    """The question id and the two words on the page, once a question is shown."""
    qid = d.text("#qid")
    if not qid:
        return None
    words = d.script("return ['left-word','right-word'].map(i => "
                     "[...document.getElementById(i).children].map(li => li.textContent))")
    return qid, words[0], words[1]


def next_question(d, previous):
    return wait("the next question", lambda: (lambda s: s if s and s[0] != previous else None)(shown(d)))


def check_security(port, token):
    def status(path, host):
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        c.putrequest("GET", path, skip_host=True)
        c.putheader("Host", host)
        c.endheaders()
        code = c.getresponse().status
        c.close()
        return code
    ok_host = f"127.0.0.1:{port}"
    assert status(f"/?token={token}", ok_host) == 200
    assert status("/", ok_host) == 403, "no token must be refused"
    assert status("/?token=wrong", ok_host) == 403, "a wrong token must be refused"
    assert status(f"/?token={token}", f"evil.example:{port}") == 403, "a foreign Host must be refused"
    assert status(f"/video/1?token={token}", ok_host) == 404, "no video is named: nothing served"
    assert status(f"/../../etc/passwd?token={token}", ok_host) == 404


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("--screenshot")
    ap.add_argument("--recorded", metavar="ROLLOUTS",
                    help="only check two videos of this file (the Python recorder's output) on the page")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp()
    if args.recorded:
        return only_recorded(args, tmp)
    out = os.path.join(tmp, "prefs.jsonl")
    server = subprocess.Popen([args.binary, "label", ROLLOUTS, "--out", out, "--strategy", "random",
                               "--budget", "8", "--annotator", "tester"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    drv_port = free_port()
    driver = subprocess.Popen(["chromedriver", f"--port={drv_port}"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    d = None
    try:
        url = server.stdout.readline().strip().split()[-1]
        m = re.match(r"http://127\.0\.0\.1:(\d+)/\?token=([0-9a-f]{32})$", url)
        assert m, url
        port, token = int(m.group(1)), m.group(2)
        check_security(port, token)
        wait("chromedriver", lambda: _up(drv_port))
        d = Driver(drv_port)
        d.go(url)

        # 1. Click "left is better".
        q1, l1, r1 = wait("the first question", lambda: shown(d))
        d.click("#left-better")
        q2, l2, r2 = next_question(d, q1)
        got = lines(out)
        assert len(got) == 1 and got[0]["id"] == q1, got
        assert got[0]["preferred"] == l1 and got[0]["rejected"] == r1, (got, l1, r1)
        assert got[0]["annotator"] == "tester" and got[0]["time_s"] >= 0

        # 2. Keys: → (right is better), then ↓ (equal).
        d.key(ARROW_RIGHT)
        q3, l3, r3 = next_question(d, q2)
        got = lines(out)
        assert len(got) == 2 and got[1]["id"] == q2 and got[1]["preferred"] == r2, got
        d.key(ARROW_DOWN)
        q4, _, _ = next_question(d, q3)
        got = lines(out)
        assert len(got) == 3 and got[2]["id"] == q3 and got[2].get("tie") is True, got
        assert (got[2]["preferred"], got[2]["rejected"]) == (l3, r3)

        # 3. Undo: a retraction line, and the same pair (same rollouts, same sides) again.
        d.click("#undo")
        q5, l5, r5 = next_question(d, q4)
        got = lines(out)
        assert len(got) == 4 and got[3] == {"retract": q3}, got
        assert q5.split(":")[1] == q3.split(":")[1] and (l5, r5) == (l3, r3), (q5, q3)

        # 4. Reload: the tab keeps its question.
        d.go(url)
        q6, l6, r6 = wait("the question after reload", lambda: shown(d))
        assert q6 == q5, (q6, q5)
        if args.screenshot:
            time.sleep(1.5)  # let the replay run a few steps
            d.screenshot(args.screenshot)

        # 5. Can't tell writes a can't-tell record (no judgment); the next answer is by key again.
        d.key("s")
        q7, l7, r7 = next_question(d, q6)
        got = lines(out)
        assert len(got) == 5 and got[4]["cannot_tell"] == [l6, r6] and got[4]["id"] == q6, got
        assert got[4]["annotator"] == "tester" and "preferred" not in got[4], got
        d.key(ARROW_LEFT)
        next_question(d, q7)
        got = lines(out)
        assert len(got) == 6 and got[5]["id"] == q7 and got[5]["preferred"] == l7, got
        progress = d.text("#progress")
        assert progress.startswith("question 5 of 8"), progress

        # 6. Answer until the budget is spent: the banner says so and no pair is left.
        q = d.text("#qid")
        for _ in range(3):
            d.key(ARROW_LEFT)
            q = next_question(d, q)[0]
        d.key(ARROW_LEFT)
        wait("the stop banner", lambda: d.script("return !document.getElementById('stop').hidden"))
        assert d.text("#stop").startswith("Budget spent: 7 answers saved"), d.text("#stop")
        assert d.text("#qid") == ""
        got = lines(out)
        live = [l for l in got if "retract" not in l]
        assert len(got) == 10 and len(live) == 9, got
        assert len({l["id"] for l in live}) == 9
        assert sum("cannot_tell" in l for l in live) == 1, live
        print("browser test: click, keys, equal, undo, reload, can't tell, budget banner: the file has", len(got), "lines as expected")
        video_sync(args.binary, d, tmp)
    finally:
        if d:
            d.quit()
        driver.kill()
        server.kill()
        server.wait()


# Clips made the way the Python recorder makes them (PyAV, VP9/WebM and H.264/MP4; the recorder
# itself replaces this once it is in the tree): frame i of clip k is a flat colour whose red
# channel encodes i, so the test can read which frame each side shows.
FPS = 10


def level(i):
    return 40 + 6 * i


def frame_index(red):
    return round((red - 40) / 6)


def make_clip(path, codec, n, blue):
    import av
    import numpy as np
    c = av.open(path, "w")
    s = c.add_stream(codec, rate=FPS)
    s.width, s.height, s.pix_fmt = 96, 64, "yuv420p"
    s.options = {"deadline": "realtime", "cpu-used": "8"} if codec == "libvpx-vp9" else {"preset": "ultrafast"}
    for i in range(n):
        f = np.zeros((64, 96, 3), np.uint8)
        f[:, :, 0], f[:, :, 1], f[:, :, 2] = level(i), 160, blue
        for packet in s.encode(av.VideoFrame.from_ndarray(f, format="rgb24")):
            c.mux(packet)
    for packet in s.encode():
        c.mux(packet)
    c.close()


def write_png(path, rgb, w=32, h=24):
    """A flat-colour PNG (stdlib only: zlib + struct)."""
    import struct
    import zlib
    row = b"\x00" + bytes(rgb) * w
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(row * h)) + chunk(b"IEND", b""))


def ev(t, name, time_s=None):
    e = {"t": t, "event": name}
    if time_s is not None:
        e["time_s"] = time_s
    return e


def v2(i, events, **extra):
    return {"format": "tp2p-rollout/2", "id": i, "events": events, "word": [e["event"] for e in events], **extra}


def media_files(tmp):
    """Two rollouts files of tp2p-rollout/2: two videos; image frames beside a rollout with no media."""
    make_clip(os.path.join(tmp, "a.webm"), "libvpx-vp9", 30, 60)
    make_clip(os.path.join(tmp, "b.mp4"), "libx264", 24, 200)
    os.makedirs(os.path.join(tmp, "frames"))
    files = []
    for i in range(10):
        files.append(f"frames/{i}.png")
        write_png(os.path.join(tmp, files[-1]), (level(i), 90, 30))
    env = {"id": "synthetic-colour-ramp"}
    videos = [
        # Left: a WebM at 10 fps; the last event's time is given (2.5 s), the others are t / fps.
        v2(0, [ev(5, "pickup_key"), ev(12, "open_door"), ev(20, "reach_goal", 2.5)], steps=29,
           video="a.webm", fps=FPS, env=env, hidden={"return": 3}, policy="scripted"),
        v2(1, [ev(8, "pickup_key"), ev(15, "drop_key")], steps=23, video="b.mp4", fps=FPS, env=env,
           hidden={"return": 1}),
    ]
    frames = [
        v2(2, [ev(3, "open_door"), ev(7, "pickup_key")], steps=9, frames={"fps": 5, "files": files}, env=env,
           hidden={"return": 2}),
        # No media and no fps: its events follow the page's 4 steps per second.
        v2(3, [ev(2, "drop_key"), ev(6, "pickup_key")], steps=8, hidden={"return": 0}),
    ]
    paths = []
    for name, rows in (("videos.jsonl", videos), ("frames.jsonl", frames)):
        paths.append(os.path.join(tmp, name))
        with open(paths[-1], "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in rows)
    return paths


# Everything one script reads in one turn of the page: the clock, each side's media (the red
# channel of its centre pixel: which frame it shows) and its word's marks.
STATE_JS = """
const probe = document.createElement('canvas');
probe.width = 8; probe.height = 8;
const ctx = probe.getContext('2d');
return ['left', 'right'].map((side) => {
  const v = document.getElementById(side + '-video');
  const c = document.getElementById(side + '-canvas');
  let red = null;
  const src = v.hidden ? c : v;
  if (v.hidden ? c.dataset.frame !== undefined : v.readyState >= 2) {
    ctx.drawImage(src, 0, 0, 8, 8);
    red = ctx.getImageData(4, 4, 1, 1).data[0];
  }
  const marks = [...document.getElementById(side + '-word').children].map(
    (li) => ({event: li.textContent, cls: li.className, time: Number(li.dataset.time)}));
  return {kind: document.getElementById(side).dataset.kind, hidden: v.hidden, paused: v.paused,
          t: v.currentTime, duration: v.duration, ready: v.readyState, frame: c.dataset.frame, red, marks,
          clock: clock.t, playing: clock.playing};
});"""


def check_marks(sides):
    """Each event is marked done exactly when the clock has passed its time; the latest one done
    is highlighted for a second."""
    for s in sides:
        done = [m for m in s["marks"] if m["time"] <= s["clock"] + 1e-6]
        for m in s["marks"]:
            want = "done" if m in done else "later"
            assert m["cls"].split()[0] == want, (m, s["clock"])
        now = [m for m in s["marks"] if "now" in m["cls"].split()]
        if done and s["clock"] - done[-1]["time"] < 1 - 1e-6:
            assert now == [done[-1]], s
        else:
            assert not now or abs(s["clock"] - done[-1]["time"] - 1) < 0.05, s


def set_clock(d, t):
    d.script(f"play(false); clock.t = {t}; draw();")


def start_label(binary, path, out):
    server = subprocess.Popen([binary, "label", path, "--out", out, "--budget", "1"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return server, server.stdout.readline().strip().split()[-1]


def video_sync(binary, d, tmp):
    """Two recorded videos (WebM and MP4) on one clock: both play, pause, step and replay
    together, show the clock's frame, and each event is marked under its side as it happens."""
    videos, frames = media_files(tmp)
    out = os.path.join(tmp, "prefs_video.jsonl")
    server, url = start_label(binary, videos, out)
    try:
        d.go(url)
        qid = wait("the question", lambda: shown(d))[0]
        ids = [int(x) for x in qid.split(":r")[1].split("-r")]  # rollout ids, left and right
        n_frames = {0: 30, 1: 24}
        state = lambda: d.script(STATE_JS)
        wait("both videos loaded", lambda: all(s["kind"] == "video" and not s["hidden"] and s["ready"] >= 2
                                                for s in state()))
        # Playing from the start: both advance on the clock (the page's 0.15 s tolerance, plus a
        # frame), and every sample of the words agrees with the clock.
        d.key("r")
        seen = set()
        end = time.time() + 20
        while time.time() < end:
            sides = state()
            check_marks(sides)
            if all(not s["paused"] for s in sides) and sides[0]["clock"] > 0.3:
                for s in sides:
                    assert abs(s["t"] - s["clock"]) < 0.35, sides
                    if s["red"] is not None:
                        assert abs(frame_index(s["red"]) - s["t"] * FPS) <= 2.5, sides
            seen.update(m["event"] for s in sides for m in s["marks"] if "now" in m["cls"])
            if sides[0]["clock"] > 1.9:
                break
            time.sleep(0.03)
        # Each event before 1.9 s was highlighted as it happened (for a second each).
        assert {"pickup_key", "open_door", "drop_key"} <= seen, seen
        # Pause: both stop at the clock's time, and stay there.
        d.click("#play")
        wait("both paused at the clock", lambda: all(
            s["paused"] and abs(s["t"] - s["clock"]) <= 0.02 for s in state()))
        before = state()
        time.sleep(0.5)
        after = state()
        assert [s["t"] for s in after] == [s["t"] for s in before], (before, after)
        # Mid-frame times: both show the clock's frame; the words are marked by time (the
        # left's last event by its time_s, 2.5 s, not t / fps = 2.0 s).
        for t, done0, done1 in ((1.25, 2, 1), (2.15, 2, 2), (2.35, 2, 2), (2.55, 3, 2)):
            set_clock(d, t)
            def at_frame():
                sides = state()
                # A video shorter than the clock shows its last frame.
                return all(s["paused"] and s["red"] is not None and abs(s["t"] - min(t, s["duration"])) < 0.03
                           and frame_index(s["red"]) == min(int(t * FPS), n - 1)
                           for s, n in zip(sides, (n_frames[i] for i in ids))) and sides
            sides = wait(f"both videos showing the frame of {t} s", at_frame)
            check_marks(sides)
            done = {0: done0, 1: done1}
            assert [sum(m["cls"].startswith("done") for m in s["marks"]) for s in sides] == [done[i] for i in ids], sides
        # Step: the clock goes to the next frame (1/10 s), both paused videos show it.
        set_clock(d, 1.25)
        d.click("#step")
        wait("both videos at the next frame", lambda: all(
            s["paused"] and abs(s["clock"] - 1.3) < 1e-9 and abs(s["t"] - 1.3) < 0.03 for s in state()))
        # Replay: back to the start, both playing again.
        d.key("r")
        wait("both videos replaying from 0", lambda: all(
            not s["paused"] and s["t"] < 1.0 and s["clock"] < 1.0 for s in state()))
        d.key(ARROW_LEFT)
        wait("the answer on disk", lambda: os.path.exists(out) and len(lines(out)) == 1)
        print("browser test: two PyAV videos (WebM, MP4) play, pause, step and replay in sync; events marked at their times")
    finally:
        server.kill()
        server.wait()
    frame_sequence(binary, d, tmp, frames)


def frame_sequence(binary, d, tmp, path):
    """Image frames beside a rollout without media: the frames follow the clock (served by id and
    index), the other side's events follow its steps."""
    out = os.path.join(tmp, "prefs_frames.jsonl")
    server, url = start_label(binary, path, out)
    try:
        d.go(url)
        wait("the question", lambda: shown(d))
        state = lambda: d.script(STATE_JS)
        for t in (0.1, 0.95, 1.3, 1.9, 2.5):
            set_clock(d, t)
            def ready():
                sides = state()
                by = {s["kind"]: s for s in sides}
                f = by.get("frames")
                want = min(int(t * 5), 9)
                return f and f["frame"] == str(want) and f["red"] is not None and frame_index(f["red"]) == want and sides
            sides = wait(f"frame of {t} s", ready)
            check_marks(sides)
            by = {s["kind"]: s for s in sides}
            assert set(by) == {"frames", "none"}, by
            # Frames at 5 fps: open_door at step 3 = 0.6 s; no media: drop_key at step 2 = 0.5 s.
            assert [m["time"] for m in by["frames"]["marks"]] == [0.6, 1.4], by
            assert [m["time"] for m in by["none"]["marks"]] == [0.5, 1.5], by
        d.key(ARROW_RIGHT)
        wait("the answer on disk", lambda: os.path.exists(out) and len(lines(out)) == 1)
        print("browser test: image frames follow the clock beside a rollout without media; events marked at their steps")
    finally:
        server.kill()
        server.wait()


def recorded_sync(binary, d, tmp, source):
    """Two videos the Python recorder made (tp2p.record): both play, pause, step and replay on
    one clock, and their events are marked at the times the file gives (time_s, else t / fps)."""
    base = os.path.dirname(os.path.abspath(source))
    picked, words = [], set()
    for r in lines(source):
        if r.get("video") and r["events"] and tuple(r["word"]) not in words:
            words.add(tuple(r["word"]))
            r["video"] = os.path.join(base, r["video"])
            picked.append(r)
        if len(picked) == 2:
            break
    assert len(picked) == 2, f"{source}: two rollouts with videos, events and distinct words needed"
    path = os.path.join(tmp, "recorded.jsonl")
    with open(path, "w") as f:
        f.writelines(json.dumps(r) + "\n" for r in picked)
    expected = {r["id"]: [e.get("time_s", e["t"] / r["fps"]) for e in r["events"]] for r in picked}
    fps = max(r["fps"] for r in picked)
    out = os.path.join(tmp, "prefs_recorded.jsonl")
    server, url = start_label(binary, path, out)
    try:
        d.go(url)
        qid = wait("the question", lambda: shown(d))[0]
        left, right = (int(x) for x in qid.split(":r")[1].split("-r"))
        state = lambda: d.script(STATE_JS)
        wait("both videos loaded", lambda: all(s["kind"] == "video" and s["ready"] >= 2 for s in state()))
        sides = state()
        for s, rid in zip(sides, (left, right)):
            got = [m["time"] for m in s["marks"]]
            assert all(abs(a - b) < 1e-3 for a, b in zip(got, expected[rid])) and len(got) == len(expected[rid]), (got, expected[rid])
        end = time.time() + 15
        while time.time() < end:
            sides = state()
            check_marks(sides)
            if all(not s["paused"] for s in sides) and sides[0]["clock"] > 0.3:
                for s in sides:
                    assert abs(s["t"] - min(s["clock"], s["duration"])) < 0.35, sides
            if sides[0]["clock"] > 2.0 or not sides[0]["playing"]:
                break
            time.sleep(0.05)
        d.click("#play")
        wait("both paused at the clock", lambda: all(
            s["paused"] and abs(s["t"] - min(s["clock"], s["duration"])) <= 0.02 for s in state()))
        set_clock(d, 0.55)
        d.click("#step")
        target = (int(0.55 * fps + 1e-9) + 1) / fps
        wait("both videos at the next frame", lambda: all(
            s["paused"] and abs(s["clock"] - target) < 1e-9 and abs(s["t"] - min(target, s["duration"])) < 0.03
            for s in state()))
        d.key("r")
        wait("both videos replaying from 0", lambda: all(not s["paused"] and s["clock"] < 1.0 for s in state()))
        d.key(ARROW_LEFT)
        wait("the answer on disk", lambda: os.path.exists(out) and len(lines(out)) == 1)
        print(f"browser test: two videos of the recorder ({source}) play, pause, step and replay in sync; events marked at their times")
    finally:
        server.kill()
        server.wait()


def only_recorded(args, tmp):
    drv_port = free_port()
    driver = subprocess.Popen(["chromedriver", f"--port={drv_port}"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    d = None
    try:
        wait("chromedriver", lambda: _up(drv_port))
        d = Driver(drv_port)
        recorded_sync(args.binary, d, tmp, args.recorded)
    finally:
        if d:
            d.quit()
        driver.kill()
    return 0


def _up(port):
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=2) as r:
            return json.load(r)["value"]["ready"]
    except (urllib.error.URLError, ConnectionError, OSError):
        return False


if __name__ == "__main__":
    sys.exit(main())
