"""Shared fixtures: the repository, the CLI binary the Python results are compared
with (``REENTRY_FIT_BIN``, else ``$CARGO_TARGET_DIR/release/reentry-fit``, else
``target/release/reentry-fit``; ``.ci/test`` builds it), and a runner for it."""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FIXTURE = REPO / "fixtures" / "thesis-marv-1hz.csv"
SCENARIO = REPO / "data" / "scenarios" / "thesis-marv.toml"


def cli_binary() -> Path:
    if os.environ.get("REENTRY_FIT_BIN"):
        return Path(os.environ["REENTRY_FIT_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    if not target.is_absolute():
        target = REPO / target
    return target / "release" / "reentry-fit"


@pytest.fixture(scope="session")
def cli():
    binary = cli_binary()
    if not binary.exists():
        pytest.fail(f"{binary}: no CLI binary (run `cargo build --release`, or set REENTRY_FIT_BIN)")

    def run(*args, check=None):
        p = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
        if check is not None:
            assert p.returncode == check, p.stderr
        return p

    return run
