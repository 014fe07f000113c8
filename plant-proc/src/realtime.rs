//! The plant's real-time loop (`--mode realtime`, SPEC §4).
//!
//! The plant ticks every dt / rate-scale of wall time against absolute
//! deadlines ([`Pacer`]: sleep, then spin the last `--spin-us`). At tick k it
//! publishes x_k, then polls for ActuatorSample k (and ControlSample k, for
//! the record) until tick k+1. If u_k arrived before tick k+1 it steps with
//! it; otherwise that is a deadline miss: it steps with the held u_{k−1}
//! (u = 0, ς = 0 before the first sample) and counts it. Late samples of an
//! older step are discarded (their latency is still recorded). So a run with
//! no miss is the lockstep run, bit for bit.
//!
//! Nothing in the loop allocates or does file I/O: trace rows go to a buffer
//! pre-sized for K steps (written after the loop), latencies to pre-sized
//! histograms, the list of missed steps to a pre-sized vector.
//!
//! Before tick 0 the plant sends [`PINGS`] warm-up pings around the ring
//! (echoed without stepping the models), so the clock starts with all
//! three processes in their loops.
//!
//! If no ActuatorSample at all arrives for `--grace` seconds, the plant
//! names the silent (or dead) peer, stops, and writes what it recorded.

use crate::{connect, drain_until_end, End, World};
use shared_types::alloc_count::AllocSnapshot;
use shared_types::ipc::{
    self, process_alive, IpcError, IpcOptions, ProcArgs, Rx, Transport, Tx, Waiter,
};
use shared_types::rt::{mono_ns, LatencyHist, Pacer};
use shared_types::services::Role;
use shared_types::trace::{check_actuator, check_control, check_state};
use shared_types::wire::{flags, ActuatorSample, ControlSample, Header, PlantSample, Zeroed};
use shared_types::{Divergence, Recorder, Scenario, StepRecord};
use std::collections::BTreeMap;
use std::path::Path;

/// Ticks after which the loop counts as warmed up (allocation report).
pub const WARMUP: u64 = 1000;
/// Ticks within this much simulated time after a mode switch count as
/// "after a switch" in the latency split [s].
pub const AFTER_SWITCH_S: f64 = 0.005;
/// How many missed step indices summary.json lists (the count is exact).
pub const MISSED_LIST: usize = 10_000;
/// Delay from the end of the warm-up to tick 0 [ns].
const LEAD_NS: u64 = 2_000_000;
/// Warm-up pings around the ring before tick 0 (see [`flags::PING`]).
pub const PINGS: u64 = 200;

/// The histograms of a real-time run, by name (also the `.hgrm` file names).
pub const HISTS: [&str; 14] = [
    "loop_latency",
    "loop_latency_co",
    "loop_latency_after_switch",
    "loop_latency_steady",
    "plant_to_ctrl",
    "ctrl_compute",
    "ctrl_to_act",
    "act_compute",
    "act_to_plant",
    "ctrl_residence",
    "act_residence",
    "plant_compute",
    "tick_lateness",
    "tick_period",
];
const LOOP: usize = 0;
const LOOP_CO: usize = 1;
const AFTER: usize = 2;
const STEADY: usize = 3;
const P2C: usize = 4;
const C_COMP: usize = 5;
const C2A: usize = 6;
const A_COMP: usize = 7;
const A2P: usize = 8;
const C_RES: usize = 9;
const A_RES: usize = 10;
const P_COMP: usize = 11;
const LATE: usize = 12;
const PERIOD: usize = 13;

/// What the real-time loop produced.
pub struct Outcome {
    /// How it ended.
    pub end: End,
    /// Wall time from tick 0 to the end of the loop [s].
    pub wall_s: f64,
    /// Extra summary.json fields.
    pub extra: BTreeMap<String, serde_json::Value>,
}

/// Trace rows of the run, in one buffer allocated (and touched) before the
/// loop: per row σ, x[n], y_d, z[n], θ̂[n], ι, v̄, v, ς, u, ΔW as f64.
struct RowBuf {
    n: usize,
    width: usize,
    data: Vec<f64>,
    rows: usize,
    /// Rows recorded before their ControlSample came (filled in when it does).
    ctrl_missing: Vec<bool>,
}

impl RowBuf {
    fn new(n: usize, rows: usize) -> Self {
        let width = 3 * n + 8;
        let mut data = Vec::with_capacity(width * rows);
        data.resize(width * rows, 0.0); // writes every page now
        RowBuf {
            n,
            width,
            data,
            rows: 0,
            ctrl_missing: vec![false; rows],
        }
    }

    /// Fill in the controller's record of an earlier row whose
    /// ControlSample arrived after the row was taken (its ActuatorSample came
    /// first: the two travel separately). Returns whether a row was filled.
    #[inline]
    fn fill_ctrl(&mut self, cs: &ControlSample) -> bool {
        let (n, i) = (self.n, cs.header.k as usize);
        if i >= self.rows || !self.ctrl_missing.get(i).copied().unwrap_or(false) {
            return false;
        }
        let Some(row) = self.data.get_mut(i * self.width..(i + 1) * self.width) else {
            return false;
        };
        row[1 + n] = cs.yd;
        row[2 + n..2 + 2 * n].copy_from_slice(&cs.z[..n]);
        row[2 + 2 * n..2 + 3 * n].copy_from_slice(&cs.theta[..n]);
        let tail = &mut row[2 + 3 * n..];
        tail[0] = cs.iota;
        tail[1] = cs.vbar;
        tail[2] = cs.v;
        self.ctrl_missing[i] = false;
        true
    }

    #[inline]
    fn push(&mut self, r: &StepRecord) {
        let n = self.n;
        let start = self.rows * self.width;
        let Some(row) = self.data.get_mut(start..start + self.width) else {
            return; // cannot happen: sized for K rows
        };
        row[0] = r.sigma as f64;
        row[1..1 + n].copy_from_slice(&r.x[..n]);
        row[1 + n] = r.yd;
        row[2 + n..2 + 2 * n].copy_from_slice(&r.z[..n]);
        row[2 + 2 * n..2 + 3 * n].copy_from_slice(&r.theta[..n]);
        let tail = &mut row[2 + 3 * n..];
        tail[0] = r.iota;
        tail[1] = r.vbar;
        tail[2] = r.v;
        tail[3] = r.varsigma;
        tail[4] = r.u;
        tail[5] = r.dw;
        self.rows += 1;
    }

    fn get(&self, i: usize, dt: f64) -> StepRecord {
        let n = self.n;
        let row = &self.data[i * self.width..(i + 1) * self.width];
        let mut r = StepRecord {
            k: i as u64,
            t: i as f64 * dt,
            sigma: row[0] as u32,
            ..StepRecord::default()
        };
        r.x[..n].copy_from_slice(&row[1..1 + n]);
        r.yd = row[1 + n];
        r.z[..n].copy_from_slice(&row[2 + n..2 + 2 * n]);
        r.theta[..n].copy_from_slice(&row[2 + 2 * n..2 + 3 * n]);
        let tail = &row[2 + 3 * n..];
        r.iota = tail[0];
        r.vbar = tail[1];
        r.v = tail[2];
        r.varsigma = tail[3];
        r.u = tail[4];
        r.dw = tail[5];
        r
    }
}

/// Receive side state of one step.
struct Await {
    ctrl: Option<ControlSample>,
    act: Option<ActuatorSample>,
    recv_ns: u64,
}

/// Counters of the run.
#[derive(Default)]
struct Counters {
    misses: u64,
    late_samples: u64,
    ctrl_record_missing: u64,
    last_act_seen: u64,
    last_ctrl_seen: u64,
}

/// The outcome of a run whose transport could not even be opened.
pub fn failed(e: IpcError) -> Outcome {
    Outcome {
        end: End::Failed(e),
        wall_s: 0.0,
        extra: BTreeMap::new(),
    }
}

/// Check the flags of a real-time run against the scenario.
pub fn check_flags(
    a: &ProcArgs,
    s: &Scenario,
    timeout: std::time::Duration,
) -> Result<(), IpcError> {
    let period = a.period_ns(s.sim.dt);
    if period as u128 >= timeout.as_nanos() {
        return Err(IpcError::Flag {
            flag: "--rate-scale",
            message: format!(
                "a wall period of {:.3} s is not shorter than --timeout {:?}",
                period as f64 * 1e-9,
                timeout
            ),
        });
    }
    if s.steps() > a.max_trace_rows {
        return Err(IpcError::Flag {
            flag: "--max-trace-rows",
            message: format!(
                "real time buffers the trace in memory: {} steps exceed the limit of {} (shorten --duration or raise --max-trace-rows)",
                s.steps(),
                a.max_trace_rows
            ),
        });
    }
    Ok(())
}

/// Open the ports, shake hands, tick, tell the peers it is over, write the
/// rows. `transport` names the transport in messages.
#[allow(clippy::too_many_arguments)]
pub fn run<Tr: Transport>(
    mut tr: Tr,
    a: &ProcArgs,
    opts: &IpcOptions,
    s: &Scenario,
    w: &mut World,
    rec: &mut Recorder,
    cap_hits: &mut u64,
) -> Outcome {
    let mut out = Outcome {
        end: End::Completed,
        wall_s: 0.0,
        extra: BTreeMap::new(),
    };
    let (mut tx, mut rx_ctrl, mut rx_act, peers) = match connect(&mut tr, opts, s) {
        Ok(c) => c,
        Err(e) => {
            out.end = End::Failed(e);
            return out;
        }
    };
    let (ctrl_pid, act_pid) = (peers.pid(Role::Ctrl), peers.pid(Role::Actuator));

    // Everything the loop touches is allocated here.
    let n = w.n;
    let period = a.period_ns(w.dt);
    let spin_ns = a.spin_us * 1000;
    let grace_ns = (a.grace * 1e9) as u64;
    let strategy = opts.wait;
    let mut rows = RowBuf::new(n, w.steps as usize);
    let mut h: Vec<LatencyHist> = HISTS.iter().map(|_| LatencyHist::new()).collect();
    let mut missed: Vec<u64> = Vec::with_capacity(MISSED_LIST);
    let mut c = Counters::default();
    let mut last_ctrl = ControlSample::zeroed();
    let (mut held_u, mut held_vs) = (0.0_f64, 0.0_f64);
    let mut last_switch_k: Option<u64> = None;
    let mut warm: Option<AllocSnapshot> = None;
    let mut prev_actual: u64 = 0;
    let after_switch_steps = (AFTER_SWITCH_S / w.dt).round() as u64;

    if let Err(e) = warm_up(&mut tx, &mut rx_ctrl, &mut rx_act, opts, act_pid, n) {
        out.end = End::Failed(e);
        return out;
    }
    let t0 = mono_ns() + LEAD_NS;
    c.last_act_seen = t0;
    c.last_ctrl_seen = t0;
    let mut pacer = Pacer::new(t0, period, spin_ns);
    let mut k: u64 = 0;
    let end = loop {
        if k == WARMUP {
            warm = Some(AllocSnapshot::now());
        }
        if let Some(sig) = ipc::stop_requested() {
            break End::Failed(IpcError::Interrupted(sig));
        }
        if k >= w.steps {
            break End::Completed;
        }
        let tick = pacer.wait();
        h[LATE].record(tick.lateness_ns());
        if k > 0 {
            h[PERIOD].record(tick.actual_ns.saturating_sub(prev_actual));
        }
        prev_actual = tick.actual_ns;
        let t = k as f64 * w.dt;
        let sigma = w.switching.mode(k);
        if w.switching.switched() {
            last_switch_k = Some(k);
        }
        if let Err(d) = check_state(k, t, &w.x[..n], w.limit) {
            break End::Diverged(d);
        }
        let x = w.x;
        let mut send_ns = 0;
        if let Err(e) = tx.send_with(|p| {
            p.header.k = k;
            p.header.t = t;
            p.header.n = n as u32;
            p.sigma = sigma;
            p.x = x;
            send_ns = mono_ns();
            p.header.stamps.plant_send_ns = send_ns;
        }) {
            break End::Failed(e);
        }
        let until = pacer.deadline(k + 1);
        let got = match await_step(
            &mut rx_ctrl,
            &mut rx_act,
            k,
            until,
            strategy,
            &mut c,
            &mut h[LOOP],
            &mut rows,
        ) {
            Ok(g) => g,
            Err(e) => break End::Failed(e),
        };
        let compute_start = mono_ns();
        let (cs, u, vs) = match got.act {
            Some(act) => {
                let cs = match got.ctrl {
                    Some(cs) => cs,
                    None => last_ctrl,
                };
                if got.ctrl.is_some() {
                    if let Err(d) = check_control(k, t, cs.v, w.limit) {
                        break End::Diverged(d);
                    }
                }
                if act.header.flags & flags::ACTUATOR_ERROR != 0 {
                    break End::Diverged(Divergence {
                        k,
                        t,
                        signal: "v".into(),
                        value: cs.v,
                    });
                }
                if let Err(d) = check_actuator(k, t, act.u, w.limit) {
                    break End::Diverged(d);
                }
                *cap_hits = act.cap_hits;
                let st = &act.header.stamps;
                let lat = got.recv_ns.saturating_sub(st.plant_send_ns);
                h[LOOP].record(lat);
                h[LOOP_CO].record(got.recv_ns.saturating_sub(tick.scheduled_ns));
                let near_switch = last_switch_k.is_some_and(|ks| k - ks < after_switch_steps);
                h[if near_switch { AFTER } else { STEADY }].record(lat);
                h[P2C].record(st.ctrl_recv_ns.saturating_sub(st.plant_send_ns));
                h[C_COMP].record(st.ctrl_compute_ns);
                h[C_RES].record(st.ctrl_send_ns.saturating_sub(st.ctrl_recv_ns));
                h[C2A].record(st.act_recv_ns.saturating_sub(st.ctrl_send_ns));
                h[A_COMP].record(st.act_compute_ns);
                h[A_RES].record(st.act_send_ns.saturating_sub(st.act_recv_ns));
                h[A2P].record(got.recv_ns.saturating_sub(st.act_send_ns));
                held_u = act.u;
                held_vs = act.varsigma;
                (cs, act.u, act.varsigma)
            }
            None => {
                // Deadline miss: hold u_{k−1}.
                c.misses += 1;
                if missed.len() < MISSED_LIST {
                    missed.push(k);
                }
                let now = mono_ns();
                if now.saturating_sub(c.last_act_seen) >= grace_ns {
                    break End::Failed(silent_peer(
                        &c, now, grace_ns, ctrl_pid, act_pid, k, a.grace,
                    ));
                }
                (got.ctrl.unwrap_or(last_ctrl), held_u, held_vs)
            }
        };
        last_ctrl = cs;
        let dw = w.noise.next_dw();
        rows.push(&StepRecord {
            k,
            t,
            sigma,
            x: w.x,
            yd: cs.yd,
            z: cs.z,
            theta: cs.theta,
            iota: cs.iota,
            vbar: cs.vbar,
            v: cs.v,
            varsigma: vs,
            u,
            dw,
        });
        if got.ctrl.is_none() {
            // Recorded with the last ControlSample for now; filled in if
            // ControlSample k still comes (see `RowBuf::fill_ctrl`).
            if let Some(m) = rows.ctrl_missing.get_mut(k as usize) {
                *m = true;
            }
            c.ctrl_record_missing += 1;
        }
        w.plant.step(&mut w.x[..n], u, sigma, dw);
        h[P_COMP].record(mono_ns().saturating_sub(compute_start));
        k += 1;
    };
    let loop_end = mono_ns();
    let allocs = warm.map(AllocSnapshot::since);
    out.wall_s = loop_end.saturating_sub(t0) as f64 * 1e-9;
    out.end = end;

    // Tell the peers (as lockstep does), then wait briefly for their acks.
    let fl = match &out.end {
        End::Completed | End::Diverged(_) => flags::END,
        End::Failed(e) => e.abort_flags(Role::Plant),
        End::Io(_) => flags::with_fault(flags::END | flags::ABORT, Role::Plant),
    };
    let fault = match &out.end {
        End::Failed(e) => Some(e.fault(Role::Plant)),
        _ => None,
    };
    let steps_done = rows.rows as u64;
    let _ = tx.send_with(|p| {
        p.header.k = steps_done;
        p.header.n = n as u32;
        p.header.flags = fl;
    });
    let waiter = Waiter::new(opts);
    let ack_timeout = opts.timeout.min(std::time::Duration::from_secs(1));
    if fault != Some(Role::Ctrl) {
        drain_until_end(&waiter, &mut rx_ctrl, Role::Ctrl, ctrl_pid, ack_timeout);
        if fault != Some(Role::Actuator) {
            drain_until_end(&waiter, &mut rx_act, Role::Actuator, act_pid, ack_timeout);
        }
    }

    // After the loop: rows, histograms, figures.
    for i in 0..rows.rows {
        if let Err(e) = rec.record(&rows.get(i, w.dt)) {
            out.end = End::Io(anyhow::Error::new(e).context("cannot write trace.csv"));
            break;
        }
    }
    for (name, hist) in HISTS.iter().zip(&h) {
        let p = rec.dir().join(format!("{name}.hgrm"));
        if let Err(e) = hist.write_hgrm(&p) {
            eprintln!("plant-proc: warning: cannot write {}: {e}", p.display());
        }
    }
    let sim_s = steps_done as f64 * w.dt;
    let x = &mut out.extra;
    let hists: serde_json::Map<String, serde_json::Value> = HISTS
        .iter()
        .zip(&h)
        .map(|(n, h)| (format!("{n}_ns"), h.stats_json()))
        .collect();
    x.insert("latency".into(), serde_json::Value::Object(hists));
    x.insert("period_ns".into(), serde_json::json!(period));
    x.insert("rate_hz".into(), serde_json::json!(1e9 / period as f64));
    x.insert("rate_scale".into(), serde_json::json!(a.rate_scale));
    x.insert("spin_us".into(), serde_json::json!(a.spin_us));
    x.insert("deadline_misses".into(), serde_json::json!(c.misses));
    x.insert(
        "miss_rate".into(),
        serde_json::json!(if steps_done > 0 {
            c.misses as f64 / steps_done as f64
        } else {
            0.0
        }),
    );
    x.insert("missed_steps".into(), serde_json::json!(missed));
    x.insert(
        "missed_steps_truncated".into(),
        serde_json::json!(c.misses > missed.len() as u64),
    );
    x.insert("late_samples".into(), serde_json::json!(c.late_samples));
    x.insert(
        "ctrl_record_missing".into(),
        serde_json::json!(c.ctrl_record_missing),
    );
    x.insert(
        "real_time_factor".into(),
        serde_json::json!(if out.wall_s > 0.0 {
            sim_s / out.wall_s
        } else {
            0.0
        }),
    );
    x.insert(
        "after_switch_window_s".into(),
        serde_json::json!(AFTER_SWITCH_S),
    );
    x.insert(
        "alloc".into(),
        match allocs {
            Some(d) => {
                let mut v = d.to_json();
                v["after_tick"] = serde_json::json!(WARMUP);
                v["ticks"] = serde_json::json!(steps_done.saturating_sub(WARMUP));
                v
            }
            None => serde_json::Value::Null,
        },
    );
    x.insert(
        "rt".into(),
        serde_json::json!({
            "fifo": a.fifo,
            "mlockall": a.rt_config().mlockall,
            "cpu": a.cpu,
        }),
    );
    out
}

/// Poll both subscribers until ActuatorSample k (and ControlSample k) came,
/// or until `until` (tick k+1). Late samples of older steps are discarded;
/// the latency of a late ActuatorSample is still recorded in `late_hist`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn await_step<RC: Rx<ControlSample>, RA: Rx<ActuatorSample>>(
    rx_ctrl: &mut RC,
    rx_act: &mut RA,
    k: u64,
    until: u64,
    strategy: ipc::WaitStrategy,
    c: &mut Counters,
    late_hist: &mut LatencyHist,
    rows: &mut RowBuf,
) -> Result<Await, IpcError> {
    let mut got = Await {
        ctrl: None,
        act: None,
        recv_ns: 0,
    };
    let mut polls: u64 = 0;
    loop {
        while let Some(cs) = rx_ctrl.try_recv()? {
            c.last_ctrl_seen = mono_ns();
            check_end(&cs.header, Role::Ctrl, k)?;
            if cs.header.is_ping() {
                continue;
            }
            if cs.header.k == k {
                got.ctrl = Some(cs);
            } else if cs.header.k < k && rows.fill_ctrl(&cs) {
                c.ctrl_record_missing -= 1;
            }
        }
        while let Some(act) = rx_act.try_recv()? {
            let now = mono_ns();
            c.last_act_seen = now;
            check_end(&act.header, Role::Actuator, k)?;
            if act.header.is_ping() {
                continue;
            }
            if act.header.k == k {
                got.act = Some(act);
                got.recv_ns = now;
            } else if act.header.k < k {
                c.late_samples += 1;
                late_hist.record(now.saturating_sub(act.header.stamps.plant_send_ns));
            } else {
                return Err(IpcError::Sequence {
                    peer: Role::Actuator,
                    what: "ActuatorSample",
                    expected: k,
                    got: act.header.k,
                });
            }
        }
        if got.act.is_some() && got.ctrl.is_some() {
            return Ok(got);
        }
        let now = mono_ns();
        if now >= until {
            return Ok(got);
        }
        polls += 1;
        if strategy.block && polls > strategy.yields {
            let left = std::time::Duration::from_nanos((until - now).min(1_000_000));
            rx_act.block(left)?;
        } else if strategy.yield_phase && polls > strategy.spins {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

/// Send [`PINGS`] pings around the ring, one at a time, each awaited (with
/// the peer timeout): afterwards all three processes are in their loops
/// with warm caches and page tables. The models are not stepped.
fn warm_up<TX: Tx<PlantSample>, RC: Rx<ControlSample>, RA: Rx<ActuatorSample>>(
    tx: &mut TX,
    rx_ctrl: &mut RC,
    rx_act: &mut RA,
    opts: &IpcOptions,
    act_pid: u32,
    n: usize,
) -> Result<(), IpcError> {
    let waiter = Waiter::new(opts);
    for i in 0..PINGS {
        tx.send_with(|p| {
            p.header.k = i;
            p.header.n = n as u32;
            p.header.flags = flags::PING;
        })?;
        loop {
            let a = waiter.recv(
                rx_act,
                ipc::Expect {
                    peer: Role::Actuator,
                    pid: act_pid,
                    what: "warm-up ActuatorSample",
                    k: i,
                },
            )?;
            check_end(&a.header, Role::Actuator, 0)?;
            if a.header.is_ping() && a.header.k == i {
                break;
            }
        }
        while let Some(c) = rx_ctrl.try_recv()? {
            check_end(&c.header, Role::Ctrl, 0)?;
        }
    }
    Ok(())
}

/// An END from a peer aborts the run.
#[inline]
fn check_end(h: &Header, peer: Role, k: u64) -> Result<(), IpcError> {
    if h.is_end() {
        return Err(IpcError::from_abort(peer, k, h.flags));
    }
    Ok(())
}

/// The error naming the peer that went silent for the grace period.
#[cold]
fn silent_peer(
    c: &Counters,
    now: u64,
    grace_ns: u64,
    ctrl_pid: u32,
    act_pid: u32,
    k: u64,
    grace_s: f64,
) -> IpcError {
    let died = |peer, pid| IpcError::PeerDied {
        peer,
        pid,
        what: "ActuatorSample",
        k,
    };
    if !process_alive(ctrl_pid) {
        return died(Role::Ctrl, ctrl_pid);
    }
    if !process_alive(act_pid) {
        return died(Role::Actuator, act_pid);
    }
    let peer = if now.saturating_sub(c.last_ctrl_seen) >= grace_ns {
        Role::Ctrl
    } else {
        Role::Actuator
    };
    IpcError::Timeout {
        peer,
        what: if peer == Role::Ctrl {
            "ControlSample"
        } else {
            "ActuatorSample"
        },
        k,
        timeout: std::time::Duration::from_secs_f64(grace_s),
    }
}

/// The real-time table printed after the summary (µs).
pub fn table(extra: &BTreeMap<String, serde_json::Value>) -> String {
    let mut s = String::new();
    let us = |v: &serde_json::Value, q: &str| v[q].as_u64().unwrap_or(0) as f64 / 1000.0;
    if let Some(lat) = extra.get("latency") {
        s += &format!(
            "{:<26} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
            "histogram [µs]", "p50", "p90", "p99", "p99.9", "p99.99", "max", "count"
        );
        for name in HISTS {
            let v = &lat[format!("{name}_ns")];
            s += &format!(
                "{:<26} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>10}\n",
                name,
                us(v, "p50"),
                us(v, "p90"),
                us(v, "p99"),
                us(v, "p999"),
                us(v, "p9999"),
                us(v, "max"),
                v["count"].as_u64().unwrap_or(0)
            );
        }
    }
    let g = |k: &str| extra.get(k).cloned().unwrap_or(serde_json::Value::Null);
    s += &format!(
        "rate {} Hz   deadline misses {} (rate {})   late samples {}   real-time factor {}   allocations after warm-up {}",
        g("rate_hz"),
        g("deadline_misses"),
        g("miss_rate"),
        g("late_samples"),
        g("real_time_factor"),
        g("alloc")
    );
    s
}

/// Where the `.hgrm` files go (for the message).
pub fn hgrm_note(dir: &Path) -> String {
    format!(
        "wrote {}/*.hgrm ({} histograms)",
        dir.display(),
        HISTS.len()
    )
}
