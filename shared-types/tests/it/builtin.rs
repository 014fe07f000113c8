use shared_types::scenario::{Scenario, BUILTIN};

#[test]
fn every_builtin_parses_and_validates() {
    for (name, _) in BUILTIN {
        let l = Scenario::load(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        l.scenario
            .validate()
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&l.scenario.name, name);
    }
}
