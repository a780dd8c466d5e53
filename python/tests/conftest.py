"""Shared set-up of the Python suite: the repository, the `coop` binary the suite compares with
(`target/debug/coop`, which the README's test command builds first; `COOP_BIN` overrides), and a
small scenario."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"

POINT_MASSES = """
method = "ida-pbc"
duration_s = 1.0
seed = 4

[control]
period_s = 0.01

[[agents]]
name = "p"
model = "point-mass"
q0 = [0.0, 0.0]
ida_pbc = { kv = [2.0, 2.0] }

[[agents]]
name = "q"
model = "point-mass"
q0 = [0.3, 0.1]
ida_pbc = { kv = [2.0, 2.0] }

[[edges]]
a = "p"
b = "q"
gain = [4.0, 4.0]
"""


def coop_bin() -> pathlib.Path:
    if "COOP_BIN" in os.environ:
        return pathlib.Path(os.environ["COOP_BIN"])
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "debug" / "coop"


@pytest.fixture(scope="session")
def coop_cli():
    exe = coop_bin()
    if not exe.exists():
        pytest.fail(f"{exe} is missing: build it first (cargo build --workspace)")

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([str(exe), *args], capture_output=True, text=True, check=False)

    return run


@pytest.fixture
def point_masses(tmp_path):
    p = tmp_path / "pm.toml"
    p.write_text(POINT_MASSES)
    return p
