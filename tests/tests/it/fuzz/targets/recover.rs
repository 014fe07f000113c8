//! The folders `cosim recover` reads: `record.bin` of a finished, an
//! unfinished (killed) and a real-time run, with header fields and slot
//! words overwritten (committed rows beyond the file, capacities and
//! orders that overflow, NaN bit patterns, presence words at their
//! extremes), truncated, extended or random. A refusal is one line; a
//! recovered folder must be readable by `cosim plot` and by the replay
//! (`--latency replay:DIR` with the scenario the record was made of: a
//! refusal is one line, and the recovered folder of an unedited record
//! replays to its own trace, byte for byte).

use crate::fuzz::gen::{self, BinEdit};
use crate::fuzz::material;
use proptest::prelude::*;

/// One record.
#[derive(Debug, Clone)]
pub enum Input {
    /// Material log `seed` with binary edits.
    Edited(usize, Vec<BinEdit>),
    /// Random bytes.
    Bytes(Vec<u8>),
}

/// The generator.
pub fn input() -> impl Strategy<Value = Input> {
    prop_oneof![
        12 => (any::<usize>(), proptest::collection::vec(gen::bin_edit(), 0..6))
            .prop_map(|(i, e)| Input::Edited(i, e)),
        1 => proptest::collection::vec(any::<u8>(), 0..6000).prop_map(Input::Bytes),
    ]
}

/// Write record.bin, recover, and read back what recovery wrote.
pub fn run(input: &Input) {
    let dir = crate::fuzz::case_dir("recover_folders");
    let logs = material::logs();
    let bytes = match input {
        Input::Edited(i, edits) => gen::bin_edited(&logs[*i % logs.len()], edits),
        Input::Bytes(b) => b.clone(),
    };
    std::fs::write(dir.path().join("record.bin"), bytes).expect("write record.bin");
    let r = match cosim::launch::recover(dir.path()) {
        Ok(r) => r,
        Err(e) => return crate::fuzz::one_line("cosim recover", &e),
    };
    let trace = shared_types::record::trace::read_trace(&dir.path().join("trace.csv"))
        .unwrap_or_else(|e| panic!("recovered trace.csv does not read back: {e}"));
    assert_eq!(trace.rows.len() as u64, r.committed, "recovered rows");
    let timing = shared_types::record::timing::read(&dir.path().join("timing.csv"))
        .unwrap_or_else(|e| panic!("recovered timing.csv does not read back: {e}"));
    assert_eq!(timing.len() as u64, r.committed, "recovered timing rows");
    shared_types::record::Summary::read(dir.path())
        .unwrap_or_else(|e| panic!("recovered summary.json does not read back: {e}"));
    if let Err(e) = cosim::plot::run_figures(dir.path()) {
        panic!("cosim plot refuses a recovered folder: {e:#}");
    }
    if let Input::Edited(i, edits) = input {
        replay(
            dir.path(),
            material::log_scenario(*i % logs.len()),
            edits.is_empty(),
        );
    }
}

/// Replay the recovered folder `dir` with scenario `v`: a refusal is one
/// line; the folder of an unedited record (`exact`) replays, to its trace.
fn replay(dir: &std::path::Path, v: &shared_types::Valid, exact: bool) {
    let spec = format!("replay:{}", dir.display());
    let cfg = plant_proc::WorldConfig {
        actuation: Some(shared_types::latency::Actuation::Arrival),
        latency: spec.parse().unwrap_or_else(|e| panic!("{spec}: {e}")),
    };
    let out = crate::fuzz::case_dir("recover_folders");
    match cosim::run_in_process(v, &cfg, out.path()) {
        Err(e) => {
            assert!(
                !exact,
                "the replay refuses the recovered folder of an unedited record: {e:#}"
            );
            crate::fuzz::one_line("the replay of a recovered folder", &format!("{e:#}"));
        }
        Ok(_) if exact => {
            let read = |p: &std::path::Path| {
                std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            };
            assert!(
                read(&out.path().join("trace.csv")) == read(&dir.join("trace.csv")),
                "the replay of an unedited record differs from its recovered trace"
            );
        }
        Ok(_) => {}
    }
}
