"""Laws written in Python for the tests and the benchmark."""

import math

import slidewire


class PdGravity:
    """PD + gravity compensation on the nominal model: examples/pd-gravity's law, in Python
    (same gains, same G0 of eq. 83), so a run of each can be compared."""

    name = "py-pd-gravity"
    signal_names = ["gravity_1", "gravity_2"]

    def __init__(self, kp=(600.0, 600.0), kd=(150.0, 150.0)):
        n = slidewire.scenario()["nominal"]
        self.kp, self.kd = kp, kd
        g = n["g_m_s2"]
        self.a = (n["m1_kg"] + n["m2_kg"]) * g * n["l1_m"]
        self.b = n["m2_kg"] * g * n["l2_m"]

    def step(self, t, q, qdot, q_d, qd_dot, qd_ddot):
        c12 = self.b * math.cos(q[0] + q[1])
        g1, g2 = self.a * math.cos(q[0]) + c12, c12
        tau = (
            g1 - self.kp[0] * (q[0] - q_d[0]) - self.kd[0] * (qdot[0] - qd_dot[0]),
            g2 - self.kp[1] * (q[1] - q_d[1]) - self.kd[1] * (qdot[1] - qd_dot[1]),
        )
        return tau, [g1, g2]


class Counting:
    """Zero torque; counts its calls and resets, and remembers every t it saw."""

    def __init__(self):
        self.resets = 0
        self.times = []

    def reset(self):
        self.resets += 1
        self.times = []

    def step(self, t, q, qdot, q_d, qd_dot, qd_ddot):
        self.times.append(t)
        return (0.0, 0.0)
