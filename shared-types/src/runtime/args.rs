//! The command-line flags of the three processes, and every default in one
//! place ([`defaults`]): the flags all three take ([`CommonArgs`]), the
//! plant's own ([`PlantArgs`]) and the peers' ([`PeerArgs`]). The
//! supervisor (`cosim launch`) takes all of them and hands each process
//! its share.

use super::error::NodeError;
use super::hygiene::HygieneConfig;
pub use super::mode::Mode;
use super::transport::{validate_domain, TransportOptions, ZenohOptions};
use super::wait::WaitStrategy;
use crate::scenario::{Overrides, RunLength, ScenarioError, Valid, UNTIL_STOPPED_REFUSED};
use crate::services::Role;
use std::path::PathBuf;
use std::time::Duration;

/// Which transport wires the three processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TransportKind {
    /// iceoryx2 zero-copy publish/subscribe.
    #[default]
    Iceoryx2,
    /// Unix datagram sockets (the benchmark's baseline).
    Uds,
    /// zenoh over TCP: the ring across machines (docs/WIRE.md §10).
    Zenoh,
}

crate::names::named!(pub(crate) TransportKind, "a transport", {
    Iceoryx2 => "iceoryx2" | "iox2" | "iox",
    Uds => "uds" | "unix",
    Zenoh => "zenoh",
});

/// Every default of the processes and the supervisor, in one place. The
/// real-time ones were chosen by measurement (BENCHMARKS.md).
pub mod defaults {
    use super::{Mode, Role, WaitStrategy};

    /// Mode of every entry point.
    pub const MODE: Mode = Mode::Realtime;
    /// Domain of a process started by hand (the supervisor makes a unique one).
    pub(crate) const DOMAIN: &str = "default";
    /// Seconds without an answer after which a peer counts as failed.
    pub const TIMEOUT_S: f64 = 3.0;
    /// Real time: seconds without any ActuatorSample after which the plant
    /// names the silent peer and stops.
    pub const GRACE_S: f64 = 0.5;
    /// Real time: the plant sleeps until this long before each tick, then
    /// spins to it [µs] (0: one absolute clock_nanosleep per tick).
    pub const SPIN_US: u64 = 0;
    /// Real time: the peers sleep until this long before the next sample
    /// is due [µs] (0: off, wait with the wait strategy at once).
    pub(crate) const WAKE_AHEAD_US: u64 = 0;
    /// Wall period = dt / rate scale.
    pub(crate) const RATE_SCALE: f64 = 1.0;
    /// Polls before a blocking wait sleeps on the event (a bounded spin:
    /// safe under SCHED_FIFO).
    pub(crate) const SPIN_BEFORE_BLOCK: u64 = 2_000;

    /// The wait strategy of `role` in `mode`.
    pub(crate) fn wait(mode: Mode, role: Role) -> WaitStrategy {
        match (mode, role) {
            // Lockstep: three processes on two cores; yielding between polls
            // hands the core over at once.
            (Mode::Lockstep, _) => WaitStrategy::YIELD,
            // Real time: the plant polls a bounded while for u_k, then
            // sleeps on the actuator's event; the peers sleep on theirs.
            (Mode::Realtime, Role::Plant) => WaitStrategy::spin_then_block(SPIN_BEFORE_BLOCK),
            (Mode::Realtime, _) => WaitStrategy::BLOCK,
        }
    }

    /// The ring layout's SCHED_FIFO priorities of plant, controller and
    /// actuator: rising along the ring, so that on their one CPU each
    /// hop's receiver preempts its sender at once (BENCHMARKS.md, the
    /// layout study).
    pub const RING_PRIO: [i32; 3] = [70, 75, 80];

    /// SCHED_FIFO priority of `role` in `mode` (None: SCHED_OTHER).
    pub(crate) fn fifo(mode: Mode, role: Role) -> Option<i32> {
        match (mode, role) {
            (Mode::Lockstep, _) => None,
            (Mode::Realtime, Role::Plant) => Some(RING_PRIO[0]),
            (Mode::Realtime, Role::Ctrl) => Some(RING_PRIO[1]),
            (Mode::Realtime, Role::Actuator) => Some(RING_PRIO[2]),
        }
    }

    /// CPUs of `role` in `mode` on a machine with these CPUs (None: no
    /// pinning): in real time all three on one CPU, the one of `online`
    /// that has served the fewest device interrupts
    /// (`crate::runtime::hygiene::quietest_cpu`); the others are left to
    /// the supervisor and the system. On a machine with one CPU, none.
    pub fn cpus(mode: Mode, _role: Role, online: &[usize]) -> Option<Vec<usize>> {
        if mode == Mode::Lockstep || online.len() < 2 {
            return None;
        }
        let quiet = crate::runtime::hygiene::quietest_cpu(online);
        Some(vec![quiet.unwrap_or(online[online.len() - 1])])
    }

    /// PM QoS, mlockall and timer slack are on in real time.
    pub(crate) fn rt_extras(mode: Mode) -> bool {
        mode == Mode::Realtime
    }
}

/// The scenario of a command given no `--scenario`.
pub(crate) const DEFAULT_SCENARIO: &str = "example2";

/// Scenario selection and overrides, the same for every entry point.
#[derive(clap::Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// Built-in scenario name (example1, example2, ...) or path to a TOML file
    /// [default: example2; a replay: the scenario of the run it replays].
    #[arg(long)]
    pub scenario: Option<String>,
    /// Seed of the noise and switching streams (overrides sim.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run length in seconds (overrides sim.duration; a multiple of dt),
    /// or `inf`: a real-time run goes until it is stopped (Ctrl-C ends it
    /// cleanly). Left out, the scenario's duration is the run's length, in
    /// real time too.
    #[arg(long, value_name = "S|inf")]
    pub duration: Option<RunLength>,
    /// Noise scale s (overrides sim.noise_scale; 0 = deterministic).
    #[arg(long)]
    pub noise_scale: Option<f64>,
    /// periodic:P | random:MEAN[:MIN] | markov:RATE | schedule:FILE
    #[arg(long)]
    pub switching: Option<String>,
}

impl ScenarioArgs {
    /// The overrides of the flags.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            seed: self.seed,
            duration: match self.duration {
                Some(RunLength::Seconds(s)) => Some(s),
                Some(RunLength::UntilStopped) | None => None,
            },
            noise_scale: self.noise_scale,
            switching: self.switching.clone(),
        }
    }

    /// The scenario's name or path (the default if none was given).
    pub fn name(&self) -> &str {
        self.scenario.as_deref().unwrap_or(DEFAULT_SCENARIO)
    }

    /// Whether the run goes until it is stopped (`--duration inf`).
    pub fn until_stopped(&self) -> bool {
        self.duration == Some(RunLength::UntilStopped)
    }

    /// Load, override and validate the scenario. `--duration inf` leaves
    /// its duration as it is (see [`Self::until_stopped`]).
    pub fn load(&self) -> Result<Valid, ScenarioError> {
        crate::scenario::load(self.name(), &self.overrides())
    }

    /// [`Self::load`] for a run that has an end (`cosim sim`, `mc`,
    /// `sweep`): `--duration inf` is refused in one line
    /// ([`UNTIL_STOPPED_REFUSED`]).
    pub fn load_finite(&self) -> Result<Valid, ScenarioError> {
        self.refuse_until_stopped()?;
        self.load()
    }

    /// `--duration inf` refused in one line ([`UNTIL_STOPPED_REFUSED`]).
    pub fn refuse_until_stopped(&self) -> Result<(), ScenarioError> {
        if self.until_stopped() {
            let (flag, message) = UNTIL_STOPPED_REFUSED
                .split_once(": ")
                .unwrap_or((UNTIL_STOPPED_REFUSED, ""));
            return Err(ScenarioError::Override {
                flag: flag.into(),
                message: message.into(),
            });
        }
        Ok(())
    }

    /// A replay of run folder DIR (`latency` is `replay:DIR`) with no
    /// `--scenario`: the scenario is the one the run saved there
    /// (`crate::scenario::RUN_SCENARIO_FILE`), so the replay needs no
    /// flag. Folders of older runs hold none: the default stays, and the
    /// replay's fingerprint check refuses a mismatch in one line.
    pub fn replaying(&mut self, latency: Option<&str>) {
        if self.scenario.is_some() {
            return;
        }
        let Some(spec) = latency.and_then(|l| l.parse::<crate::latency::LatencySpec>().ok()) else {
            return;
        };
        if let crate::latency::Delay::Replay(dir) = &spec.delay {
            let saved = dir.join(crate::scenario::RUN_SCENARIO_FILE);
            if saved.is_file() {
                self.scenario = Some(saved.display().to_string());
            }
        }
    }

    /// The same flags as arguments (for the supervisor).
    pub(crate) fn to_args(&self) -> Vec<String> {
        let mut a = vec!["--scenario".to_string(), self.name().to_string()];
        if let Some(s) = self.seed {
            a.extend(["--seed".into(), s.to_string()]);
        }
        if let Some(d) = self.duration {
            a.extend(["--duration".into(), d.to_string()]);
        }
        if let Some(s) = self.noise_scale {
            a.extend(["--noise-scale".into(), s.to_string()]);
        }
        if let Some(s) = &self.switching {
            a.extend(["--switching".into(), s.clone()]);
        }
        a
    }
}

/// The flags of all three processes.
#[derive(clap::Args, Debug, Clone)]
pub struct CommonArgs {
    /// The scenario.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// `realtime` (the plant ticks every dt of wall time) or `lockstep`
    /// (each step waits for the whole ring).
    #[arg(long, default_value_t = defaults::MODE)]
    pub mode: Mode,
    /// Domain: runs in different domains never see each other; the three
    /// processes of one run use the same one. `cosim launch` makes a unique
    /// one per launch (its files removed after the run) unless this is
    /// given; a process started by hand uses `default`.
    #[arg(long, default_value = defaults::DOMAIN, hide_default_value = true)]
    pub domain: String,
    /// iceoryx2 (default), uds (Unix datagram sockets, the baseline) or
    /// zenoh (TCP, across machines).
    #[arg(long, default_value = "iceoryx2")]
    pub transport: TransportKind,
    /// zenoh: listen on this endpoint (e.g. `tcp/0.0.0.0:7447`); the
    /// process becomes the router the others connect to. Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Vec<String>,
    /// zenoh: connect to this endpoint (e.g. `tcp/SIM_HOST:7447`). Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_connect: Vec<String>,
    /// zenoh: a zenoh configuration file, instead of the two lists.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["zenoh_listen", "zenoh_connect"])]
    pub zenoh_config: Option<PathBuf>,
    /// Seconds without an answer after which a peer counts as failed.
    #[arg(long, default_value_t = defaults::TIMEOUT_S)]
    pub timeout: f64,
    /// Wait strategy: spin[:N],yield[:N],block (default: by mode and role).
    #[arg(long)]
    pub wait: Option<WaitStrategy>,
    /// Real time: wall period = dt / rate-scale (0.5 = half speed).
    #[arg(long, default_value_t = defaults::RATE_SCALE)]
    pub rate_scale: f64,
    /// Real-time hygiene.
    #[command(flatten)]
    pub hygiene: HygieneArgs,
    /// Announce this protocol version instead of ours (tests of the refusal).
    #[arg(long, hide = true)]
    pub protocol: Option<u32>,
}

/// The real-time hygiene flags (each item has an off switch).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct HygieneArgs {
    /// SCHED_FIFO at this priority (1..=99) instead of the default layout.
    #[arg(long, conflicts_with = "no_fifo")]
    pub fifo: Option<i32>,
    /// Run SCHED_OTHER (real time is SCHED_FIFO by default).
    #[arg(long)]
    pub no_fifo: bool,
    /// Do not hold the PM QoS request (/dev/cpu_dma_latency = 0).
    #[arg(long)]
    pub no_pm_qos: bool,
    /// Do not lock memory.
    #[arg(long)]
    pub no_mlockall: bool,
    /// Keep the kernel's timer slack (50 µs) instead of 1 ns.
    #[arg(long)]
    pub no_timer_slack: bool,
    /// Run on these CPUs (comma-separated) instead of the default placement.
    #[arg(long, value_delimiter = ',', conflicts_with = "no_pin")]
    pub cpu: Option<Vec<usize>>,
    /// Do not pin to CPUs.
    #[arg(long)]
    pub no_pin: bool,
}

impl HygieneArgs {
    /// The same flags as arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = Vec::new();
        if let Some(p) = self.fifo {
            a.extend(["--fifo".into(), p.to_string()]);
        }
        for (on, flag) in [
            (self.no_fifo, "--no-fifo"),
            (self.no_pm_qos, "--no-pm-qos"),
            (self.no_mlockall, "--no-mlockall"),
            (self.no_timer_slack, "--no-timer-slack"),
            (self.no_pin, "--no-pin"),
        ] {
            if on {
                a.push(flag.into());
            }
        }
        if let Some(c) = &self.cpu {
            a.extend(["--cpu".into(), join(c)]);
        }
        a
    }

    /// What `role` asks for in `mode`.
    pub fn config(&self, mode: Mode, role: Role) -> HygieneConfig {
        let extras = defaults::rt_extras(mode);
        HygieneConfig {
            fifo: if self.no_fifo {
                None
            } else {
                self.fifo.or_else(|| defaults::fifo(mode, role))
            },
            pm_qos: extras && !self.no_pm_qos,
            mlockall: extras && !self.no_mlockall,
            timer_slack: extras && !self.no_timer_slack,
            cpus: if self.no_pin {
                None
            } else {
                self.cpu
                    .clone()
                    .or_else(|| defaults::cpus(mode, role, &super::hygiene::online_cpus()))
            },
        }
    }

    /// Check the values.
    pub fn check(&self) -> Result<(), NodeError> {
        if let Some(p) = self.fifo {
            if !(1..=99).contains(&p) {
                return Err(NodeError::Flag {
                    flag: "--fifo",
                    message: format!("{p} must be a priority in 1..=99"),
                });
            }
        }
        Ok(())
    }
}

/// The plant's own flags.
#[derive(clap::Args, Debug, Clone)]
pub struct PlantArgs {
    /// Run folder of the record (default `runs/<scenario>-seed<seed>-<mode>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Real time: sleep until this long before each tick, then spin [µs].
    #[arg(long, default_value_t = defaults::SPIN_US)]
    pub spin_us: u64,
    /// Real time: seconds without any ActuatorSample after which the silent
    /// peer is named and the run stops.
    #[arg(long, default_value_t = defaults::GRACE_S)]
    pub grace: f64,
    /// When u acts: `arrival` (from its arrival time; real-time default) or
    /// `ideal` (over the whole step; lockstep default).
    #[arg(long)]
    pub actuation: Option<String>,
    /// Latency model: none | const:DUR | uniform:MIN:MAX | hgrm:FILE |
    /// replay:DIR, optionally `,loss:P` (lockstep; real time measures it).
    #[arg(long)]
    pub latency: Option<String>,
    /// Keep the binary record (record.bin) after rendering the CSV files.
    #[arg(long)]
    pub keep_log: bool,
}

/// The flags of the controller and the actuator only.
#[derive(clap::Args, Debug, Clone)]
pub struct PeerArgs {
    /// Real time: after each sample, sleep until this long before the next
    /// one is due (its plant stamp + one period), then wait [µs]; 0 = off.
    #[arg(long, default_value_t = defaults::WAKE_AHEAD_US)]
    pub wake_ahead_us: u64,
}

fn join(c: &[usize]) -> String {
    c.iter()
        .map(|c| c.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

impl PlantArgs {
    /// The same flags as arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = vec![
            "--spin-us".to_string(),
            self.spin_us.to_string(),
            "--grace".into(),
            self.grace.to_string(),
        ];
        if let Some(o) = &self.out {
            a.extend(["--out".into(), o.display().to_string()]);
        }
        if let Some(x) = &self.actuation {
            a.extend(["--actuation".into(), x.clone()]);
        }
        if let Some(x) = &self.latency {
            a.extend(["--latency".into(), x.clone()]);
        }
        if self.keep_log {
            a.push("--keep-log".into());
        }
        a
    }
}

impl PeerArgs {
    /// The same flags as arguments.
    pub fn to_args(&self) -> Vec<String> {
        vec!["--wake-ahead-us".into(), self.wake_ahead_us.to_string()]
    }
}

impl CommonArgs {
    /// The same flags as arguments, without `--wait` and the hygiene
    /// (the supervisor sets those per process).
    pub fn to_args_shared(&self) -> Vec<String> {
        let mut a = self.scenario.to_args();
        a.extend([
            "--mode".into(),
            self.mode.to_string(),
            "--domain".into(),
            self.domain.clone(),
            "--transport".into(),
            self.transport.name().into(),
            "--timeout".into(),
            self.timeout.to_string(),
            "--rate-scale".into(),
            self.rate_scale.to_string(),
        ]);
        if let Some(p) = self.protocol {
            a.extend(["--protocol".into(), p.to_string()]);
        }
        a
    }

    /// The zenoh flags as options.
    pub fn zenoh_options(&self) -> ZenohOptions {
        ZenohOptions {
            listen: self.zenoh_listen.clone(),
            connect: self.zenoh_connect.clone(),
            config: self.zenoh_config.clone(),
        }
    }

    /// The zenoh flags as arguments.
    pub fn zenoh_args(z: &ZenohOptions) -> Vec<String> {
        let mut a = Vec::new();
        for e in &z.listen {
            a.extend(["--zenoh-listen".into(), e.clone()]);
        }
        for e in &z.connect {
            a.extend(["--zenoh-connect".into(), e.clone()]);
        }
        if let Some(c) = &z.config {
            a.extend(["--zenoh-config".into(), c.display().to_string()]);
        }
        a
    }

    /// Check the flags; returns the timeout.
    pub fn check(&self) -> Result<Duration, NodeError> {
        validate_domain(&self.domain)?;
        let zenoh_flags = !(self.zenoh_listen.is_empty()
            && self.zenoh_connect.is_empty()
            && self.zenoh_config.is_none());
        if zenoh_flags && self.transport != TransportKind::Zenoh {
            return Err(NodeError::Flag {
                flag: "--zenoh-listen/--zenoh-connect/--zenoh-config",
                message: format!("apply to --transport zenoh, not {}", self.transport.name()),
            });
        }
        if self.mode == Mode::Lockstep {
            self.scenario.refuse_until_stopped()?;
        }
        let flag = |flag: &'static str, message: String| NodeError::Flag { flag, message };
        if !(self.rate_scale.is_finite() && self.rate_scale > 0.0 && self.rate_scale <= 1e6) {
            return Err(flag(
                "--rate-scale",
                format!("{} must be a number in (0, 1e6]", self.rate_scale),
            ));
        }
        self.hygiene.check()?;
        if !(self.timeout.is_finite() && self.timeout > 0.0 && self.timeout <= 86_400.0) {
            return Err(flag(
                "--timeout",
                format!("{} must be a number of seconds in (0, 86400]", self.timeout),
            ));
        }
        Ok(Duration::from_secs_f64(self.timeout))
    }

    /// The wait strategy of `role`.
    pub fn wait(&self, role: Role) -> WaitStrategy {
        self.wait.unwrap_or_else(|| defaults::wait(self.mode, role))
    }

    /// The hygiene `role` asks for.
    pub fn hygiene(&self, role: Role) -> HygieneConfig {
        self.hygiene.config(self.mode, role)
    }

    /// The transport options of `role` waiting with `wait`.
    pub fn transport_options(
        &self,
        role: Role,
        wait: WaitStrategy,
    ) -> Result<TransportOptions, NodeError> {
        let timeout = self.check()?;
        Ok(TransportOptions {
            role,
            domain: self.domain.clone(),
            timeout,
            mode: self.mode,
            blocking: wait.block,
            zenoh: self.zenoh_options(),
        })
    }

    /// The wall period of one step in real time: dt / rate-scale [ns].
    pub fn period_ns(&self, dt: f64) -> u64 {
        ((dt / self.rate_scale) * 1e9).round().max(1.0) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser, Debug)]
    struct Cli {
        #[command(flatten)]
        common: CommonArgs,
    }

    fn common(args: &[&str]) -> CommonArgs {
        let mut a = vec!["x"];
        a.extend_from_slice(args);
        Cli::try_parse_from(a)
            .unwrap_or_else(|e| panic!("{e}"))
            .common
    }

    #[test]
    fn duration_inf_runs_until_stopped_and_keeps_the_scenario() {
        let c = common(&["--duration", "inf"]);
        assert!(c.scenario.until_stopped());
        assert_eq!(c.scenario.duration, Some(RunLength::UntilStopped));
        assert_eq!(c.scenario.overrides().duration, None);
        // The scenario's own duration stays (and so its fingerprint).
        let plain = common(&[]).scenario.load().expect("example2");
        let s = c.scenario.load().expect("example2 until stopped");
        assert_eq!(s.sim.duration, plain.sim.duration);
        assert_eq!(s.fingerprint(), plain.fingerprint());
        // Real time (the default mode) takes it; the supervisor passes it on.
        c.check().expect("real time goes until stopped");
        let a = c.scenario.to_args();
        let at = a.iter().position(|x| x == "--duration").expect("passed on");
        assert_eq!(a[at + 1], "inf");
        // Left out, the scenario's duration is the run's, in real time too.
        let d = common(&["--duration", "2"]);
        assert!(!d.scenario.until_stopped());
        assert_eq!(d.scenario.overrides().duration, Some(2.0));
        assert!(!common(&[]).scenario.until_stopped());
    }

    #[test]
    fn duration_inf_is_refused_where_a_run_has_an_end() {
        let c = common(&["--duration", "inf", "--mode", "lockstep"]);
        let e = c.check().expect_err("lockstep has an end");
        assert_eq!(e.to_string(), UNTIL_STOPPED_REFUSED);
        let e = c.scenario.load_finite().expect_err("sim, mc, sweep");
        assert_eq!(e.to_string(), UNTIL_STOPPED_REFUSED);
        assert_eq!(
            UNTIL_STOPPED_REFUSED,
            "--duration inf: only a real-time run can go until it is stopped"
        );
        let finite = common(&["--duration", "1", "--mode", "lockstep"]);
        finite.check().expect("a finite lockstep run");
        finite.scenario.load_finite().expect("a finite run");
        let e = Cli::try_parse_from(["x", "--duration", "nan"]).expect_err("nan");
        assert!(
            e.to_string().contains("not a number of seconds or `inf`"),
            "{e}"
        );
    }
}
