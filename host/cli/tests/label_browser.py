#!/usr/bin/env python3
"""Drives the labelling page in a real headless Chromium over W3C WebDriver (plain HTTP, only
the standard library): answers by click and by key, undoes, reloads, and checks the answer file
line by line; also checks that requests without the token or with a foreign Host header get 403.

Then plays recorded videos: it records two short WebM clips in the same browser (MediaRecorder
on a canvas, so no encoder is needed), labels two rollouts that name them, and checks that both
`<video>` elements play, pause, step and replay on the page's one clock.

Usage: label_browser.py TP2P_BINARY [--screenshot PNG]   (runs `TP2P_BINARY label ...`)
Needs `chromium` and `chromedriver` (Debian: chromium, chromium-driver) on PATH.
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
    args = ap.parse_args()
    tmp = tempfile.mkdtemp()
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


RECORD_JS = """
const [seconds, hue, done] = arguments;
const c = document.createElement("canvas");
c.width = 64; c.height = 48;
const ctx = c.getContext("2d");
const rec = new MediaRecorder(c.captureStream(10), {mimeType: "video/webm;codecs=vp8"});
const chunks = [];
rec.ondataavailable = (e) => chunks.push(e.data);
rec.onstop = async () => {
  const bytes = new Uint8Array(await new Blob(chunks).arrayBuffer());
  let s = "";
  for (let i = 0; i < bytes.length; i += 8192) s += String.fromCharCode(...bytes.subarray(i, i + 8192));
  done(btoa(s));
};
let f = 0;
const draw = () => { ctx.fillStyle = `hsl(${hue + 10 * f++}, 80%, 50%)`; ctx.fillRect(0, 0, 64, 48); };
draw();
const timer = setInterval(draw, 100);
rec.start(100);
setTimeout(() => { clearInterval(timer); rec.stop(); }, seconds * 1000);
"""

VIDEOS_JS = """return ['left', 'right'].map((side) => {
  const v = document.getElementById(side + '-video');
  return {hidden: v.hidden, paused: v.paused, t: v.currentTime, ready: v.readyState,
          canvas_hidden: document.getElementById(side + '-canvas').hidden, clock: clock.t};
});"""


def video_sync(binary, d, tmp):
    """Two rollouts with recorded videos: both play, pause, step and replay on one clock."""
    with open(ROLLOUTS) as f:
        rollouts = [json.loads(line) for line in f if line.strip()]
    picked, words = [], set()
    for r in rollouts:
        if tuple(r["word"]) not in words:
            words.add(tuple(r["word"]))
            picked.append(r)
        if len(picked) == 2:
            break
    for i, r in enumerate(picked):
        clip = d.script_async(RECORD_JS, 3, 120 * i)
        with open(os.path.join(tmp, f"clip{i}.webm"), "wb") as f:
            f.write(base64.b64decode(clip))
        r["video"] = f"clip{i}.webm"
    path = os.path.join(tmp, "rollouts_video.jsonl")
    with open(path, "w") as f:
        f.writelines(json.dumps(r) + "\n" for r in picked)
    out = os.path.join(tmp, "prefs_video.jsonl")
    server = subprocess.Popen([binary, "label", path, "--out", out, "--budget", "1"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = server.stdout.readline().strip().split()[-1]
        d.go(url)
        wait("the question", lambda: shown(d))
        ready = lambda: all(not v["hidden"] and v["canvas_hidden"] and v["ready"] >= 2
                            for v in d.script(VIDEOS_JS))
        wait("both videos loaded", ready)
        # Playing: both advance, within the page's 0.15 s tolerance of the clock (plus a frame).
        wait("both videos playing", lambda: all(not v["paused"] and v["t"] > 0.8 for v in d.script(VIDEOS_JS)))
        left, right = d.script(VIDEOS_JS)
        assert abs(left["t"] - right["t"]) < 0.35 and abs(left["t"] - left["clock"]) < 0.35, (left, right)
        # Pause: both stop at the clock's time, and stay there.
        d.click("#play")
        wait("both paused at the clock", lambda: all(
            v["paused"] and abs(v["t"] - v["clock"]) <= 0.02 for v in d.script(VIDEOS_JS)))
        before = d.script(VIDEOS_JS)
        time.sleep(0.5)
        after = d.script(VIDEOS_JS)
        assert [v["t"] for v in after] == [v["t"] for v in before], (before, after)
        # Step: the clock goes to the next step (a quarter second), both paused videos show it.
        d.click("#step")
        target = (int(before[0]["clock"] * 4 + 1e-9) + 1) / 4
        wait("both videos at the next step", lambda: all(
            v["paused"] and v["clock"] == target and abs(v["t"] - target) < 0.03 for v in d.script(VIDEOS_JS)))
        # Replay: back to the start, both playing again.
        d.key("r")
        wait("both videos replaying from 0", lambda: all(
            not v["paused"] and v["t"] < 1.0 and v["clock"] < 1.0 for v in d.script(VIDEOS_JS)))
        d.key(ARROW_LEFT)
        wait("the answer on disk", lambda: os.path.exists(out) and len(lines(out)) == 1)
        print("browser test: two recorded videos play, pause, step and replay in sync")
    finally:
        server.kill()
        server.wait()


def _up(port):
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=2) as r:
            return json.load(r)["value"]["ready"]
    except (urllib.error.URLError, ConnectionError, OSError):
        return False


if __name__ == "__main__":
    sys.exit(main())
