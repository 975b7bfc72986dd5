"""Short soaks of the live sockets (issue 20): memory stays flat under a flood and with a
ZeroMQ subscriber that never reads, and drop counts are honest. The long versions (20 s,
RSS over time, before/after) are ``benchmarks/soak_live.py``."""

import os
import sys
import time

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))

import soak_live  # noqa: E402

from tendoscope.live.transport import Address, ZmqSink, ZmqSource  # noqa: E402

SRC = os.path.join(os.path.dirname(__file__), "..", "src")
pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc (Linux)")
PAYLOAD = "x" * 1000


def test_udp_flood_memory_flat_and_kernel_drops_counted():
    """`live` on UDP under a flood (interrupted 1 s after it): RSS flat, the kernel's drops
    reported (they match the seq gaps), exit 130 after Ctrl-C."""
    r = soak_live.live_flood("udp", 3.0, SRC, interrupt_after=1.0)
    assert r["ready_line"] and r["rc"] == 130, r
    assert r["rss_growth_mb"] < 50, r["rss_mb"]
    s = r["summary"]
    assert s["samples"] + s["skipped"] < r["sent"]                 # it could not keep up ...
    assert s["os_dropped"] > 0 and s["lost"] <= s["os_dropped"]    # ... and says what it lost
    assert s["latency_from"] == "sender"


def test_zmq_sub_queue_is_bounded():
    """A ZeroMQ SUB that is not read while 200 MB are published: RSS stays flat (RCVHWM),
    and the publisher's send never blocks."""
    zmq = pytest.importorskip("zmq")
    port = soak_live.free_port(soak_live.socket.SOCK_STREAM)
    pub = zmq.Context.instance().socket(zmq.PUB)
    pub.bind(f"tcp://127.0.0.1:{port}")
    src = ZmqSource(Address("zmq", "127.0.0.1", port))
    try:
        time.sleep(0.3)   # connected and subscribed
        rss0 = soak_live.rss_mb(os.getpid())
        for _ in range(200_000):
            pub.send_string(PAYLOAD)
        time.sleep(0.5)
        grow = soak_live.rss_mb(os.getpid()) - rss0
        text, _ = src.receive()
        assert text == PAYLOAD
    finally:
        src.close()
        pub.close(0)
    assert grow < 50, grow


def test_stalled_subscriber_does_not_grow_the_publisher():
    """The XPUB of `replay` with a subscriber that never reads: 300 MB offered, RSS flat,
    the drops counted, every send returns."""
    zmq = pytest.importorskip("zmq")
    port = soak_live.free_port(soak_live.socket.SOCK_STREAM)
    sink = ZmqSink(Address("zmq", "127.0.0.1", port), xpub=True, linger_s=0)
    sub = zmq.Context.instance().socket(zmq.SUB)
    sub.setsockopt(zmq.RCVHWM, 10)
    sub.setsockopt_string(zmq.SUBSCRIBE, "")
    sub.connect(f"tcp://127.0.0.1:{port}")
    try:
        assert sink.wait_subscriber(5.0)
        rss0 = soak_live.rss_mb(os.getpid())
        t0 = time.perf_counter()
        for _ in range(300_000):
            sink.send(PAYLOAD)
        took = time.perf_counter() - t0
        grow = soak_live.rss_mb(os.getpid()) - rss0
    finally:
        sub.close(0)
        sink.close()
    assert grow < 50, grow
    assert sink.dropped > 250_000 and took < 30
