"""A run from Python is `coop sim`'s run: the same summary, and series equal to the bit to what
`coop sim --record` writes."""

import json
import threading

import numpy as np
import pytest

import coop
from conftest import SCENARIOS

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = None

CASES = [
    ("paper-s1-ida-two-arms.toml", None),
    ("paper-s2-rpbc-two-arms.toml", None),
    ("paper-s3-delay-loss-rpbc.toml", 3.0),
]


def without_wall_time(summary):
    s = dict(summary)
    s.pop("wall_time_s", None)
    return s


def assert_same_series(run, rec):
    assert list(run.agents) == list(rec.agents)
    for name, a in run.agents.items():
        for key, value in a.items():
            np.testing.assert_array_equal(value, rec.agents[name][key], err_msg=f"{name}.{key}")
    assert len(run.edges) == len(rec.edges)
    for e, r in zip(run.edges, rec.edges):
        for key, value in e.items():
            if isinstance(value, np.ndarray):
                np.testing.assert_array_equal(value, r[key], err_msg=f"edge {e['a']}-{e['b']}.{key}")
            else:
                assert value == r[key]


@pytest.mark.parametrize("file,duration", CASES)
def test_a_run_from_python_equals_coop_sim_to_the_bit(coop_cli, tmp_path, file, duration):
    path = SCENARIOS / file
    summary_file, mcap = tmp_path / "s.json", tmp_path / "r.mcap"
    args = ["sim", str(path), "-q", "--summary", str(summary_file), "--record", str(mcap)]
    if duration is not None:
        args += ["--duration", str(duration)]
    out = coop_cli(*args)
    assert out.returncode == 0, out.stderr
    run = coop.simulate(path, duration=duration)
    assert run.stopped is None
    assert without_wall_time(run.summary) == without_wall_time(json.loads(summary_file.read_text()))
    rec = coop.read_mcap(mcap)
    assert rec.complete and rec.stopped_early is None
    assert_same_series(run, rec)
    steps = round((duration or run.summary["duration_s"]) / run.summary["period_s"])
    for a in run.agents.values():
        assert a["t"].shape == (steps + 1,)
        assert a["z"].shape == (steps + 1, 2)
        assert a["q"].shape[0] == steps + 1
    assert run.links == run.summary["links"]


def test_the_method_override_is_coop_sim_s(coop_cli, tmp_path):
    path = SCENARIOS / "paper-e2-leaderless.toml"
    out = coop_cli("sim", str(path), "-q", "--method", "ida-pbc", "--duration", "2",
                   "--summary", str(tmp_path / "s.json"))
    assert out.returncode == 0, out.stderr
    run = coop.simulate(path, method="ida-pbc", duration=2.0)
    assert run.summary["method"] == "ida-pbc"
    assert without_wall_time(run.summary) == without_wall_time(
        json.loads((tmp_path / "s.json").read_text())
    )


@pytest.mark.skipif(tomllib is None, reason="tomllib is Python 3.11+")
def test_a_dict_runs_as_its_file():
    path = SCENARIOS / "paper-s2-rpbc-two-arms.toml"
    with open(path, "rb") as f:
        d = tomllib.load(f)
    d["name"] = path.stem
    from_dict = coop.simulate(d, duration=2.0)
    from_file = coop.simulate(path, duration=2.0)
    assert without_wall_time(from_dict.summary) == without_wall_time(from_file.summary)
    for name in from_file.agents:
        np.testing.assert_array_equal(from_dict.agents[name]["z"], from_file.agents[name]["z"])


def test_a_dict_with_numpy_values_runs(point_masses):
    base = coop.simulate(point_masses)
    d = {
        "method": "ida-pbc",
        "duration_s": np.float64(1.0),
        "seed": np.int64(4),
        "control": {"period_s": 0.01},
        "agents": [
            {"name": "p", "model": "point-mass", "q0": np.zeros(2), "ida_pbc": {"kv": [2.0, 2.0]}},
            {"name": "q", "model": "point-mass", "q0": np.array([0.3, 0.1]),
             "ida_pbc": {"kv": [2.0, 2.0]}},
        ],
        "edges": [{"a": "p", "b": "q", "gain": [4.0, 4.0]}],
        "name": "pm",
    }
    run = coop.simulate(d)
    assert without_wall_time(run.summary) == without_wall_time(base.summary)


def test_an_agent_that_stops_the_run_is_an_exception_with_the_run(point_masses):
    text = point_masses.read_text().replace("gain = [4.0, 4.0]", "gain = [1.0e7, 1.0e7]")
    with pytest.raises(coop.AgentStopped) as e:
        coop.simulate(coop.Scenario.from_toml(text), duration=5.0)
    assert "stopped the run at step" in str(e.value)
    run = e.value.run
    assert run.summary["stopped"] is not None
    k = len(run.agents["p"]["t"])
    assert 0 < k < 501
    assert np.isfinite(run.agents["p"]["tau"]).all()


def test_runs_in_threads_release_the_gil_and_equal_serial_runs():
    path = SCENARIOS / "paper-s2-rpbc-two-arms.toml"
    serial = [coop.simulate(path, duration=d) for d in (3.0, 4.0)]
    results = [None, None]

    def work(i, d):
        results[i] = coop.simulate(path, duration=d)

    threads = [threading.Thread(target=work, args=(i, d)) for i, d in enumerate((3.0, 4.0))]
    for t in threads:
        t.start()
    # The GIL is released during a run: this thread keeps running Python meanwhile. (With the
    # GIL held for a whole run it would get no turn until a run ended.)
    turns = 0
    while any(t.is_alive() for t in threads):
        turns += 1
        threading.Event().wait(0.001)
    for t in threads:
        t.join()
    assert turns > 10, f"the main thread ran {turns} times during two runs"
    for r, s in zip(results, serial):
        assert without_wall_time(r.summary) == without_wall_time(s.summary)
        np.testing.assert_array_equal(r.agents["arm_a"]["q"], s.agents["arm_a"]["q"])
