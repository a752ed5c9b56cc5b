"""Tool orientation as motion coordinates y = h(theta) (eq 5) with exact P, H, P', H' (eqs 5b, 18).

Coordinates. With R the end-effector frame's rotation in the world and R_ref a fixed reference orientation,
the relative rotation E = R_ref^T R is measured by

    s(E) = 1/2 vee(E - E^T)      (3,),   vee([a]x) = a,

i.e. s = sin(phi) u for a rotation of angle phi about the unit axis u, both in the reference frame's axes.
s = 0 at R = R_ref, and s is a local chart of the rotations for phi < 90 deg: component i is the rotation
about the reference frame's axis i. For a tool whose z axis is its axis, with R_ref holding that axis normal
to a surface, s_x and s_y tilt the tool axis and s_z turns the tool about it; a task may keep any subset.

Derivatives. The angular velocity w = J_w theta' (world axes, Pinocchio LOCAL_WORLD_ALIGNED frame Jacobian)
gives R' = [w]x R, so with w_r = R_ref^T w:

    E' = [w_r]x E
    s' = 1/2 vee([w_r]x E + E^T [w_r]x) = L(E) w_r,          L(E) = 1/2 (tr(E) I - E)

(the identity vee([a]x E + E^T [a]x) = (tr(E) I - E) a holds for every 3x3 E). L is linear in E, so

    P  = S L(E) R_ref^T J_w                                    H  = 0   (R_ref fixed)
    P' = S [L(E') R_ref^T J_w + L(E) R_ref^T J_w']             H' = 0

with S the selection of the kept rows and J_w' = d/dt J_w along the motion (getFrameJacobianTimeVariation),
so that y'' = P theta'' + P' theta' + H' exactly.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .exceptions import ConfigError

if TYPE_CHECKING:
    from .robot_model import PointKinematics
    from .surfaces import MapTerms

__all__ = ["AXIS_NAMES", "OrientationTask", "orientation_error_rad", "rotation_from_rpy_deg"]

AXIS_NAMES = ("x", "y", "z")
"""Names of the three orientation coordinates: rotations about the reference frame's x, y, z axes."""


def _skew(a: np.ndarray, out: np.ndarray) -> np.ndarray:
    out[0, 1], out[0, 2], out[1, 2] = -a[2], a[1], -a[0]
    out[1, 0], out[2, 0], out[2, 1] = a[2], -a[1], a[0]
    return out


def rotation_from_rpy_deg(rpy_deg) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (3, 3) from (roll, pitch, yaw) [deg], the URDF convention."""
    try:
        r, p, y = np.radians(np.asarray(rpy_deg, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError("rpy_deg", rpy_deg, "3 finite angles (roll, pitch, yaw) [deg]") from None
    if not all(math.isfinite(v) for v in (r, p, y)):
        raise ConfigError("rpy_deg", rpy_deg, "3 finite angles (roll, pitch, yaw) [deg]")
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def orientation_error_rad(R: np.ndarray, R_ref: np.ndarray) -> float:
    """Angle [rad] of the rotation R_ref^T R (0 when the orientations agree), robust near 0 and pi."""
    E = R_ref.T @ R
    s = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    c = 0.5 * (float(np.trace(E)) - 1.0)
    return math.atan2(float(np.linalg.norm(s)), c)


class OrientationTask:
    """Orientation coordinates y = S s(R_ref^T R) of the end-effector frame (see the module docstring).

    Args:
        reference_rotation: R_ref (3, 3), a rotation matrix (orthonormal within 1e-9, det +1), world frame.
        components: the kept coordinates, a subset of ("x", "y", "z") (or indices 0..2), in output order.
    """

    def __init__(self, reference_rotation, components=AXIS_NAMES) -> None:
        try:
            R = np.array(reference_rotation, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError("reference_rotation", reference_rotation, "a 3x3 rotation matrix") from None
        if R.shape != (3, 3) or not np.isfinite(R).all():
            raise ConfigError("reference_rotation", reference_rotation, "a 3x3 rotation matrix")
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0.0:
            raise ConfigError(
                "reference_rotation", R.round(6).tolist(), "a rotation (R^T R = I within 1e-9, det R = +1)"
            )
        rows = []
        for c in components:
            if isinstance(c, str) and c in AXIS_NAMES:
                rows.append(AXIS_NAMES.index(c))
            elif isinstance(c, int | np.integer) and not isinstance(c, bool) and 0 <= int(c) < 3:
                rows.append(int(c))
            else:
                raise ConfigError("components", list(components), "a subset of x, y, z")
        if not rows or len(set(rows)) != len(rows):
            raise ConfigError("components", list(components), "a non-empty subset of x, y, z without repeats")
        R.setflags(write=False)
        self.reference_rotation = R
        self.rows = tuple(rows)
        self.dim = len(rows)
        self._R_ref_t = np.ascontiguousarray(R.T)
        self._rows = np.array(rows, dtype=np.intp)
        # per-call work arrays (allocated once)
        self._E = np.zeros((3, 3))
        self._E_dot = np.zeros((3, 3))
        self._L = np.zeros((3, 3))
        self._skew = np.zeros((3, 3))

    @property
    def components(self) -> tuple[str, ...]:
        return tuple(AXIS_NAMES[r] for r in self.rows)

    @staticmethod
    def _rate_matrix(E: np.ndarray, out: np.ndarray) -> np.ndarray:
        """L(E) = 1/2 (tr(E) I - E): s' = L(E) w_r; linear in E."""
        np.multiply(E, -0.5, out=out)
        half_trace = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2])
        out[0, 0] += half_trace
        out[1, 1] += half_trace
        out[2, 2] += half_trace
        return out

    def coordinates(self, R: np.ndarray) -> np.ndarray:
        """s(R_ref^T R) (3,), all three coordinates (not only the kept ones)."""
        E = self._R_ref_t @ R
        return 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])

    def evaluate(self, kin: PointKinematics, t: float, out: MapTerms | None = None) -> MapTerms:
        """y, P, H, P', H' (eqs 5, 18) of the orientation coordinates at the kinematics `kin`, time t [s]."""
        from .surfaces import MapTerms

        n = kin.J.shape[1]
        if out is None or out.jac.shape != (self.dim, n):
            out = MapTerms.zeros(self.dim, n)
        E, E_dot, L, rows = self._E, self._E_dot, self._L, self._rows
        Rt = self._R_ref_t
        np.dot(Rt, kin.R, out=E)
        w_r = Rt @ (kin.J_w @ kin.theta_dot)  # angular velocity in the reference axes
        np.dot(_skew(w_r, self._skew), E, out=E_dot)  # E' = [w_r]x E
        s = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        Jw_r = Rt @ kin.J_w  # (3, n)
        Jw_dot_r = Rt @ kin.J_w_dot
        out.value[:] = s[rows]
        self._rate_matrix(E, L)
        np.dot(L[rows], Jw_r, out=out.jac)  # P = S L(E) R_ref^T J_w
        jac_dot = L[rows] @ Jw_dot_r
        self._rate_matrix(E_dot, L)
        jac_dot += L[rows] @ Jw_r  # P' = S [L(E') R_ref^T J_w + L(E) R_ref^T J_w']
        out.jac_dot[:] = jac_dot
        out.rate[:] = 0.0
        out.rate_dot[:] = 0.0
        return out
