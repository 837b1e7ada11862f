"""A law of your own: local torque minimization by its textbook formula.

    redundancy compare --law-file examples/my_law.py --laws my_torque_min,torque_min

Hollerbach & Suh (1987), Ma's eq. (5) with psi = 0: among the torques that
realize the task acceleration xdd, the least ||tau||,
``tau = Jt^T (Jt Jt^T)^-1 (xdd - Jd qd + Jt b)`` with ``Jt = J H^-1``.
"""

import numpy as np

import redundancy


class MyTorqueMin(redundancy.Law):
    name = "my_torque_min"
    summary = "least ||tau||, written from the terms"

    def torque(self, terms, xdd):
        Jt = terms.J @ np.linalg.inv(terms.H)  # inertia-weighted Jacobian, eq. (4)
        rhs = xdd - terms.Jd @ terms.qd + Jt @ terms.b  # [m/s^2]
        return Jt.T @ np.linalg.solve(Jt @ Jt.T, rhs)  # [N m]
