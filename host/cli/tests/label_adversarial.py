#!/usr/bin/env python3
"""Hostile clients and a full disk against `tp2p label` (issue 18), loopback only.

Each check starts its own `tp2p label` on 127.0.0.1, attacks it, and checks that the server
neither dies, freezes, corrupts its answer file, writes past its budget nor serves what it must
not. Every check failed against the tiny_http server this replaced (see docs/label.md, "Threat
model"); each is bounded in time (the slowest waits out the 10 s head and body timeouts).

Usage: label_adversarial.py TP2P_BINARY [--require-tmpfs] [--only NAME,...]
  --require-tmpfs  fail (instead of skipping) when the full-disk check cannot mount a tmpfs
                   (it needs root; CI runs as root).
Standard library only.
"""

import argparse
import errno
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROLLOUTS = os.path.join(HERE, "fixtures", "label", "rollouts.jsonl")
CHECKS = []


def check(f):
    CHECKS.append(f)
    return f


class Failed(Exception):
    pass


class Skipped(Exception):
    pass


def expect(cond, what):
    if not cond:
        raise Failed(what)


class Labeller:
    """`tp2p label` in the background; stdout/stderr in files."""

    def __init__(self, binary, tmp, *args, out=None, rollouts=ROLLOUTS):
        self.tmp = tmp
        self.out = out or os.path.join(tmp, "prefs.jsonl")
        self.so = open(os.path.join(tmp, "stdout"), "w+")
        self.se = open(os.path.join(tmp, "stderr"), "w+")
        self.proc = subprocess.Popen(
            [binary, "label", rollouts, "--out", self.out, *args],
            stdout=self.so, stderr=self.se, stdin=subprocess.DEVNULL)
        t0 = time.monotonic()
        while True:
            self.so.seek(0)
            first = self.so.readline()
            if first.startswith("label at http://127.0.0.1:"):
                url = first.split("http://127.0.0.1:", 1)[1].strip()
                port, token = url.split("/?token=")
                self.port, self.token = int(port), token
                self.host = f"127.0.0.1:{self.port}"
                return
            if self.proc.poll() is not None or time.monotonic() - t0 > 20:
                self.stop()
                raise Failed("the server did not start: " + self.stderr())
            time.sleep(0.02)

    def alive(self):
        return self.proc.poll() is None

    def stderr(self):
        self.se.seek(0)
        return self.se.read()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def request(self, method, path, body=b"", headers=None, timeout=5.0, token=True, origin=True):
        h = {"Host": self.host, "Connection": "close"}
        if token:
            h["X-Token"] = self.token
        if origin and method == "POST":
            h["Origin"] = f"http://{self.host}"
        if body:
            h["Content-Type"] = "application/json"
        h["Content-Length"] = str(len(body))
        h.update(headers or {})
        return raw(self.port, method, path, h, body, timeout)

    def get_json(self, path):
        code, _, body = self.request("GET", path)
        expect(code == 200, f"GET {path}: {code} {body[:200]!r}")
        return json.loads(body)

    def questions(self, client):
        return self.get_json(f"/api/questions?client={client}")["questions"]

    def answer(self, client, lease, verdict="left", annotator="adv"):
        body = json.dumps({"client": client, "annotator": annotator, "lease": lease,
                           "verdict": verdict, "time_s": 0.1}).encode()
        return self.request("POST", "/api/answer", body)

    def threads(self):
        with open(f"/proc/{self.proc.pid}/status") as f:
            return int(next(l for l in f if l.startswith("Threads:")).split()[1])

    def peak_rss_mb(self):
        with open(f"/proc/{self.proc.pid}/status") as f:
            return int(next(l for l in f if l.startswith("VmHWM:")).split()[1]) / 1024


def raw(port, method, path, headers, body=b"", timeout=5.0):
    """One request; (status, headers, body), or (None, {}, b"") if the connection failed."""
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
            s.settimeout(timeout)
            head = f"{method} {path} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in headers.items())
            s.sendall(head.encode() + b"\r\n" + body)
            return parse(read_all(s))
    except OSError:
        return None, {}, b""


def read_all(s):
    data = b""
    while True:
        chunk = s.recv(65536)
        if not chunk:
            return data
        data += chunk


def parse(data):
    head, _, body = data.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    try:
        code = int(lines[0].split()[1])
    except (IndexError, ValueError):
        return None, {}, b""
    hdrs = {}
    for l in lines[1:]:
        k, _, v = l.partition(":")
        hdrs[k.strip().lower()] = v.strip()
    return code, hdrs, body


def lines_of(path):
    with open(path, "rb") as f:
        return f.read()


def well_formed(path):
    """Every line of the answer file is a complete JSON object; returns the count."""
    data = lines_of(path)
    expect(data == b"" or data.endswith(b"\n"), f"the answer file ends in a partial line: {data[-80:]!r}")
    n = 0
    for i, l in enumerate(data.split(b"\n")[:-1]):
        try:
            json.loads(l)
        except ValueError:
            raise Failed(f"line {i + 1} of the answer file is not JSON: {l[:120]!r}")
        n += 1
    return n


def timed(f):
    t0 = time.monotonic()
    r = f()
    return r, time.monotonic() - t0


# ---- the checks -------------------------------------------------------------------------------


@check
def huge_content_length_does_not_kill(binary, tmp, args):
    """Content-Length: 10^14, without and with the token: refused, and the server lives."""
    l = Labeller(binary, tmp)
    try:
        for token in (False, True):
            code, _, _ = l.request("POST", "/api/answer", headers={"Content-Length": "100000000000000"},
                                   token=token, timeout=3)
            time.sleep(0.3)
            expect(l.alive(), f"the server died after Content-Length 10^14 (token={token}): {l.stderr()[-300:]}")
            expect(code in (403, 413), f"Content-Length 10^14 (token={token}) answered {code}")
        expect(l.request("GET", "/api/questions?client=a")[0] == 200, "the server stopped answering")
    finally:
        l.stop()


@check
def a_stalled_body_or_head_does_not_freeze_others(binary, tmp, args):
    """A body announced and never sent, a head never finished, a connection that sends nothing:
    others are served at once, and the three are closed within the timeouts."""
    l = Labeller(binary, tmp)
    try:
        body_conn = socket.create_connection(("127.0.0.1", l.port))
        body_conn.sendall((f"POST /api/answer HTTP/1.1\r\nHost: {l.host}\r\nX-Token: {l.token}\r\n"
                           f"Origin: http://{l.host}\r\nContent-Length: 2000\r\n\r\n{{\"cli").encode())
        head_conn = socket.create_connection(("127.0.0.1", l.port))
        head_conn.sendall(f"GET /api/questions HTTP/1.1\r\nHost: {l.host}\r\nX-To".encode())
        idle_conn = socket.create_connection(("127.0.0.1", l.port))
        time.sleep(0.3)
        (code, _, _), dt = timed(lambda: l.request("GET", "/api/questions?client=b", timeout=5))
        expect(code == 200 and dt < 3, f"another client waited {dt:.1f} s (status {code}) behind a stalled one")
        for name, c in (("body", body_conn), ("head", head_conn), ("idle", idle_conn)):
            c.settimeout(15)
            t0 = time.monotonic()
            try:
                data = read_all(c)
            except OSError:
                data = b""
            dt = time.monotonic() - t0
            expect(dt < 14, f"the {name} connection was kept {dt:.0f}+ s")
            if name == "body":
                expect(parse(data)[0] in (408, None), f"a stalled body got {parse(data)[0]}")
            c.close()
    finally:
        l.stop()


@check
def idle_connections_are_cheap_and_bounded(binary, tmp, args):
    """200 idle connections: a few threads, and a new client is still served at once."""
    l = Labeller(binary, tmp)
    conns = []
    try:
        for _ in range(200):
            conns.append(socket.create_connection(("127.0.0.1", l.port)))
        time.sleep(0.5)
        threads = l.threads()
        (code, _, _), dt = timed(lambda: l.request("GET", "/api/questions?client=c", timeout=5))
        expect(code == 200 and dt < 3, f"with 200 idle connections a request took {dt:.1f} s ({code})")
        expect(threads <= 16, f"200 idle connections cost {threads} threads")
    finally:
        for c in conns:
            c.close()
        l.stop()


@check
def oversized_heads_are_refused(binary, tmp, args):
    """A 64 KiB header, or 300 headers: 431 (or the connection closed), and the server lives."""
    l = Labeller(binary, tmp)
    try:
        for extra in ({"X-Big": "a" * 65536}, {f"X-H{i}": "v" for i in range(300)}):
            code, _, _ = l.request("GET", "/api/questions?client=h", headers=extra, timeout=5)
            expect(code in (431, None), f"an oversized head answered {code}")
        expect(l.alive() and l.request("GET", "/")[0] == 200, "the server stopped answering")
    finally:
        l.stop()


@check
def big_bodies_are_refused_before_and_while_streaming(binary, tmp, args):
    """A 1 MiB body with its Content-Length, and a chunked one without: 413."""
    l = Labeller(binary, tmp)
    try:
        code, _, _ = l.request("POST", "/api/answer", body=b"x" * (1 << 20), timeout=5)
        expect(code == 413, f"a 1 MiB body answered {code}")
        chunk = b"x" * 65536
        chunked = (b"%x\r\n" % len(chunk) + chunk + b"\r\n") * 4 + b"0\r\n\r\n"
        h = {"Host": l.host, "X-Token": l.token, "Origin": f"http://{l.host}",
             "Transfer-Encoding": "chunked", "Connection": "close"}
        code, _, _ = raw(l.port, "POST", "/api/answer", h, chunked)
        expect(code in (413, None), f"a 256 KiB chunked body answered {code}")
        # A GET with a body that never ends is not drained for ever.
        with socket.create_connection(("127.0.0.1", l.port), timeout=3) as c:
            c.sendall((f"GET /api/questions?client=g HTTP/1.1\r\nHost: {l.host}\r\nX-Token: {l.token}\r\n"
                       "Transfer-Encoding: chunked\r\n\r\n10\r\nxxxxxxxxxxxxxxxx\r\n").encode())
            try:
                data = read_all(c)
            except OSError:
                raise Failed("a GET with an endless body: the connection stays open, draining it")
            expect(parse(data)[0] == 400, f"a GET with an endless body answered {parse(data)[0]}")
        expect(l.alive() and l.request("GET", "/")[0] == 200, "the server stopped answering")
    finally:
        l.stop()


@check
def a_full_disk_leaves_no_partial_line(binary, tmp, args):
    """The answer file on a small tmpfs, filled while answering: the failing answer gets a 5xx
    and leaves nothing; once space is freed the next answers are acknowledged and the file
    parses (a restart and `tp2p infer` accept it)."""
    mnt = os.path.join(tmp, "disk")
    os.mkdir(mnt)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", mnt], capture_output=True, text=True)
    if r.returncode != 0:
        msg = f"cannot mount a tmpfs (needs root): {r.stderr.strip()}"
        if args.require_tmpfs:
            raise Failed(msg)
        raise Skipped(msg)
    try:
        out = os.path.join(mnt, "prefs.jsonl")
        l = Labeller(binary, tmp, "--budget", "500", "--strategy", "random", out=out)
        acked = 0
        try:
            q = l.questions("d")
            code, _, _ = l.answer("d", q[0]["lease"])
            expect(code == 200, f"the first answer got {code}")
            acked += 1
            # Fill the disk: the answer file keeps the rest of its last page, then a line crosses
            # into a page there is no room for.
            fd = os.open(os.path.join(mnt, "filler"), os.O_WRONLY | os.O_CREAT)
            try:
                while True:
                    os.write(fd, b"\0" * 512)
            except OSError as e:
                expect(e.errno == errno.ENOSPC, f"filling: {e}")
            finally:
                os.close(fd)
            refused = None
            for _ in range(200):
                q = l.questions("d")
                expect(q, "no question to answer")
                code, _, body = l.answer("d", q[0]["lease"])
                if code == 200:
                    acked += 1
                    continue
                refused = code
                break
            expect(refused is not None and refused >= 500, f"a full disk: the answer got {refused}")
            expect(well_formed(out) == acked, "the file does not hold exactly the acknowledged answers")
            os.remove(os.path.join(mnt, "filler"))
            for _ in range(3):
                q = l.questions("d")
                code, _, _ = l.answer("d", q[0]["lease"])
                expect(code == 200, f"after freeing space an answer got {code}")
                acked += 1
            expect(well_formed(out) == acked, "the file does not hold exactly the acknowledged answers")
        finally:
            l.stop()
        r = subprocess.run([binary, "infer", out, "--top", "1"], capture_output=True, text=True)
        expect(r.returncode == 0, f"tp2p infer refused the answer file: {r.stderr.strip()}")
        l2 = Labeller(binary, tmp, "--budget", "500", out=out)
        l2.stop()
        expect("resuming" in l2.stderr(), f"a restart did not resume: {l2.stderr()}")
    finally:
        subprocess.run(["umount", mnt], check=False)
        os.rmdir(mnt)


@check
def the_budget_bounds_answers_whatever_the_clients(binary, tmp, args):
    """--budget 3 --lease-s 1 with three clients answering every lease they ever held (expired
    ones too): at most 3 answers written."""
    l = Labeller(binary, tmp, "--budget", "3", "--lease-s", "1", "--strategy", "random")
    try:
        held = {c: [q["lease"] for q in l.questions(c)] for c in "abc"}
        time.sleep(1.3)
        for c in "abc":
            held[c] += [q["lease"] for q in l.questions(c)]
        ok = sum(l.answer(c, lease)[0] == 200 for c in "abc" for lease in held[c])
        n = well_formed(l.out)
        expect(n <= 3 and ok <= 3, f"--budget 3 wrote {n} answers ({ok} acknowledged)")
    finally:
        l.stop()


@check
def a_client_cannot_answer_anothers_lease(binary, tmp, args):
    """Client b quoting client a's lease is refused (409) and nothing is written."""
    l = Labeller(binary, tmp)
    try:
        theirs = l.questions("a")[0]["lease"]
        code, _, _ = l.answer("b", theirs)
        expect(code == 409 and well_formed(l.out) == 0, f"client b answered client a's lease: {code}")
    finally:
        l.stop()


@check
def operator_text_is_data_not_markup(binary, tmp, args):
    """--annotator '</script><script>…' cannot add a script to the page."""
    evil = "</script><script>window.pwned=1</script><!--"
    l = Labeller(binary, tmp, "--annotator", evil)
    try:
        code, _, page = l.request("GET", "/")
        expect(code == 200, f"the page: {code}")
        expect(page.count(b"<script") == 1 and page.count(b"</script>") == 1,
               "the annotator's text became markup: " + repr(page.count(b"</script>")) + " </script> tags")
        expect(b"window.pwned" in page, "the annotator's text is missing from the page")
    finally:
        l.stop()


def video_rollouts(tmp, video):
    path = os.path.join(tmp, "rollouts_video.jsonl")
    with open(ROLLOUTS) as src, open(path, "w") as dst:
        for line in src:
            r = json.loads(line)
            if r["id"] == 1:
                r["video"] = video
            dst.write(json.dumps(r) + "\n")
    return path


@check
def ranges_are_streamed_with_206_416_and_head(binary, tmp, args):
    """A 256 MiB video: a small range costs no memory, a range past the end is 416, HEAD works,
    and a video replaced by a FIFO or a link to /dev/zero is not read."""
    video = os.path.join(tmp, "big.webm")
    size = 256 << 20
    with open(video, "wb") as f:
        f.truncate(size)
        f.seek(size - 4)
        f.write(b"tail")
    l = Labeller(binary, tmp, rollouts=video_rollouts(tmp, "big.webm"))
    try:
        code, h, body = l.request("GET", f"/video/1?token={l.token}", headers={"Range": "bytes=-4"}, timeout=10)
        expect(code == 206 and body == b"tail", f"bytes=-4: {code} {body[:8]!r}")
        expect(h.get("content-range") == f"bytes {size - 4}-{size - 1}/{size}", f"Content-Range {h.get('content-range')}")
        for _ in range(3):
            l.request("GET", "/video/1", headers={"Range": "bytes=1000-1099"}, timeout=10)
        rss = l.peak_rss_mb()
        expect(rss < 120, f"range requests on a 256 MiB video: peak RSS {rss:.0f} MB")
        code, h, body = l.request("GET", "/video/1", headers={"Range": f"bytes={size}-"})
        expect(code == 416 and h.get("content-range") == f"bytes */{size}", f"bytes={size}-: {code} {h.get('content-range')}")
        code, h, body = l.request("HEAD", "/video/1")
        expect(code == 200 and h.get("content-length") == str(size) and body == b"", f"HEAD video: {code} {h}")
        expect(l.request("HEAD", "/")[0] == 200, "HEAD /")
        # The operator's file swapped after the start: a FIFO would block a read, /dev/zero
        # never ends. Neither is read.
        os.remove(video)
        os.mkfifo(video)
        code, _, _ = l.request("GET", "/video/1", timeout=5)
        expect(code == 404, f"a video swapped for a FIFO answered {code}")
        os.remove(video)
        os.symlink("/dev/zero", video)
        code, _, _ = l.request("GET", "/video/1", timeout=5)
        expect(code == 404, f"a video swapped for a link to /dev/zero answered {code}")
        expect(l.alive() and l.request("GET", "/")[0] == 200, "the server stopped answering")
    finally:
        l.stop()
    # At the start, a link to a device is refused with a clear error (exit 2).
    r = subprocess.run([binary, "label", video_rollouts(tmp, "big.webm"), "--out", os.path.join(tmp, "p2.jsonl")],
                       capture_output=True, text=True, timeout=20)
    expect(r.returncode == 2 and "not a" in r.stderr, f"a video linked to /dev/zero: exit {r.returncode}, {r.stderr.strip()}")


@check
def undo_says_what_it_withdrew(binary, tmp, args):
    """Undo with nothing to withdraw says so; after an answer it names the answer withdrawn."""
    l = Labeller(binary, tmp)
    try:
        def undo():
            code, _, body = l.request("POST", "/api/undo", json.dumps({"client": "u", "annotator": "adv"}).encode())
            expect(code == 200, f"undo: {code} {body[:200]!r}")
            return json.loads(body)
        r = undo()
        expect("undone" in r and r["undone"] is None, f"undo with nothing to withdraw: {str(r)[:200]}")
        q = l.questions("u")[0]
        expect(l.answer("u", q["lease"])[0] == 200, "answer")
        r = undo()
        want = f"q{q['q']}:r{q['left']}-r{q['right']}"
        expect(r.get("undone") == want, f"undo said {r.get('undone')!r}, expected {want!r}")
    finally:
        l.stop()


@check
def refusals_are_counted_not_each_logged(binary, tmp, args):
    """50 requests with a wrong token: at most a handful of log lines, and a count at the end."""
    l = Labeller(binary, tmp)
    try:
        for _ in range(50):
            code, _, _ = l.request("GET", "/api/questions?client=x", headers={"X-Token": "wrong"})
            expect(code == 403, f"a wrong token answered {code}")
    finally:
        l.stop()
    err = l.stderr()
    logged = sum("refused a request" in line for line in err.splitlines())
    expect(logged <= 6, f"{logged} refusal lines for 50 refused requests")
    expect("refused 50 request" in err, "no count of the refused requests: " + err[-300:])


@check
def a_non_regular_out_is_refused(binary, tmp, args):
    """--out a FIFO: exit 2 at once (it used to hang opening it)."""
    fifo = os.path.join(tmp, "out.fifo")
    os.mkfifo(fifo)
    try:
        r = subprocess.run([binary, "label", ROLLOUTS, "--out", fifo], capture_output=True, text=True, timeout=10)
    except subprocess.TimeoutExpired:
        raise Failed("--out FIFO hangs")
    expect(r.returncode == 2 and "not a regular file" in r.stderr, f"--out FIFO: exit {r.returncode}, {r.stderr.strip()}")


@check
def a_post_must_be_same_origin(binary, tmp, args):
    """With the token, a POST from a foreign Origin (or with neither Origin nor Sec-Fetch-Site)
    is refused; the page's own origin is accepted."""
    l = Labeller(binary, tmp)
    try:
        q = l.questions("o")[0]
        body = json.dumps({"client": "o", "annotator": "adv", "lease": q["lease"], "verdict": "left"}).encode()
        for hdrs, what in (({"Origin": "http://evil.example"}, "a foreign Origin"),
                           ({"Sec-Fetch-Site": "cross-site"}, "Sec-Fetch-Site: cross-site"),
                           ({}, "no Origin")):
            code, _, _ = l.request("POST", "/api/answer", body, headers=hdrs, origin=False)
            expect(code == 403, f"{what} answered {code}")
        expect(well_formed(l.out) == 0, "a refused POST wrote an answer")
        code, _, _ = l.request("POST", "/api/answer", body, headers={"Sec-Fetch-Site": "same-origin"}, origin=False)
        expect(code == 200, f"Sec-Fetch-Site: same-origin answered {code}")
    finally:
        l.stop()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("binary")
    ap.add_argument("--require-tmpfs", action="store_true")
    ap.add_argument("--only", default="")
    args = ap.parse_args()
    only = set(filter(None, args.only.split(",")))
    failed = 0
    t_all = time.monotonic()
    for f in CHECKS:
        if only and f.__name__ not in only:
            continue
        tmp = tempfile.mkdtemp(prefix="tp2p-adv-")
        t0 = time.monotonic()
        try:
            f(os.path.abspath(args.binary), tmp, args)
            verdict = "ok"
        except Skipped as e:
            verdict = f"SKIPPED: {e}"
        except Failed as e:
            verdict = f"FAILED: {e}"
            failed += 1
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        print(f"{f.__name__}: {verdict} ({time.monotonic() - t0:.1f} s)", flush=True)
    print(f"label adversarial: {failed} failed ({time.monotonic() - t_all:.0f} s)")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
