//! Fuzzing of everything a user hands in: scenario files, plant
//! expressions, `--switching` specs and schedule files, `--latency` specs
//! (with their `.hgrm` files and replay folders), the run folders that
//! `cosim plot` and `cosim recover` read, and the figures drawn from them.
//!
//! Each target is a proptest over a structure-aware generator (valid
//! material mutated at the byte, value and cell level, numeric extremes,
//! awkward text) and random bytes, calling the same library functions as
//! the command line, in this process. Every input must be accepted or
//! refused with a one-line error; nothing may panic; a case that runs
//! longer than `COSIM_FUZZ_HANG_SECS` (default 60) aborts the process,
//! naming the target and printing the input. A failing input is counted
//! and the run goes on (the first is shrunk and shown). `COSIM_FUZZ_CASES`
//! sets the inputs per target (a few hundred by default, so that `cargo
//! test` runs this file in seconds; at least one), `COSIM_FUZZ_MAX_SECS` a
//! time limit per target, `COSIM_FUZZ_THREADS` its workers (default 1),
//! `COSIM_FUZZ_SEED` the seed of the generators (default
//! [`DEFAULT_SEED`]: the same inputs on every run; each target and worker
//! draws from its own stream of it; printed with the result);
//! `scripts/fuzz.sh` runs a million of each, on every CPU. Every case
//! works in a folder of its own, removed after it.

mod gen;
mod material;
mod targets;

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

/// Cases per target: `COSIM_FUZZ_CASES`, else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("COSIM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(default)
}

/// The seed of the generators when `COSIM_FUZZ_SEED` is not set.
const DEFAULT_SEED: u64 = 0x00c0_51e7;

/// The seed of the generators: `COSIM_FUZZ_SEED`, else [`DEFAULT_SEED`].
fn seed() -> u64 {
    match std::env::var("COSIM_FUZZ_SEED") {
        Ok(v) => v
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("COSIM_FUZZ_SEED `{v}`: expected a whole number")),
        Err(_) => DEFAULT_SEED,
    }
}

/// The generator stream of worker `worker` of target `name` under `seed`:
/// 32 bytes of splitmix64 over the three.
fn rng(seed: u64, name: &str, worker: usize) -> TestRng {
    let mut x = name.bytes().fold(seed ^ 0x9e37_79b9_7f4a_7c15, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    }) ^ (worker as u64).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    let mut bytes = [0u8; 32];
    for chunk in bytes.chunks_mut(8) {
        x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = x;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        chunk.copy_from_slice(&(z ^ (z >> 31)).to_le_bytes());
    }
    TestRng::from_seed(RngAlgorithm::ChaCha, &bytes)
}

/// The time limit of a target, `COSIM_FUZZ_MAX_SECS` [s]: it stops
/// there with fewer inputs than asked if need be (and says how many).
fn max_secs() -> Option<f64> {
    std::env::var("COSIM_FUZZ_MAX_SECS")
        .ok()
        .and_then(|v| v.trim().parse().ok())
}

/// Panics unless `msg` is a non-empty error of one line.
pub fn one_line(what: &str, msg: &str) {
    assert!(
        !msg.trim().is_empty() && !msg.contains('\n') && !msg.contains('\r'),
        "{what}: refused with an error that is not one line: {msg:?}"
    );
}

/// The case being run on each thread: (thread, target, start, input).
type Running = Vec<(std::thread::ThreadId, &'static str, Instant, String)>;

fn running() -> &'static Mutex<Running> {
    static R: OnceLock<Mutex<Running>> = OnceLock::new();
    R.get_or_init(|| {
        let limit = std::env::var("COSIM_FUZZ_HANG_SECS")
            .ok()
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(60u64);
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(500));
            let now = Instant::now();
            if let Ok(r) = running().lock() {
                for (_, target, start, input) in r.iter() {
                    if now.duration_since(*start) > Duration::from_secs(limit) {
                        // Straight to the file descriptor: the test
                        // harness captures `eprintln!` of this thread.
                        use std::io::Write;
                        let _ = writeln!(
                            std::io::stderr(),
                            "fuzz target {target}: one case ran longer than {limit} s (a hang); input:\n{input}"
                        );
                        std::process::abort();
                    }
                }
            }
        });
        Mutex::new(Vec::new())
    })
}

/// Marks the case of this thread as running until dropped.
struct Watch;

impl Watch {
    fn start(target: &'static str, input: String) -> Watch {
        let id = std::thread::current().id();
        if let Ok(mut r) = running().lock() {
            r.retain(|e| e.0 != id);
            r.push((id, target, Instant::now(), input));
        }
        Watch
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        let id = std::thread::current().id();
        if let Ok(mut r) = running().lock() {
            r.retain(|e| e.0 != id);
        }
    }
}

/// Worker threads per target: `COSIM_FUZZ_THREADS`, else 1.
fn threads() -> usize {
    std::env::var("COSIM_FUZZ_THREADS")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .filter(|&t| t >= 1)
        .unwrap_or(1)
}

/// Run target `name`: `cases(default)` inputs of the generator `strategy`
/// through `test` (which panics on a failure), each under the hang watch,
/// for at most [`max_secs`], on [`threads`] workers (each with its own
/// generator stream of [`seed`]). A failing input is counted and the run
/// goes on; the first one is shrunk the way proptest shrinks. Prints the
/// inputs, the time, the rate, the failures and the seed (the line
/// `scripts/fuzz.sh` reads), then panics if any failed, or if no input ran
/// (or fewer than asked without a time limit).
fn fuzz<S>(
    name: &'static str,
    default: u32,
    strategy: impl Fn() -> S + Sync,
    test: impl Fn(&S::Value) + Sync,
) where
    S: Strategy,
    S::Value: std::fmt::Debug,
{
    use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
    let n = cases(default);
    assert!(
        n >= 1,
        "fuzz {name}: COSIM_FUZZ_CASES=0 runs nothing; ask for at least one"
    );
    let seed = seed();
    let workers = threads();
    let budget = max_secs();
    let start = Instant::now();
    let claimed = AtomicU32::new(0);
    let done = AtomicU32::new(0);
    let failures = AtomicU64::new(0);
    let first: Mutex<Option<(String, String)>> = Mutex::new(None);
    let work = |index: usize| {
        let strategy = strategy();
        let mut runner = TestRunner::new_with_rng(
            Config {
                failure_persistence: None,
                ..Config::default()
            },
            rng(seed, name, index),
        );
        let fails = |v: &S::Value| -> Option<String> {
            let _w = Watch::start(name, format!("{v:?}"));
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| test(v)))
                .err()
                .map(|p| panic_message(p.as_ref()))
        };
        loop {
            if budget.is_some_and(|b| start.elapsed().as_secs_f64() >= b) {
                break;
            }
            if claimed
                .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |c| {
                    (c < n).then_some(c + 1)
                })
                .is_err()
            {
                break;
            }
            let mut tree = strategy
                .new_tree(&mut runner)
                .unwrap_or_else(|e| panic!("fuzz {name}: the generator gave up: {e}"));
            let failed = fails(&tree.current());
            done.fetch_add(1, Ordering::Relaxed);
            let Some(msg) = failed else {
                continue;
            };
            failures.fetch_add(1, Ordering::Relaxed);
            let shrink_it = first.lock().map(|f| f.is_none()).unwrap_or(false);
            if shrink_it {
                let found = shrink(&mut tree, msg, &fails);
                if let Ok(mut f) = first.lock() {
                    f.get_or_insert(found);
                }
            }
        }
    };
    std::thread::scope(|scope| {
        let work = &work;
        let handles: Vec<_> = (0..workers).map(|i| scope.spawn(move || work(i))).collect();
        for h in handles {
            if let Err(p) = h.join() {
                std::panic::resume_unwind(p);
            }
        }
    });
    let secs = start.elapsed().as_secs_f64();
    let done = done.into_inner();
    let failures = failures.into_inner();
    remove_case_root(name);
    println!(
        "fuzz-result {name} inputs={done} of={n} secs={secs:.1} rate={:.0} failures={failures} threads={workers} seed={seed}",
        f64::from(done) / secs.max(1e-9)
    );
    if let Some((input, msg)) = first.into_inner().ok().flatten() {
        panic!(
            "fuzz {name} (seed {seed}): {failures} of {done} inputs failed; the first, shrunk: {input}\n{msg}"
        );
    }
    assert!(done >= 1, "fuzz {name}: no input ran");
    assert!(
        budget.is_some() || done == n,
        "fuzz {name}: {done} of {n} inputs ran"
    );
}

/// Shrink the failing input of `tree` (failing with `msg`) as proptest
/// does: simplify while it fails, complicate when it passes; at most 4096
/// steps or 60 s. Returns the smallest failing input and its failure.
fn shrink<T>(
    tree: &mut T,
    mut msg: String,
    fails: &impl Fn(&T::Value) -> Option<String>,
) -> (String, String)
where
    T: ValueTree,
    T::Value: std::fmt::Debug,
{
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut best = format!("{:?}", tree.current());
    let mut more = tree.simplify();
    let mut steps = 0;
    while more && steps < 4096 && Instant::now() < deadline {
        steps += 1;
        let v = tree.current();
        more = match fails(&v) {
            Some(m) => {
                (best, msg) = (format!("{v:?}"), m);
                tree.simplify()
            }
            None => tree.complicate(),
        };
    }
    (best, msg)
}

/// The message of a panic payload.
fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "a panic without a message".to_string())
}

/// The temp folder of this test process.
fn case_root() -> PathBuf {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| std::env::temp_dir().join(format!("cosim-fuzz-{}", std::process::id())))
        .clone()
}

/// Remove the (empty) folder of `target`, and the temp folder of this
/// process once no target (and no material) uses it.
fn remove_case_root(target: &str) {
    let _ = std::fs::remove_dir(case_root().join(target));
    let _ = std::fs::remove_dir(case_root().join("material"));
    let _ = std::fs::remove_dir(case_root());
}

/// An empty folder for one case of `target`, of its own: no other case,
/// worker or test shares it. Removed with what it holds when dropped (also
/// when the case panicked).
fn case_dir(target: &str) -> tempfile::TempDir {
    let parent = case_root().join(target);
    std::fs::create_dir_all(&parent).expect("case folder");
    tempfile::Builder::new()
        .prefix("case-")
        .tempdir_in(&parent)
        .expect("case folder")
}

/// One `#[test]` a target: its name (the test's, and its folder's), its
/// default cases, and its module under `targets`.
macro_rules! fuzz_targets {
    ($($name:ident: $cases:expr => $module:ident,)*) => {$(
        #[test]
        fn $name() {
            fuzz(
                stringify!($name),
                $cases,
                targets::$module::input,
                targets::$module::run,
            );
        }
    )*};
}

fuzz_targets! {
    scenario_files: 300 => scenario,
    plant_expressions: 600 => expr,
    switching_specs: 600 => switching,
    latency_specs: 300 => latency,
    plot_folders: 150 => plot,
    recover_folders: 200 => recover,
    figures: 60 => figures,
}

/// Found by the fuzzing (`scripts/fuzz.sh`, whose profile checks
/// overflows): a trace whose second time is 1e308 made the step 1e308 s,
/// and j · dt in ns overflowed u64 in the figure of latency over time.
#[test]
fn plot_folder_with_a_huge_step() {
    use targets::latency::{File, Json};
    let _done = RemoveRoot("plot_folders");
    targets::plot::run(&targets::plot::Input::Run {
        trace: Some(File::Cells(
            vec![],
            vec![gen::Edit::Number(1438597104, "1e308")],
        )),
        summary: Some((true, Json(vec![], vec![]))),
        timing: Some(File::Cells(vec![], vec![])),
        hgrms: vec![],
        draw: None,
    });
}

/// Runs [`remove_case_root`] when dropped (a test outside [`fuzz`]).
struct RemoveRoot(&'static str);

impl Drop for RemoveRoot {
    fn drop(&mut self) {
        remove_case_root(self.0);
    }
}
