//! `[controller] kind`: the fuzzy backstepping controller is the default
//! and keeps every existing canonical form; `pid` reads its gains, refuses
//! the other kind's fields and bad values in one line, and round-trips
//! through the run folder's scenario.toml.

use shared_types::scenario::{ControllerModel, PidSpec, Scenario, BUILTIN};

fn builtin(name: &str) -> String {
    BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| t.to_string())
        .unwrap_or_else(|| panic!("{name} is built in"))
}

/// example2 with its `[controller]` table replaced by `table`.
fn with_controller(table: &str) -> String {
    let t = builtin("example2");
    let start = t.find("[controller]").expect("a [controller] table");
    let end = t.find("[reference]").expect("a [reference] table");
    format!("{}{table}\n\n{}", &t[..start], &t[end..])
}

fn parse(text: &str) -> Result<Scenario, String> {
    Scenario::from_toml(text, "test.toml")
        .and_then(|s| s.validate().map(|()| s))
        .map_err(|e| e.to_string())
}

fn expect_err(text: &str, needles: &[&str]) {
    let e = parse(text).expect_err("scenario should be rejected");
    assert!(!e.contains('\n'), "error must be one line: {e:?}");
    for n in needles {
        assert!(e.contains(n), "error {e:?} lacks {n:?}");
    }
}

#[test]
fn an_absent_kind_is_the_fuzzy_controller_and_an_explicit_one_changes_nothing() {
    let plain = parse(&builtin("example2")).expect("example2");
    assert_eq!(plain.controller.kind(), "fuzzy-backstepping");
    let text = builtin("example2").replacen(
        "[controller]\n",
        "[controller]\nkind = \"fuzzy-backstepping\"\n",
        1,
    );
    let explicit = parse(&text).expect("explicit kind");
    assert_eq!(explicit, plain);
    assert_eq!(explicit.canonical_form(), plain.canonical_form());
    assert_eq!(explicit.fingerprint(), plain.fingerprint());
    assert!(!plain.canonical_form().contains("\"kind\":\"fuzzy"));
}

#[test]
fn a_pid_reads_its_gains_with_ki_kd_v0_defaulting_to_zero() {
    let s = parse(&with_controller(
        "[controller]\nkind = \"pid\"\nkp = 3.0\nkd = 1.5",
    ))
    .expect("pid");
    assert_eq!(s.controller.kind(), "pid");
    assert_eq!(
        s.controller,
        ControllerModel::Pid(PidSpec {
            kp: 3.0,
            ki: 0.0,
            kd: 1.5,
            v0: 0.0
        })
    );
    assert!(s.controller.fuzzy().is_none());
    let canon = s.canonical_form();
    assert!(
        canon.contains(r#""controller":{"kind":"pid","kp":3.0,"ki":0.0,"kd":1.5,"v0":0.0}"#),
        "{canon}"
    );
    let other = parse(&with_controller(
        "[controller]\nkind = \"pid\"\nkp = 3.0\nkd = 1.0",
    ))
    .expect("pid");
    assert_ne!(s.fingerprint(), other.fingerprint());
}

#[test]
fn a_pid_scenario_round_trips_through_toml() {
    let s = parse(&with_controller(
        "[controller]\nkind = \"pid\"\nkp = 3.0\nki = 0.25\nkd = 1.5\nv0 = 0.5",
    ))
    .expect("pid");
    let text = toml::to_string(&s).expect("serialises");
    let back = parse(&text).expect("re-reads");
    assert_eq!(back, s);
    let fuzzy = parse(&builtin("example2")).expect("example2");
    let back = parse(&toml::to_string(&fuzzy).expect("serialises")).expect("re-reads");
    assert_eq!(back, fuzzy);
}

#[test]
fn a_wrong_kind_field_or_value_is_one_line() {
    expect_err(
        &with_controller("[controller]\nkind = \"lqr\"\nkp = 1.0"),
        &["unknown variant `lqr`", "fuzzy-backstepping", "pid"],
    );
    expect_err(
        &with_controller("[controller]\nkind = \"pid\"\nkd = 1.0"),
        &["missing field `kp`"],
    );
    // the fuzzy controller's gains are not a PID's
    expect_err(
        &with_controller("[controller]\nkind = \"pid\"\nkp = 1.0\nk = [2.0, 4.0]"),
        &["unknown field `k`"],
    );
    expect_err(
        &with_controller("[controller]\nkind = \"pid\"\nkp = nan"),
        &["controller.kp"],
    );
    expect_err(
        &with_controller("[controller]\nkind = \"pid\"\nkp = 1.0\nki = inf"),
        &["controller.ki"],
    );
    // and a PID's gains are not the fuzzy controller's
    let text = builtin("example2").replacen("[controller]\n", "[controller]\nkp = 1.0\n", 1);
    expect_err(&text, &["unknown field `kp`"]);
}

#[test]
fn every_builtin_scenario_loads_and_validates() {
    for (name, _) in BUILTIN {
        shared_types::scenario::load(name, &Default::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
