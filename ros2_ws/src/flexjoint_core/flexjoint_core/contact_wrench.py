"""The force the end point applies to the constraint surfaces, in the world frame: f = g_x^T lambda [N].

With E = g_x J (eq 3b) the constraint force on the links is E^T lambda = J^T (g_x^T lambda) (eq 1), so the
Cartesian force at the end point is g_x^T lambda = sum_j lambda_j n_j, n_j the j-th row of g_x: the unit
normal of surface j at the end point for the plane (n), the moving plane (n), the sphere ((x - c) / |x - c|)
and the cylinder (the radial unit vector). The signs follow surfaces.py: the surface pushes the end point
with -f, the end point presses on it with f.

g_x is taken from the constraint itself: its evaluate() at the end point with the identity as Jacobian
(J = I3, so E = g_x), so no surface's gradient is written twice. Buffers are allocated at construction;
`force_n` only computes. A constraint that is affine in x (surfaces.AffinePointMap: the planes) has a
constant g_x and needs no end point.
"""

from __future__ import annotations

import numpy as np

from .robot_model import PointKinematics
from .surfaces import AffinePointMap, ConstraintModel, MapTerms

__all__ = ["ContactWrench"]


class ContactWrench:
    """f = g_x^T lambda [N] of one constraint (m rows), world frame.

    Args:
        constraint: the surfaces (surfaces.ConstraintModel).
    """

    def __init__(self, constraint: ConstraintModel) -> None:
        self.constraint = constraint
        self.m = int(constraint.m)
        self.needs_end_point = not isinstance(constraint, AffinePointMap)
        zeros3, eye3 = np.zeros(3), np.eye(3)
        # the end point as a 3-joint "robot" whose joints are x itself: J = I3, so E = g_x
        self._kin = PointKinematics(
            np.zeros(3), zeros3, eye3, np.zeros((3, 3)), np.zeros(3), zeros3, eye3, np.zeros((3, 3)),
            np.zeros((3, 3)),
        )
        self._terms = MapTerms.zeros(self.m, 3)
        self._force = np.zeros(3)

    def normals(self, x_m: np.ndarray, t_s: float) -> np.ndarray:
        """g_x (m, 3) at the end point x [m], time t [s]: row j the unit normal of surface j (a view of a
        buffer: valid until the next call)."""
        self._kin.x[:] = x_m
        return self.constraint.evaluate(self._kin, t_s, self._terms).jac

    def force_n(self, x_m: np.ndarray | None, t_s: float, lambda_n: np.ndarray) -> np.ndarray:
        """sum_j lambda_j n_j (3,) [N] at the end point x [m] (None: only for needs_end_point False), time t
        [s]; lambda (m,) [N]. A view of a buffer: valid until the next call."""
        if x_m is None:
            if self.needs_end_point:
                raise ValueError("ContactWrench.force_n: this surface's normal depends on the end point")
            x_m = self._kin.x
        np.dot(np.asarray(lambda_n, dtype=float), self.normals(x_m, t_s), out=self._force)
        return self._force
