//! The world step against hand-computed values: an input acts from the
//! moment it arrives (piecewise drift over the step), a sample arriving at
//! exactly t_{k+1} acts in step k+1, an older sample arriving after a newer
//! one is ignored, and ideal actuation uses u_k over the whole step.
//!
//! Plant: linear1, dx1 = (−x1 + u) dt, no noise, dt = 1 ms.

use plant_proc::{World, WorldConfig};
use shared_types::latency::{Actuation, LatencySpec};
use shared_types::record::{ActuatorRecord, RowAssembler};
use shared_types::Overrides;

fn world(actuation: Actuation) -> (World, RowAssembler) {
    let s = shared_types::scenario::load("linear1", &Overrides::default()).expect("linear1");
    let w = World::new(
        &s,
        &WorldConfig {
            actuation: Some(actuation),
            latency: LatencySpec::default(),
        },
    )
    .expect("world");
    let rows = RowAssembler::new(1, s.sim.dt, w.dt_ns());
    (w, rows)
}

/// Actuator sample `j` (u = v = `u`, ς = 0) arriving at `at_ns` [ns from t_0].
fn deliver(w: &mut World, rows: &mut RowAssembler, j: u64, u: f64, at_ns: u64) {
    let a = ActuatorRecord { u, varsigma: 0.0 };
    w.actuator(j, &a, u, false, Some((at_ns, 0)), rows);
}

/// Step 0, in which actuator sample 0 (u = `u`) arrives at `at_ns`.
fn step_0_with(w: &mut World, rows: &mut RowAssembler, u: f64, at_ns: u64) {
    w.begin().expect("finite").expect("step 0");
    deliver(w, rows, 0, u, at_ns);
    w.finish(rows).expect("finite");
}

/// x after one more `begin`.
fn x_now(w: &mut World) -> f64 {
    w.begin().expect("finite").expect("a step").x[0]
}

const X0: f64 = 0.1;

#[test]
fn an_input_acts_from_its_arrival() {
    let (mut w, mut rows) = world(Actuation::Arrival);
    let b = w.begin().expect("ok").expect("step 0");
    assert_eq!(b.x[0], X0);
    deliver(&mut w, &mut rows, 0, 2.0, 400_000);
    w.finish(&mut rows).expect("finite");
    // [0, 0.4 ms) with u = 0 (nothing before), [0.4 ms, 1 ms) with u = 2.
    let mut inc = (-X0 + 0.0) * (400_000f64 / 1e9);
    inc += (-X0 + 2.0) * (600_000f64 / 1e9);
    assert_eq!(x_now(&mut w), X0 + inc);
    rows.finish(); // no ControlSample was delivered: end the run
    let r = rows.pop().expect("row 0");
    assert_eq!(r.act.map(|a| a.u), Some(2.0));
}

#[test]
fn an_arrival_at_exactly_the_next_tick_acts_in_the_next_step() {
    let (mut w, mut rows) = world(Actuation::Arrival);
    step_0_with(&mut w, &mut rows, 2.0, 1_000_000);
    // Step 0: nothing arrived, u = 0 over the whole step.
    let x1 = X0 + (-X0 + 0.0) * 1e-3;
    assert_eq!(x_now(&mut w), x1);
    w.finish(&mut rows).expect("finite");
    // Step 1: u_0 = 2 from its start, over the whole step.
    assert_eq!(x_now(&mut w), x1 + (-x1 + 2.0) * 1e-3);
}

#[test]
fn an_older_sample_arriving_after_a_newer_one_is_ignored() {
    let (mut w, mut rows) = world(Actuation::Arrival);
    w.begin().expect("ok");
    w.finish(&mut rows).expect("finite");
    let x1 = x_now(&mut w);
    // In step 1: sample 1 (u = 3) at 1.2 ms, then the late sample 0 (u = 5).
    deliver(&mut w, &mut rows, 1, 3.0, 1_200_000);
    deliver(&mut w, &mut rows, 0, 5.0, 1_500_000);
    w.finish(&mut rows).expect("finite");
    let mut inc = (-x1 + 0.0) * (200_000f64 / 1e9);
    inc += (-x1 + 3.0) * (800_000f64 / 1e9);
    assert_eq!(x_now(&mut w), x1 + inc);
    // Both samples are in the record, in their own rows.
    rows.finish();
    assert_eq!(rows.pop().expect("row 0").act.map(|a| a.u), Some(5.0));
    let r1 = rows.pop().expect("row 1");
    assert_eq!(r1.act.map(|a| a.u), Some(3.0));
}

#[test]
fn ideal_actuation_uses_u_k_over_the_whole_step() {
    let (mut w, mut rows) = world(Actuation::Ideal);
    step_0_with(&mut w, &mut rows, 2.0, 999_999);
    assert_eq!(x_now(&mut w), X0 + (-X0 + 2.0) * 1e-3);
}

#[test]
fn a_bad_input_stops_the_step_where_it_arrives() {
    let (mut w, mut rows) = world(Actuation::Arrival);
    w.begin().expect("ok");
    w.finish(&mut rows).expect("finite");
    w.begin().expect("ok");
    // u_0 = 1e9 (above the limit of 1e6) arrives late, in step 1.
    let a = ActuatorRecord {
        u: 1e9,
        varsigma: 0.0,
    };
    w.actuator(0, &a, 0.0, false, Some((1_100_000, 0)), &mut rows);
    let d = w.finish(&mut rows).expect_err("diverges");
    assert_eq!((d.k, d.signal.to_string()), (1, "u".to_string()));
}
