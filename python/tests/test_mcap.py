"""Recordings read back into arrays, whole or damaged."""

import numpy as np

import coop


def test_a_cut_recording_is_read_up_to_its_damage(coop_cli, tmp_path, point_masses):
    mcap = tmp_path / "r.mcap"
    out = coop_cli("sim", str(point_masses), "-q", "--record", str(mcap))
    assert out.returncode == 0, out.stderr
    whole = coop.read_mcap(mcap)
    assert whole.complete
    assert len(whole.agents["p"]["t"]) == 101
    cut = tmp_path / "cut.mcap"
    data = mcap.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    part = coop.read_mcap(cut)
    assert not part.complete
    assert part.stopped_early
    n = len(part.agents["p"]["t"])
    assert n < 101
    np.testing.assert_array_equal(part.agents["p"]["z"], whole.agents["p"]["z"][:n])


def test_an_unreadable_recording_is_an_os_error_naming_it(tmp_path):
    missing = tmp_path / "none.mcap"
    try:
        coop.read_mcap(missing)
    except OSError as e:
        assert str(missing) in str(e)
    else:
        raise AssertionError("no error for a missing file")
