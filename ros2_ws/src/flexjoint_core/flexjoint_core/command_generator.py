"""Command generators of section 3: command accelerations z (eqs 10, 20, 21) and command forces Gamma
(eqs 11, 22, 23), with integration constants that keep z, z', Gamma, Gamma' continuous.

Both generators have one structure. Integrating the command's second derivative, eq (10) or (11), twice gives

    u(t) = A + B (t - t_0) + F(t),

    motion (u = z):     F = y_d''  + C1 e' + C2 e + C3 I1 + C4 I2 + C5 I3,      e = y_d - y
    force  (u = Gamma): F = lam_d  + B1 I1 + B2 I2 + B3 I3,                      e = lam_d - lam

where I1, I2, I3 are the first, second and third running integrals of e (the paper's w-dot, w and its
integral; p likewise) and A, B are integration constants (the paper's z_a, z'_a, Gamma_a, Gamma'_a collected).
Differentiating twice returns eq (10) / (11), so between discontinuities of the desired trajectory the error
obeys eq (12) / (13).

Discretisation, eqs (21), (23): at sample k the measured y_k, y'_k (lambda_k) and the desired values at t_k
give u_{k+1}; the integrals advance by the backward-Euler cascade with e_{k+1} ~ e_k:
    I1_{k+1} = I1_k + h e_k,  I2_{k+1} = I2_k + h I1_{k+1},  I3_{k+1} = I3_k + h I2_{k+1}.

Discontinuities of the desired trajectory. A jump of y_d, y_d', y_d'' or y_d''' (lam_d, lam_d') at a segment
boundary t_b would make F, hence u or u', jump: an infinite torque. The constants absorb it: at the first
sample k_b at or after t_b, with Delta = (new segment) - (old segment's formula), both evaluated at t_{k_b},

    Delta F  = Delta y_d'' + C1 Delta y_d' + C2 Delta y_d + (C3 h + C4 h^2 + C5 h^3) Delta y_d
    Delta F' = Delta y_d''' + C1 Delta y_d'' + C2 Delta y_d' + [rate of the integral terms' Delta]
    A <- A - Delta F + Delta F' (t_{k_b} - t_0),    B <- B - Delta F'

so u_{k_b+1} is exactly what the old segment would have commanded, and its rate continues. Only desired
quantities enter the Delta's: measurements and model errors cancel, so continuity does not depend on
estimating the robot's acceleration. The start (or a bumpless restart) is treated as a jump from a desired
motion equal to the measured one (e = e' = 0, y_d'' = y'' = u_0) to the given trajectory.

Difference from the paper's eqs (20)-(23), which restart the running integrals at every t_a: here they run on
from t_0. Continuity of z, z', Gamma, Gamma' (the purpose of the paper's constants) is the same, eq (10)'s
integral term C5 int(y_d - y) dt is the integral from the start as (10) is written, and the integral
action keeps its state: a restart at t_a would step z'' by -C5 I1(t_a) (with the initial 44 mm error,
about 5e5 m/s^4 at t = 0.05 s), i.e. a torque step at every boundary.

"Rate of the integral terms' Delta" is the increment the discrete cascade makes over the next sample divided
by h, not the continuous C3 Delta e: the cascade starts up with I2 growing as h^2 (1, 3, 6, ...) Delta e
rather than tau^2 Delta e / 2, and with C4 = alpha^4 = 6.25e6 that start-up alone changes the rate of z by
~2 C4 h Delta e per sample. (Evaluated literally, eq (21) loses such rates at the first sample of a segment,
and the torque spikes for one sample.)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .trajectory import TIME_TOLERANCE_S, Profile

# Rows of the level vector whose gain-weighted sum, plus the feed-forward, is F:
#   0: e', 1: e, 2: I1, 3: I2, 4: I3.   Gains are stored in the same row order.
_N_LEVELS = 5


class CommandGenerator:
    """Vector of independent scalar command channels u = A + B (t - t_0) + F (see the module docstring).

    Args:
        gains: (5, c) weights of the levels [e', e, I1, I2, I3] for each of c channels
            (motion: rows C1..C5; force: rows 0, 0, B1, B2, B3).
        profiles: the c desired profiles (y_d,i or lam_d,j).
        feedforward_order: which derivative of the desired profile is the feed-forward of F
            (2 for motion, y_d''; 0 for force, lam_d); desired derivatives up to 3 are passed to `step`.
        h_s: sample period [s].
    """

    def __init__(
        self, gains: np.ndarray, profiles: Sequence[Profile], feedforward_order: int, h_s: float
    ) -> None:
        gains = np.asarray(gains, dtype=float)
        if gains.ndim != 2 or gains.shape[0] != _N_LEVELS:
            raise ValueError(f"gains must have shape (5, channels), got {gains.shape}")
        self.c = gains.shape[1]
        if len(profiles) != self.c:
            raise ValueError(f"profiles: need one per channel ({self.c}), got {len(profiles)}")
        self.h = float(h_s)
        self.profiles = tuple(profiles)
        self._ff = int(feedforward_order)
        self._bounds = [np.array(sorted(p.boundaries), dtype=float) for p in self.profiles]
        self._next_bound = np.zeros(self.c, dtype=int)
        # state: plain floats per channel (c is 1-3 here, where numpy's per-call cost would dominate)
        self._g = [tuple(float(x) for x in gains[:, i]) for i in range(self.c)]
        self.A = [0.0] * self.c
        self.B = [0.0] * self.c
        self.I = [[0.0, 0.0, 0.0] for _ in range(self.c)]  # I1, I2, I3 per channel
        self._u = [0.0] * self.c
        self._u_rate = [0.0] * self.c
        self.u = np.zeros(self.c)  # u_k as an array (the command answering the previous sample)
        self.t0 = 0.0
        self.t_prev = 0.0
        self._started = False
        self._next_time = 0.0

    def reset(self, t_s: float, u0: np.ndarray, u0_rate: np.ndarray | None = None) -> None:
        """Start (or restart) all channels at t_s from the command value u0 and rate u0_rate.

        For a start at rest u0 is the measured acceleration (0) or the measured force, and the rate 0; the
        first `step` then absorbs the jump from "desired = measured" to the trajectory.
        """
        self._u = [float(v) for v in np.broadcast_to(np.asarray(u0, dtype=float), (self.c,))]
        rate = np.zeros(self.c) if u0_rate is None else np.broadcast_to(np.asarray(u0_rate, float), (self.c,))
        self._u_rate = [float(v) for v in rate]
        self.u[:] = self._u
        self.I = [[0.0, 0.0, 0.0] for _ in range(self.c)]
        self.A = [0.0] * self.c
        self.B = [0.0] * self.c
        self.t0 = self.t_prev = float(t_s)
        for i, b in enumerate(self._bounds):
            # boundaries at or before t_s are part of the start
            self._next_bound[i] = int(np.searchsorted(b, t_s + TIME_TOLERANCE_S, side="right"))
        self._update_next_time()
        self._started = False

    def _update_next_time(self) -> None:
        """The earliest boundary still ahead on any channel (inf: none), so most steps skip the search."""
        ahead = [float(b[j]) for b, j in zip(self._bounds, self._next_bound, strict=True) if j < len(b)]
        self._next_time = min(ahead, default=float("inf"))

    def _jump(self, i: int, d_new: np.ndarray, d_old: np.ndarray) -> tuple[float, float]:
        """(Delta F, Delta F') of channel i for desired derivatives d_new instead of d_old at this sample.

        d_*: [v, v', v'', v(3)] of the desired at t_k (new segment, and the old segment's formula).
        """
        h, g, ff = self.h, self._g[i], self._ff
        dd = (np.asarray(d_new, dtype=float) - d_old).tolist()
        de, de_dot, de_ddot = dd[0], dd[1], dd[2]
        # the part of this step's integral update that used the new e (backward-Euler cascade)
        dI1 = h * de
        dI2 = h * dI1
        dI3 = h * dI2
        dF = dd[ff] + g[0] * de_dot + g[1] * de + g[2] * dI1 + g[3] * dI2 + g[4] * dI3
        # the increment the cascade makes over the next sample, with Delta e moving at Delta e'
        nI1 = dI1 + h * (de + h * de_dot)
        nI2 = dI2 + h * nI1
        nI3 = dI3 + h * nI2
        dF_rate = (
            dd[ff + 1]
            + g[0] * de_ddot
            + g[1] * (de_dot + 0.5 * h * de_ddot)
            + (g[2] * (nI1 - dI1) + g[3] * (nI2 - dI2) + g[4] * (nI3 - dI3)) / h
        )
        return dF, dF_rate

    def step(
        self,
        t_k: float,
        desired: np.ndarray,
        e: np.ndarray,
        e_dot: np.ndarray,
        measured_ddot: np.ndarray | None = None,
    ) -> np.ndarray:
        """Advance to sample k and return u_{k+1} (a view of internal state: copy to keep).

        Args:
            t_k: sample time [s].
            desired: (>= 4, c) desired derivatives at t_k, rows v, v', v'', v(3).
            e, e_dot: error and its rate at t_k (e_dot is a level of F only where gains[0] is nonzero).
            measured_ddot: measured second derivative of the controlled quantity (motion: y dot-dot), used
                only at the first step (the jump from "desired = measured"); default: u_0 (the model's value).
        """
        h, c, ff = self.h, self.c, self._ff
        if not self._started or t_k + TIME_TOLERANCE_S >= self._next_time:
            self._absorb_jumps(t_k, desired, e, e_dot, measured_ddot)
        e_l, ed_l, ff_l = e.tolist(), e_dot.tolist(), desired[ff].tolist()
        tau = t_k - self.t0
        u, u_rate, out = self._u, self._u_rate, self.u
        for i in range(c):
            ei = e_l[i]
            Ii = self.I[i]
            Ii[0] += h * ei  # backward-Euler cascade, eqs (21), (23)
            Ii[1] += h * Ii[0]
            Ii[2] += h * Ii[1]
            g0, g1, g2, g3, g4 = self._g[i]
            F = ff_l[i] + g0 * ed_l[i] + g1 * ei + g2 * Ii[0] + g3 * Ii[1] + g4 * Ii[2]
            u_new = self.A[i] + self.B[i] * tau + F
            u_rate[i] = (u_new - u[i]) / h
            u[i] = u_new
            out[i] = u_new
        self.t_prev = t_k
        return out

    def _F(self, i: int, e: float, e_dot: float, ff_value: float) -> float:
        """F of channel i at this sample, with the integrals after this sample's update (values only)."""
        h = self.h
        I1 = self.I[i][0] + h * e
        I2 = self.I[i][1] + h * I1
        I3 = self.I[i][2] + h * I2
        g0, g1, g2, g3, g4 = self._g[i]
        return ff_value + g0 * e_dot + g1 * e + g2 * I1 + g3 * I2 + g4 * I3

    def _absorb_jumps(self, t_k, desired, e, e_dot, measured_ddot) -> None:
        """Adjust A, B for the start, or for the channels whose desired profile starts a segment at t_k."""
        h, ff = self.h, self._ff
        if not self._started:
            # from "desired = measured" (e = e' = 0, feed-forward = u_0 and its rate u_0') to the trajectory:
            # u_1 = u_0 + h u_0' exactly, and the rate continues
            self._started = True
            for i in range(self.c):
                d_new = desired[:4, i]
                d_old = d_new.copy()
                d_old[0] -= e[i]
                d_old[1] -= e_dot[i]
                if ff == 2:
                    d_old[2] = self._u[i] if measured_ddot is None else measured_ddot[i]
                    d_old[3] = self._u_rate[i]
                _, dF_rate = self._jump(i, d_new, d_old)
                F = self._F(i, float(e[i]), float(e_dot[i]), float(desired[ff, i]))
                # with tau = t_k - t0 = 0 here: u_1 = A + F
                self.A[i] = self._u[i] + h * self._u_rate[i] - F
                self.B[i] = -dF_rate
            return
        tol = t_k + TIME_TOLERANCE_S
        for i, b in enumerate(self._bounds):
            j = self._next_bound[i]
            if j < len(b) and b[j] <= tol:
                while j < len(b) and b[j] <= tol:
                    j += 1
                self._next_bound[i] = j
                p = self.profiles[i]
                d_old = p.evaluate_piece(p.segment_index(self.t_prev), t_k, 3)
                dF, dF_rate = self._jump(i, desired[:4, i], d_old)
                self.A[i] += -dF + dF_rate * (t_k - self.t0)
                self.B[i] -= dF_rate
        self._update_next_time()


def motion_gains(C: np.ndarray) -> np.ndarray:
    """Levels matrix of the motion generator from C (5, n-m) rows C1..C5."""
    return np.asarray(C, dtype=float).copy()


def force_gains(B: np.ndarray) -> np.ndarray:
    """Levels matrix of the force generator from B (3, m) rows B1..B3: [0, 0, B1, B2, B3]."""
    B = np.asarray(B, dtype=float)
    out = np.zeros((_N_LEVELS, B.shape[1]))
    out[2:] = B
    return out
