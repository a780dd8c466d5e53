"""coop from Python: cooperative passivity-based control of heterogeneous robots.

The same engine as the ``coop`` command, not a second implementation: a scenario is checked by
coop's loader (same checks, same errors), a run is ``coop sim``'s run, a recording is read by
coop's reader and a sweep is ``coop sweep``'s. Runs release the GIL, so several Python threads
run in parallel.

    >>> import coop
    >>> run = coop.simulate("scenarios/paper-s2-rpbc-two-arms.toml")   # doctest: +SKIP
    >>> run.summary["edges"][0]["error_final_m"]                        # doctest: +SKIP
    0.0015951...
    >>> run.agents["arm_a"]["z"].shape                                  # doctest: +SKIP
    (10001, 2)

A scenario is a path, TOML text (``coop.Scenario.from_toml``) or a dict with the file's keys.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Union

import numpy as np

from . import _coop
from ._coop import RunError, ScenarioError

__all__ = [
    "AgentStopped",
    "Run",
    "RunError",
    "Scenario",
    "ScenarioError",
    "load",
    "read_mcap",
    "simulate",
    "sweep",
]


class Scenario:
    """A checked scenario: where it comes from, and what the loader found in it."""

    def __init__(self, kind: str, source: str, info: Dict[str, Any]):
        self._kind = kind
        self._source = source
        self.info = info

    @classmethod
    def from_file(cls, path: Union[str, os.PathLike]) -> "Scenario":
        return cls._checked("file", os.fspath(path))

    @classmethod
    def from_toml(cls, text: str) -> "Scenario":
        return cls._checked("toml", text)

    @classmethod
    def from_dict(cls, d: Dict[str, Any]) -> "Scenario":
        return cls._checked("dict", _dict_json(d))

    @classmethod
    def _checked(cls, kind: str, source: str) -> "Scenario":
        return cls(kind, source, json.loads(_coop.check(kind, source)))

    @property
    def name(self) -> str:
        return self.info["name"]

    @property
    def agents(self) -> List[str]:
        return list(self.info["agents"])

    def __repr__(self) -> str:
        return (
            f"Scenario({self.name!r}, {self.info['method']}, {len(self.agents)} agents, "
            f"{self.info['duration_s']} s at {self.info['period_s']} s)"
        )


def _dict_json(d: Dict[str, Any]) -> str:
    if not isinstance(d, dict):
        raise TypeError(f"a scenario dict must be a dict, not {type(d).__name__}")

    def plain(v: Any) -> Any:
        # NumPy scalars and arrays in a dict are what a notebook naturally has.
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, np.generic):
            return v.item()
        raise TypeError(f"{type(v).__name__} has no TOML form")

    return json.dumps(d, default=plain, allow_nan=True)


def load(scenario: Union[str, os.PathLike, Dict[str, Any], Scenario]) -> Scenario:
    """Checks a scenario (a path, a dict, or a Scenario) and returns it; raises ScenarioError
    naming the file, line, field and value of what is wrong."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, dict):
        return Scenario.from_dict(scenario)
    if isinstance(scenario, (str, os.PathLike)):
        return Scenario.from_file(scenario)
    raise TypeError(
        f"a scenario is a path, a dict or a coop.Scenario, not {type(scenario).__name__}"
    )


@dataclass
class Run:
    """One run: the summary (as ``coop sim --summary`` writes it) and the time series.

    ``agents[name]`` holds ``t`` (s), ``q``, ``q_dot``, ``z`` (m), ``z_dot``, ``r``, ``tau``,
    ``tau_c``, ``energy_j``, ``storage_j`` and ``singular``, one row per control step; each edge
    of ``edges`` holds ``a``, ``b``, ``t``, ``error_m``, ``channel_energy_j``, ``power_a_w``,
    ``power_b_w``, ``wave_a`` and ``wave_b``. ``links`` is the per-link ledger of the summary.
    """

    summary: Dict[str, Any]
    agents: Dict[str, Dict[str, np.ndarray]]
    edges: List[Dict[str, Any]]
    stopped: Optional[str] = None
    links: List[Dict[str, Any]] = field(default_factory=list)

    def edge(self, a: str, b: str) -> Dict[str, Any]:
        for e in self.edges:
            if (e["a"], e["b"]) in ((a, b), (b, a)):
                return e
        raise KeyError(f"no edge {a}-{b} (edges: {[(e['a'], e['b']) for e in self.edges]})")


class AgentStopped(RuntimeError):
    """An agent stopped the run early (e.g. an input beyond its bound); ``run`` holds the
    summary and series of the steps run, saying where and why."""

    def __init__(self, message: str, run: Run):
        super().__init__(message)
        self.run = run


def simulate(
    scenario: Union[str, os.PathLike, Dict[str, Any], Scenario],
    *,
    duration: Optional[float] = None,
    method: Optional[str] = None,
    max_steps: Optional[int] = None,
) -> Run:
    """Runs ``scenario`` in the simulator (``coop sim``), the GIL released.

    ``duration`` (s) and ``method`` (``"ida-pbc"`` or ``"r-pbc"``) override the file's, as
    ``coop sim --duration/--method`` do. Raises AgentStopped when an agent stops the run.
    """
    sc = load(scenario)
    summary, series, stopped = _coop.simulate(
        sc._kind, sc._source, method=method, duration=duration, max_steps=max_steps
    )
    summary = json.loads(summary)
    run = Run(
        summary=summary,
        agents=series["agents"],
        edges=series["edges"],
        stopped=stopped,
        links=summary.get("links", []),
    )
    if stopped is not None:
        raise AgentStopped(stopped, run)
    return run


@dataclass
class Recording:
    """A coop MCAP file read back: the same series as a Run's, and whether the file is whole."""

    agents: Dict[str, Dict[str, np.ndarray]]
    edges: List[Dict[str, Any]]
    complete: bool
    stopped_early: Optional[str]


def read_mcap(path: Union[str, os.PathLike]) -> Recording:
    """Reads a recording of ``coop sim --record`` or ``coop run --record`` into arrays. A file
    whose writer died is read up to its damage (``complete`` is then False)."""
    d = _coop.read_mcap(os.fspath(path))
    return Recording(d["agents"], d["edges"], d["complete"], d["stopped_early"])


def sweep(
    path: Union[str, os.PathLike], *, threads: Optional[int] = None, dataframe: bool = False
):
    """Runs a sweep file (``coop sweep``) on ``threads`` threads (default: every core), the GIL
    released. Returns the table as a dict of column name -> NumPy array (text columns: lists of
    str), or a pandas DataFrame with ``dataframe=True`` (pandas must be installed)."""
    names, columns = _coop.sweep(os.fspath(path), threads=threads)
    table = dict(zip(names, columns))
    if dataframe:
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("coop.sweep(dataframe=True) needs pandas") from e
        return pd.DataFrame(table)
    return table
