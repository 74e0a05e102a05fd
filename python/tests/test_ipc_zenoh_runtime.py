"""`tp2p.ipc.ZENOH_RUNTIME` is the thread layout `tp2p bridge` runs with: the same string as
Rust's `tp2p_bridge::ZENOH_RUNTIME` (one definition, mirrored; this test keeps them equal)."""

import re

from conftest import ROOT
from tp2p import ipc


def test_the_python_layout_is_the_bridges():
    src = (ROOT / "bridge" / "src" / "lib.rs").read_text()
    m = re.search(r'pub const ZENOH_RUNTIME: &str =\s*"([^"]*)";', src)
    assert m, "tp2p_bridge::ZENOH_RUNTIME not found in bridge/src/lib.rs"
    assert ipc.ZENOH_RUNTIME == m.group(1)
