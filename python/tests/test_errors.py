"""Bad input raises an exception naming the source, the field and the value, as `coop check`
does; nothing runs."""

import pytest

import coop


def test_a_bad_file_value_names_file_line_field_and_value(tmp_path, point_masses):
    bad = tmp_path / "bad.toml"
    bad.write_text(point_masses.read_text().replace("period_s = 0.01", "period_s = -0.01"))
    with pytest.raises(coop.ScenarioError) as e:
        coop.load(bad)
    err = e.value
    assert isinstance(err, ValueError)
    assert err.file == str(bad)
    assert err.line == 7
    assert err.field == "control.period_s"
    assert "-0.01" in err.value
    assert str(bad) in str(err) and "control.period_s" in str(err)


def test_a_bad_dict_value_names_its_field_path():
    d = {
        "method": "ida-pbc",
        "duration_s": 1.0,
        "control": {"period_s": 0.01},
        "agents": [
            {"name": "p", "model": "point-mass", "q0": [0.0, 0.0], "ida_pbc": {"kv": [2.0, 2.0]}},
            {"name": "q", "model": "point-mass", "q0": [0.3], "ida_pbc": {"kv": [2.0, 2.0]}},
        ],
        "edges": [{"a": "p", "b": "q", "gain": [4.0, 4.0]}],
    }
    with pytest.raises(coop.ScenarioError) as e:
        coop.simulate(d)
    assert e.value.file == "<dict>"
    assert e.value.line is None
    assert e.value.field.startswith("agents[1].q0"), e.value.field


def test_none_in_a_dict_is_refused_naming_its_field():
    with pytest.raises(coop.ScenarioError) as e:
        coop.load({"method": "ida-pbc", "control": {"period_s": None}})
    assert e.value.field == "control.period_s"
    assert "None" in e.value.message


def test_a_missing_file_is_a_scenario_error_naming_it(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(coop.ScenarioError) as e:
        coop.simulate(missing)
    assert str(missing) in str(e.value) and "cannot read" in str(e.value)


@pytest.mark.parametrize(
    "kwargs,words",
    [
        ({"duration": -1.0}, "duration=-1:"),
        ({"duration": float("nan")}, "duration=NaN:"),
        ({"method": "pid"}, 'method="pid": unknown method'),
        ({"duration": 1e9}, "more than 10000000"),
    ],
)
def test_bad_arguments_are_value_errors_naming_them(point_masses, kwargs, words):
    with pytest.raises(ValueError) as e:
        coop.simulate(point_masses, **kwargs)
    assert words in str(e.value), str(e.value)


def test_a_wrong_type_is_a_type_error():
    with pytest.raises(TypeError):
        coop.load(42)
    with pytest.raises(TypeError):
        coop.load({"seed": object()})
