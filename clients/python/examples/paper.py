#!/usr/bin/env python3
"""The paper's adaptive fuzzy backstepping controller with a Nussbaum gain
(Wan & Li 2024; docs/MODEL.md section 7), ported from ctrl-proc
(ctrl-proc/src/{lib.rs,fuzzy.rs,reference.rs}) with the same operations in
the same order and the same libm functions, so that a lockstep run gives
ctrl-proc's trace byte for byte.

Why the bits agree: Python floats are IEEE-754 binary64 with round-to-
nearest; CPython neither fuses multiply-adds nor reassociates; every
expression below is written in the order of the Rust source (left to
right, the same parenthesisation); and ``exp`` and ``cos`` (and the
reference's ``sin``/``cos``) are ``cosim_client.libm``, a port of the
``libm`` crate's functions that the Rust models call, with the same
operations in the same order. Like Rust's, they never raise: ``cos`` of an
infinite argument is NaN (so a diverging run diverges as in Rust), and
``exp`` overflows to infinity (it is only called on arguments <= 0 here).

    python3 clients/python/examples/paper.py --mode lockstep --domain D --scenario example2 ...
"""

import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from cosim_client import Controller, Output, libm, run  # noqa: E402

NAN = float("nan")
INF = float("inf")


def nussbaum(iota):
    """N(iota) = iota^2 cos(iota), as (iota*iota)*cos(iota)."""
    return iota * iota * libm.cos(iota)


class FuzzyBasis:
    """exp(-(s - c_l)^2 / w) on every input, normalised in the log domain
    (ctrl-proc/src/fuzzy.rs)."""

    def __init__(self, centres, width):
        self.centres = [float(c) for c in centres]
        self.inv_width = 1.0 / float(width)

    def s_value(self, x):
        """S = sum_l xi_l^2 as (sum_l e_l^2) / (sum_l e_l)^2."""
        e, total = self.weights(x)
        sq = 0.0
        for v in e:
            sq += v * v
        return sq / (total * total)

    def weights(self, x):
        """e_l = exp(L_l - max L), L_l = -(sum_j (x_j - c_l)^2) * (1/w); sum."""
        ls = []
        mx = -INF
        for cl in self.centres:
            acc = 0.0
            for xj in x:
                d = xj - cl
                acc += d * d
            v = -acc * self.inv_width
            ls.append(v)
            if v > mx:
                mx = v
        if not math.isfinite(mx):
            if any(math.isnan(v) for v in x):
                return [NAN] * len(ls), NAN
            return [1.0] * len(ls), float(len(ls))
        total = 0.0
        e = []
        for v in ls:
            w = libm.exp(v - mx)
            e.append(w)
            total += w
        return e, total


class Paper(Controller):
    """The paper's controller (ctrl-proc), ported to Python."""

    def __init__(self, scenario, args):
        super().__init__(scenario, args)
        c = scenario.controller
        n = scenario.order
        self.n = n
        f = lambda v: [float(a) for a in v]  # noqa: E731
        self.k = f(c["k"])
        self.two_a2 = [2.0 * a * a for a in f(c["a"])]
        self.lam = f(c["lambda"])
        self.gamma_i = f(c["gamma_i"])
        x0n = f(c["x0_next"])
        self.x0_next = x0n + [0.0] * (n - len(x0n))
        self.gamma = float(c["gamma"])
        self.v0 = float(c["v0"])
        self.substeps = int(c["substeps"])
        self.h = scenario.dt / float(self.substeps)
        self.theta = f(c["theta0"])
        self.iota = float(c["iota0"])
        self.basis = FuzzyBasis(c["centres"], c["width"])
        self.ref = scenario.reference

    def step(self, smp):
        n = self.n
        xs = smp.x
        yd = self.ref.derivatives(smp.t, n + 1)
        theta_k = list(self.theta)
        iota_k = self.iota
        z = [0.0] * n
        s = [0.0] * n
        alpha = yd[0]  # alpha_0 = y_d, so that z_1 = x_1 - y_d
        vbar = 0.0
        for i in range(n):
            zi = xs[i] - alpha
            z[i] = zi
            # X_i = [x_1..x_i, theta_1..theta_{i-1}, y_d..y_d^(i)]
            si = self.basis.s_value(list(xs[: i + 1]) + theta_k[:i] + yd[: i + 2])
            s[i] = si
            z3 = zi * zi * zi
            fz = theta_k[i] * z3 * si / self.two_a2[i]
            if i + 1 < n:
                alpha = -self.k[i] * zi - fz + self.x0_next[i]
            else:
                vbar = -self.k[i] * zi - fz
        v = nussbaum(iota_k) * vbar + self.v0
        drive = [0.0] * n
        for i in range(n):
            z3 = z[i] * z[i] * z[i]
            drive[i] = self.lam[i] * (z3 * z3) * s[i] / self.two_a2[i]
        last = n - 1
        zn = z[last]
        zn3 = zn * zn * zn
        h = self.h
        theta = list(theta_k)
        iota = iota_k
        for _ in range(self.substeps):
            fz = theta[last] * zn3 * s[last] / self.two_a2[last]
            vb = -self.k[last] * zn - fz
            iota += h * (self.gamma * vb * zn3)
            for i in range(n):
                theta[i] += h * (-self.gamma_i[i] * theta[i] + drive[i])
        self.theta = theta
        self.iota = iota
        return Output(v, yd=yd[0], z=z, theta=theta_k, iota=iota_k, vbar=vbar)


if __name__ == "__main__":
    sys.exit(run(Paper))
