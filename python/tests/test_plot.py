"""The figures of `--plot` from Python."""

import coop
from coop import plot


def test_the_five_figures_are_drawn_and_saved(tmp_path, point_masses):
    run = coop.simulate(point_masses)
    figs = plot.figures(run, title="pm")
    assert list(figs) == list(plot.FIGURE_FILES)
    plot.save(figs, str(tmp_path / "figs"))
    for name in plot.FIGURE_FILES:
        f = tmp_path / "figs" / name
        assert f.stat().st_size > 1000, name
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rec_figs = plot.figures(run)
    assert len(rec_figs) == 5
