"""Front metrics against hand-computed fronts (issue 14 item 1)."""

import numpy as np
import pytest

from quietsky.experiments.front import (
    Point,
    covers,
    dominated_beyond_ci,
    front_markdown,
    front_of,
    front_report,
    hypervolume,
    non_dominated,
    normalise,
    selection_score,
)


def test_non_dominated_by_hand():
    xy = np.array([[0, 3], [1, 1], [2, 2], [3, 0], [1, 1], [0.5, 3]])
    # (2, 2) is beaten by (1, 1); (0.5, 3) by (0, 3); the duplicate (1, 1) stays
    assert non_dominated(xy).tolist() == [True, True, False, True, True, False]
    assert non_dominated(np.zeros((0, 2))).tolist() == []


def test_hypervolume_by_hand():
    ref = (1.0, 1.0)
    assert hypervolume([[0.0, 0.0]], ref) == 1.0
    assert hypervolume([[0.5, 0.5]], ref) == pytest.approx(0.25)
    # staircase of (0.2, 0.6) and (0.6, 0.2): 0.8*0.4 + 0.4*0.4 = 0.48
    assert hypervolume([[0.2, 0.6], [0.6, 0.2]], ref) == pytest.approx(0.48)
    # a dominated point and points beyond the reference add nothing
    assert hypervolume([[0.2, 0.6], [0.6, 0.2], [0.7, 0.7], [1.2, 0.0], [0.1, 1.0]], ref) == (
        pytest.approx(0.48)
    )
    assert hypervolume([], ref) == 0.0
    assert hypervolume([[0.2, 0.6], [0.2, 0.3]]) == pytest.approx(0.8 * 0.7)


def test_normalise_and_degenerate_anchors():
    xy = normalise([[20.0, 10.0], [26.0, 0.0]], noise_lo=20.0, noise_hi=26.0, los_hi=40.0)
    assert xy.tolist() == [[0.0, 0.25], [1.0, 0.0]]
    with pytest.raises(ValueError, match="degenerate anchors"):
        normalise([[1.0, 1.0]], 5.0, 5.0, 10.0)


def _m(clean_noise, clean_los, paper_noise, paper_los):
    return {
        "clean_median_noise_increase_db": clean_noise, "clean_los_events": clean_los,
        "paper_median_noise_increase_db": paper_noise, "paper_los_events": paper_los,
    }  # fmt: skip


def test_selection_score_by_hand():
    anchors = {
        "always-climb": _m(1.4, 300.0, 20.0, 30.0),
        "hold-lowest": _m(3.0, 400.0, 25.0, 40.0),
    }
    # clean: noise (2.2 - 1.4) / 1.6 = 0.5, LOS 100 / 400 = 0.25; paper: 0.5 and 10 / 40 = 0.25
    m = _m(2.2, 100.0, 22.5, 10.0)
    assert selection_score(m, anchors, 0.5) == pytest.approx(-(0.5 * 0.5 + 0.5 * 0.25))
    assert selection_score(m, anchors, 0.0) == pytest.approx(-0.25)  # LOS alone
    assert selection_score(m, anchors, 1.0) == pytest.approx(-0.5)  # noise alone
    # at rho = 0 a paper LOS weighs 1/40, a clean one 1/400: fewer paper events win
    assert selection_score(_m(2.0, 30.0, 24.0, 0.0), anchors, 0.0) > selection_score(
        _m(2.0, 15.0, 24.0, 2.0), anchors, 0.0
    )
    flat = {"always-climb": _m(2.0, 0.0, 20.0, 0.0), "hold-lowest": _m(2.0, 0.0, 20.0, 0.0)}
    # degenerate anchors: 0 LOS counts as 1 event, equal noise anchors leave noise out
    assert selection_score(_m(5.0, 3.0, 30.0, 1.0), flat, 0.5) == pytest.approx(-0.5 * 2.0)


def test_dominated_beyond_ci():
    base = Point("b", noise=10.0, los=10.0, noise_ci=1.0, los_ci=1.0)
    assert dominated_beyond_ci(Point("a", 8.0, 8.0, 0.5, 0.5, True), base)
    assert not dominated_beyond_ci(Point("a", 8.0, 8.0, 1.5, 0.5, True), base)  # overlaps
    assert not dominated_beyond_ci(Point("a", 8.0, 12.0, 0.0, 0.0, True), base)  # one axis


def test_covers_allows_a_tie_within_the_cis():
    base = Point("b", noise=10.0, los=0.0, noise_ci=0.0, los_ci=0.0)
    assert covers(Point("a", 8.0, 0.0, 0.5, 0.0, True), base)  # 0 LOS matched, quieter
    assert covers(Point("a", 10.4, 0.0, 0.5, 0.0, True), base)  # noise CIs overlap
    assert not covers(Point("a", 8.0, 0.5, 0.2, 0.2, True), base)  # LOS worse beyond the CIs
    assert not covers(Point("a", 11.0, 0.0, 0.5, 0.0, True), base)


def points():
    return [
        Point("always-climb", 20.0, 30.0, 0, 0),
        Point("hold-lowest", 26.0, 40.0, 0, 0),
        Point("layer-by-route", 24.5, 0.0, 0, 0),
        Point("random", 23.3, 9.0, 0.3, 2.0),
        Point("learned-greedy ρ=0", 23.0, 2.0, 0.1, 0.5, learned=True),
        Point("learned-greedy ρ=1", 20.0, 30.0, 0.0, 0.0, learned=True),
    ]


def test_front_of_by_hand():
    f = front_of(points(), "paper")
    assert f.anchors == {"noise_lo": 20.0, "noise_hi": 26.0, "los_hi": 40.0}
    # normalised: ρ=0 (0.5, 0.05), ρ=1 (0, 0.75); baselines: climb (0, 0.75), hold (1, 1),
    # layer (0.75, 0), random (0.55, 0.225)
    assert f.hv_learned == pytest.approx(1.0 * 0.25 + 0.5 * 0.70)
    assert f.hv_baselines == pytest.approx(1.0 * 0.25 + 0.45 * 0.525 + 0.25 * 0.225)
    assert f.hv_union == pytest.approx(1.0 * 0.25 + 0.5 * 0.70 + 0.25 * 0.05)
    assert f.front_learned == ("learned-greedy ρ=1", "learned-greedy ρ=0")
    assert "layer-by-route" in f.front_union and "random" not in f.front_union
    # random is beaten on both means but its noise CI (23.0-23.6) overlaps ρ=0's (22.9-23.1)
    assert f.dominated_baselines == {"hold-lowest": ["learned-greedy ρ=0", "learned-greedy ρ=1"]}
    assert f.ratio == pytest.approx(f.hv_learned / f.hv_baselines)
    # covered (within the CIs): always-climb matched by ρ=1, random by ρ=0 (its noise CI
    # overlaps, its LOS is beaten); layer-by-route's 0 LOS is not matched by ρ=0's 2 ± 0.5
    assert f.covered_baselines == {
        "always-climb": ["learned-greedy ρ=1"],
        "hold-lowest": ["learned-greedy ρ=0", "learned-greedy ρ=1"],
        "random": ["learned-greedy ρ=0"],
    }


def test_front_needs_its_anchors():
    with pytest.raises(ValueError, match="missing: hold-lowest"):
        front_of([p for p in points() if p.label != "hold-lowest"], "clean")


def test_front_report_from_sweep_rows():
    rows = []
    for pol, rho, noise, los in [
        ("always-climb", "", 20.0, 30),
        ("hold-lowest", "", 26.0, 40),
        ("learned-greedy", "0.0", 23.0, 2),
    ]:
        for ep in range(3):
            rows.append(
                {
                    "policy": pol,
                    "rho": rho,
                    "clean_median_noise_increase_db": noise + 0.1 * ep,
                    "paper_median_noise_increase_db": noise,
                    "clean_los_events": los + ep,
                    "paper_los_events": los,
                }
            )
    fronts = front_report(rows)
    assert [f.protocol for f in fronts] == ["clean", "paper"]
    assert fronts[1].front_learned == ("learned-greedy ρ=0",)
    md = front_markdown(fronts)
    assert "| paper |" in md and "learned-greedy ρ=0" in md
