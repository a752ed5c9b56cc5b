"""ITAE and explicit feedback gains (eqs 10-13, section 4) and their closed-loop poles."""

import math

import numpy as np
import pytest

from flexjoint_core.exceptions import ConfigError
from flexjoint_core.gains import (
    ITAE_2,
    ITAE_3,
    ITAE_4,
    ITAE_5,
    Gains,
    characteristic_polynomials,
    closed_loop_poles,
)


def test_itae_coefficients_are_the_standard_ones():
    assert ITAE_2 == (1.4, 1.0)
    assert ITAE_3 == (1.75, 2.15, 1.0)
    assert ITAE_4 == (2.1, 3.4, 2.7, 1.0)
    assert ITAE_5 == (2.8, 5.0, 5.5, 3.4, 1.0)


def test_paper_gains_without_integral():
    a, b = 50.0, 600.0
    g = Gains.itae(a, b, integral=False, motion_dim=2, force_dim=1)
    assert g.C.shape == (5, 2) and g.B.shape == (3, 1) and not g.integral
    for j in range(2):  # C1i = 2.1 a, C2i = 3.4 a^2, C3i = 2.7 a^3, C4i = a^4, C5 = 0
        assert g.C[:, j].tolist() == pytest.approx([2.1 * a, 3.4 * a**2, 2.7 * a**3, a**4, 0.0])
    assert g.B[:, 0].tolist() == pytest.approx([1.4 * b, b**2, 0.0])
    motion, force = characteristic_polynomials(g)
    assert motion.shape == (2, 5) and force.shape == (1, 3)
    assert motion[0].tolist() == pytest.approx([1.0, 2.1 * a, 3.4 * a**2, 2.7 * a**3, a**4])
    assert force[0].tolist() == pytest.approx([1.0, 1.4 * b, b**2])


def test_paper_gains_with_integral():
    a, b = 50.0, 600.0
    g = Gains.itae([a, a], [b], integral=True)
    assert g.integral and g.motion_dim == 2 and g.force_dim == 1
    assert g.C[:, 1].tolist() == pytest.approx([2.8 * a, 5.0 * a**2, 5.5 * a**3, 3.4 * a**4, a**5])
    assert g.B[:, 0].tolist() == pytest.approx([1.75 * b, 2.15 * b**2, b**3])
    motion, force = characteristic_polynomials(g)
    assert motion.shape == (2, 6) and force.shape == (1, 4)
    assert force[0].tolist() == pytest.approx([1.0, 1.75 * b, 2.15 * b**2, b**3])


@pytest.mark.parametrize("integral", [False, True])
@pytest.mark.parametrize("alpha", [1.0, 50.0, 300.0])
def test_itae_poles_are_stable_and_scale_with_the_natural_frequency(integral, alpha):
    beta = 12.0 * alpha
    poles = closed_loop_poles(Gains.itae(alpha, beta, integral, motion_dim=2, force_dim=1))
    order_m, order_f = (5, 3) if integral else (4, 2)
    assert poles.motion.shape == (2, order_m) and poles.force.shape == (1, order_f)
    assert np.all(poles.motion.real < 0.0) and np.all(poles.force.real < 0.0)
    # the product of |poles| is the constant term alpha^order: natural frequency alpha
    assert np.prod(np.abs(poles.motion[0])) ** (1 / order_m) == pytest.approx(alpha, rel=1e-9)
    assert np.prod(np.abs(poles.force[0])) ** (1 / order_f) == pytest.approx(beta, rel=1e-9)
    # ITAE polynomials are normalised: the poles at alpha are alpha times those at 1
    unit = closed_loop_poles(Gains.itae(1.0, 1.0, integral))
    assert np.sort_complex(poles.motion[0]) == pytest.approx(
        alpha * np.sort_complex(unit.motion[0]), rel=1e-7
    )


def test_itae_4_natural_frequency_at_alpha_50_is_50():
    poles = closed_loop_poles(Gains.itae(50.0, 600.0, False))
    assert np.prod(np.abs(poles.motion[0])) ** 0.25 == pytest.approx(50.0, rel=1e-12)
    assert np.allclose(np.poly(poles.motion[0]).real, [1.0, 105.0, 8500.0, 337500.0, 6250000.0])


def test_sampling_rate_of_the_paper_is_ten_times_the_largest_natural_frequency():
    poles = closed_loop_poles(Gains.itae(50.0, 600.0, False))
    # s^2 + 1.4 b s + b^2 has both poles on the circle |s| = b; the motion poles are much slower
    assert poles.max_natural_frequency_rad_s == pytest.approx(600.0, rel=1e-12)
    assert np.abs(poles.motion).max() < 100.0
    assert 2 * math.pi / 0.001 >= 10 * poles.max_natural_frequency_rad_s  # 6283 rad/s vs 6000 rad/s


def test_per_coordinate_frequencies():
    g = Gains.itae((40.0, 60.0), 500.0, False, force_dim=2)
    assert g.C[0].tolist() == pytest.approx([2.1 * 40, 2.1 * 60])
    assert g.B.shape == (3, 2) and g.B[1].tolist() == pytest.approx([500.0**2] * 2)
    with pytest.raises(ConfigError, match="alpha_rad_s"):
        Gains.itae((40.0, 60.0), 500.0, False, motion_dim=3)


@pytest.mark.parametrize("alpha", [0.0, -50.0, float("nan"), math.inf, [50.0, 0.0], []])
def test_non_positive_or_non_finite_frequencies_are_refused(alpha):
    with pytest.raises(ConfigError, match="alpha_rad_s"):
        Gains.itae(alpha, 600.0, False)
    with pytest.raises(ConfigError, match="beta_rad_s"):
        Gains.itae(50.0, alpha, True)


def test_explicit_gains():
    C = [[10.0], [35.0], [50.0], [24.0]]  # (s+1)(s+2)(s+3)(s+4)
    B = [[3.0], [2.0]]  # (s+1)(s+2)
    g = Gains.explicit(C, B)
    assert not g.integral and g.C.shape == (5, 1) and g.C[4, 0] == 0.0 and g.B[2, 0] == 0.0
    assert np.sort(closed_loop_poles(g).motion[0].real) == pytest.approx([-4.0, -3.0, -2.0, -1.0])
    gi = Gains.explicit(np.array([[15.0], [85.0], [225.0], [274.0], [120.0]]), [[6.0], [11.0], [6.0]])
    assert gi.integral  # inferred from nonzero C5, B3
    assert np.sort(closed_loop_poles(gi).force[0].real) == pytest.approx([-3.0, -2.0, -1.0])


def test_non_hurwitz_explicit_gains_are_refused():
    # s^4 + s^3 + s^2 + 10 s + 1: all coefficients positive, yet two roots in the right half plane
    with pytest.raises(ConfigError, match=r"C\[:, 1\].*Hurwitz") as err:
        Gains.explicit([[10.0, 1.0], [35.0, 1.0], [50.0, 10.0], [24.0, 1.0]], [[3.0], [2.0]])
    assert err.value.field == "C[:, 1]"
    # s^3 + s^2 + s + 10 (B1 B2 < B3), with integral
    C5 = [[15.0], [85.0], [225.0], [274.0], [120.0]]
    with pytest.raises(ConfigError) as err:
        Gains.explicit(C5, [[1.0], [1.0], [10.0]])
    assert err.value.field == "B[:, 0]"
    # a negative gain is named directly
    with pytest.raises(ConfigError) as err:
        Gains.explicit([[10.0], [35.0], [-50.0], [24.0]], [[3.0], [2.0]])
    assert err.value.field == "C3[0]"
    # integral on but no integral gain on the motion: a pole at s = 0
    with pytest.raises(ConfigError) as err:
        Gains.explicit([[10.0], [35.0], [50.0], [24.0], [0.0]], [[6.0], [11.0], [6.0]])
    assert err.value.field == "C5[0]"


def test_invalid_explicit_gains_are_refused():
    with pytest.raises(ConfigError, match="C2"):
        Gains.explicit([[10.0], [float("nan")], [50.0], [24.0]], [[3.0], [2.0]])
    with pytest.raises(ConfigError, match="shape"):
        Gains.explicit([[10.0], [35.0], [50.0]], [[3.0], [2.0]])
    with pytest.raises(ConfigError, match="B3"):
        Gains(
            C=np.zeros((5, 1)) + [[10.0], [35.0], [50.0], [24.0], [0.0]],
            B=[[3.0], [2.0], [1.0]],
            integral=False,
        )


def test_gains_are_read_only():
    g = Gains.itae(50.0, 600.0, False)
    with pytest.raises(ValueError):
        g.C[0, 0] = 1.0
    with pytest.raises(AttributeError):
        g.integral = True  # type: ignore[misc]
