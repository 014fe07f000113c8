//! Adaptive fuzzy backstepping controller with a Nussbaum gain (docs/MODEL.md §7) as a
//! pure model, and the PID baseline beside it ([`pid`]); [`Model`] is the
//! one a scenario's `[controller] kind` chooses.
//!
//! For i = 1..n, with the state (θ̂_k, ι_k) at sample k:
//!
//! ```text
//! z_1 = x_1 − y_d,            z_i = x_i − α_{i−1}
//! S_i = Y_i(X_i)ᵀ Y_i(X_i),   X_i = [x_1..x_i, θ̂_1..θ̂_{i−1}, y_d, y_d', .., y_d^(i)]
//! α_i = −k_i z_i − θ̂_i z_i³ S_i / (2 a_i²) + x⁰_{i+1}        (i < n)
//! v̄   = −k_n z_n − θ̂_n z_n³ S_n / (2 a_n²)
//! v   = N(ι) v̄ + v₀,          N(ι) = ι² cos ι
//! dθ̂_i/dt = −γ_i θ̂_i + λ_i z_i⁶ S_i / (2 a_i²)
//! dι/dt   = γ v̄ z_n³
//! ```
//!
//! [`Controller::step`] computes z, S, α, v̄ and v_k, records them, then
//! advances θ̂ and ι to k+1 by explicit Euler in `substeps` sub-steps of
//! h = dt/substeps with z and S frozen (v̄ recomputed from the current θ̂_n in
//! each sub-step).
//!
//! Reproducibility: the arithmetic is written in one fixed order (documented
//! at each formula), without FMA intrinsics or fast-math, and `step` does not
//! allocate: the same inputs give the same bits in every process running
//! this code, on every host (sin, cos and exp are the pure-Rust `libm`
//! crate's, not the platform's C library: docs/MODEL.md, "The math library").

use shared_types::scenario::{ControllerModel, ControllerSpec};
use shared_types::{Valid, MAX_ORDER};

mod fuzzy;
#[cfg(feature = "process")]
pub mod node;
pub mod pid;
mod reference;
mod stage;

pub use fuzzy::FuzzyBasis;
pub use pid::Pid;
pub use reference::Reference;
pub use shared_types::scenario::SineTerm;
pub use shared_types::scenario::MAX_RULES;
pub use stage::CtrlStage;

/// Largest fuzzy input dimension: X_n ∈ R^{3n}.
pub(crate) const MAX_INPUTS: usize = 3 * MAX_ORDER;

/// The Nussbaum function N(ι) = ι² cos ι (computed as (ι·ι)·cos ι, cos by
/// the `libm` crate).
pub fn nussbaum(iota: f64) -> f64 {
    iota * iota * libm::cos(iota)
}

/// Output of one controller sample (all values at step k): the row the
/// record keeps of it.
pub use shared_types::record::ControlRecord as ControlOut;

/// Everything the controller needs (symbols of docs/MODEL.md §7): the
/// scenario's `[controller]` gains (ranges as documented on
/// [`ControllerSpec`]; order n = `gains.k.len()`, every per-step vector
/// has n entries), the sample period and y_d.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerParams {
    /// k, a, λ, γ_i, γ, θ̂(0), ι(0), x⁰, v₀, the fuzzy centres and width,
    /// the sub-steps of the adaptation laws.
    pub gains: ControllerSpec,
    /// dt > 0: the sample period [s].
    pub dt: f64,
    /// y_d(t) and its derivatives.
    pub reference: Reference,
}

impl ControllerParams {
    /// From a validated scenario: `[controller]`, `[reference]` and
    /// dt = `sim.dt`; `None` if its controller is not the fuzzy
    /// backstepping one.
    pub fn from_scenario(s: &Valid) -> Option<Self> {
        Some(ControllerParams {
            gains: s.controller.fuzzy()?.clone(),
            dt: s.sim.dt,
            reference: Reference::from_spec(&s.reference),
        })
    }

    /// The order n = `gains.k.len()`.
    pub fn order(&self) -> usize {
        self.gains.k.len()
    }
}

/// The controller: fixed-size state, no allocation per sample.
#[derive(Debug, Clone)]
pub struct Controller {
    /// n: plant order.
    n: usize,
    /// k_i.
    k: [f64; MAX_ORDER],
    /// 2 a_i² (computed as 2.0 * a * a).
    two_a2: [f64; MAX_ORDER],
    /// λ_i.
    lambda: [f64; MAX_ORDER],
    /// γ_i.
    gamma_i: [f64; MAX_ORDER],
    /// x⁰_{i+1}, i = 1..n−1 (index i−1), zero beyond.
    x0_next: [f64; MAX_ORDER],
    /// γ.
    gamma: f64,
    /// v₀.
    v0: f64,
    /// h = dt / substeps.
    h: f64,
    /// Sub-steps per sample.
    substeps: u32,
    /// θ̂_{i,k}.
    theta: [f64; MAX_ORDER],
    /// ι_k.
    iota: f64,
    /// The fuzzy basis.
    basis: FuzzyBasis,
    /// y_d.
    reference: Reference,
    /// The parameters as given (for `reset` and inspection).
    params: ControllerParams,
}

fn to_array(v: &[f64]) -> [f64; MAX_ORDER] {
    let mut a = [0.0; MAX_ORDER];
    a[..v.len()].copy_from_slice(v);
    a
}

impl Controller {
    /// The controller with θ̂ = θ̂(0), ι = ι(0).
    ///
    /// `p` is not checked here: the ranges are those of each field's doc,
    /// which the scenario validator enforces (build from a
    /// [`Valid`] scenario with [`Controller::from_scenario`]). Vectors longer
    /// than [`MAX_ORDER`], or more than [`MAX_RULES`] centres, panic.
    pub fn new(p: ControllerParams) -> Self {
        let n = p.order();
        let g = &p.gains;
        let basis = FuzzyBasis::new(&g.centres, g.width);
        let mut two_a2 = [0.0; MAX_ORDER];
        for (t, a) in two_a2.iter_mut().zip(&g.a) {
            *t = 2.0 * a * a;
        }
        Controller {
            n,
            k: to_array(&g.k),
            two_a2,
            lambda: to_array(&g.lambda),
            gamma_i: to_array(&g.gamma_i),
            x0_next: to_array(&g.x0_next),
            gamma: g.gamma,
            v0: g.v0,
            h: p.dt / f64::from(g.substeps),
            substeps: g.substeps,
            theta: to_array(&g.theta0),
            iota: g.iota0,
            basis,
            reference: p.reference.clone(),
            params: p,
        }
    }

    /// The controller of a validated scenario; `None` if the scenario
    /// chooses another kind ([`Model::from_scenario`] builds any).
    pub fn from_scenario(s: &Valid) -> Option<Self> {
        ControllerParams::from_scenario(s).map(Self::new)
    }

    /// n: the plant order.
    pub fn order(&self) -> usize {
        self.n
    }

    /// θ̂_k, i = 1..n (the estimates the next `step` will use).
    pub fn theta(&self) -> &[f64] {
        &self.theta[..self.n]
    }

    /// ι_k (the argument the next `step` will use).
    pub fn iota(&self) -> f64 {
        self.iota
    }

    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The fuzzy basis.
    pub fn basis(&self) -> &FuzzyBasis {
        &self.basis
    }

    /// The reference y_d.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Back to θ̂ = θ̂(0), ι = ι(0).
    pub fn reset(&mut self) {
        self.theta = to_array(&self.params.gains.theta0);
        self.iota = self.params.gains.iota0;
    }

    /// One sample: from x_k at t_k compute v_k (and the record), then update
    /// θ̂ and ι to step k+1 (docs/MODEL.md §7.5 per-sample order).
    ///
    /// `t`: t_k [s]; `x`: the measured state x_k, at least n entries (extra
    /// entries are ignored; a missing entry reads as NaN, which propagates
    /// to v).
    pub fn step(&mut self, t: f64, x: &[f64]) -> ControlOut {
        let n = self.n;
        let mut xs = [f64::NAN; MAX_ORDER];
        for (d, s) in xs[..n].iter_mut().zip(x) {
            *d = *s;
        }
        // y_d^(j), j = 0..=n
        let mut yd = [0.0; MAX_ORDER + 1];
        self.reference.derivatives(t, &mut yd[..=n]);

        let theta_k = self.theta;
        let iota_k = self.iota;
        let mut z = [0.0; MAX_ORDER];
        let mut s = [0.0; MAX_ORDER];
        let mut input = [0.0; MAX_INPUTS];
        // α_0 = y_d, so that z_1 = x_1 − y_d
        let mut alpha = yd[0];
        let mut vbar = 0.0;
        for i in 0..n {
            // z_i = x_i − α_{i−1}
            let zi = xs[i] - alpha;
            z[i] = zi;
            // X_i = [x_1..x_i, θ̂_1..θ̂_{i−1}, y_d..y_d^(i)], length 3i
            let m = 3 * (i + 1);
            input[..=i].copy_from_slice(&xs[..=i]);
            input[i + 1..2 * i + 1].copy_from_slice(&theta_k[..i]);
            input[2 * i + 1..m].copy_from_slice(&yd[..=i + 1]);
            let si = self.basis.s_value(&input[..m]);
            s[i] = si;
            // fuzzy term θ̂_i z_i³ S_i / (2 a_i²) as ((θ̂_i·z³)·S_i)/(2a_i²)
            let z3 = zi * zi * zi;
            let fz = theta_k[i] * z3 * si / self.two_a2[i];
            if i + 1 < n {
                // α_i = (−k_i z_i) − fuzzy + x⁰_{i+1}
                alpha = -self.k[i] * zi - fz + self.x0_next[i];
            } else {
                // v̄ = (−k_n z_n) − fuzzy
                vbar = -self.k[i] * zi - fz;
            }
        }
        let v = nussbaum(iota_k) * vbar + self.v0;

        // adaptation drives with z and S frozen: λ_i z_i⁶ S_i / (2 a_i²)
        // as ((λ_i·z⁶)·S_i)/(2a_i²), z⁶ = z³·z³
        let mut drive = [0.0; MAX_ORDER];
        for i in 0..n {
            let z3 = z[i] * z[i] * z[i];
            drive[i] = self.lambda[i] * (z3 * z3) * s[i] / self.two_a2[i];
        }
        let last = n - 1;
        let zn = z[last];
        let zn3 = zn * zn * zn;
        let h = self.h;
        let mut theta = theta_k;
        let mut iota = iota_k;
        for _ in 0..self.substeps {
            // v̄ from the current θ̂_n (equals vbar in the first sub-step)
            let fz = theta[last] * zn3 * s[last] / self.two_a2[last];
            let vb = -self.k[last] * zn - fz;
            // ι ← ι + h·((γ·v̄)·z_n³)
            iota += h * (self.gamma * vb * zn3);
            // θ̂_i ← θ̂_i + h·((−γ_i θ̂_i) + drive_i)
            for i in 0..n {
                theta[i] += h * (-self.gamma_i[i] * theta[i] + drive[i]);
            }
        }
        self.theta = theta;
        self.iota = iota;

        ControlOut {
            yd: yd[0],
            z,
            theta: theta_k,
            iota: iota_k,
            vbar,
            v,
        }
    }
}

/// The controller a scenario chooses (`[controller] kind`): one of the
/// models, stepped alike.
// One per stage, built once: boxing the large variant would only add an
// indirection to every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Model {
    /// `fuzzy-backstepping` (the default): the paper's controller.
    FuzzyBackstepping(Controller),
    /// `pid`: the baseline of docs/WIRE.md §8.
    Pid(Pid),
}

impl Model {
    /// The controller of a validated scenario.
    pub fn from_scenario(s: &Valid) -> Self {
        match &s.controller {
            ControllerModel::FuzzyBackstepping(g) => {
                Model::FuzzyBackstepping(Controller::new(ControllerParams {
                    gains: g.clone(),
                    dt: s.sim.dt,
                    reference: Reference::from_spec(&s.reference),
                }))
            }
            ControllerModel::Pid(g) => Model::Pid(Pid::new(
                g.clone(),
                s.sim.dt,
                Reference::from_spec(&s.reference),
            )),
        }
    }

    /// One sample: v_k and the record from x_k at t_k, then the model's
    /// state advances to k+1 ([`Controller::step`], `Pid::step`).
    #[inline]
    pub fn step(&mut self, t: f64, x: &[f64]) -> ControlOut {
        match self {
            Model::FuzzyBackstepping(c) => c.step(t, x),
            Model::Pid(p) => p.step(t, x),
        }
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        match self {
            Model::FuzzyBackstepping(c) => c.reset(),
            Model::Pid(p) => p.reset(),
        }
    }
}
