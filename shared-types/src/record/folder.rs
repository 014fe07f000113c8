//! A run owns its folder: before a run writes into `DIR`, [`claim`] makes
//! sure that no earlier run's files are left there to be mistaken for its
//! own (a shorter run beside the figures of a longer one).
//!
//! Data path: `cosim sim` and `plant-proc` call [`claim`] before the
//! record is created; it removes the files of `DIR` that a run or
//! `cosim plot` writes (`is_run_file`) and the caller prints one line
//! naming them ([`replaced_note`]). Anything else in the folder (the
//! supervisor's `launch.log`, the user's own files, links, sub-folders) is
//! left alone. The folder of the run being replayed is refused: the
//! replay reads it.

use super::RecordError;
use std::path::Path;

/// The files of a run folder that a run writes, by exact name.
const RUN_FILES: [&str; 5] = [
    super::log::LOG_FILE,
    "trace.csv",
    "timing.csv",
    "summary.json",
    crate::scenario::RUN_SCENARIO_FILE,
];

/// The figures `cosim plot` draws into a run folder (`cosim/src/plot/run.rs`),
/// each as `NAME.svg` and `NAME.png`; `x<i>`, `theta<i>` and `hgrm_<stem>`
/// are families.
const FIGURES: [&str; 7] = ["y_yd", "z1", "iota", "sigma", "v", "u", "hysteresis"];

/// Whether a file named `name` in a run folder is one that a run (or
/// `cosim plot` on it) writes: `record.bin`, `trace.csv`, `timing.csv`,
/// `summary.json`, `scenario.toml`, the histograms `*.hgrm`, and the run figures as
/// `.svg`/`.png`.
pub(crate) fn is_run_file(name: &str) -> bool {
    if RUN_FILES.contains(&name) {
        return true;
    }
    if let Some(stem) = name.strip_suffix(".hgrm") {
        return !stem.is_empty();
    }
    let Some(stem) = name
        .strip_suffix(".svg")
        .or_else(|| name.strip_suffix(".png"))
    else {
        return false;
    };
    let numbered = |prefix: &str| {
        stem.strip_prefix(prefix)
            .is_some_and(|i| !i.is_empty() && i.bytes().all(|b| b.is_ascii_digit()))
    };
    FIGURES.contains(&stem)
        || stem == "latency"
        || numbered("x")
        || numbered("theta")
        || stem.strip_prefix("hgrm_").is_some_and(|s| !s.is_empty())
}

/// Make `dir` this run's folder: the files an earlier run wrote there
/// (`is_run_file`, regular files only) are removed, so that nothing of
/// it is left beside this run's files; their names are returned, for the
/// caller's one-line note. Anything else stays. Refused: a `dir` that is a
/// file, and the folder of the run being replayed (`replayed`), which the
/// replay reads.
pub fn claim(dir: &Path, replayed: Option<&Path>) -> Result<Vec<String>, RecordError> {
    let shown = crate::text::path(dir);
    let folder = |reason: String| RecordError::Folder {
        dir: shown.clone(),
        reason,
    };
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(_) if dir.exists() && !dir.is_dir() => return Err(folder("it is a file".into())),
        Err(e) => return Err(folder(e.to_string())),
    };
    if let Some(r) = replayed {
        let same = match (dir.canonicalize(), r.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        };
        if same {
            return Err(RecordError::ReplaysItself { dir: shown });
        }
    }
    let mut found = Vec::new();
    for e in entries {
        let e = e.map_err(|e| folder(e.to_string()))?;
        let Ok(name) = e.file_name().into_string() else {
            continue;
        };
        // A link or a folder of that name was put there by someone else.
        if is_run_file(&name) && e.file_type().is_ok_and(|t| t.is_file()) {
            found.push(name);
        }
    }
    found.sort();
    for name in &found {
        std::fs::remove_file(dir.join(name)).map_err(|e| {
            folder(format!(
                "cannot remove {}: {e}",
                crate::text::path(&dir.join(name))
            ))
        })?;
    }
    Ok(found)
}

/// The one-line note of what [`claim`] replaced, `None` if nothing.
pub fn replaced_note(dir: &Path, removed: &[String]) -> Option<String> {
    (!removed.is_empty()).then(|| {
        format!(
            "replaced the earlier run in {} ({})",
            crate::text::path(dir),
            list(removed)
        )
    })
}

/// "a, b, c" for a few names, "a, b, c, … (12 files)" for more.
fn list(names: &[String]) -> String {
    const SHOWN: usize = 4;
    let mut s = names[..names.len().min(SHOWN)].join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(", … ({} files)", names.len()));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::scratch;

    fn touch(dir: &Path, name: &str) {
        std::fs::write(dir.join(name), b"x").expect("write");
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .expect("read")
            .map(|e| e.expect("entry").file_name().into_string().expect("utf-8"))
            .collect();
        v.sort();
        v
    }

    #[test]
    fn the_run_files_are_known_by_name() {
        for f in [
            "record.bin",
            "trace.csv",
            "timing.csv",
            "summary.json",
            "loop_latency.hgrm",
            "loop_latency_co.hgrm",
            "y_yd.svg",
            "y_yd.png",
            "z1.png",
            "x1.svg",
            "x12.png",
            "theta3.svg",
            "iota.png",
            "sigma.svg",
            "v.png",
            "u.svg",
            "hysteresis.png",
            "latency.svg",
            "hgrm_loop_latency.png",
        ] {
            assert!(is_run_file(f), "{f}");
        }
        for f in [
            "launch.log",
            "notes.txt",
            "x.png",
            "xa.png",
            "theta.svg",
            "hgrm_.png",
            ".hgrm",
            "my_plot.png",
            "trace.csv.bak",
            "y_yd.pdf",
            "soak.csv",
            "mc.json",
        ] {
            assert!(!is_run_file(f), "{f}");
        }
    }

    #[test]
    fn a_new_or_empty_folder_is_claimed() {
        let s = scratch("folder-new");
        assert!(claim(&s.path().join("not-yet"), None)
            .expect("a new folder")
            .is_empty());
        assert!(!s.path().join("not-yet").exists(), "claim creates nothing");
        assert!(claim(s.path(), None).expect("an empty folder").is_empty());
        touch(s.path(), "launch.log");
        touch(s.path(), "notes.txt");
        assert!(claim(s.path(), None).expect("only other files").is_empty());
        assert_eq!(names(s.path()), ["launch.log", "notes.txt"]);
    }

    #[test]
    fn an_earlier_run_is_replaced_and_named_in_one_line() {
        let s = scratch("folder-replace");
        for f in ["trace.csv", "summary.json", "x1.png", "launch.log"] {
            touch(s.path(), f);
        }
        let gone = claim(s.path(), None).expect("replaced");
        assert_eq!(gone, ["summary.json", "trace.csv", "x1.png"]);
        assert_eq!(
            replaced_note(s.path(), &gone).expect("a note"),
            format!(
                "replaced the earlier run in {} (summary.json, trace.csv, x1.png)",
                s.path().display()
            )
        );
        assert_eq!(names(s.path()), ["launch.log"]);
        assert_eq!(replaced_note(s.path(), &[]), None);
    }

    #[test]
    fn many_files_are_listed_in_short() {
        let s = scratch("folder-many");
        for i in 1..=6 {
            touch(s.path(), &format!("x{i}.png"));
        }
        let gone = claim(s.path(), None).expect("replaced");
        let note = replaced_note(s.path(), &gone).expect("a note");
        assert!(
            note.contains("(x1.png, x2.png, x3.png, x4.png, … (6 files))"),
            "{note}"
        );
    }

    #[test]
    fn exactly_the_run_files_are_removed() {
        let s = scratch("folder-exact");
        let run = [
            "record.bin",
            "trace.csv",
            "timing.csv",
            "summary.json",
            "scenario.toml",
            "loop_latency.hgrm",
            "y_yd.svg",
            "y_yd.png",
            "theta2.png",
            "hgrm_tick_lateness.svg",
            "latency.png",
        ];
        let other = ["launch.log", "notes.txt", "my_plot.png", "soak.csv"];
        for f in run.iter().chain(&other) {
            touch(s.path(), f);
        }
        // A folder and a link named like run files belong to someone else.
        std::fs::create_dir(s.path().join("z1.png")).expect("mkdir");
        std::os::unix::fs::symlink("/dev/null", s.path().join("u.svg")).expect("symlink");
        assert_eq!(claim(s.path(), None).expect("replaced").len(), run.len());
        let mut left: Vec<&str> = other.to_vec();
        left.extend(["u.svg", "z1.png"]);
        left.sort();
        assert_eq!(names(s.path()), left);
        assert!(claim(s.path(), None)
            .expect("now the folder is free")
            .is_empty());
    }

    #[test]
    fn the_replayed_run_is_not_replaced() {
        let s = scratch("folder-self");
        touch(s.path(), "record.bin");
        let e = claim(s.path(), Some(&s.path().join(".")))
            .expect_err("refused")
            .to_string();
        assert_eq!(
            e,
            format!(
                "{} is the run being replayed; give the replay a folder of its own (--out)",
                s.path().display()
            )
        );
        assert_eq!(names(s.path()), ["record.bin"], "nothing removed");
        claim(s.path(), Some(&s.path().join("other"))).expect("another run replayed");
    }

    #[test]
    fn a_file_is_not_a_run_folder() {
        let s = scratch("folder-file");
        let f = s.path().join("afile");
        touch(s.path(), "afile");
        let e = claim(&f, None).expect_err("refused").to_string();
        assert_eq!(
            e,
            format!("cannot use {} as a run folder: it is a file", f.display())
        );
        assert!(f.is_file(), "the file is left alone");
    }
}
