//! Helpers shared by the cosim integration tests.
#![allow(dead_code)]

use std::path::Path;

pub use tempfile::TempDir;

/// A fresh, empty folder under the system's temporary folder, removed on
/// drop (also when a test fails).
pub fn temp_dir(tag: &str) -> TempDir {
    let prefix = format!("cosim-test-{tag}-");
    tempfile::Builder::new()
        .prefix(&prefix)
        .tempdir()
        .expect("create temp dir")
}

/// A scenario by name with overrides.
pub fn scenario(name: &str, seed: Option<u64>, duration: Option<f64>) -> shared_types::Valid {
    let o = shared_types::Overrides {
        seed,
        duration,
        ..Default::default()
    };
    cosim::load_scenario(name, &o).expect("load scenario")
}

/// Checks that `path` is a well-formed SVG document: starts (after an
/// optional XML declaration) with `<svg`, and its tags nest properly.
pub fn assert_valid_svg(path: &Path) {
    let text = std::fs::read_to_string(path).expect("read svg");
    assert!(!text.is_empty(), "{} is empty", path.display());
    let mut rest = text.trim_start();
    if rest.starts_with("<?xml") {
        let end = rest.find("?>").expect("end of XML declaration");
        rest = rest[end + 2..].trim_start();
    }
    assert!(
        rest.starts_with("<svg"),
        "{} does not start with <svg",
        path.display()
    );
    // Tag balance.
    let mut stack: Vec<String> = Vec::new();
    let bytes = rest.as_bytes();
    let mut i = 0;
    while let Some(off) = rest[i..].find('<') {
        let start = i + off;
        if rest[start..].starts_with("<!--") {
            let end = rest[start..].find("-->").expect("end of comment");
            i = start + end + 3;
            continue;
        }
        let end = start + rest[start..].find('>').expect("end of tag");
        let tag = &rest[start + 1..end];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack
                .pop()
                .unwrap_or_else(|| panic!("{}: stray </{name}>", path.display()));
            assert_eq!(open, name.trim(), "{}: mismatched tags", path.display());
        } else if !tag.ends_with('/') && !tag.starts_with('?') && !tag.starts_with('!') {
            let name: String = tag.chars().take_while(|c| !c.is_whitespace()).collect();
            stack.push(name);
        }
        i = end + 1;
        let _ = bytes;
    }
    assert!(
        stack.is_empty(),
        "{}: unclosed tags {stack:?}",
        path.display()
    );
}

/// Checks that `path` is a PNG that decodes, and returns its size.
pub fn assert_valid_png(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).expect("read png");
    assert!(
        bytes.starts_with(&[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]),
        "{}: no PNG signature",
        path.display()
    );
    let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG decodes");
    assert!(info.width > 0 && info.height > 0);
    (info.width, info.height)
}

/// Checks both files of figure `stem` in `dir`.
pub fn assert_figure(dir: &Path, stem: &str) {
    let svg = dir.join(format!("{stem}.svg"));
    let png = dir.join(format!("{stem}.png"));
    assert!(svg.is_file(), "missing {}", svg.display());
    assert!(png.is_file(), "missing {}", png.display());
    assert_valid_svg(&svg);
    assert_valid_png(&png);
}

/// A scenario file built to diverge, written into `dir`: the built-in
/// `diverge` (dx1 = (x1² + u) dt from x1(0) = 5) with the Nussbaum
/// adaptation switched off (γ = 0, so N(ι) = 0 and u = 0): x1 blows up at
/// t ≈ 0.2 s on every path. (With the shipped γ = 0.001 the Nussbaum gain
/// catches x1 within 0.1 s: dι/dt = γ v̄ z1³ is large at z1 = 5.)
pub fn diverging_scenario(dir: &Path) -> String {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/diverge.toml");
    let text = std::fs::read_to_string(&src).expect("read scenarios/diverge.toml");
    let text: String = text
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("gamma =") {
                "gamma = 0.0".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let p = dir.join("diverge-no-nussbaum.toml");
    std::fs::write(&p, text + "\n").expect("write scenario");
    p.to_string_lossy().into_owned()
}

/// A number of `summary.json` read from its text with Rust's exact float
/// parser (serde_json's default parser may be off by one ulp).
pub fn summary_number(text: &str, key: &str) -> Option<f64> {
    let pat = format!("\"{key}\":");
    let at = text.find(&pat)? + pat.len();
    let rest = text[at..].trim_start();
    let end = rest.find([',', '\n', '}']).unwrap_or(rest.len());
    rest[..end].trim().parse().ok()
}

/// `cosim ARGS…`: (exit code, stdout, stderr).
pub fn cosim(args: &[&str]) -> (Option<i32>, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cosim"))
        .args(args)
        .output()
        .expect("run cosim");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `cosim args`, which must exit 0 (else the test fails, showing its
/// stderr); its stdout.
pub fn cosim_ok(args: &[&str]) -> String {
    let (code, out, err) = cosim(args);
    assert_eq!(code, Some(0), "cosim {}: {err}", args.join(" "));
    out
}

/// A path as the `&str` of an argument.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The names in `dir`, sorted.
pub fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("read")
        .map(|e| e.expect("entry").file_name().into_string().expect("utf-8"))
        .collect();
    v.sort();
    v
}
