"""Fixtures of the wmr Python tests: the `wmr` CLI to compare against, and a working folder."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

import wmr

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def wmr_cli():
    """Runs the `wmr` CLI: the binary named by WMR_BIN or the workspace's release build, as a
    separate process (required when WMR_REQUIRE_CLI=1, as in CI); without one, the same CLI code
    in this process (`wmr.cli`)."""
    exe = os.environ.get("WMR_BIN") or str(ROOT / "target" / "release" / "wmr")
    if Path(exe).is_file():

        def run(*args):
            return subprocess.run([exe, *map(str, args)], check=True, capture_output=True, text=True)

        return run
    if os.environ.get("WMR_REQUIRE_CLI") == "1":
        pytest.fail(f"no wmr binary at {exe} (build it with cargo build --release -p wmr-cli, or set WMR_BIN)")

    def in_process(*args):
        assert wmr.cli([str(a) for a in args]) == 0

    return in_process


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A fresh working folder (the NN weight cache `.wmr-cache` is shared with the repository's)."""
    cache = ROOT / ".wmr-cache"
    monkeypatch.chdir(tmp_path)
    if cache.is_dir():
        shutil.copytree(cache, tmp_path / ".wmr-cache")
    return tmp_path
