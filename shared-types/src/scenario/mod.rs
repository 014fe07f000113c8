//! The scenario file: everything that defines a run, as data (TOML).
//!
//! A scenario names the plant (expression strings per state and mode), the
//! switching signal, the Bouc–Wen actuator, the controller gains, the
//! reference, the step and the duration. Symbols are those of
//! `docs/MODEL.md`; every adopted reading of the paper lives in a scenario
//! file, never in code.
//!
//! Data path: TOML text ([`Scenario::load`], [`Scenario::from_toml`]) →
//! command-line [`Overrides`] (`overrides`) → the one validator
//! (`validate`) → a [`Valid`] scenario, which is what every model and
//! process is built from. Built-in names (`example1`, `example2`, ...)
//! resolve to the files of `scenarios/`, embedded in the binaries; any
//! other string is a path.

mod overrides;
mod validate;

pub use overrides::{parse_switching_override, Overrides, RunLength, UNTIL_STOPPED_REFUSED};
pub use validate::{
    allowed_variables, check_expression, check_milstein_psi, expression_ops, DIFFERENTIABLE_OPS,
};

use crate::text::one_line;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// Largest plant order n supported by the wire types and the trace.
pub const MAX_ORDER: usize = 16;
/// Largest number of plant modes m.
pub(crate) const MAX_MODES: usize = 64;
/// Largest number of fuzzy rules (controller centres c_l).
pub const MAX_RULES: usize = 32;
/// Variables a plant expression may use besides `x1..xn`.
pub const INPUT_VAR: &str = "u";
/// Longest plant expression [bytes] (exmex's parse time grows faster than
/// the length).
pub const MAX_EXPRESSION_LEN: usize = 10_000;
/// Most operations ([`expression_ops`]) in a ψ that Milstein
/// differentiates: exmex's derivative recurses over the expression and
/// grows with it; beyond this it can take seconds per ψ and a deep stack.
pub(crate) const MAX_MILSTEIN_OPS: usize = 32;

/// The scenarios shipped in `scenarios/`, embedded so that a name works from
/// any directory: (name, TOML text).
pub const BUILTIN: &[(&str, &str)] = &[
    ("example1", include_str!("../../../scenarios/example1.toml")),
    (
        "example1-noise0.1",
        include_str!("../../../scenarios/example1-noise0.1.toml"),
    ),
    ("example2", include_str!("../../../scenarios/example2.toml")),
    (
        "example2-printed",
        include_str!("../../../scenarios/example2-printed.toml"),
    ),
    (
        "example2-sqrt",
        include_str!("../../../scenarios/example2-sqrt.toml"),
    ),
    (
        "example2-f12-printed",
        include_str!("../../../scenarios/example2-f12-printed.toml"),
    ),
    (
        "example2-pd",
        include_str!("../../../scenarios/example2-pd.toml"),
    ),
    ("linear1", include_str!("../../../scenarios/linear1.toml")),
    (
        "linear-pd",
        include_str!("../../../scenarios/linear-pd.toml"),
    ),
    ("diverge", include_str!("../../../scenarios/diverge.toml")),
];

/// A whole run. Top-level tables of the TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used in output folder names and figure titles.
    pub name: String,
    /// Free text: where the numbers come from, which reading is adopted.
    #[serde(default)]
    pub description: String,
    /// Time grid, seed, noise, integrator.
    pub sim: SimSpec,
    /// The switched pure-feedback Itô plant (docs/MODEL.md §2).
    pub plant: PlantSpec,
    /// The switching signal σ(t) (docs/MODEL.md §5, "arbitrary").
    pub switching: SwitchingSpec,
    /// The Bouc–Wen actuator (docs/MODEL.md §6).
    pub actuator: ActuatorSpec,
    /// The controller: the adaptive fuzzy backstepping controller
    /// (docs/MODEL.md §7, the default) or a baseline (`kind = "pid"`).
    pub controller: ControllerModel,
    /// The reference y_d(t) (docs/MODEL.md §7.1).
    pub reference: ReferenceSpec,
}

/// `[sim]`: time grid and randomness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// dt: the sample period and integration step [s].
    pub dt: f64,
    /// Run length [s]; must be a whole number of steps (K = duration/dt).
    pub duration: f64,
    /// Seed of the noise stream ΔW_k and of the switching stream.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// s: noise scale multiplying ψ (1 = the paper, 0 = deterministic ODE).
    #[serde(default = "one")]
    pub noise_scale: f64,
    /// Euler–Maruyama or Milstein (docs/MODEL.md §3).
    #[serde(default)]
    pub integrator: Integrator,
    /// A state, v or u with |value| above this stops the run as diverged.
    #[serde(default = "default_divergence_limit")]
    pub divergence_limit: f64,
}

/// Stochastic integrator of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// x_{k+1} = x_k + (f+g) dt + s ψ ΔW (strong order 0.5).
    #[default]
    EulerMaruyama,
    /// Euler–Maruyama + ½ Σ_j s²ψ_j ∂ψ_i/∂x_j (ΔW² − dt) (strong order 1).
    Milstein,
}

/// `[plant]`: order n = `x0.len()`, m = `modes.len()`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// x(0): initial state, one value per state (its length is the order n).
    pub x0: Vec<f64>,
    /// One entry per mode σ = 1..m.
    pub modes: Vec<ModeSpec>,
}

/// `[[plant.modes]]`: the functions of one mode, one expression per state i.
///
/// Expressions use `x1..xn` and `u` (the actuator output) with exmex's float
/// operators (`+ - * / ^ sin cos tan exp ln sqrt abs ...`, constants `PI`, `E`),
/// computed by the `libm` crate ([`crate::math::LibmOps`]).
/// ψ may not use `u`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeSpec {
    /// f_{i,σ}(x̄_i, x_{i+1}) (and u in f_{n,σ}): the pure-feedback part.
    pub f: Vec<String>,
    /// g_{i,σ}(x): the unknown perturbation; omitted = all zero.
    #[serde(default)]
    pub g: Vec<String>,
    /// ψ_{i,σ}(x̄_i): the diffusion; omitted = all zero.
    #[serde(default)]
    pub psi: Vec<String>,
}

/// `[switching]`: the switching signal σ(t) ∈ {1..m}. Mode changes take
/// effect on the step grid: σ_k = σ(t_k).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum SwitchingSpec {
    /// σ cycles 1 → 2 → … → m → 1 every `period` seconds.
    Periodic {
        /// P: dwell time in each mode [s].
        period: f64,
        /// σ(0), 1-based.
        #[serde(default = "one_usize")]
        initial_mode: usize,
    },
    /// Dwell times drawn i.i.d. exponential with mean D (at least the minimum
    /// dwell); the next mode is uniform over the other modes.
    Random {
        /// D: mean dwell time [s].
        mean_dwell: f64,
        /// Minimum dwell time [s]: a drawn dwell is max(draw, min_dwell).
        #[serde(default)]
        min_dwell: f64,
        /// σ(0), 1-based.
        #[serde(default = "one_usize")]
        initial_mode: usize,
    },
    /// Continuous-time Markov chain: leave the current mode at rate q
    /// (holding time exponential with mean 1/q), jump to the next mode
    /// drawn from row σ of `jump` (uniform over the other modes if omitted).
    Markov {
        /// q: exit rate [1/s].
        rate: f64,
        /// Jump probabilities, m × m, rows sum to 1, zero diagonal.
        #[serde(default)]
        jump: Vec<Vec<f64>>,
        /// σ(0), 1-based.
        #[serde(default = "one_usize")]
        initial_mode: usize,
    },
    /// Explicit schedule: (t, mode) pairs, t increasing, the first at t = 0.
    Schedule {
        /// [[t, mode], ...]: from time t on, σ = mode (1-based).
        entries: Vec<(f64, usize)>,
    },
}

/// `[actuator]`: Bouc–Wen hysteresis u = μ1 v + μ2 ς (docs/MODEL.md §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// μ1: linear (elastic) gain on v.
    pub mu1: f64,
    /// μ2: gain on the hysteretic state ς.
    pub mu2: f64,
    /// β: Bouc–Wen shape parameter (|dv| term).
    pub beta: f64,
    /// χ: Bouc–Wen shape parameter (dv term).
    pub chi: f64,
    /// n: Bouc–Wen exponent (the paper never gives it; n ≥ 1, default 2).
    #[serde(default = "two")]
    pub n: f64,
    /// Cap on the RK4 pieces per sample increment (reported when hit).
    #[serde(default = "default_max_pieces")]
    pub max_pieces: u32,
}

/// `[controller]`: which controller runs, chosen by the table's `kind` key.
///
/// `kind = "fuzzy-backstepping"` (the paper's controller; the default when
/// `kind` is absent, so a file without it means what it always meant) or
/// `kind = "pid"` (the baseline of docs/WIRE.md §8). The fuzzy controller
/// serialises without `kind` (the canonical form and the fingerprint of
/// every scenario written before `kind` existed are unchanged); any other
/// kind serialises with `kind` as its first key.
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerModel {
    /// The adaptive fuzzy backstepping controller (docs/MODEL.md §7).
    FuzzyBackstepping(ControllerSpec),
    /// A PID on e = x1 − y_d (docs/WIRE.md §8, docs/MODEL.md §7.6).
    Pid(PidSpec),
}

/// The value of `kind` when it is absent.
const DEFAULT_CONTROLLER_KIND: &str = "fuzzy-backstepping";

/// `[controller]` with its `kind` tag, as read.
#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
enum TaggedController {
    FuzzyBackstepping(ControllerSpec),
    Pid(PidSpec),
}

impl<'de> Deserialize<'de> for ControllerModel {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        if !table.contains_key("kind") {
            table.insert("kind".into(), DEFAULT_CONTROLLER_KIND.into());
        }
        let tagged = TaggedController::deserialize(toml::Value::Table(table))
            .map_err(|e| D::Error::custom(e.message()))?;
        Ok(match tagged {
            TaggedController::FuzzyBackstepping(c) => ControllerModel::FuzzyBackstepping(c),
            TaggedController::Pid(p) => ControllerModel::Pid(p),
        })
    }
}

impl Serialize for ControllerModel {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        /// The kinds that are written with their tag (every one but the default).
        #[derive(Serialize)]
        #[serde(tag = "kind", rename_all = "kebab-case")]
        enum Tagged<'a> {
            Pid(&'a PidSpec),
        }
        match self {
            ControllerModel::FuzzyBackstepping(c) => c.serialize(s),
            ControllerModel::Pid(p) => Tagged::Pid(p).serialize(s),
        }
    }
}

impl ControllerModel {
    /// The `kind` of the table: `fuzzy-backstepping` or `pid`.
    pub fn kind(&self) -> &'static str {
        match self {
            ControllerModel::FuzzyBackstepping(_) => DEFAULT_CONTROLLER_KIND,
            ControllerModel::Pid(_) => "pid",
        }
    }

    /// v₀: the actuator's v_{−1} (and, for the fuzzy controller, the
    /// offset of v = N(ι) v̄ + v₀).
    pub fn v0(&self) -> f64 {
        match self {
            ControllerModel::FuzzyBackstepping(c) => c.v0,
            ControllerModel::Pid(p) => p.v0,
        }
    }

    /// The fuzzy backstepping gains, if that is the controller.
    pub fn fuzzy(&self) -> Option<&ControllerSpec> {
        match self {
            ControllerModel::FuzzyBackstepping(c) => Some(c),
            ControllerModel::Pid(_) => None,
        }
    }
}

/// `[controller] kind = "pid"`: v_k = −((kp·e_k + ki·I_k) + kd·de_k) on
/// e = x1 − y_d, with I_k = I_{k−1} + e_k·dt and de_k = (e_k − e_{k−1})/dt
/// (docs/WIRE.md §8: the operations and their order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidSpec {
    /// kp: proportional gain [u per unit of e].
    pub kp: f64,
    /// ki: integral gain [u per unit of e·s]; omitted = 0 (a PD).
    #[serde(default)]
    pub ki: f64,
    /// kd: derivative gain [u per unit of e/s]; omitted = 0.
    #[serde(default)]
    pub kd: f64,
    /// v₀: the actuator's v_{−1} only (not added to v).
    #[serde(default)]
    pub v0: f64,
}

/// `[controller]` of the fuzzy backstepping controller (`kind =
/// "fuzzy-backstepping"` or no `kind`): gains of docs/MODEL.md §7. Vectors
/// have one entry per step i = 1..n.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// k_i > 0: linear feedback gains.
    pub k: Vec<f64>,
    /// a_i > 0: design constants of the fuzzy term θ̂ z³ S / (2a²).
    pub a: Vec<f64>,
    /// λ_i ≥ 0: adaptation gains of θ̂_i.
    pub lambda: Vec<f64>,
    /// γ_i ≥ 0: leakage (σ-modification) of θ̂_i.
    pub gamma_i: Vec<f64>,
    /// γ: adaptation gain of the Nussbaum argument ι.
    pub gamma: f64,
    /// θ̂_i(0) ≥ 0.
    pub theta0: Vec<f64>,
    /// ι(0).
    #[serde(default)]
    pub iota0: f64,
    /// x⁰_{i+1}, i = 1..n−1: offsets added to α_i (0 in both examples).
    /// Omitted = all zero.
    #[serde(default)]
    pub x0_next: Vec<f64>,
    /// v₀: offset of v = N(ι) v̄ + v₀; also v_{−1} of the actuator.
    #[serde(default)]
    pub v0: f64,
    /// c_l: centres of the fuzzy memberships (one rule per centre).
    #[serde(default = "default_centres")]
    pub centres: Vec<f64>,
    /// w > 0: width of μ_l(s) = exp(−(s − c_l)²/w).
    #[serde(default = "two")]
    pub width: f64,
    /// Explicit-Euler sub-steps of the adaptation laws per sample (z frozen).
    #[serde(default = "one_u32")]
    pub substeps: u32,
}

/// `[reference]`: y_d(t) = offset + Σ_j amp_j sin(freq_j t + phase_j).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Constant offset of y_d.
    #[serde(default)]
    pub offset: f64,
    /// The sinusoids.
    #[serde(default)]
    pub terms: Vec<SineTerm>,
}

/// One sinusoid of the reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineTerm {
    /// Amplitude.
    pub amp: f64,
    /// Angular frequency ω [rad/s].
    pub freq: f64,
    /// Phase φ [rad].
    #[serde(default)]
    pub phase: f64,
}

fn default_seed() -> u64 {
    1
}
fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}
fn one_usize() -> usize {
    1
}
fn one_u32() -> u32 {
    1
}
fn default_divergence_limit() -> f64 {
    1e6
}
fn default_max_pieces() -> u32 {
    100_000
}
fn default_centres() -> Vec<f64> {
    vec![-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]
}

/// A scenario that cannot be used: one line, naming the field.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {path}: {reason}")]
    Io {
        /// Path as given.
        path: String,
        /// OS error.
        reason: String,
    },
    /// Not valid TOML, an unknown key, a missing key or a wrong type.
    #[error("scenario {source_name}: {message}")]
    Parse {
        /// File or built-in name.
        source_name: String,
        /// One-line message with the line number.
        message: String,
    },
    /// A value that is out of range or inconsistent.
    #[error("scenario field `{field}`: {message}")]
    Invalid {
        /// Dotted path of the field, e.g. `controller.k`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A command-line override that does not parse.
    #[error("{flag}: {message}")]
    Override {
        /// The flag, e.g. `--switching`.
        flag: String,
        /// What is wrong.
        message: String,
    },
}

pub(crate) fn invalid(field: impl Into<String>, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        field: field.into(),
        message: message.into(),
    }
}

/// Where a scenario came from and its exact text (for hashing and records).
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The parsed scenario.
    pub scenario: Scenario,
    /// Built-in name or path as given.
    pub source_name: String,
}

impl Scenario {
    /// Parse TOML text; `source_name` appears in errors.
    pub fn from_toml(text: &str, source_name: &str) -> Result<Self, ScenarioError> {
        toml::from_str::<Scenario>(text).map_err(|e| {
            let msg = e.message().replace('\n', " ");
            let msg = one_line(msg.trim());
            let message = match e.span() {
                Some(span) => {
                    let start = span.start.min(text.len());
                    let line = text.as_bytes()[..start]
                        .iter()
                        .filter(|b| **b == b'\n')
                        .count()
                        + 1;
                    let snippet = text.lines().nth(line - 1).unwrap_or("").trim();
                    if snippet.is_empty() || snippet.len() > 80 {
                        format!("line {line}: {msg}")
                    } else {
                        format!("line {line} (`{}`): {msg}", one_line(snippet))
                    }
                }
                None => msg.into_owned(),
            };
            ScenarioError::Parse {
                source_name: one_line(source_name).into_owned(),
                message,
            }
        })
    }

    /// Resolve a built-in name or read a path, then parse (not yet validated).
    pub fn load(name_or_path: &str) -> Result<Loaded, ScenarioError> {
        if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Ok(Loaded {
                scenario: Self::from_toml(text, name_or_path)?,
                source_name: name_or_path.to_string(),
            });
        }
        let text = std::fs::read_to_string(Path::new(name_or_path)).map_err(|e| {
            let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
            ScenarioError::Io {
                path: one_line(name_or_path).into_owned(),
                reason: format!("{e} (built-in names: {})", names.join(", ")),
            }
        })?;
        Ok(Loaded {
            scenario: Self::from_toml(&text, name_or_path)?,
            source_name: name_or_path.to_string(),
        })
    }

    /// Plant order n.
    pub fn order(&self) -> usize {
        self.plant.x0.len()
    }

    /// Number of modes m.
    pub fn modes(&self) -> usize {
        self.plant.modes.len()
    }

    /// Number of steps K = duration / dt (meaningful once validated).
    pub fn steps(&self) -> u64 {
        (self.sim.duration / self.sim.dt).round() as u64
    }

    /// dt in whole nanoseconds (rounded): the grid of arrival times.
    pub fn dt_ns(&self) -> u64 {
        (self.sim.dt * 1e9).round() as u64
    }

    /// The canonical form the [`Scenario::fingerprint`] hashes: the
    /// effective scenario (after overrides, with every default filled in)
    /// as compact JSON, without `description`: the keys `name`, `sim`,
    /// `plant`, `switching`, `actuator`, `controller`, `reference` in this
    /// order, each table's keys in the order of its fields here, floats in
    /// serde_json's shortest round-trip form (docs/WIRE.md §4). The fuzzy
    /// controller's table has no `kind` key; any other controller's has
    /// `kind` first ([`ControllerModel`]).
    pub fn canonical_form(&self) -> String {
        /// The scenario without its free text, borrowed.
        #[derive(Serialize)]
        struct Canonical<'a> {
            name: &'a str,
            sim: &'a SimSpec,
            plant: &'a PlantSpec,
            switching: &'a SwitchingSpec,
            actuator: &'a ActuatorSpec,
            controller: &'a ControllerModel,
            reference: &'a ReferenceSpec,
        }
        // Exhaustive on purpose: a new field must be placed in (or
        // explicitly out of) the canonical form.
        let Scenario {
            name,
            description: _,
            sim,
            plant,
            switching,
            actuator,
            controller,
            reference,
        } = self;
        let c = Canonical {
            name,
            sim,
            plant,
            switching,
            actuator,
            controller,
            reference,
        };
        // Serialising these plain structs cannot fail; keep a stable
        // stand-in rather than panic if it ever did.
        serde_json::to_string(&c).unwrap_or_else(|e| format!("unserialisable scenario: {e}"))
    }

    /// The fingerprint peers compare at start-up (docs/WIRE.md §4): FNV-1a
    /// 64 over the UTF-8 bytes of [`Scenario::canonical_form`]. It covers
    /// everything that defines the run (seed, duration, noise scale,
    /// switching included) except the free-text description, and does not
    /// depend on the Rust release (a pinned value in the tests guards it).
    pub fn fingerprint(&self) -> u64 {
        use std::hash::Hasher;
        let mut h = fnv::FnvHasher::default();
        h.write(self.canonical_form().as_bytes());
        h.finish()
    }
}

impl SwitchingSpec {
    /// σ(0), 1-based.
    pub fn initial_mode(&self) -> usize {
        match self {
            SwitchingSpec::Periodic { initial_mode, .. }
            | SwitchingSpec::Random { initial_mode, .. }
            | SwitchingSpec::Markov { initial_mode, .. } => *initial_mode,
            SwitchingSpec::Schedule { entries } => entries.first().map_or(1, |e| e.1),
        }
    }
}

impl fmt::Display for SwitchingSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SwitchingSpec::Periodic { period, .. } => write!(f, "periodic:{period}"),
            SwitchingSpec::Random {
                mean_dwell,
                min_dwell,
                ..
            } => write!(f, "random:{mean_dwell}:{min_dwell}"),
            SwitchingSpec::Markov { rate, .. } => write!(f, "markov:{rate}"),
            SwitchingSpec::Schedule { entries } => write!(f, "schedule({} entries)", entries.len()),
        }
    }
}

/// A scenario that passed [`Scenario::validate`]: the only way to get one
/// is [`Scenario::into_valid`] (or [`load`]), so a `&Valid` in a signature
/// says the checks were made. Derefs to the [`Scenario`].
#[derive(Debug, Clone, PartialEq)]
pub struct Valid(Scenario);

impl std::ops::Deref for Valid {
    type Target = Scenario;
    fn deref(&self) -> &Scenario {
        &self.0
    }
}

impl Valid {
    /// The scenario with `sim.seed` replaced (a seed is always valid):
    /// path i of a Monte Carlo run.
    pub fn with_seed(&self, seed: u64) -> Valid {
        let mut s = self.0.clone();
        s.sim.seed = seed;
        Valid(s)
    }

    /// The scenario itself.
    pub fn scenario(&self) -> &Scenario {
        &self.0
    }
}

/// Resolve a built-in name or read a path, apply the command-line
/// overrides and validate: the one way every front end gets a scenario.
/// The file of a run folder that holds the run's effective scenario
/// (overrides applied), so that a replay of the folder needs no flag.
pub(crate) const RUN_SCENARIO_FILE: &str = "scenario.toml";

impl Valid {
    /// Write the effective scenario into the run folder `dir`
    /// (`RUN_SCENARIO_FILE`); one line on failure.
    pub fn write_to_run(&self, dir: &Path) -> Result<(), String> {
        let path = dir.join(RUN_SCENARIO_FILE);
        let text = toml::to_string(&self.0).map_err(|e| {
            format!(
                "cannot write {}: {e}",
                one_line(&path.display().to_string())
            )
        })?;
        std::fs::write(&path, text).map_err(|e| {
            format!(
                "cannot write {}: {e}",
                one_line(&path.display().to_string())
            )
        })
    }
}

pub fn load(name_or_path: &str, o: &Overrides) -> Result<Valid, ScenarioError> {
    let mut s = Scenario::load(name_or_path)?.scenario;
    s.apply_overrides(o)?;
    s.into_valid()
}
