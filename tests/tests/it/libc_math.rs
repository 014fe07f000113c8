//! The three process binaries import none of the C library's transcendental
//! functions: the models' math is the pure-Rust `libm` crate's, so their
//! bits do not depend on the host (docs/MODEL.md, "The math library").
//!
//! Reads `nm -D --undefined-only` of the built `plant-proc`, `ctrl-proc`
//! and `hysteresis-proc`; skipped, with the reason printed, where `nm` is
//! not installed. The imports dependencies keep outside the models are
//! listed in [`ALLOWED`] with the reason. And the trace does not change when
//! glibc picks other implementations of its functions for the CPU.

use cosim_tests::{bins, cosim_bin, Scratch};
use std::path::Path;
use std::process::Command;

/// The C library's transcendental functions (each also in its `f` and `l`
/// forms): none may be imported.
const TRANSCENDENTAL: &[&str] = &[
    "sin", "cos", "tan", "sincos", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
    "asinh", "acosh", "atanh", "exp", "exp2", "exp10", "expm1", "log", "log1p", "log2", "log10",
    "logb", "pow", "pow10", "cbrt", "hypot", "erf", "erfc", "tgamma", "lgamma", "lgamma_r", "j0",
    "j1", "jn", "y0", "y1", "yn",
];

/// (binary, symbol, why): imports a dependency needs outside the models.
const ALLOWED: &[(&str, &str, &str)] = &[
    (
        "plant-proc",
        "log2",
        "hdrhistogram 7.5 `iter_quantiles` (`.hgrm` percentile rows, \
         ⌊log2(1/(1−q))⌋ halvings): real-time output only, never the trace",
    ),
    ("plant-proc", "pow", TOKIO_POW),
    ("ctrl-proc", "pow", TOKIO_POW),
    ("hysteresis-proc", "pow", TOKIO_POW),
];

/// Why `pow` is there: the zenoh transport runs on tokio, whose
/// multi-thread scheduler keeps an exponentially weighted mean of its task
/// poll times (`tokio/src/runtime/scheduler/multi_thread/stats.rs`,
/// `f64::powf`): scheduling only, never the trace.
const TOKIO_POW: &str = "tokio (zenoh's runtime): its scheduler's poll-time EWMA";

/// Undefined dynamic symbols of `bin`, without their version (`pow@GLIBC_2.29` → `pow`).
/// None if `nm` cannot be run.
fn undefined(bin: &Path) -> Option<Vec<String>> {
    let out = Command::new("nm")
        .args(["-D", "--undefined-only"])
        .arg(bin)
        .output()
        .ok()?;
    assert!(
        out.status.success(),
        "nm -D --undefined-only {} failed: {}",
        bin.display(),
        String::from_utf8_lossy(&out.stderr).trim()
    );
    Some(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| l.split_whitespace().last())
            .map(|s| s.split('@').next().unwrap_or(s).to_string())
            .collect(),
    )
}

fn is_transcendental(sym: &str) -> bool {
    TRANSCENDENTAL.iter().any(|t| {
        sym == *t
            || sym
                .strip_prefix(t)
                .is_some_and(|rest| rest == "f" || rest == "l" || rest == "f_r" || rest == "l_r")
    })
}

#[test]
fn process_binaries_import_no_c_library_transcendental_function() {
    if Command::new("nm").arg("--version").output().is_err() {
        println!("skipped: `nm` (binutils) is not installed, so the imports cannot be listed");
        return;
    }
    let b = bins();
    let mut bad = Vec::new();
    for (name, path) in [
        ("plant-proc", &b.plant),
        ("ctrl-proc", &b.ctrl),
        ("hysteresis-proc", &b.act),
    ] {
        let syms = undefined(path).expect("nm ran for --version");
        assert!(
            syms.iter().any(|s| s == "write" || s == "malloc"),
            "{name}: nm listed no libc import at all ({} symbols): is it dynamically linked?",
            syms.len()
        );
        let found: Vec<&String> = syms.iter().filter(|s| is_transcendental(s)).collect();
        println!("{name}: imports {found:?}");
        for s in found {
            if !ALLOWED.iter().any(|(b, a, _)| *b == name && a == s) {
                bad.push(format!("{name} imports `{s}`"));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "C library transcendental functions in the process binaries (route them through the libm crate): {}",
        bad.join(", ")
    );
}

#[test]
fn the_symbol_filter_knows_the_c_names() {
    for s in [
        "sin",
        "sinf",
        "cosl",
        "pow",
        "log1p",
        "lgamma_r",
        "lgammaf_r",
        "expm1f",
    ] {
        assert!(is_transcendental(s), "{s}");
    }
    for s in [
        "sinus", "floor", "sqrt", "fmod", "logging", "write", "powerpc",
    ] {
        assert!(!is_transcendental(s), "{s}");
    }
}

/// glibc chooses its sin, exp, pow … by CPU (on x86_64, variants that use
/// FMA where the CPU has it), and they differ in last bits: before the
/// models used `libm`, `example2` parted at step 518 between a plain run
/// and one with those variants disabled. The trace must be the same bytes
/// either way. (Where the tunable changes nothing, or there is no glibc,
/// the two runs are equal anyway.)
#[test]
fn the_trace_does_not_depend_on_the_cpu_variant_glibc_picks() {
    let dir = Scratch::new("glibc-variants");
    let run = |name: &str, tunables: Option<&str>| -> Vec<u8> {
        let out = dir.join(name);
        let mut c = Command::new(cosim_bin());
        c.args(["sim", "--scenario", "example2", "--duration", "5", "--out"])
            .arg(&out);
        if let Some(t) = tunables {
            c.env("GLIBC_TUNABLES", t);
        }
        let o = c.output().expect("cannot run cosim");
        assert!(
            o.status.success(),
            "cosim sim ({name}): {}",
            String::from_utf8_lossy(&o.stderr).trim()
        );
        std::fs::read(out.join("trace.csv")).expect("trace.csv")
    };
    let plain = run("plain", None);
    let no_fma = run("no-fma", Some("glibc.cpu.hwcaps=-AVX2,-FMA"));
    assert_eq!(plain.len(), no_fma.len(), "trace lengths");
    assert!(
        plain == no_fma,
        "the trace depends on glibc's CPU variant: first difference at byte {}",
        plain
            .iter()
            .zip(&no_fma)
            .position(|(a, b)| a != b)
            .unwrap_or(0)
    );
}
