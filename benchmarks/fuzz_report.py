"""Fuzz outcome counts by category, for every input surface (not a test).

    python benchmarks/fuzz_report.py [--cli 300] [--live 5000] [--reader 300] [--seed 20] [--json FILE]

Runs the seeded corpora of ``tests/test_fuzz.py`` without stopping at a bad outcome:

- ``cli``: command-line mutants (``run_cli_corpus``: every command, option values replaced
  by hostile text);
- ``live``: hostile and ordinary messages through one ``LiveEstimator`` (``_live_messages``);
- ``recording``, ``recording-bytes``, ``robot``, ``mcap``, ``hdf5``, ``sweep``: the readers
  (``run_reader_corpus``).

and prints, per surface, the count of each category: *documented error* (a one-line
``InputError`` or exit 2 / 3 with one ``tendoscope: error:`` line; a live message counted
and skipped), *usage error* (argparse, exit 2), *finite result* (a checked, finite,
plausible result; exit 0), *traceback* (any other exception), *hang* (over the timeout),
*invariant violation* (a result that fails the check, or a file changed that was not
named). Then the details behind each category. Not a test: ``tests/test_fuzz.py`` asserts
the invariant on smaller corpora.
"""

from __future__ import annotations

import argparse
import collections
import importlib.util
import json
import os
import random
import signal
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def load_fuzz():
    spec = importlib.util.spec_from_file_location("tendoscope_fuzz", os.path.join(HERE, "..", "tests", "test_fuzz.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def cli_category(key: str, F) -> str:
    if key.startswith("BAD: "):
        k = key[5:]
        if "TimeoutError" in k:
            return F.HANG
        if k.startswith("traceback") or k.endswith("escaped"):
            return F.TRACEBACK
        return F.INVARIANT
    if key.startswith("usage error"):
        return F.USAGE
    if key.startswith("documented error") or key.startswith("non-finite result"):
        return F.DOCUMENTED
    return F.FINITE   # exit 0, observability's documented exit 1 (not detectable)


def run_live(F, n: int, seed: int, timeout: int) -> collections.Counter:
    from tendoscope.live.engine import LiveEstimator

    rnd = random.Random(seed)
    live = LiveEstimator(F._live_model(), warn=lambda m: None)
    counts: collections.Counter = collections.Counter()

    def alarm(signum, frame):
        raise TimeoutError("hang")

    prev = signal.signal(signal.SIGALRM, alarm)
    try:
        for _ in range(n):
            addr = rnd.choice(["127.0.0.1:5000"] * 9 + ["127.0.0.1:6000"])
            live.ended = False
            msg = F._live_messages(rnd)
            signal.alarm(timeout)
            try:
                out = F._live_outcome(live, msg, addr)
                cat = F.DOCUMENTED if out.startswith("skipped") else F.FINITE
            except TimeoutError:
                out, cat = "over the timeout", F.HANG
            except AssertionError as e:
                out, cat = str(e)[:80], F.INVARIANT
            except Exception as e:   # noqa: BLE001
                out, cat = type(e).__name__, F.TRACEBACK
            finally:
                signal.alarm(0)
            counts[f"{cat}: {out}"] += 1
    finally:
        signal.signal(signal.SIGALRM, prev)
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", type=int, default=300, help="CLI mutants (default 300)")
    ap.add_argument("--live", type=int, default=5000, help="live messages (default 5000)")
    ap.add_argument("--reader", type=int, default=300, help="cases per reader surface (default 300)")
    ap.add_argument("--seed", type=int, default=20)
    ap.add_argument("--timeout", type=int, default=120, help="[s] per case before it counts as a hang")
    ap.add_argument("--json", metavar="FILE", help="also write the counts as JSON")
    a = ap.parse_args(argv)
    F = load_fuzz()
    details: dict[str, collections.Counter] = {}
    times: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="tendoscope-fuzz-") as d:
        for surface in F.READER_SURFACES:
            if a.reader <= 0:
                break
            t0 = time.perf_counter()
            details[surface] = F.run_reader_corpus(surface, a.reader, a.seed, os.path.join(d, surface), a.timeout)
            times[surface] = time.perf_counter() - t0
            print(f"{surface}: {a.reader} cases in {times[surface]:.0f} s", file=sys.stderr)
        if a.live > 0:
            t0 = time.perf_counter()
            details["live"] = run_live(F, a.live, a.seed, a.timeout)
            times["live"] = time.perf_counter() - t0
            print(f"live: {a.live} messages in {times['live']:.0f} s", file=sys.stderr)
        if a.cli > 0:
            t0 = time.perf_counter()
            raw = F.run_cli_corpus(a.cli, a.seed, os.path.join(d, "cli"), strict=False, timeout=a.timeout)
            details["cli"] = collections.Counter({f"{cli_category(k, F)}: {k}": v for k, v in raw.items()})
            times["cli"] = time.perf_counter() - t0
            print(f"cli: {a.cli} mutants in {times['cli']:.0f} s", file=sys.stderr)
    table = {}
    for surface, c in details.items():
        row = dict.fromkeys(F.CATEGORIES, 0)
        for k, v in c.items():
            row[k.split(":", 1)[0]] += v
        table[surface] = row
    total = {cat: sum(r[cat] for r in table.values()) for cat in F.CATEGORIES}
    w = max(len(s) for s in [*table, "total"])
    print(f"{'surface':{w}s} " + " ".join(f"{c:>20s}" for c in F.CATEGORIES))
    for surface, row in [*table.items(), ("total", total)]:
        print(f"{surface:{w}s} " + " ".join(f"{row[c]:20d}" for c in F.CATEGORIES))
    print()
    for surface, c in details.items():
        print(f"{surface}:")
        for k, v in sorted(c.items(), key=lambda kv: -kv[1]):
            print(f"  {v:6d}  {k}")
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump({"seed": a.seed, "table": table, "total": total, "seconds": times,
                       "details": {s: dict(c) for s, c in details.items()}}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
