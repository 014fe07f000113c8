//! A run owns its folder: `cosim sim` into a folder holding an earlier run
//! (with its figures) removes exactly the earlier run's files (the figures
//! `cosim plot` drew among them), says so in one line and leaves
//! everything else; a replay into the folder it replays is refused; `--out`
//! naming a file is blamed on the folder.

use crate::common::{cosim, names, s, temp_dir};

#[test]
fn a_run_owns_its_folder() {
    let tmp = temp_dir("run-folder");
    let dir = tmp.path().join("run");
    let sim = |duration: &str, extra: &[&str]| {
        let mut a = vec!["sim", "--duration", duration, "--out", s(&dir)];
        a.extend_from_slice(extra);
        cosim(&a)
    };
    let (code, out, err) = sim("0.05", &["--plot"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!out.contains("replaced"), "{out}");
    let figures: Vec<String> = names(&dir)
        .into_iter()
        .filter(|n| n.ends_with(".png") || n.ends_with(".svg"))
        .collect();
    assert!(figures.len() >= 10, "{figures:?}");
    for f in ["launch.log", "notes.txt"] {
        std::fs::write(dir.join(f), b"kept\n").expect("write");
    }

    let (code, out, err) = sim("0.02", &[]);
    assert_eq!(code, Some(0), "{err}");
    let notes: Vec<&str> = out.lines().filter(|l| l.contains("replaced")).collect();
    assert_eq!(notes.len(), 1, "{out}");
    assert!(
        notes[0].starts_with(&format!("replaced the earlier run in {} (", dir.display())),
        "{out}"
    );
    assert_eq!(
        names(&dir),
        [
            "launch.log",
            "notes.txt",
            "scenario.toml",
            "summary.json",
            "timing.csv",
            "trace.csv"
        ],
        "the earlier run's files, figures among them, are gone; others stay"
    );
    let trace = std::fs::read_to_string(dir.join("trace.csv")).expect("trace");
    assert_eq!(trace.lines().count(), 1 + 20, "the new run's 20 rows");

    let replay = format!("replay:{}", dir.display());
    let (code, _, err) = cosim(&["sim", "--latency", &replay, "--out", s(&dir)]);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(
        err.trim(),
        format!(
            "cosim: {} is the run being replayed; give the replay a folder of its own (--out)",
            dir.display()
        )
    );
    assert!(dir.join("trace.csv").exists(), "nothing removed");

    let file = tmp.path().join("afile");
    std::fs::write(&file, b"x").expect("write");
    let (code, _, err) = cosim(&["sim", "--duration", "0.02", "--out", s(&file)]);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(
        err.trim(),
        format!(
            "cosim: cannot use {} as a run folder: it is a file",
            file.display()
        )
    );
}
