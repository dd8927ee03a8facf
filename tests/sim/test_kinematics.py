"""Vertical and horizontal kinematics against the reference timing (spec 2.2)."""

import numpy as np
import pytest

from quietsky.atmosphere import TasTable, cas_to_tas_mps
from quietsky.sim.kinematics import ground_speed_profile, vertical_profile
from quietsky.units import FT_TO_M, KT_TO_MPS, M_TO_FT

VS, ACC, CAP = 7.62, 1.524, 1.05


def samples(alt0_ft, target_ft, dt, steps, substeps=1):
    alt, vs, out = np.array([alt0_ft * FT_TO_M]), np.array([0.0]), []
    tgt = np.array([target_ft * FT_TO_M])
    for _ in range(steps):
        a, v = vertical_profile(alt, vs, tgt, dt, substeps, VS, ACC, CAP)
        alt, vs = a[-1], v[-1]
        out.append(float(alt[0] * M_TO_FT))
    return out


def test_500ft_change_paper_timing():
    s = samples(1000, 1500, 4.0, 7)
    assert s[:6] == pytest.approx([1080, 1180, 1280, 1380, 1480, 1500], abs=1e-6)
    assert s[6] == 1500 and s[5] == 1500  # exactly on target, snapped


def test_ground_to_1000ft_paper_timing():
    s = samples(0, 1000, 4.0, 12)
    assert s[0] == pytest.approx(80, abs=1e-6)
    assert s[9] < 999.0 and s[10] == pytest.approx(1000, abs=1e-9)  # 11 steps = 44 s


def test_descent_is_symmetric():
    up = samples(1000, 1500, 4.0, 6)
    down = samples(1500, 1000, 4.0, 6)
    assert np.allclose(np.array(up) - 1000, 1500 - np.array(down))


def test_one_second_substeps_finish_within_24s():
    s = samples(1000, 1500, 1.0, 24)
    first = next(i for i, z in enumerate(s) if z == 1500)
    assert first + 1 == 22  # on target after 22 s, i.e. before the 6th 4 s decision


def test_substeps_vectorised_equal_sequential():
    alt0 = np.array([300.0, 457.2, 609.6])
    tgt = np.array([457.2, 304.8, 609.6])
    vs0 = np.array([3.0, -7.62, 0.0])
    a, v = vertical_profile(alt0, vs0, tgt, 1.0, 4, VS, ACC, CAP)
    alt, vs = alt0, vs0
    for k in range(4):
        a1, v1 = vertical_profile(alt, vs, tgt, 1.0, 1, VS, ACC, CAP)
        alt, vs = a1[0], v1[0]
        assert np.allclose(a[k], alt) and np.allclose(v[k], vs)


def test_tas_from_cas():
    cas = 60 * KT_TO_MPS
    assert cas_to_tas_mps(cas, 0.0) == pytest.approx(cas, rel=1e-7)
    assert cas_to_tas_mps(cas, 1000 * FT_TO_M) / cas == pytest.approx(1.0148, abs=5e-4)
    assert cas_to_tas_mps(cas, 3000 * FT_TO_M) / cas == pytest.approx(1.0452, abs=5e-4)
    t = TasTable(cas, 1000.0)
    z = np.linspace(0, 999, 777)
    assert np.abs(t(z) - cas_to_tas_mps(cas, z)).max() < 1e-7


def test_ground_speed_accelerates_then_tracks_tas():
    tas = np.full((4, 1), 30.0)
    gs = ground_speed_profile(np.array([0.0]), tas, 4.0, 3.5)
    assert gs[:, 0].tolist() == [14.0, 28.0, 30.0, 30.0]
    assert np.array_equal(ground_speed_profile(np.array([0.0]), tas, 4.0, np.inf), tas)
