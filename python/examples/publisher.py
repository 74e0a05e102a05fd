"""Publishes events to a running `tp2p monitor` (Terminal 2 of python/README.md).

    python python/examples/publisher.py --task kitchen 0 0 1

Arguments are vocabulary ids (the order of `tp2p inspect TASK.wfa`).
"""

import argparse
import sys
import time


import iceoryx2 as iox2  # noqa: E402

from tp2p import ipc as tp2p_ipc  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default=tp2p_ipc.DEFAULT_TASK)
    ap.add_argument("--interval", type=float, default=0.0, help="seconds between events")
    ap.add_argument("ids", type=int, nargs="+")
    args = ap.parse_args()
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    pub = tp2p_ipc.EventPublisher(node, args.task)
    progress = tp2p_ipc.ProgressSubscriber(node, args.task)
    while progress.try_recv() is not None:  # skip the history
        pass
    if pub.subscribers() == 0:
        print(f"warning: no monitor subscribed to tp2p/{args.task}/events", file=sys.stderr)
    for i, ev in enumerate(args.ids):
        if i and args.interval:
            time.sleep(args.interval)
        e = pub.emit(ev)
        print(f"sent seq {e.seq} id {e.event}", flush=True)
    # Samples of an exited publisher can be lost: wait until the monitor has stepped on the last one.
    if pub.subscribers() > 0 and not pub.wait_for_progress(progress, pub.next_seq - 1, 2.0):
        print("warning: no progress for the last event within 2 s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
