"""Command generators of section 3: command accelerations z (eqs 10, 20, 21) and command forces Gamma
(eqs 11, 22, 23), with the integration constants that keep z, z', Gamma, Gamma' continuous.

Both generators have the same structure. Integrating the command's second derivative twice over a segment
[t_a, t_b) of the desired trajectory gives (eqs 20, 22)

    u(t) = A + B (t - t_a) + F(t),

    motion (u = z):     F = y_d''  + C1 e' + C2 e + C3 I1 + C4 I2 + C5 I3,      e = y_d - y
    force  (u = Gamma): F = lam_d  + B1 I1 + B2 I2 + B3 I3,                      e = lam_d - lam

where I1, I2, I3 are the first, second and third running integrals of e from t_a (the paper's w-dot, w and
its integral; p likewise), and A, B are the constants z_a, z'_a (Gamma_a, Gamma'_a) of eqs (20)-(23)
collected. Differentiating twice returns eq (10) / (11), so inside a segment the error obeys eq (12) / (13).

Discretisation (eqs 21, 23): at sample k the measured y_k, y'_k (lambda_k) and the desired values at t_k
give u_{k+1}; the integrals advance by backward Euler with e_{k+1} ~ e_k:
    I1_{k+1} = I1_k + h e_k,  I2_{k+1} = I2_k + h I1_{k+1},  I3_{k+1} = I3_k + h I2_{k+1}.

Segment starts. Evaluated literally, eq (21) pairs values at t_k with
(t_{k+1} - t_a): z stays continuous at the first sample of a segment, but its first difference loses the rate
of the error terms, so z' jumps for one sample and the torque spikes (~1e3 N m at t = 0.05 s in the 3R
example). Here the constants are chosen from the discrete command itself: at the first sample k_a of a
segment,
    u_{k_a+1} = u_{k_a} + h u'_{k_a}            (continue the previous command's value and rate),
    B = u'_{k_a} - F'(t_{k_a}),   A = u_{k_a+1} - F_{k_a},   u_{k+1} = A + B (t_k - t_{k_a}) + F_k,
with u'_{k_a} = (u_{k_a} - u_{k_a-1}) / h and F' the analytic rate of F:
    motion: F' = y_d''' + C1 e'' + C2 e' + C3 e + C4 I1 + C5 I2,  e'' = y_d'' - z_{k_a} (the model's y'' = z)
    force:  F' = lam_d' + B1 e + B2 I1 + B3 I2.
Each channel restarts at its own profile's boundaries; gains are diagonal, so channels are independent.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

# Rows of the level vector L whose weighted sum, plus the feed-forward, is F:
#   0: e', 1: e, 2: I1, 3: I2, 4: I3.   Gains are stored in the same row order.
_N_LEVELS = 5


class CommandGenerator:
    """Vector of independent scalar command channels u = A + B tau + F (see module docstring).

    Args:
        gains: (5, c) weights of the levels [e', e, I1, I2, I3] for each of c channels
            (motion: rows C1..C5; force: rows 0, 0, B1, B2, B3).
        boundaries: per channel, the times [s] at which that channel's desired profile starts a segment.
        h_s: sample period [s].
    """

    def __init__(self, gains: np.ndarray, boundaries: Sequence[Sequence[float]], h_s: float) -> None:
        gains = np.asarray(gains, dtype=float)
        if gains.ndim != 2 or gains.shape[0] != _N_LEVELS:
            raise ValueError(f"gains must have shape (5, channels), got {gains.shape}")
        self.c = gains.shape[1]
        if len(boundaries) != self.c:
            raise ValueError(f"boundaries: need one list per channel ({self.c}), got {len(boundaries)}")
        self.h = float(h_s)
        self.gains = gains
        # eps: a boundary counts for the sample at or just after it (floating-point sample times)
        self._eps = 1e-9 * max(self.h, 1e-9)
        self._bounds = [np.array(sorted(b), dtype=float) for b in boundaries]
        self._next_bound = np.zeros(self.c, dtype=int)
        # state, allocated once
        self.A = np.zeros(self.c)
        self.B = np.zeros(self.c)
        self.t_a = np.zeros(self.c)
        self.I = np.zeros((3, self.c))  # I1, I2, I3
        self.u = np.zeros(self.c)  # u_{k}: the command answering the previous sample
        self.u_rate = np.zeros(self.c)  # (u_k - u_{k-1}) / h
        self._levels = np.zeros((_N_LEVELS, self.c))
        self._level_rates = np.zeros((_N_LEVELS, self.c))
        self._F = np.zeros(self.c)
        self._started = False
        self.restarted = np.zeros(self.c, dtype=bool)  # which channels restarted at the last step

    def reset(self, t_s: float, u0: np.ndarray, u0_rate: np.ndarray | None = None) -> None:
        """Start (or restart) all channels at time t_s from the command value u0 and rate u0_rate.

        For a start at rest u0 is the measured acceleration (0) or force, and the rate is 0; a bumpless
        restart uses the measured motion and force. The first `step` then restarts every channel.
        """
        self.u[:] = u0
        self.u_rate[:] = 0.0 if u0_rate is None else u0_rate
        self.I[:] = 0.0
        for i, b in enumerate(self._bounds):
            # boundaries at or before t_s are consumed by the first step's restart
            self._next_bound[i] = int(np.searchsorted(b, t_s + self._eps, side="right"))
        self._started = False

    def step(
        self,
        t_k: float,
        e: np.ndarray,
        e_dot: np.ndarray,
        e_ddot: np.ndarray,
        feedforward: np.ndarray,
        feedforward_rate: np.ndarray,
    ) -> np.ndarray:
        """Advance to sample k and return u_{k+1} (a view of internal state: copy to keep).

        Args:
            t_k: sample time [s].
            e, e_dot: error and its rate at t_k from measurements (force channels: e_dot unused, pass zeros).
            e_ddot: error acceleration estimate, used only at a segment start (force: zeros).
            feedforward, feedforward_rate: y_d'' and y_d''' (motion) or lam_d and lam_d' (force) at t_k.
        """
        h = self.h
        restart = self.restarted
        restart[:] = not self._started
        for i, b in enumerate(self._bounds):
            j = self._next_bound[i]
            while j < len(b) and b[j] <= t_k + self._eps:
                restart[i] = True
                j += 1
            self._next_bound[i] = j
        self._started = True

        I = self.I
        if restart.any():
            I[:, restart] = 0.0
        # backward-Euler integrals with e_{k+1} ~ e_k (eqs 21, 23)
        I[0] += h * e
        I[1] += h * I[0]
        I[2] += h * I[1]

        L = self._levels
        L[0] = e_dot
        L[1] = e
        L[2:] = I
        F = self._F
        np.einsum("lc,lc->c", self.gains, L, out=F)
        F += feedforward

        if restart.any():
            R = self._level_rates
            R[0] = e_ddot
            R[1] = e_dot
            R[2] = e
            R[3:] = 0.0  # I1, I2 at t_a: zero, the integrals restart there
            F_rate = np.einsum("lc,lc->c", self.gains, R) + feedforward_rate
            u_next = self.u + h * self.u_rate
            self.B[restart] = (self.u_rate - F_rate)[restart]
            self.A[restart] = (u_next - F)[restart]
            self.t_a[restart] = t_k

        u_new = self.A + self.B * (t_k - self.t_a) + F
        self.u_rate[:] = (u_new - self.u) / h
        self.u[:] = u_new
        return self.u


def motion_gains(C: np.ndarray) -> np.ndarray:
    """Levels matrix of the motion generator from C (5, n-m) rows C1..C5."""
    return np.asarray(C, dtype=float).copy()


def force_gains(B: np.ndarray) -> np.ndarray:
    """Levels matrix of the force generator from B (3, m) rows B1..B3: [0, 0, B1, B2, B3]."""
    B = np.asarray(B, dtype=float)
    out = np.zeros((_N_LEVELS, B.shape[1]))
    out[2:] = B
    return out
