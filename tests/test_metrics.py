"""The figures of merit judge a run that blows up as unsettled, whatever the comparisons with NaN say."""

import math

import numpy as np

from syncgen.check import metrics

T = np.arange(6) * 0.1


def _axis(e, first_event=None, band=None):
    return metrics.compute(T, np.array(e, dtype=float).reshape(-1, 1), ["q1"], True, first_event, [0.0],
                           band).axes[0]


def test_settling_time_of_a_settled_error():
    assert math.isclose(_axis([1.0, 0.5, 0.1, 0.01, 0.005, 0.001]).settling_time, 0.3)


def test_an_error_that_turns_nan_never_settles():
    assert _axis([1.0, 0.5, 0.01, 0.01, np.nan, np.nan]).settling_time is None


def test_recovery_time_counts_nan_as_outside_the_band():
    assert _axis([1.0, 0.01, 0.01, 0.01, np.nan, 0.01], first_event=0.15).recovery_time == 0.5 - 0.15
    assert _axis([1.0, 0.01, 0.5, 0.01, 0.01, np.nan], first_event=0.15).recovery_time is None


def test_an_infinite_initial_error_has_no_settling_time():
    assert _axis([np.inf, 1.0, 0.0, 0.0, 0.0, 0.0]).settling_time is None
