"""Where the tests find the CRL dataset subset (no licence, never shipped or committed):
``$TENDOSCOPE_CRL_DATA``, else ``../shared/data/crl-tdcr`` beside the repository (a worktree
sits one level deeper). Tests that read it carry :data:`needs_data` and skip without it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

_REPO = Path(__file__).resolve().parents[1]
_CANDIDATES = [_REPO.parent / "shared" / "data" / "crl-tdcr", _REPO.parent.parent / "shared" / "data" / "crl-tdcr"]
DATA = Path(os.environ.get("TENDOSCOPE_CRL_DATA") or next((c for c in _CANDIDATES if c.is_dir()), _CANDIDATES[0]))
RUNS = DATA / "20260127"
needs_data = pytest.mark.skipif(not RUNS.is_dir(), reason=f"CRL dataset subset not found at {DATA} "
                                "(no licence, not shipped; set TENDOSCOPE_CRL_DATA)")
