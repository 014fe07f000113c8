//! The zenoh transport: the same three processes, loops, handshake, END
//! and skip rules, across machines. A sample is the exact `repr(C)` bytes
//! of its wire type (docs/WIRE.md §2), put on the key
//! `cosim/<domain>/<service>`; there is no second serialization.
//!
//! Topology (docs/WIRE.md §10): a star. The process given `--zenoh-listen`
//! (the plant, when `cosim launch` wires it) opens its session as a zenoh
//! router; the others are clients that `--zenoh-connect` to it. Multicast
//! scouting is off: nothing is discovered on the network, every link is
//! named. `--zenoh-config FILE` replaces all of this with the user's own
//! zenoh configuration.
//!
//! Data path of one sample: `send_with` fills a zeroed `T`, `put` hands a
//! copy of its bytes to zenoh (one allocation, zenoh's, counted apart like
//! iceoryx2's loans); the subscriber's callback, on a zenoh thread, copies
//! the bytes into a preallocated queue and wakes the waiting loop, which
//! `try_recv`s it (no allocation on the loop's side).
//!
//! Liveness: each process holds a liveliness token
//! `cosim/<domain>/alive/<process>`; each subscriber one more,
//! `cosim/<domain>/sub/<service>/<process>`, declared after its subscriber,
//! which publishers wait for (a sample put before a subscriber exists is
//! lost). A peer whose token is gone (its session closed, or its TCP link
//! broke: a killed remote process) is dead. Hellos are answered by a
//! queryable `cosim/<domain>/hello/<process>`, kept for the transport's
//! life, so a late peer still gets ours.

use super::{Peers, Rx, Transport, TransportOptions, Tx, Wire, ZenohOptions};
use crate::runtime::alloc_count::ipc_scope;
use crate::runtime::args::Mode;
use crate::runtime::error::check_stop;
use crate::runtime::error::NodeError;
use crate::runtime::handshake::{check_peers, HelloCollector, HELLO_LINGER};
use crate::runtime::signals::stop_requested;
use crate::runtime::wait::poll_until;
use crate::services::{Link, Role};
use crate::wire::{Hello, Pod, Zeroed};
use ::zenoh::Wait as _;
use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// How long one liveliness or Hello query waits for its replies.
const QUERY_TIMEOUT: Duration = Duration::from_millis(200);
/// Pause of a refusing process's linger.
const RETRY: Duration = Duration::from_millis(5);

/// The zenoh transport of one process.
pub struct Zenoh {
    opts: TransportOptions,
    session: ::zenoh::Session,
    /// `cosim/<domain>`.
    root: String,
    _alive: ::zenoh::liveliness::LivelinessToken,
    hello: Option<::zenoh::query::Queryable<()>>,
}

impl std::fmt::Debug for Zenoh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Zenoh")
            .field("root", &self.root)
            .field("zid", &self.session.zid().to_string())
            .finish_non_exhaustive()
    }
}

fn open_err(
    what: &'static str,
    service: &'static str,
    domain: &str,
    e: impl std::fmt::Display,
) -> NodeError {
    NodeError::Open {
        what,
        service,
        domain: domain.to_string(),
        reason: e.to_string(),
    }
}

fn transport_err(op: &'static str, service: &'static str, e: impl std::fmt::Display) -> NodeError {
    NodeError::Transport {
        op,
        service,
        reason: e.to_string(),
    }
}

/// The zenoh configuration of `z`: the user's file, or the star with
/// multicast scouting off.
fn config(z: &ZenohOptions) -> Result<::zenoh::Config, String> {
    if let Some(path) = &z.config {
        return ::zenoh::Config::from_file(path).map_err(|e| format!("{}: {e}", path.display()));
    }
    let mut c = ::zenoh::Config::default();
    let json = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    let mode = if z.listen.is_empty() {
        "client"
    } else {
        "router"
    };
    let set = |c: &mut ::zenoh::Config, k: &str, v: &str| {
        c.insert_json5(k, v).map_err(|e| format!("{k} = {v}: {e}"))
    };
    set(&mut c, "mode", &format!("\"{mode}\""))?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "scouting/gossip/enabled", "false")?;
    set(
        &mut c,
        "timestamping/enabled",
        "{ router: false, peer: false, client: false }",
    )?;
    set(&mut c, "listen/endpoints", &json(&z.listen))?;
    set(&mut c, "connect/endpoints", &json(&z.connect))?;
    // A client waits for its router up to the timeout, not forever.
    set(
        &mut c,
        "connect/timeout_ms",
        "{ router: -1, peer: -1, client: 0 }",
    )?;
    Ok(c)
}

impl Zenoh {
    /// Open this process's zenoh session and declare its liveliness token.
    pub fn open(opts: &TransportOptions) -> Result<Self, NodeError> {
        super::validate_domain(&opts.domain)?;
        let domain = opts.domain.as_str();
        let z = &opts.zenoh;
        if z.config.is_none() && z.listen.is_empty() && z.connect.is_empty() {
            return Err(NodeError::Flag {
                flag: "--transport zenoh",
                message: "needs --zenoh-listen, --zenoh-connect or --zenoh-config".into(),
            });
        }
        let cfg = config(z).map_err(|e| open_err("zenoh config", "zenoh", domain, e))?;
        let session = open_session(cfg, opts.timeout)
            .map_err(|e| open_err("zenoh session", "zenoh", domain, e))?;
        let root = format!("cosim/{domain}");
        let alive = session
            .liveliness()
            .declare_token(format!("{root}/alive/{}", opts.role.process_name()))
            .wait()
            .map_err(|e| open_err("liveliness token", "zenoh", domain, e))?;
        Ok(Zenoh {
            opts: opts.clone(),
            session,
            root,
            _alive: alive,
            hello: None,
        })
    }

    fn key(&self, service: &str) -> String {
        format!("{}/{service}", self.root)
    }
}

/// Open a session, retrying a client's connection up to `timeout` (a
/// router started a moment later is not a failure).
fn open_session(cfg: ::zenoh::Config, timeout: Duration) -> Result<::zenoh::Session, String> {
    let start = Instant::now();
    loop {
        match ::zenoh::open(cfg.clone()).wait() {
            Ok(s) => return Ok(s),
            Err(e) => {
                if start.elapsed() >= timeout || stop_requested().is_some() {
                    return Err(e.to_string());
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }
}

fn token_present(session: &::zenoh::Session, key: &str) -> bool {
    match session.liveliness().get(key).timeout(QUERY_TIMEOUT).wait() {
        Ok(replies) => {
            while let Ok(r) = replies.recv() {
                if r.result().is_ok() {
                    return true;
                }
            }
            false
        }
        Err(_) => false,
    }
}

/// The queue between a subscriber's callback (a zenoh thread) and the
/// loop: preallocated to the link's buffer size; when full, the oldest
/// sample goes, as with iceoryx2's safe overflow.
#[derive(Debug)]
struct Inbox<T> {
    q: Mutex<VecDeque<T>>,
    cap: usize,
    ready: Condvar,
}

/// Sending end: a zenoh publisher on the link's key.
pub struct ZenohTx<T: Wire> {
    publisher: ::zenoh::pubsub::Publisher<'static>,
    session: ::zenoh::Session,
    /// `cosim/<domain>/sub/<service>/<process>` of each subscriber.
    tokens: Vec<(String, Role)>,
    link: &'static Link,
    _t: std::marker::PhantomData<T>,
}

impl<T: Wire> std::fmt::Debug for ZenohTx<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohTx")
            .field("link", &self.link.service)
            .finish_non_exhaustive()
    }
}

/// Receiving end: a zenoh subscriber whose callback fills the inbox.
pub struct ZenohRx<T: Wire> {
    inbox: Arc<Inbox<T>>,
    _subscriber: ::zenoh::pubsub::Subscriber<()>,
    _token: ::zenoh::liveliness::LivelinessToken,
    session: ::zenoh::Session,
    /// The publisher's liveliness key, known from the link.
    publisher_key: String,
    /// Whether the handshake named the publisher (until then it counts as alive).
    publisher_named: bool,
    link: &'static Link,
}

impl<T: Wire> std::fmt::Debug for ZenohRx<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohRx")
            .field("link", &self.link.service)
            .finish_non_exhaustive()
    }
}

impl<T: Wire> Tx<T> for ZenohTx<T> {
    #[inline]
    fn send_with<F: FnOnce(&mut T)>(&mut self, fill: F) -> Result<(), NodeError> {
        let mut v = T::zeroed();
        fill(&mut v);
        let publisher = &self.publisher;
        ipc_scope(|| publisher.put(v.as_bytes()).wait())
            .map_err(|e| transport_err("send", self.link.service, e))
    }

    fn wait_connected(&mut self, timeout: Duration) -> Result<(), NodeError> {
        // One timeout for all the link's subscribers.
        let start = Instant::now();
        for (key, role) in &self.tokens {
            let left = timeout.saturating_sub(start.elapsed());
            poll_until(
                left,
                || Ok(token_present(&self.session, key)),
                || NodeError::ConnectTimeout {
                    peer: *role,
                    service: self.link.service,
                    timeout,
                },
            )?;
        }
        Ok(())
    }
}

impl<T: Wire> Rx<T> for ZenohRx<T> {
    #[inline]
    fn try_recv(&mut self) -> Result<Option<T>, NodeError> {
        let mut q = self.inbox.q.lock().unwrap_or_else(|p| p.into_inner());
        Ok(q.pop_front())
    }

    fn block(&mut self, max: Duration) -> Result<(), NodeError> {
        let q = self.inbox.q.lock().unwrap_or_else(|p| p.into_inner());
        if q.is_empty() && !max.is_zero() {
            let _ = self
                .inbox
                .ready
                .wait_timeout(q, max)
                .map_err(|_| transport_err("wait", self.link.service, "poisoned"))?;
        }
        check_stop()
    }

    fn wait_connected(&mut self, timeout: Duration) -> Result<(), NodeError> {
        poll_until(
            timeout,
            || Ok(token_present(&self.session, &self.publisher_key)),
            || NodeError::ConnectTimeout {
                peer: self.link.publisher,
                service: self.link.service,
                timeout,
            },
        )
    }

    fn publisher_alive(&mut self) -> bool {
        !self.publisher_named || token_present(&self.session, &self.publisher_key)
    }

    fn set_publisher(&mut self, _hello: &Hello) {
        self.publisher_named = true;
    }
}

impl Transport for Zenoh {
    type Tx<T: Wire> = ZenohTx<T>;
    type Rx<T: Wire> = ZenohRx<T>;

    fn publisher<T: Wire>(&mut self, link: &'static Link) -> Result<ZenohTx<T>, NodeError> {
        use ::zenoh::qos::CongestionControl;
        // Reliable (zenoh's default). Lockstep loses nothing (a full queue
        // waits); real time drops rather than hold the sender's tick, as
        // iceoryx2 does.
        let cc = match self.opts.mode {
            Mode::Lockstep => CongestionControl::Block,
            Mode::Realtime => CongestionControl::Drop,
        };
        let publisher = self
            .session
            .declare_publisher(self.key(link.service))
            .congestion_control(cc)
            .express(true)
            .wait()
            .map_err(|e| open_err("publisher", link.service, &self.opts.domain, e))?;
        let tokens = link
            .subscribers
            .iter()
            .map(|r| {
                (
                    format!("{}/sub/{}/{}", self.root, link.service, r.process_name()),
                    *r,
                )
            })
            .collect();
        Ok(ZenohTx {
            publisher,
            session: self.session.clone(),
            tokens,
            link,
            _t: std::marker::PhantomData,
        })
    }

    fn subscriber<T: Wire>(&mut self, link: &'static Link) -> Result<ZenohRx<T>, NodeError> {
        let cap = super::iox::buffer_size(self.opts.mode, self.opts.role);
        let inbox = Arc::new(Inbox {
            q: Mutex::new(VecDeque::with_capacity(cap)),
            cap,
            ready: Condvar::new(),
        });
        let sink = Arc::clone(&inbox);
        let subscriber = self
            .session
            .declare_subscriber(self.key(link.service))
            .callback(move |sample: ::zenoh::sample::Sample| {
                let bytes = sample.payload().to_bytes();
                // A payload of another size is not ours: dropped (the
                // handshake has checked the peers' layout already).
                if let Some(v) = T::from_bytes(&bytes) {
                    let mut q = sink.q.lock().unwrap_or_else(|p| p.into_inner());
                    if q.len() == sink.cap {
                        q.pop_front();
                    }
                    q.push_back(v);
                    drop(q);
                    sink.ready.notify_one();
                }
            })
            .wait()
            .map_err(|e| open_err("subscriber", link.service, &self.opts.domain, e))?;
        let token = self
            .session
            .liveliness()
            .declare_token(format!(
                "{}/sub/{}/{}",
                self.root,
                link.service,
                self.opts.role.process_name()
            ))
            .wait()
            .map_err(|e| open_err("liveliness token", link.service, &self.opts.domain, e))?;
        Ok(ZenohRx {
            inbox,
            _subscriber: subscriber,
            _token: token,
            session: self.session.clone(),
            publisher_named: false,
            publisher_key: format!("{}/alive/{}", self.root, link.publisher.process_name()),
            link,
        })
    }

    fn handshake(&mut self, me: &Hello) -> Result<Peers, NodeError> {
        const SVC: &str = crate::services::HELLO;
        let domain = self.opts.domain.clone();
        let mine = me.as_bytes().to_vec();
        let queryable = self
            .session
            .declare_queryable(format!(
                "{}/hello/{}",
                self.root,
                self.opts.role.process_name()
            ))
            .callback(move |q: ::zenoh::query::Query| {
                let _ = q.reply(q.key_expr().clone(), mine.as_slice()).wait();
            })
            .wait()
            .map_err(|e| open_err("queryable", SVC, &domain, e))?;
        self.hello = Some(queryable);
        let timeout = self.opts.timeout;
        let start = Instant::now();
        let mut col = HelloCollector::new(me, &self.opts.domain);
        let peers = self.opts.role.peers();
        let result = loop {
            let mut refused = None;
            for (i, p) in peers.iter().enumerate() {
                if col.heard(i) {
                    continue;
                }
                let key = format!("{}/hello/{}", self.root, p.process_name());
                if let Ok(replies) = self.session.get(key).timeout(QUERY_TIMEOUT).wait() {
                    while let Ok(r) = replies.recv() {
                        let Ok(s) = r.result() else { continue };
                        let Some(h) = Hello::from_bytes(&s.payload().to_bytes()) else {
                            continue;
                        };
                        if let Err(e) = col.add(&h) {
                            refused.get_or_insert(e);
                        }
                    }
                }
            }
            if let Some(e) = refused {
                break Err(e);
            }
            if let Some(p) = col.done() {
                break Ok(p);
            }
            col.pause(start, timeout)?;
        };
        match result {
            Ok(p) => {
                check_peers(me, &p.hellos)?;
                Ok(p)
            }
            Err(e) => {
                // Let the peers read our Hello too (the queryable answers
                // until we leave), so that each reports the refusal.
                let linger = Instant::now();
                while linger.elapsed() < HELLO_LINGER {
                    std::thread::sleep(RETRY);
                }
                Err(e)
            }
        }
    }

    fn name(&self) -> &'static str {
        "zenoh"
    }
}
