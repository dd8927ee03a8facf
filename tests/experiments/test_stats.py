"""Summary statistics (quietsky.experiments.stats)."""

import numpy as np
import pytest

from quietsky.experiments.stats import summarize, t975


def test_stats():
    assert t975(1) == 12.706 and t975(30) == 2.042
    assert t975(60) == pytest.approx(2.000, abs=2e-3) and t975(1000) == pytest.approx(
        1.962, abs=1e-3
    )
    s = summarize([1.0, 2.0, 3.0, np.nan])
    assert s["n"] == 3 and s["mean"] == 2.0 and s["ci95"] == pytest.approx(4.303 / np.sqrt(3))
    assert summarize([])["n"] == 0


def test_identical_values_have_exactly_no_spread():
    """0.1 seven times: numpy's mean is 1 ulp off and the std 1.5e-17; both print as 0."""
    s = summarize([0.1] * 7)
    assert s["mean"] == 0.1 and s["std"] == 0.0 and s["ci95"] == 0.0
