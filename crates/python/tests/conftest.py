"""Shared fixtures: the repository's paths and the `slung` command line to compare against."""

from __future__ import annotations

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="session")
def slung_cli() -> str:
    """The `slung` binary: $SLUNG_BIN (set by .ci/run), else a built one in target/."""
    explicit = os.environ.get("SLUNG_BIN")
    if explicit:
        assert pathlib.Path(explicit).is_file(), f"SLUNG_BIN={explicit} does not exist"
        return explicit
    for profile in ("release", "debug"):
        candidate = ROOT / "target" / profile / "slung"
        if candidate.is_file():
            return str(candidate)
    found = shutil.which("slung")
    if found is None:
        pytest.fail("no slung binary: build it (cargo build --release) or set SLUNG_BIN")
    return found
