#!/usr/bin/env python3
"""A plain PID on e = y - y_d, in the controller role of a run.

The discrete law, with its exact operation order (the Rust baseline
controller computes the same operations in the same order, so a lockstep
run gives the same trace byte for byte; docs/WIRE.md section 8):

    y_d,k = (((offset + amp_1*sin(freq_1*t_k + phase_1)) + amp_2*sin(...)) + ...)
            (the scenario's [reference] terms in file order; amp_j*1.0*sin,
            as ctrl-proc's reference, so y_d is its bits)
    e_k   = x1_k - y_d,k                      (y = x1)
    I_k   = I_{k-1} + e_k*dt                  (I_{-1} = 0: I_0 = e_0*dt)
    de_k  = (e_k - e_{k-1}) / dt              (e_{-1} = e_0: de_0 = 0)
    v_k   = -((kp*e_k + ki*I_k) + kd*de_k)

dt is the scenario's sim.dt, t_k the PlantSample's t. The scenario's v0 is
not added (it remains the actuator's v_{-1}). Diagnostics: yd = y_d,k and
z1 = e_k (the paper's z1 = x1 - y_d); z2.., theta, iota and vbar are not
given (NaN).

    python3 clients/python/examples/pid.py --kp 10 --kd 5 --mode lockstep --domain D ...
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from cosim_client import Controller, Output, run  # noqa: E402


class PID(Controller):
    """PID on e = x1 - y_d: v = -(kp e + ki I + kd de)."""

    @classmethod
    def add_arguments(cls, p):
        p.add_argument("--kp", type=float, default=10.0, help="proportional gain (10)")
        p.add_argument("--ki", type=float, default=0.0, help="integral gain (0)")
        p.add_argument("--kd", type=float, default=5.0, help="derivative gain (5)")

    def __init__(self, scenario, args):
        super().__init__(scenario, args)
        self.kp, self.ki, self.kd = args.kp, args.ki, args.kd
        self.dt = scenario.dt
        self.ref = scenario.reference
        self.e_prev = None  # e_{k-1}; None before step 0 (e_{-1} = e_0)
        self.integral = 0.0  # I_{k-1}

    def step(self, s):
        yd = self.ref.value(s.t)
        e = s.x[0] - yd
        e_prev = e if self.e_prev is None else self.e_prev
        self.integral = self.integral + e * self.dt
        de = (e - e_prev) / self.dt
        v = -((self.kp * e + self.ki * self.integral) + self.kd * de)
        self.e_prev = e
        return Output(v, yd=yd, z=(e,))


if __name__ == "__main__":
    sys.exit(run(PID))
