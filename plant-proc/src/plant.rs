//! The stochastic switched pure-feedback plant (docs/MODEL.md §2) as a
//! pure model: the compiled f, g, ψ (and ∂ψ/∂x for Milstein) of every mode
//! and one integrator step (Euler–Maruyama or Milstein), with the input
//! either constant over the step or piecewise constant (actuation on
//! arrival).
//!
//! ```text
//! dx_i = ( f_{i,σ}(x̄_i, x_{i+1}) + g_{i,σ}(x) ) dt + ψ_{i,σ}(x̄_i) dw,   i < n
//! dx_n = ( f_{n,σ}(x̄_n, u)       + g_{n,σ}(x) ) dt + ψ_{n,σ}(x̄_n) dw
//! ```

use shared_types::scenario::{Integrator, PlantSpec, MAX_ORDER};
use shared_types::Valid;

use crate::expr::{CompiledExpr, MAX_SLOTS};

/// An expression that does not compile (parse, variables, constant
/// evaluation, or ∂ψ/∂x for Milstein).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The field path (e.g. `plant.modes[2].psi[1]`) and what is wrong.
    #[error("scenario field `{field}`: {message}")]
    Expression {
        /// e.g. `plant.modes[2].psi[1]`.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// The compiled functions of one mode σ.
#[derive(Debug, Clone)]
struct Mode {
    /// f_{i,σ}, i = 1..n.
    f: Vec<CompiledExpr>,
    /// g_{i,σ}, i = 1..n (constant zero if omitted).
    g: Vec<CompiledExpr>,
    /// ψ_{i,σ}, i = 1..n (constant zero if omitted).
    psi: Vec<CompiledExpr>,
    /// ∂ψ_i/∂x_j at `i*n + j` (Milstein only; empty otherwise).
    dpsi: Vec<CompiledExpr>,
    /// Whether every ψ_i is the constant 0 (no diffusion in this mode).
    psi_zero: bool,
    /// Whether every ∂ψ_i/∂x_j is the constant 0 (Milstein term vanishes).
    dpsi_zero: bool,
}

/// The plant: compiled f, g, ψ (and ∂ψ/∂x for Milstein) of every mode.
#[derive(Debug, Clone)]
pub struct Plant {
    n: usize,
    modes: Vec<Mode>,
    dt: f64,
    noise_scale: f64,
    integrator: Integrator,
    x0: Vec<f64>,
}

impl Plant {
    /// Compile the plant of a validated scenario (dt, noise scale and
    /// integrator come from `[sim]`).
    ///
    /// * `s` — the scenario; uses `plant`, `sim.dt` (dt), `sim.noise_scale`
    ///   (s) and `sim.integrator`.
    pub fn from_scenario(s: &Valid) -> Result<Self, PlantError> {
        Self::new(&s.plant, s.sim.dt, s.sim.noise_scale, s.sim.integrator)
    }

    /// Compile a plant spec. Only what compiling finds is refused; the
    /// ranges (1 ≤ n ≤ MAX_ORDER, n expressions per list, dt > 0, s ≥ 0) are
    /// the scenario validator's.
    ///
    /// * `spec` — `[plant]`: x(0) (its length is the order n) and the
    ///   expressions f_{i,σ}, g_{i,σ}, ψ_{i,σ} of every mode σ = 1..m.
    /// * `dt` — dt, the integration step [s].
    /// * `noise_scale` — s, the factor on ψ (1 = the paper, 0 = ODE).
    /// * `integrator` — Euler–Maruyama or Milstein (docs/MODEL.md §3).
    pub fn new(
        spec: &PlantSpec,
        dt: f64,
        noise_scale: f64,
        integrator: Integrator,
    ) -> Result<Self, PlantError> {
        let n = spec.x0.len();
        let milstein = integrator == Integrator::Milstein;
        let mut modes = Vec::with_capacity(spec.modes.len());
        for (j, ms) in spec.modes.iter().enumerate() {
            let base = format!("plant.modes[{}]", j + 1);
            let list = |name: &str, texts: &[String], allow_u: bool, required: bool| {
                let field = format!("{base}.{name}");
                if texts.is_empty() && !required {
                    return Ok(vec![CompiledExpr::ZERO; n]);
                }
                texts
                    .iter()
                    .enumerate()
                    .map(|(i, t)| {
                        CompiledExpr::compile(t, n, allow_u, &format!("{field}[{}]", i + 1))
                    })
                    .collect::<Result<Vec<_>, _>>()
            };
            let f = list("f", &ms.f, true, true)?;
            let g = list("g", &ms.g, true, false)?;
            let psi = list("psi", &ms.psi, false, false)?;
            let mut dpsi = Vec::new();
            if milstein {
                dpsi.reserve(n * n);
                for (i, p) in psi.iter().enumerate() {
                    let field = format!("{base}.psi[{}]", i + 1);
                    for xj in 0..n {
                        dpsi.push(p.partial_x(xj, n, &field)?);
                    }
                }
            }
            let psi_zero = psi
                .iter()
                .all(|p| matches!(p, CompiledExpr::Const(c) if *c == 0.0));
            let dpsi_zero = dpsi
                .iter()
                .all(|p| matches!(p, CompiledExpr::Const(c) if *c == 0.0));
            modes.push(Mode {
                f,
                g,
                psi,
                dpsi,
                psi_zero,
                dpsi_zero,
            });
        }
        Ok(Plant {
            n,
            modes,
            dt,
            noise_scale,
            integrator,
            x0: spec.x0.clone(),
        })
    }

    /// Order n.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Number of modes m.
    pub fn modes(&self) -> usize {
        self.modes.len()
    }

    /// x(0) of the spec.
    pub fn x0(&self) -> &[f64] {
        &self.x0
    }

    /// dt [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// s, the noise scale.
    pub fn noise_scale(&self) -> f64 {
        self.noise_scale
    }

    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    #[inline]
    fn slots(&self, x: &[f64], u: f64) -> [f64; MAX_SLOTS] {
        let mut s = [0.0; MAX_SLOTS];
        s[..self.n].copy_from_slice(&x[..self.n]);
        s[self.n] = u;
        s
    }

    #[inline]
    fn mode_ref(&self, mode: u32) -> &Mode {
        let idx = (mode as usize).wrapping_sub(1);
        assert!(
            idx < self.modes.len(),
            "plant mode {mode} out of range 1..={}",
            self.modes.len()
        );
        &self.modes[idx]
    }

    /// Drift f_{i,σ}(x, u) + g_{i,σ}(x, u) of every state into `out[..n]`.
    ///
    /// * `x` — x, the state (length ≥ n).
    /// * `u` — u, the actuator output.
    /// * `mode` — σ, 1-based (panics outside 1..=m).
    /// * `out` — receives the n drift components.
    pub fn drift(&self, x: &[f64], u: f64, mode: u32, out: &mut [f64]) {
        let md = self.mode_ref(mode);
        let s = self.slots(x, u);
        for ((o, f), g) in out[..self.n].iter_mut().zip(&md.f).zip(&md.g) {
            *o = f.eval(&s) + g.eval(&s);
        }
    }

    /// Diffusion ψ_{i,σ}(x) of every state into `out[..n]` (without the
    /// noise scale s).
    ///
    /// * `x` — x, the state (length ≥ n).
    /// * `mode` — σ, 1-based (panics outside 1..=m).
    /// * `out` — receives the n diffusion components.
    pub fn diffusion(&self, x: &[f64], mode: u32, out: &mut [f64]) {
        let md = self.mode_ref(mode);
        let s = self.slots(x, 0.0);
        for (o, p) in out[..self.n].iter_mut().zip(&md.psi) {
            *o = p.eval(&s);
        }
    }

    /// x ← x_{k+1} = EM/Milstein(x_k, u_k, σ_k, ΔW_k):
    ///
    /// ```text
    /// x_{k+1,i} = x_{k,i} + [ ((f_i + g_i)·dt + (s·ψ_i)·ΔW)
    ///             + (½·(s·s)·(ΔW·ΔW − dt))·(Σ_j ψ_j·∂ψ_i/∂x_j) ]   (Milstein part)
    /// ```
    ///
    /// (the sum runs over j = 1..n left to right, skipping derivatives that
    /// are the constant 0).
    ///
    /// every term evaluated at x_k (all increments are computed first, then
    /// added), in this fixed order, without FMA. With s = 0 the diffusion
    /// is not evaluated (the ODE step).
    ///
    /// * `x` — x_k on entry, x_{k+1} on return (length n; panics otherwise).
    /// * `u` — u_k, the actuator output H(v_k).
    /// * `mode` — σ_k, 1-based (panics outside 1..=m).
    /// * `dw` — ΔW_k ~ N(0, dt), from [`NoiseStream::next_dw`](crate::noise::NoiseStream::next_dw).
    #[inline]
    pub fn step(&mut self, x: &mut [f64], u: f64, mode: u32, dw: f64) {
        let dt = self.dt;
        self.step_pieces(x, &[(u, dt)], mode, dw);
    }

    /// As [`Self::step`] with a piecewise-constant input over the step:
    /// `pieces` = (u⁽ᵖ⁾, τ_{p+1} − τ_p [s]), in time order, at least one.
    /// The drift is the time-weighted sum over the pieces, every term
    /// evaluated at x_k, summed left to right (the first piece's term is
    /// the start, so one piece of length dt is exactly [`Self::step`]):
    ///
    /// ```text
    /// x_{k+1,i} = x_{k,i} + [ Σ_p (f_i + g_i)(x_k, u⁽ᵖ⁾)·(τ_{p+1} − τ_p) + (s·ψ_i)·ΔW ] + Milstein part
    /// ```
    ///
    /// The diffusion (and Milstein's correction) does not depend on u.
    #[inline]
    pub(crate) fn step_pieces(&mut self, x: &mut [f64], pieces: &[(f64, f64)], mode: u32, dw: f64) {
        let n = self.n;
        assert_eq!(x.len(), n, "state length {} != plant order {n}", x.len());
        assert!(!pieces.is_empty(), "a step has at least one input piece");
        let md = self.mode_ref(mode);
        let mut s = self.slots(x, pieces[0].0);
        let dt = self.dt;
        let mut inc = [0.0f64; MAX_ORDER];
        let dtau = pieces[0].1;
        for ((d, f), g) in inc[..n].iter_mut().zip(&md.f).zip(&md.g) {
            *d = (f.eval(&s) + g.eval(&s)) * dtau;
        }
        for &(u, dtau) in &pieces[1..] {
            s[n] = u;
            for ((d, f), g) in inc[..n].iter_mut().zip(&md.f).zip(&md.g) {
                *d += (f.eval(&s) + g.eval(&s)) * dtau;
            }
        }
        let sc = self.noise_scale;
        if sc != 0.0 && !md.psi_zero {
            let mut psi = [0.0f64; MAX_ORDER];
            for ((d, p), e) in inc[..n].iter_mut().zip(psi.iter_mut()).zip(&md.psi) {
                *p = e.eval(&s);
                *d += (sc * *p) * dw;
            }
            if self.integrator == Integrator::Milstein && !md.dpsi_zero {
                let c = 0.5 * (sc * sc) * (dw * dw - dt);
                for (d, row) in inc[..n].iter_mut().zip(md.dpsi.chunks_exact(n)) {
                    let mut acc = 0.0;
                    for (p, de) in psi[..n].iter().zip(row) {
                        if let CompiledExpr::Const(z) = de {
                            if *z == 0.0 {
                                continue;
                            }
                        }
                        acc += *p * de.eval(&s);
                    }
                    *d += c * acc;
                }
            }
        }
        for (xi, d) in x.iter_mut().zip(&inc[..n]) {
            *xi += *d;
        }
    }
}
