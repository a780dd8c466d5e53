"""The notebook-style example of examples/python runs and draws its figures."""

import subprocess
import sys

from conftest import ROOT


def test_the_two_arm_comparison_runs(tmp_path):
    script = ROOT / "examples" / "python" / "two_arm_comparison.py"
    out = subprocess.run(
        [sys.executable, str(script), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "IDA-PBC (s1): below 1 cm at 4.782 s" in out.stdout, out.stdout
    assert "r-PBC (s2): below 1 cm at 7.138 s" in out.stdout, out.stdout
    for png in ("s1-s2.png", "delay.png"):
        assert (tmp_path / png).stat().st_size > 10_000, png
