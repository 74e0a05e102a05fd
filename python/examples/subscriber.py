"""Prints a running `tp2p monitor`'s progress, one JSON object per line (Terminal 3 of
python/README.md).

    python python/examples/subscriber.py --task kitchen --count 3
"""

import argparse
import json
import sys


import iceoryx2 as iox2  # noqa: E402

from tp2p import ipc as tp2p_ipc  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default=tp2p_ipc.DEFAULT_TASK)
    ap.add_argument("--count", type=int, default=None, help="exit after N samples")
    ap.add_argument("--timeout", type=float, default=None, help="give up after S seconds idle")
    args = ap.parse_args()
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    sub = tp2p_ipc.ProgressSubscriber(node, args.task)
    print(f"subscribed to tp2p/{args.task}/progress", file=sys.stderr, flush=True)
    seen = 0
    while args.count is None or seen < args.count:
        p = sub.recv(timeout=args.timeout if args.timeout is not None else 3600.0)
        if p is None:
            if args.timeout is not None:
                print("timeout", file=sys.stderr)
                return 1
            continue
        seen += 1
        print(json.dumps(p.as_dict()), flush=True)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(0)
