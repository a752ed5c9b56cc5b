"""Contact force of a constrained robot from the acceleration-level constraint (eqs 28 and 30).

The link equation (1) with F^c = E^T lambda on its left-hand side, and the derivative of (3b), read

    M theta_dd = f - E^T lambda,       f = -(Q + D (theta_dot - psi_dot) + K (theta - psi)),
    E theta_dd + bias = 0,             bias = E_dot theta_dot + G_dot.

Eliminating theta_dd = M^-1 (f - E^T lambda) gives

    lambda = (E M^-1 E^T)^-1 (E M^-1 f + bias),

which is eq (28) with its sign corrected (the printed (28) has "+ E_dot theta_dot + G_dot" inside the
braces, where the substitution gives "-"), and the lambda row of eq (30). M is factorised once (Cholesky);
no inverse is formed.
"""

from __future__ import annotations

import eigenpy
import numpy as np

__all__ = ["constrained_accelerations", "contact_force"]

_SUCCESS = eigenpy.ComputationInfo.Success


def constrained_accelerations(
    M: np.ndarray, E: np.ndarray, f: np.ndarray, bias: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Solve M theta_dd = f - E^T lambda, E theta_dd + bias = 0 for (theta_dd, lambda).

    Args:
        M: (n, n) symmetric positive definite mass matrix [kg m^2].
        E: (m, n) constraint Jacobian; m = 0 gives the unconstrained theta_dd = M^-1 f.
        f: (n,) generalized force on the links other than the contact force [N m].
        bias: (m,) E_dot theta_dot + G_dot [m/s^2 for a position constraint].

    Returns:
        theta_dd (n,) [rad/s^2] and lambda (m,) [N for a position constraint].

    Raises:
        numpy.linalg.LinAlgError: M not positive definite, or E M^-1 E^T singular (E rank deficient).
    """
    llt = eigenpy.LLT(M)
    if llt.info() != _SUCCESS:
        raise np.linalg.LinAlgError("contact: mass matrix M is not positive definite")
    a_free = llt.solve(f)  # M^-1 f, the acceleration without contact force
    m = E.shape[0]
    if m == 0:
        return a_free, np.zeros(0)
    if m == 1:  # the common case: scalar (E M^-1 E^T)
        e = E[0]
        w = llt.solve(e)  # M^-1 E^T (n,)
        a = float(e @ w)
        if not a > 0.0:
            raise np.linalg.LinAlgError("contact: E M^-1 E^T is singular (constraint Jacobian is zero)")
        lam = np.array([(float(e @ a_free) + float(bias[0])) / a])
        return a_free - w * lam[0], lam
    W = np.asarray(llt.solve(np.ascontiguousarray(E.T))).reshape(M.shape[0], m)  # M^-1 E^T (n, m)
    lam = np.linalg.solve(E @ W, E @ a_free + bias)
    return a_free - W @ lam, lam


def contact_force(M: np.ndarray, E: np.ndarray, f: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """lambda = (E M^-1 E^T)^-1 (E M^-1 f + bias), eq (28) (sign corrected) / the lambda of eq (30).

    Args:
        M: (n, n) mass matrix, symmetric positive definite [kg m^2].
        E: (m, n) constraint Jacobian of eq (3b).
        f: (n,) -(Q + D (theta_dot - psi_dot) + K (theta - psi)) [N m].
        bias: (m,) E_dot theta_dot + G_dot.

    Returns:
        lambda (m,), the contact force with F^c = E^T lambda on the left of eq (1) [N].
    """
    return constrained_accelerations(M, E, f, bias)[1]
