//! `plant-proc`: the world of the co-simulation. It owns time, the noise
//! stream and the switching signal, steps the plant, and records the run
//! (`trace.csv`, `summary.json`, mode "lockstep").
//!
//! One step k (SPEC §4), in the order of the in-process reference run:
//! σ_k; check x_k; publish PlantSample{k,t,σ,x}; receive ControlSample k;
//! check v_k; receive ActuatorSample k; check u_k; ΔW_k; row k;
//! x_{k+1} = EM(x_k, u_k, σ_k, ΔW_k). Row k is written to the trace right
//! after PlantSample k+1 is sent, while the peers compute (same bytes, less
//! time on the critical path).
//!
//! `--mode realtime` runs the fixed-rate loop of [`realtime`] instead
//! (summary mode "realtime", latency histograms, `.hgrm` files).

mod realtime;

use anyhow::{Context, Result};
use clap::Parser;
use plant_proc::{NoiseStream, Plant, Switching};
use shared_types::alloc_count::CountingAlloc;
use shared_types::ipc::{
    self, exit_code, hello_for, Expect, Iox, IpcError, IpcOptions, Mode, ProcArgs, Rx, Transport,
    TransportKind, Tx, Waiter,
};
use shared_types::rt::LatencyHist;
use shared_types::services::{Role, LINKS};
use shared_types::trace::{check_actuator, check_control, check_state};
use shared_types::wire::{
    flags, monotonic_ns, ActuatorSample, ControlSample, HasHeader, Header, PlantSample,
};
use shared_types::{Divergence, Recorder, Scenario, StepRecord, MAX_ORDER};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[derive(Parser, Debug)]
#[command(
    name = "plant-proc",
    version,
    about = "The plant process of the three-process co-simulation (records the run)"
)]
struct Cli {
    #[command(flatten)]
    args: ProcArgs,
}

/// How the step loop ended.
#[derive(Debug)]
enum End {
    /// All K steps done.
    Completed,
    /// A signal left its bound (rows 0..k−1 kept).
    Diverged(Divergence),
    /// The run could not go on.
    Failed(IpcError),
    /// The trace could not be written.
    Io(anyhow::Error),
}

/// The plant's models and state.
struct World {
    plant: Plant,
    noise: NoiseStream,
    switching: Switching,
    x: [f64; MAX_ORDER],
    n: usize,
    steps: u64,
    dt: f64,
    limit: f64,
}

impl World {
    fn new(s: &Scenario) -> Result<Self> {
        let n = s.order();
        let mut x = [0.0; MAX_ORDER];
        x[..n].copy_from_slice(&s.plant.x0);
        Ok(World {
            plant: Plant::from_scenario(s)?,
            noise: NoiseStream::new(s.sim.seed, s.sim.dt),
            switching: Switching::new(&s.switching, s.modes(), s.sim.seed, s.sim.dt),
            x,
            n,
            steps: s.steps(),
            dt: s.sim.dt,
            limit: s.sim.divergence_limit,
        })
    }
}

/// What the loop measured, for the summary.
struct Measured {
    end: End,
    cap_hits: u64,
    round_trip: LatencyHist,
    /// plant→ctrl, ctrl compute, ctrl→act, act compute, act→plant.
    segments: [LatencyHist; 5],
    wall_s: f64,
    transport: &'static str,
}

/// Names of [`Measured::segments`] in summary.json.
const SEGMENTS: [&str; 5] = [
    "plant_to_ctrl",
    "ctrl_compute",
    "ctrl_to_act",
    "act_compute",
    "act_to_plant",
];

fn main() -> ExitCode {
    let cli = Cli::parse();
    ipc::install_signal_handlers();
    match run(&cli.args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("plant-proc: {e:#}");
            ExitCode::from(exit_code::FAILURE)
        }
    }
}

fn run(a: &ProcArgs) -> Result<ExitCode> {
    let opts = a.ipc_options(Role::Plant)?;
    a.pin()?;
    let s = a.scenario()?;
    if a.mode == Mode::Realtime {
        realtime::check_flags(a, &s, opts.timeout)?;
    }
    for w in a.rt_config().apply() {
        eprintln!("plant-proc: warning: {w}");
    }
    let mut world = World::new(&s)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-seed{}-{}", s.name, s.sim.seed, a.mode)));
    let mut rec = Recorder::create(&out, &s)
        .with_context(|| format!("cannot create trace in {}", out.display()))?;

    let (m, mut extra) = match a.mode {
        Mode::Lockstep => {
            let m = match a.transport {
                TransportKind::Iceoryx2 => match Iox::open(&opts) {
                    Ok(tr) => run_loop(tr, &opts, &s, &mut world, &mut rec),
                    Err(e) => failed_before_start(e, "iceoryx2"),
                },
                TransportKind::Uds => match ipc::uds::Uds::open(&opts) {
                    Ok(tr) => run_loop(tr, &opts, &s, &mut world, &mut rec),
                    Err(e) => failed_before_start(e, "uds"),
                },
            };
            let mut extra = BTreeMap::new();
            extra.insert("round_trip_ns".into(), m.round_trip.stats_json());
            let segments: serde_json::Map<String, serde_json::Value> = SEGMENTS
                .iter()
                .zip(&m.segments)
                .map(|(n, h)| (n.to_string(), h.stats_json()))
                .collect();
            extra.insert("segments_ns".into(), serde_json::Value::Object(segments));
            (m, extra)
        }
        Mode::Realtime => {
            let mut cap_hits = 0;
            let (o, transport) = match a.transport {
                TransportKind::Iceoryx2 => match Iox::open(&opts) {
                    Ok(tr) => (
                        realtime::run(tr, a, &opts, &s, &mut world, &mut rec, &mut cap_hits),
                        "iceoryx2",
                    ),
                    Err(e) => (realtime::failed(e), "iceoryx2"),
                },
                TransportKind::Uds => match ipc::uds::Uds::open(&opts) {
                    Ok(tr) => (
                        realtime::run(tr, a, &opts, &s, &mut world, &mut rec, &mut cap_hits),
                        "uds",
                    ),
                    Err(e) => (realtime::failed(e), "uds"),
                },
            };
            let m = Measured {
                end: o.end,
                cap_hits,
                round_trip: LatencyHist::new(),
                segments: Default::default(),
                wall_s: o.wall_s,
                transport,
            };
            (m, o.extra)
        }
    };

    extra.insert("transport".into(), serde_json::json!(m.transport));
    extra.insert("wait".into(), serde_json::json!(opts.wait.to_string()));
    extra.insert("domain".into(), serde_json::json!(opts.domain));
    extra.insert("actuator_cap_hits".into(), serde_json::json!(m.cap_hits));
    let (divergence, error) = match &m.end {
        End::Completed => (None, None),
        End::Diverged(d) => (Some(d.clone()), None),
        End::Failed(e) => (None, Some(e.to_string())),
        End::Io(e) => (None, Some(format!("{e:#}"))),
    };
    let interrupted = match &m.end {
        End::Failed(e) => e.is_interrupt(),
        _ => false,
    };
    extra.insert(
        "ended_by".into(),
        serde_json::json!(match &m.end {
            End::Completed => "completed",
            End::Diverged(_) => "diverged",
            End::Failed(_) if interrupted => "interrupted",
            End::Failed(_) | End::Io(_) => "error",
        }),
    );
    if let Some(e) = &error {
        extra.insert("error".into(), serde_json::json!(e));
    }
    let summary = rec
        .finish(&s, a.mode.name(), divergence.as_ref(), m.wall_s, extra)
        .with_context(|| format!("cannot write summary in {}", out.display()))?;
    println!("{}", summary.human());
    if a.mode == Mode::Realtime {
        println!("{}", realtime::table(&summary.extra));
        println!("{}", realtime::hgrm_note(&out));
    }
    println!("wrote {}/trace.csv and summary.json", out.display());

    Ok(match m.end {
        End::Completed => ExitCode::SUCCESS,
        End::Diverged(d) => {
            eprintln!("plant-proc: {d}");
            ExitCode::from(exit_code::DIVERGED)
        }
        End::Failed(e) => {
            eprintln!(
                "plant-proc: {e}; trace.csv keeps the {} completed steps",
                summary.steps
            );
            ExitCode::from(if interrupted {
                exit_code::INTERRUPTED
            } else {
                exit_code::FAILURE
            })
        }
        End::Io(e) => {
            eprintln!("plant-proc: {e:#}");
            ExitCode::from(exit_code::FAILURE)
        }
    })
}

/// Whether the run was stopped by a signal (ours or a peer's).
fn failed_before_start(e: IpcError, transport: &'static str) -> Measured {
    Measured {
        end: End::Failed(e),
        cap_hits: 0,
        round_trip: LatencyHist::new(),
        segments: Default::default(),
        wall_s: 0.0,
        transport,
    }
}

/// The plant's ports, connected: data ports first, then the handshake (a
/// peer's Hello implies its ports exist), then the connection counts, so
/// nothing is sent before both peers listen. Shared by both loops.
#[allow(clippy::type_complexity)]
pub(crate) fn connect<Tr: Transport>(
    tr: &mut Tr,
    opts: &IpcOptions,
    s: &Scenario,
) -> Result<
    (
        Tr::Tx<PlantSample>,
        Tr::Rx<ControlSample>,
        Tr::Rx<ActuatorSample>,
        ipc::Peers,
    ),
    IpcError,
> {
    let mut tx = tr.publisher::<PlantSample>(&LINKS[0])?;
    let mut rx_ctrl = tr.subscriber::<ControlSample>(&LINKS[1])?;
    let mut rx_act = tr.subscriber::<ActuatorSample>(&LINKS[2])?;
    let peers = tr.handshake(&hello_for(Role::Plant, s))?;
    tx.wait_connected(opts.timeout)?;
    rx_ctrl.wait_connected(opts.timeout)?;
    rx_act.wait_connected(opts.timeout)?;
    Ok((tx, rx_ctrl, rx_act, peers))
}

/// Open the ports, shake hands, run the steps, tell the peers it is over.
fn run_loop<Tr: Transport>(
    mut tr: Tr,
    opts: &IpcOptions,
    s: &Scenario,
    w: &mut World,
    rec: &mut Recorder,
) -> Measured {
    let transport = tr.name();
    let mut m = Measured {
        end: End::Completed,
        cap_hits: 0,
        round_trip: LatencyHist::new(),
        segments: Default::default(),
        wall_s: 0.0,
        transport,
    };
    let (mut tx, mut rx_ctrl, mut rx_act, peers) = match connect(&mut tr, opts, s) {
        Ok(c) => c,
        Err(e) => {
            m.end = End::Failed(e);
            return m;
        }
    };
    let waiter = Waiter::new(opts);
    let (ctrl_pid, act_pid) = (peers.pid(Role::Ctrl), peers.pid(Role::Actuator));

    let n = w.n;
    let mut pending: Option<StepRecord> = None;
    let mut k: u64 = 0;
    let start = Instant::now();
    let end = loop {
        if let Some(sig) = ipc::stop_requested() {
            break End::Failed(IpcError::Interrupted(sig));
        }
        if k >= w.steps {
            break End::Completed;
        }
        let t = k as f64 * w.dt;
        let sigma = w.switching.mode(k);
        if let Err(d) = check_state(k, t, &w.x[..n], w.limit) {
            break End::Diverged(d);
        }
        let x = w.x;
        let sent = tx.send_with(|p| {
            p.header.k = k;
            p.header.t = t;
            p.header.n = n as u32;
            p.sigma = sigma;
            p.x = x;
            p.header.stamps.plant_send_ns = monotonic_ns();
        });
        if let Err(e) = sent {
            break End::Failed(e);
        }
        // Row k−1 while the peers compute step k.
        if let Some(r) = pending.take() {
            if let Err(e) = rec.record(&r) {
                break End::Io(anyhow::Error::new(e).context("cannot write trace.csv"));
            }
        }
        let c = match waiter.recv(
            &mut rx_ctrl,
            Expect {
                peer: Role::Ctrl,
                pid: ctrl_pid,
                what: "ControlSample",
                k,
            },
        ) {
            Ok(c) => c,
            Err(e) => break End::Failed(e),
        };
        if let Err(e) = check_seq(&c.header, Role::Ctrl, "ControlSample", k) {
            break End::Failed(e);
        }
        if let Err(d) = check_control(k, t, c.v, w.limit) {
            break End::Diverged(d);
        }
        let a = match waiter.recv(
            &mut rx_act,
            Expect {
                peer: Role::Actuator,
                pid: act_pid,
                what: "ActuatorSample",
                k,
            },
        ) {
            Ok(a) => a,
            Err(e) => break End::Failed(e),
        };
        let recv_ns = monotonic_ns();
        if let Err(e) = check_seq(&a.header, Role::Actuator, "ActuatorSample", k) {
            break End::Failed(e);
        }
        if a.header.flags & flags::ACTUATOR_ERROR != 0 {
            // As the in-process run: an actuator error is a divergence of v.
            break End::Diverged(Divergence {
                k,
                t,
                signal: "v".into(),
                value: c.v,
            });
        }
        if let Err(d) = check_actuator(k, t, a.u, w.limit) {
            break End::Diverged(d);
        }
        m.cap_hits = a.cap_hits;
        let st = &a.header.stamps;
        m.round_trip
            .record(recv_ns.saturating_sub(st.plant_send_ns));
        let marks = [
            st.plant_send_ns,
            st.ctrl_recv_ns,
            st.ctrl_send_ns,
            st.act_recv_ns,
            st.act_send_ns,
            recv_ns,
        ];
        for (h, w) in m.segments.iter_mut().zip(marks.windows(2)) {
            h.record(w[1].saturating_sub(w[0]));
        }
        let dw = w.noise.next_dw();
        pending = Some(StepRecord {
            k,
            t,
            sigma,
            x: w.x,
            yd: c.yd,
            z: c.z,
            theta: c.theta,
            iota: c.iota,
            vbar: c.vbar,
            v: c.v,
            varsigma: a.varsigma,
            u: a.u,
            dw,
        });
        w.plant.step(&mut w.x[..n], a.u, sigma, dw);
        k += 1;
    };
    m.wall_s = start.elapsed().as_secs_f64();
    m.end = end;
    if let Some(r) = pending.take() {
        if let Err(e) = rec.record(&r) {
            m.end = End::Io(anyhow::Error::new(e).context("cannot write trace.csv"));
        }
    }

    // Tell the peers, then wait (briefly) for their END acknowledgements so
    // that all three leave together. A peer that failed is not waited for;
    // the actuator learns the END through the controller.
    let fl = match &m.end {
        End::Completed | End::Diverged(_) => flags::END,
        End::Failed(e) => e.abort_flags(Role::Plant),
        End::Io(_) => flags::with_fault(flags::END | flags::ABORT, Role::Plant),
    };
    let fault = match &m.end {
        End::Failed(e) => Some(e.fault(Role::Plant)),
        _ => None,
    };
    let ctrl_failed = fault == Some(Role::Ctrl);
    let act_failed = fault == Some(Role::Actuator);
    let steps_done = rec.rows();
    let _ = tx.send_with(|p| {
        p.header.k = steps_done;
        p.header.n = n as u32;
        p.header.flags = fl;
    });
    let ack_timeout = opts.timeout.min(std::time::Duration::from_secs(1));
    if !ctrl_failed {
        drain_until_end(&waiter, &mut rx_ctrl, Role::Ctrl, ctrl_pid, ack_timeout);
        if !act_failed {
            drain_until_end(&waiter, &mut rx_act, Role::Actuator, act_pid, ack_timeout);
        }
    }
    m
}

/// An END from a peer aborts the run; any other step than `k` is a protocol
/// error.
fn check_seq(h: &Header, peer: Role, what: &'static str, k: u64) -> Result<(), IpcError> {
    if h.is_end() {
        return Err(IpcError::from_abort(peer, k, h.flags));
    }
    if h.k != k {
        return Err(IpcError::Sequence {
            peer,
            what,
            expected: k,
            got: h.k,
        });
    }
    Ok(())
}

/// Receive until the peer's END (or its death, or the timeout).
pub(crate) fn drain_until_end<T: ipc::Wire + HasHeader, R: Rx<T>>(
    waiter: &Waiter,
    rx: &mut R,
    peer: Role,
    pid: u32,
    timeout: std::time::Duration,
) {
    let e = Expect {
        peer,
        pid,
        what: "END",
        k: 0,
    };
    for _ in 0..8 {
        match waiter.recv_within(rx, e, timeout) {
            Ok(v) if v.header().is_end() => return,
            Ok(_) => continue,
            Err(_) => return,
        }
    }
}
