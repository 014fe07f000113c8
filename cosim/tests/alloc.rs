//! Zero allocations in our own per-step code after warm-up: the three
//! models composed (plant, controller, actuator, noise, switching), the
//! latency histograms and the trace statistics, under a counting global
//! allocator. A canary allocation inside each measured window proves that
//! the window counts: exactly one allocation is seen, the canary's.

use cosim::{Next, Simulation};
use shared_types::record::hist::LatencyHist;
use shared_types::runtime::alloc_count::{ipc_scope, AllocSnapshot, CountingAlloc};
use shared_types::runtime::clock::mono_ns;
use shared_types::{Overrides, TraceStats};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn counting_allocator_counts_and_attributes() {
    let before = AllocSnapshot::now();
    let v = std::hint::black_box(Box::new(1u8));
    drop(v);
    let w = ipc_scope(|| std::hint::black_box(Box::new(5u64)));
    drop(w);
    let d = AllocSnapshot::since(before);
    assert_eq!((d.ours, d.ipc), (1, 1), "{d:?}");
}

#[test]
fn model_loop_allocates_nothing_after_warm_up() {
    for name in ["example2", "example1-noise0.1"] {
        let s = cosim::load_scenario(
            name,
            &Overrides {
                duration: Some(if name == "example2" { 20.0 } else { 2.0 }),
                ..Default::default()
            },
        )
        .expect("scenario");
        let mut sim = Simulation::new(&s).expect("builds");
        let mut lat = LatencyHist::new();
        let mut stats = TraceStats::new(s.sim.duration);
        // warm-up: the first 1000 steps
        for _ in 0..1000 {
            if let Next::Row(r) = sim.next_row() {
                stats.add(r);
            }
        }
        let before = AllocSnapshot::now();
        // The canary: the one allocation the window must count.
        drop(std::hint::black_box(Box::new(1u8)));
        let mut rows = 0u64;
        loop {
            let t0 = mono_ns();
            match sim.next_row() {
                Next::Row(r) => {
                    stats.add(r);
                    rows += 1;
                }
                Next::End(None) => break,
                Next::End(Some(d)) => panic!("{name} diverged: {d}"),
            }
            lat.record_correct(mono_ns() - t0, 1_000);
        }
        let d = AllocSnapshot::since(before);
        assert!(rows > 10_000, "{name}: {rows}");
        assert_eq!(
            d.ours, 1,
            "{name}: the canary and no allocation in the loop: {d:?}"
        );
    }
}
