//! The PID baseline (`[controller] kind = "pid"`) as a pure model: the law
//! of docs/WIRE.md §8, operation for operation, so that a client that
//! computes the same (clients/python/examples/pid.py) gives the same bits.
//!
//! ```text
//! y_d,k = ctrl-proc's reference at t_k       (Reference::value)
//! e_k   = x1_k − y_d,k
//! I_k   = I_{k−1} + e_k·dt                   I_{−1} = 0
//! de_k  = (e_k − e_{k−1}) / dt               e_{−1} = e_0, so de_0 = 0
//! v_k   = −((kp·e_k + ki·I_k) + kd·de_k)
//! ```
//!
//! The record: y_d, z1 = e_k; z2.., θ̂, ι and v̄ are NaN (the PID has none).

use crate::{ControlOut, Reference};
use shared_types::scenario::PidSpec;
use shared_types::MAX_ORDER;

/// The PID: gains, the sample period and y_d, and the state (I, e_{k−1}).
#[derive(Debug, Clone)]
pub struct Pid {
    /// kp, ki, kd (and the actuator's v₀, unused here).
    gains: PidSpec,
    /// dt > 0: the sample period [s].
    dt: f64,
    /// y_d.
    reference: Reference,
    /// I_{k−1} (0 before the first step).
    integral: f64,
    /// e_{k−1}; `None` before the first step.
    e_prev: Option<f64>,
}

impl Pid {
    /// The PID with I = 0 and no previous error.
    pub(crate) fn new(gains: PidSpec, dt: f64, reference: Reference) -> Self {
        Pid {
            gains,
            dt,
            reference,
            integral: 0.0,
            e_prev: None,
        }
    }

    /// The gains.
    pub fn gains(&self) -> &PidSpec {
        &self.gains
    }

    /// I_{k−1}: the integral the next step adds to.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Back to I = 0 and no previous error.
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.e_prev = None;
    }

    /// One sample: v_k from x1_k at t_k (`x[0]`; an empty `x` reads as
    /// NaN, which propagates to v), then I and e_{k−1} advance.
    pub(crate) fn step(&mut self, t: f64, x: &[f64]) -> ControlOut {
        let g = &self.gains;
        let yd = self.reference.value(t);
        let e = x.first().copied().unwrap_or(f64::NAN) - yd;
        let e_prev = self.e_prev.unwrap_or(e);
        self.integral += e * self.dt;
        let de = (e - e_prev) / self.dt;
        let v = -((g.kp * e + g.ki * self.integral) + g.kd * de);
        self.e_prev = Some(e);
        let mut z = [f64::NAN; MAX_ORDER];
        z[0] = e;
        ControlOut {
            yd,
            z,
            theta: [f64::NAN; MAX_ORDER],
            iota: f64::NAN,
            vbar: f64::NAN,
            v,
        }
    }
}
