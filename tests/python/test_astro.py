"""Python API of the astrodynamics core (names fixed by the API; values from Vallado / Curtis)."""
import math

import numpy as np
import pytest

import kessler
from kessler import astro


def test_constants():
    assert astro.MU_EARTH == 398600.4418
    assert astro.R_EARTH == 6378.137


def test_coe_round_trip_curtis_4_3():
    # Curtis Example 4.3 (mu = 398600)
    r = np.array([-6045.0, -3490.0, 2500.0])
    v = np.array([-3.457, 6.618, 2.533])
    el = astro.rv_to_coe(r, v, mu=398600.0)
    assert el.e == pytest.approx(0.1712123, abs=1e-6)
    assert math.degrees(el.i) == pytest.approx(153.2492, abs=1e-3)
    r2, v2 = astro.coe_to_rv(el.a, el.e, el.i, el.raan, el.argp, el.nu, mu=398600.0)
    assert isinstance(r2, np.ndarray) and r2.shape == (3,)
    np.testing.assert_allclose(r2, r, rtol=1e-12)
    np.testing.assert_allclose(v2, v, rtol=1e-12)


def test_propagate_vallado_2_4():
    r, v = astro.propagate([1131.340, -2282.343, 6672.423], [-5.64305, 4.30333, 2.42879], 2400.0)
    np.testing.assert_allclose(r, [-4219.7527, 4363.0292, -3958.7666], atol=1e-3)
    np.testing.assert_allclose(v, [3.689866, -1.916735, -6.112511], atol=1e-6)


def test_manoeuvres():
    h = astro.hohmann(6569.48111, 42159.48557)
    assert h.dv_total == pytest.approx(3.935224, abs=1e-5)
    assert h.tof == pytest.approx(18924.17, abs=0.05)
    hp = astro.hohmann_plane_change(6569.137, 42158.137, math.radians(28.5))
    assert math.degrees(hp.dtheta1) == pytest.approx(2.1667, abs=1e-3)
    assert hp.dv_total == pytest.approx(4.270227, abs=2e-5)
    assert astro.plane_change_dv(5.892311, math.radians(15)) == pytest.approx(1.538202, abs=1e-6)
    p = astro.phasing(12756.274, math.radians(20), 1, catch_up=True)
    assert p.a == pytest.approx(12279.3332, abs=1e-3)
    assert p.dv_total == pytest.approx(0.219269, abs=1e-6)
    assert p.tof == pytest.approx(13541.70, abs=0.01)


def test_lambert_vallado_7_5_and_multirev():
    sols = astro.lambert([15945.34, 0, 0], [12214.83399, 10249.46731, 0], 4560.0)
    assert len(sols) == 1 and sols[0].branch == "single" and sols[0].converged
    np.testing.assert_allclose(sols[0].v1, [2.058913, 2.915965, 0.0], atol=1e-5)
    r1, r2 = np.array([7000.0, 0, 0]), np.array([0, 7200.0, 300.0])
    sols = astro.lambert(r1, r2, 30000.0, max_revs=5)
    assert {s.branch for s in sols} == {"single", "left", "right"}
    for s in sols:
        rr, _ = astro.propagate(r1, s.v1, 30000.0)
        assert np.linalg.norm(rr - r2) / np.linalg.norm(r2) < 1e-8


def test_bad_input_raises_with_function_name():
    with pytest.raises(ValueError, match="hohmann_plane_change"):
        astro.hohmann_plane_change(7000, 7100, -1.0)
    with pytest.raises(ValueError, match="lambert"):
        astro.lambert([7000, 0, 0], [0, 7000, 0], -5.0)
    with pytest.raises(ValueError):
        astro.propagate([1, 2], [1, 2, 3], 1.0)


def test_tle_load(data_dir, tmp_path):
    recs = kessler.tle.load(str(data_dir / "iridium33_debris_2021-10.tle"))
    assert len(recs) == 332
    t = recs[0]
    assert t.norad_id == 24946 and t.name.startswith("IRIDIUM 33")
    assert t.epoch_iso.startswith("2021-10-02")
    assert 7000 < t.elements.a < 7300 and 0 <= t.elements.mean_anomaly < 2 * math.pi
    bad = tmp_path / "bad.tle"
    lines = (data_dir / "iridium33_debris_2021-10.tle").read_text().splitlines()[:6]
    lines[5] = lines[5][:-1] + str((int(lines[5][-1]) + 1) % 10)
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"bad.tle:6:.*checksum"):
        kessler.tle.load(str(bad))
    assert len(kessler.tle.load(str(bad), skip_invalid=True)) == 1
