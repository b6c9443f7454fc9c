"""Hand-written oracles for the four-bar arm of thesis §3.4.1: the regressor of eq. 3-21 and the
§3.4.4 sinusoids of eq. 3-23, written out independently of the symbolic pipeline."""
import math

import numpy as np


def Y_hand(q, qd, qdd):
    """Eq. 3-21 with q̇_r = q̇_d, q̈_r = q̈_d (Lemma 4.1's Y_d), columns a1..a4."""
    c21, s21 = math.cos(q[1] - q[0]), math.sin(q[1] - q[0])
    return np.array([[qdd[0], 0.0, c21 * qdd[1] - s21 * qd[1] ** 2, s21 * qdd[1] + c21 * qd[1] ** 2],
                     [0.0, qdd[1], c21 * qdd[0] + s21 * qd[0] ** 2, s21 * qdd[0] - c21 * qd[0] ** 2]])


def sinusoid_hand(t):
    """Eq. 3-23: q1 = π/4 + 2(1 − cos 3t), q2 = π/6 + (1 − cos 5t)."""
    return (np.array([math.pi / 4 + 2 * (1 - math.cos(3 * t)), math.pi / 6 + 1 - math.cos(5 * t)]),
            np.array([6 * math.sin(3 * t), 5 * math.sin(5 * t)]),
            np.array([18 * math.cos(3 * t), 25 * math.cos(5 * t)]))
