//! docs/WIRE.md agrees with the code: every payload's type name, size,
//! alignment and field (offset, type, order, nothing left out), the
//! constants and flag bits, the service names and their subscriber slots,
//! the iceoryx2 settings, and the fingerprint's formula and a pinned value.
//! The tables are parsed from the document; the offsets come from
//! `core::mem::offset_of!`.

use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use shared_types::scenario::{load, Overrides, MAX_ORDER};
use shared_types::services::{self, LINKS, PROTOCOL_VERSION};
use shared_types::wire::{
    ActuatorSample, ControlSample, Flags, Header, Hello, PlantSample, Stamps, HELLO_NAME_LEN, NONE,
};
use std::mem::{align_of, offset_of, size_of};

fn doc() -> String {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/WIRE.md");
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

/// The text under the heading whose line starts with `heading`, up to the
/// next heading.
fn section<'a>(doc: &'a str, heading: &str) -> &'a str {
    let start = doc
        .find(&format!("\n{heading}"))
        .unwrap_or_else(|| panic!("WIRE.md has no heading `{heading}`"))
        + 1;
    let body = &doc[start..];
    let first = body.find('\n').map_or(body.len(), |i| i + 1);
    let end = body[first..]
        .find("\n#")
        .map_or(body.len(), |i| first + i + 1);
    &body[..end]
}

/// The tables of a text: each a list of rows (header row first), cells
/// trimmed and unquoted from backticks; separator rows dropped.
fn tables(text: &str) -> Vec<Vec<Vec<String>>> {
    let mut out: Vec<Vec<Vec<String>>> = Vec::new();
    let mut cur: Vec<Vec<String>> = Vec::new();
    for line in text.lines() {
        let l = line.trim();
        if let Some(inner) = l.strip_prefix('|').and_then(|r| r.strip_suffix('|')) {
            let cells: Vec<String> = inner
                .split('|')
                .map(|c| c.trim().trim_matches('`').to_string())
                .collect();
            if !cells.iter().all(|c| c.chars().all(|ch| "-: ".contains(ch))) {
                cur.push(cells);
            }
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Rows of the table under `heading` whose header's first cell is `first`.
fn table(doc: &str, heading: &str, first: &str) -> Vec<Vec<String>> {
    let t = tables(section(doc, heading))
        .into_iter()
        .find(|t| t[0][0] == first)
        .unwrap_or_else(|| panic!("`{heading}` has no table starting with `{first}`"));
    t[1..].to_vec()
}

/// One field as the code has it.
#[derive(Debug, PartialEq)]
struct Field {
    name: &'static str,
    offset: usize,
    ty: String,
    size: usize,
}

fn short(type_name: &str) -> String {
    match type_name.rsplit_once("::") {
        Some((_, t)) if !type_name.starts_with('[') => t.to_string(),
        _ => type_name.to_string(),
    }
}

fn field<S, T>(name: &'static str, offset: usize, _get: impl for<'a> Fn(&'a S) -> &'a T) -> Field {
    Field {
        name,
        offset,
        ty: short(std::any::type_name::<T>()),
        size: size_of::<T>(),
    }
}

macro_rules! fields {
    ($t:ty { $($f:ident),+ $(,)? }) => {
        vec![$(field(stringify!($f), offset_of!($t, $f), |s: &$t| &s.$f)),+]
    };
}

/// (doc name, type name, size, align, fields) of payload `$t`, its
/// fields listed in order.
macro_rules! payload {
    ($t:ident { $($f:ident),+ $(,)? }) => {
        (
            stringify!($t),
            // SAFETY: type_name has no preconditions.
            unsafe { <$t as ZeroCopySend>::type_name() },
            size_of::<$t>(),
            align_of::<$t>(),
            fields!($t { $($f),+ }),
        )
    };
}

/// (doc name, type name, size, align, fields) of every payload.
fn payloads() -> Vec<(&'static str, &'static str, usize, usize, Vec<Field>)> {
    vec![
        payload!(Stamps {
            plant_send_ns,
            ctrl_recv_ns,
            ctrl_send_ns,
            act_recv_ns,
            act_send_ns,
            plant_recv_ns,
            ctrl_compute_ns,
            act_compute_ns
        }),
        payload!(Header {
            k,
            t,
            flags,
            n,
            stamps,
            ctrl_prev,
            act_prev
        }),
        payload!(PlantSample {
            header,
            sigma,
            _pad,
            x
        }),
        payload!(ControlSample {
            header,
            v,
            yd,
            iota,
            vbar,
            z,
            theta
        }),
        payload!(ActuatorSample {
            header,
            u,
            varsigma,
            v,
            cap_hits
        }),
        payload!(Hello {
            protocol,
            role,
            fingerprint,
            seed,
            steps,
            pid,
            name_len,
            name,
            fifo,
            priority,
            cpus,
            hygiene,
            _pad,
            timer_slack_ns,
            node_id,
            reserved
        }),
    ]
}

#[test]
fn every_payload_table_matches_the_code() {
    let doc = doc();
    for (name, type_name, size, align, fields) in payloads() {
        // The field lists above are complete: the fields tile the type.
        let mut end = 0;
        for f in &fields {
            assert_eq!(f.offset, end, "{name}.{}: a gap or a missing field", f.name);
            end = f.offset + f.size;
        }
        assert_eq!(end, size, "{name}: fields do not cover the type");

        let heading = format!("### `{name}`");
        let info = table(&doc, &heading, "type name");
        assert_eq!(
            info,
            vec![vec![
                type_name.to_string(),
                size.to_string(),
                align.to_string()
            ]],
            "{name}: type name, size, alignment"
        );
        let rows = table(&doc, &heading, "offset");
        let got: Vec<(String, String, String)> = rows
            .iter()
            .map(|r| (r[0].clone(), r[1].clone(), r[2].clone()))
            .collect();
        let want: Vec<(String, String, String)> = fields
            .iter()
            .map(|f| (f.offset.to_string(), f.name.to_string(), f.ty.clone()))
            .collect();
        assert_eq!(got, want, "{name}: (offset, field, type) rows");
    }
}

#[test]
fn constants_and_flags_match_the_code() {
    let doc = doc();
    let heading = "## 3. Constants and flags";
    let consts = table(&doc, heading, "constant");
    let value = |name: &str| {
        consts
            .iter()
            .find(|r| r[0] == name)
            .unwrap_or_else(|| panic!("no constant {name}"))[1]
            .clone()
    };
    assert_eq!(value("PROTOCOL_VERSION"), PROTOCOL_VERSION.to_string());
    assert_eq!(value("MAX_ORDER"), MAX_ORDER.to_string());
    assert_eq!(value("HELLO_NAME_LEN"), HELLO_NAME_LEN.to_string());
    assert_eq!(value("NONE"), NONE.to_string());
    assert_eq!(consts.len(), 4);

    let want = [
        ("END", Flags::END.bits()),
        ("ABORT", Flags::ABORT.bits()),
        ("INTERRUPTED", Flags::INTERRUPTED.bits()),
        ("ACTUATOR_ERROR", Flags::ACTUATOR_ERROR.bits()),
        ("PING", Flags::PING.bits()),
        ("SKIP_CTRL", Flags::SKIP_CTRL.bits()),
        ("SKIP_ACT", Flags::SKIP_ACT.bits()),
        ("SKIPPED", Flags::SKIPPED.bits()),
    ];
    let rows = table(&doc, heading, "flag");
    let got: Vec<(String, u32)> = rows
        .iter()
        .map(|r| {
            let bit: u32 = r[1].parse().unwrap_or_else(|_| panic!("bit of {}", r[0]));
            (r[0].clone(), 1 << bit)
        })
        .collect();
    let want: Vec<(String, u32)> = want.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    assert_eq!(got, want);
    let text = section(&doc, heading);
    assert!(text.contains(&format!("`FAULT` = {:#x}", Flags::FAULT.bits())));
    let f = Flags::END.with_fault(shared_types::services::Role::Actuator);
    assert_eq!(f.bits(), 1 | (3 << 8), "the role number sits at bit 8");
}

#[test]
fn service_names_and_subscriber_slots_match_the_code() {
    let doc = doc();
    let rows = table(&doc, "## 1. Services", "service");
    let mut want = vec![(
        services::HELLO.to_string(),
        "Hello".to_string(),
        slots_hello(),
    )];
    for (link, payload) in LINKS
        .iter()
        .zip(["PlantSample", "ControlSample", "ActuatorSample"])
    {
        want.push((
            link.service.to_string(),
            payload.to_string(),
            slots_data(link),
        ));
    }
    let got: Vec<(String, String, String)> = rows
        .iter()
        .map(|r| (r[0].clone(), r[1].clone(), r[4].clone()))
        .collect();
    assert_eq!(got, want);
    // Publisher and subscribers, by process name.
    for (r, link) in rows[1..].iter().zip(LINKS.iter()) {
        let name = |role: services::Role| match role {
            services::Role::Plant => "plant-proc",
            services::Role::Ctrl => "controller",
            services::Role::Actuator => "actuator",
        };
        assert_eq!(r[2], name(link.publisher), "{}", link.service);
        let subs: Vec<&str> = link.subscribers.iter().map(|s| name(*s)).collect();
        assert_eq!(r[3], subs.join(", "), "{}", link.service);
    }
}

#[cfg(feature = "iceoryx2")]
fn slots_hello() -> String {
    shared_types::runtime::transport::iox::HELLO_SLOTS.to_string()
}

#[cfg(feature = "iceoryx2")]
fn slots_data(link: &services::Link) -> String {
    shared_types::runtime::transport::iox::max_subscribers(link).to_string()
}

#[cfg(not(feature = "iceoryx2"))]
fn slots_hello() -> String {
    "4".into()
}

#[cfg(not(feature = "iceoryx2"))]
fn slots_data(link: &services::Link) -> String {
    (link.subscribers.len() + 1).to_string()
}

#[cfg(feature = "iceoryx2")]
#[test]
fn iceoryx2_settings_match_the_transport() {
    use shared_types::runtime::args::Mode;
    use shared_types::runtime::transport::iox::{self, buffer_size};
    use shared_types::services::Role;
    let doc = doc();
    let rows = table(&doc, "### 6.2 Data service settings", "setting");
    let b = |v: bool| v.to_string();
    let both = |v: String| vec![v.clone(), v];
    let modes = |f: &dyn Fn(Mode) -> usize| {
        vec![f(Mode::Lockstep).to_string(), f(Mode::Realtime).to_string()]
    };
    let want: Vec<(&str, Vec<String>)> = vec![
        ("enable_safe_overflow", both(b(iox::SAFE_OVERFLOW))),
        ("history_size", both(iox::DATA_HISTORY.to_string())),
        (
            "subscriber_max_buffer_size",
            modes(&|m| buffer_size(m, Role::Plant)),
        ),
        (
            "subscriber_max_borrowed_samples",
            both(iox::MAX_BORROWED.to_string()),
        ),
        ("max_publishers", both(iox::DATA_PUBLISHERS.to_string())),
        ("max_nodes", both(iox::MAX_NODES.to_string())),
        (
            "subscriber buffer_size, controller and actuator",
            modes(&|m| buffer_size(m, Role::Ctrl)),
        ),
        (
            "subscriber buffer_size, plant-proc",
            modes(&|m| buffer_size(m, Role::Plant)),
        ),
        (
            "publisher max_loaned_samples",
            both(iox::MAX_LOANED.to_string()),
        ),
    ];
    assert_eq!(
        buffer_size(Mode::Realtime, Role::Actuator),
        buffer_size(Mode::Realtime, Role::Ctrl)
    );
    let got: Vec<(String, Vec<String>)> = rows
        .iter()
        .map(|r| (r[0].replace('`', ""), r[1..].to_vec()))
        .collect();
    let want: Vec<(String, Vec<String>)> =
        want.into_iter().map(|(n, v)| (n.to_string(), v)).collect();
    assert_eq!(got, want);

    let hello = table(&doc, "## 4. The handshake and the fingerprint", "setting");
    let got: Vec<(String, String)> = hello
        .iter()
        .map(|r| (r[0].replace('`', ""), r[1].clone()))
        .collect();
    let h = iox::HELLO_SLOTS.to_string();
    let hist = iox::HELLO_HISTORY.to_string();
    let want: Vec<(String, String)> = [
        ("enable_safe_overflow", b(iox::SAFE_OVERFLOW)),
        ("history_size", hist.clone()),
        ("subscriber_max_buffer_size", h.clone()),
        ("max_publishers", h.clone()),
        ("max_subscribers", h.clone()),
        ("max_nodes", iox::MAX_NODES.to_string()),
        ("subscriber buffer_size", h),
        ("subscriber history_request", hist),
    ]
    .into_iter()
    .map(|(a, v)| (a.to_string(), v))
    .collect();
    assert_eq!(got, want);

    let domain = table(&doc, "### 6.1 Finding the domain", "setting");
    assert_eq!(
        domain[0],
        vec![
            "global.prefix".to_string(),
            format!("{}<domain>_", services::DOMAIN_PREFIX)
        ]
    );
    let uid_root = services::iceoryx2_root();
    assert!(uid_root.starts_with("/tmp/cosim-iceoryx2-") && uid_root.ends_with('/'));
    assert!(domain[1][1].starts_with("/tmp/cosim-iceoryx2-<uid>/"));
}

/// FNV-1a 64, written out as WIRE.md §4 states it.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn the_fingerprint_is_the_documented_hash_of_the_canonical_form() {
    let s = load("example2", &Overrides::default()).expect("example2");
    let canon = s.canonical_form();
    assert_eq!(s.fingerprint(), fnv1a(canon.as_bytes()));
    assert!(
        canon.starts_with(r#"{"name":"example2","sim":{"dt":0.001,"duration":40.0,"seed":1,"#),
        "{canon}"
    );
    let keys = [
        "\"sim\":",
        "\"plant\":",
        "\"switching\":",
        "\"actuator\":",
        "\"controller\":",
        "\"reference\":",
    ];
    let at: Vec<usize> = keys.iter().map(|k| canon.find(k).expect(k)).collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "key order: {canon}");
    assert!(!canon.contains("description"));
    // Pinned: a change of this value is a change of the contract (every
    // peer's fingerprint changes with it).
    assert_eq!(format!("{:016x}", s.fingerprint()), PINNED_EXAMPLE2);

    // The description is not covered; everything else is.
    let mut t = s.scenario().clone();
    t.description = "another text".into();
    assert_eq!(t.fingerprint(), s.fingerprint());
    let seeded = load(
        "example2",
        &Overrides {
            seed: Some(2),
            ..Overrides::default()
        },
    )
    .expect("example2 seed 2");
    assert_ne!(seeded.fingerprint(), s.fingerprint());
    let switched = load(
        "example2",
        &Overrides {
            switching: Some("random:0.5".into()),
            ..Overrides::default()
        },
    )
    .expect("example2 random");
    assert_ne!(switched.fingerprint(), s.fingerprint());
}

/// `Scenario::fingerprint` of the built-in example2 (no overrides).
const PINNED_EXAMPLE2: &str = "8e7353d0ad56a68f";
