"""The report figures: labelled, one row per robot in the detection maps, no crossing hidden by the binning."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from _cli_helpers import make_log
from hypothesis import given, settings
from hypothesis import strategies as st

from resilient.report import figures as report
from resilient.report.log_reader import load_log


@settings(max_examples=40, deadline=None)
@given(k=st.integers(1, 3000), n=st.integers(1, 5), spike=st.integers(0, 10**6), seed=st.integers(0, 2**16))
def test_binning_never_hides_a_spike(k, n, spike, seed):
    values = np.random.default_rng(seed).random((k, n))
    step, robot = spike % k, spike % n
    values[step, robot] = 5.0  # one step above the threshold
    binned = report._bin_max(values, report._HEAT_BINS)
    assert binned.shape == (min(k, report._HEAT_BINS), n)
    assert binned[:, robot].max() == 5.0
    np.testing.assert_array_equal(binned.max(axis=0), values.max(axis=0))


def test_detection_figure_has_a_row_per_robot_and_labelled_axes(tmp_path: Path):
    log = load_log(make_log(tmp_path / "log.npz", n=4, steps=400))
    fig = report.plot_detection(log)
    maps = [ax for ax in fig.axes if ax.images]
    stats = [k for k in ("cusum", "glr", "bernoulli", "doa") if k in log.arrays]  # synthetic logs have no GLR
    assert len(maps) == len(stats) + 1  # one map per statistic, then the alarms
    for ax in maps:
        assert ax.get_ylabel()
        image = np.asarray(ax.images[0].get_array())
        assert image.shape[0] == log.n_robots  # robots on the rows
    assert maps[-1].get_xlabel() == "time (s)"
    # The alarm panel: robot 1 raised deception alarms, so its row holds the deception code (1).
    alarms = np.asarray(maps[-1].images[0].get_array())
    assert set(np.unique(alarms[1])) >= {1.0}
    # One box per attack window.
    assert len(maps[-1].patches) == len(log["attack_windows"])


def test_every_figure_labels_its_axes(tmp_path: Path):
    log = load_log(make_log(tmp_path / "log.npz", n=3, steps=100))
    for _, draw in report._FIGURES:
        fig = draw(log)
        main = [ax for ax in fig.axes if ax.get_xlabel()]
        assert main, draw.__name__
        for ax in main:
            assert "(" in ax.get_xlabel(), (draw.__name__, ax.get_xlabel())  # units
