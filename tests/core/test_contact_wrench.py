"""contact_wrench.ContactWrench: f = g_x^T lambda, with g_x the constraint's own gradient, checked against the
constraint's E = g_x J (eq 3b) at poses of the 3R arm, and unit normals for every surface kind."""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint_core.contact_wrench import ContactWrench
from flexjoint_core.robot_model import paper_3r
from flexjoint_core.surfaces import CylinderConstraint, MapTerms, PlaneConstraint, SphereConstraint

ROBOT = paper_3r()
RNG = np.random.default_rng(15)


def _kin(theta_deg):
    return ROBOT.point_kinematics(np.radians(theta_deg), np.zeros(ROBOT.n))


def _surfaces(x0: np.ndarray):
    tilted = np.array([1.0, 0.3, -0.2]) / np.linalg.norm([1.0, 0.3, -0.2])
    return {
        "plane": PlaneConstraint(tilted, float(tilted @ x0)),
        "moving_plane": PlaneConstraint(tilted, float(tilted @ x0), offset_rate_m_s=0.05),
        "sphere": SphereConstraint(x0 + np.array([0.3, -0.1, 0.2]), 0.2),
        "cylinder": CylinderConstraint(x0 + np.array([0.1, 0.25, 0.0]), [0.0, 0.6, 0.8], 0.3),
    }


class TwoSurfaces:
    """Two one-row constraints stacked (m = 2): g = [g_a; g_b], the rows of each in turn."""

    m = 2

    def __init__(self, a, b) -> None:
        self.a, self.b = a, b

    def evaluate(self, kin, t, out=None):
        out = MapTerms.zeros(2, kin.J.shape[1]) if out is None else out
        for row, c in enumerate((self.a, self.b)):
            terms = c.evaluate(kin, t)
            for name in ("value", "jac", "rate", "jac_dot", "rate_dot"):
                getattr(out, name)[row] = getattr(terms, name)[0]
        return out


@pytest.mark.parametrize("kind", ["plane", "moving_plane", "sphere", "cylinder"])
def test_the_normals_times_j_are_the_constraints_e_and_have_unit_length(kind):
    x0 = _kin([-30.0, 120.0, -150.0]).x
    constraint = _surfaces(x0)[kind]
    wrench = ContactWrench(constraint)
    assert wrench.needs_end_point == (kind in ("sphere", "cylinder"))
    for theta_deg in ([-30.0, 120.0, -150.0], [10.0, 80.0, -60.0], *RNG.uniform(-170, 170, (5, 3))):
        kin = _kin(theta_deg)
        for t_s in (0.0, 0.37):
            E = constraint.evaluate(kin, t_s).jac
            normals = wrench.normals(kin.x, t_s)
            np.testing.assert_allclose(normals @ kin.J, E, rtol=0, atol=1e-14)
            np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=0, atol=1e-15)
            force = wrench.force_n(kin.x, t_s, np.array([12.5]))
            np.testing.assert_allclose(force, 12.5 * normals[0], rtol=0, atol=1e-14)
            # what the links feel: J^T f = E^T lambda (eq 1)
            np.testing.assert_allclose(kin.J.T @ force, E.T @ [12.5], rtol=0, atol=1e-13)


def test_a_plane_needs_no_end_point_and_gives_lambda_n_exactly():
    n = np.array([0.0, 0.0, -1.0])
    wrench = ContactWrench(PlaneConstraint(n, 0.4))
    assert not wrench.needs_end_point
    for lam in (0.0, 20.0, 7.3, -1e-3):
        assert wrench.force_n(None, 0.2, np.array([lam])).tolist() == (lam * n).tolist()


def test_a_surface_whose_normal_moves_refuses_a_missing_end_point():
    wrench = ContactWrench(SphereConstraint([0.0, 0.0, 0.0], 1.0))
    with pytest.raises(ValueError, match="depends on the end point"):
        wrench.force_n(None, 0.0, np.array([1.0]))


def test_several_rows_give_the_sum_of_lambda_j_n_j():
    kin = _kin([10.0, 80.0, -60.0])
    s = _surfaces(kin.x)
    constraint = TwoSurfaces(s["plane"], s["sphere"])
    wrench = ContactWrench(constraint)
    lam = np.array([3.0, -8.0])
    normals = wrench.normals(kin.x, 0.1).copy()
    assert normals.shape == (2, 3)
    expected = lam[0] * normals[0] + lam[1] * normals[1]
    np.testing.assert_allclose(wrench.force_n(kin.x, 0.1, lam), expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(normals @ kin.J, constraint.evaluate(kin, 0.1).jac, rtol=0, atol=1e-14)
