//! The iceoryx2 transport: one node per process in the domain's
//! `global.prefix`, zero-copy publish/subscribe per link, and an event
//! service per link for the subscribers that block. docs/WIRE.md §6 gives
//! every setting below to writers of peers in other languages.
//!
//! Every data service has one subscriber slot (and one event listener
//! slot) beyond the ring's own (`SPARE_SUBSCRIBERS`), so that a
//! read-only tap can join a running run. The connection checks still
//! count only the ring's subscribers (the handshake has already made sure
//! that they exist), so a missing tap never blocks and an extra one never
//! counts for a missing peer.
//!
//! Safe overflow is on in both modes: a subscriber whose buffer is full
//! loses its oldest sample and never holds up the publisher, so a slow tap
//! cannot exert back-pressure on the ring.
//!
//! Lockstep: no history, one publisher, a subscriber buffer of
//! [`LOCKSTEP_BUFFER`] (2). The ring itself keeps one sample in flight per
//! hop (each process sends step k+1 only after step k came back), so a
//! ring subscriber's buffer never holds more than a sample and an END
//! behind it and nothing of the ring is ever overwritten; the publisher's
//! retry-until-delivered strategy (giving up after the timeout) only
//! applies to a service without safe overflow and is kept for that case.
//!
//! Real time: a publisher that never waits: a slow peer loses its oldest
//! samples and never blocks the plant's tick. The peers keep a buffer of
//! `RT_BUFFER` (stale samples are overwritten); the plant, which records
//! every sample that reaches it, keeps [`RT_BUFFER_PLANT`].
//!
//! Node creation removes the stale resources of dead nodes of the domain,
//! so a run after `kill -9` starts cleanly; a peer's liveness is its node's
//! state in `Node::list` (its pid, for the message, comes from its Hello).
//!
//! Allocation: the loops allocate nothing per step except inside iceoryx2
//! 0.10 itself: `Publisher::loan_uninit` creates the sample's shared state
//! (one small allocation per sent sample), counted apart by
//! [`crate::runtime::alloc_count::ipc_scope`].

use super::{Peers, Rx, Transport, TransportOptions, Tx, Wire};
use crate::runtime::alloc_count::ipc_scope;
use crate::runtime::args::Mode;
use crate::runtime::error::NodeError;
use crate::runtime::handshake::{check_peers, HelloCollector, HELLO_LINGER};
use crate::runtime::signals::stop_requested;
use crate::runtime::wait::poll_until;
use crate::services::{self, Link, Role};
use crate::wire::{Hello, Zeroed};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::{
    ipc, CallbackProgression, Config, FileName, Node, NodeBuilder, NodeName, NodeState,
    PortFactory as _, SemanticString as _, ServiceName, SignalHandlingMode,
};
use std::time::{Duration, Instant};

pub(crate) type IoxService = ipc::Service;

/// Subscriber buffer of a role on the data services: [`LOCKSTEP_BUFFER`]
/// in lockstep; in real time `RT_BUFFER` for the peers and
/// [`RT_BUFFER_PLANT`] for the plant. The largest of a mode is the
/// service's `subscriber_max_buffer_size` (a tap may ask for up to it).
pub fn buffer_size(mode: Mode, role: Role) -> usize {
    match (mode, role) {
        (Mode::Lockstep, _) => LOCKSTEP_BUFFER,
        (Mode::Realtime, Role::Plant) => RT_BUFFER_PLANT,
        (Mode::Realtime, _) => RT_BUFFER,
    }
}

/// Subscriber (and event listener) slots of every data service beyond the
/// ring's own: room for one read-only tap.
pub(crate) const SPARE_SUBSCRIBERS: usize = 1;
/// `max_nodes` of every service (the three processes, a tap, room to spare).
pub const MAX_NODES: usize = 8;
/// A subscriber's buffer in lockstep: one sample in flight plus an END.
pub const LOCKSTEP_BUFFER: usize = 2;
/// Safe overflow of every service, in both modes (see the module doc).
pub const SAFE_OVERFLOW: bool = true;
/// History of the data services: none (a late subscriber starts with the
/// next sample).
pub const DATA_HISTORY: usize = 0;
/// Publishers of a data service.
pub const DATA_PUBLISHERS: usize = 1;
/// Samples a subscriber may hold at once (each is copied out and released).
pub const MAX_BORROWED: usize = 1;
/// Samples a publisher may have on loan at once.
pub const MAX_LOANED: usize = 1;
/// The Hello service: history per publisher (a late subscriber still gets
/// every Hello sent before it joined).
pub const HELLO_HISTORY: usize = 1;
/// The Hello service: subscriber buffer, and publishers and subscribers
/// (three processes and one more).
pub const HELLO_SLOTS: usize = 4;

/// `max_subscribers` of a data service: its ring subscribers and the spare.
pub fn max_subscribers(link: &Link) -> usize {
    link.subscribers.len() + SPARE_SUBSCRIBERS
}

/// A peer's subscriber buffer in real time, with safe overflow: a slow
/// peer loses its oldest samples (they are stale anyway).
pub(crate) const RT_BUFFER: usize = 4;
/// The plant's subscriber buffer in real time: it records every sample
/// that reaches it, so it keeps a burst of late ones.
pub const RT_BUFFER_PLANT: usize = 64;
type PsFactory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<IoxService, T, ()>;
type EvFactory = iceoryx2::service::port_factory::event::PortFactory<IoxService>;

/// The shortest wait [`Rx::block`] hands to iceoryx2: its listener's
/// timeout is whole µs, and 0 µs would mean none.
const MIN_WAIT: Duration = Duration::from_micros(1);

/// The iceoryx2 transport: one node per process in the domain's prefix.
#[derive(Debug)]
pub struct Iox {
    opts: TransportOptions,
    hello: Option<HelloPorts>,
    node: iceoryx2::node::Node<IoxService>,
    config: Config,
}

/// The hello ports, kept open for the life of the transport.
#[derive(Debug)]
struct HelloPorts {
    _subscriber: iceoryx2::port::subscriber::Subscriber<IoxService, Hello, ()>,
    _publisher: iceoryx2::port::publisher::Publisher<IoxService, Hello, ()>,
    _service: PsFactory<Hello>,
}

fn service_name(s: &'static str, domain: &str) -> Result<ServiceName, NodeError> {
    ServiceName::new(s).map_err(|e| NodeError::Open {
        what: "service",
        service: s,
        domain: domain.to_string(),
        reason: format!("{e:?}"),
    })
}

/// A node named `name` in `domain`'s prefix under [`services::iceoryx2_root`]
/// (docs/WIRE.md §6), after removing the stale resources of the domain's
/// dead nodes; and the config it was made with.
pub(crate) fn domain_node(
    domain: &str,
    name: &str,
) -> Result<(iceoryx2::node::Node<IoxService>, Config), NodeError> {
    let node_err = |reason: String| NodeError::Node {
        domain: domain.to_string(),
        reason,
    };
    let mut config = Config::default();
    let prefix = format!("{}{}_", services::DOMAIN_PREFIX, domain);
    config.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|e| node_err(format!("prefix: {e:?}")))?;
    let root = services::iceoryx2_root();
    config.global.set_root_path(
        &iceoryx2::prelude::Path::new(root.as_bytes())
            .map_err(|e| node_err(format!("root path {root}: {e:?}")))?,
    );
    config.global.node.cleanup_dead_nodes_on_creation = true;
    config.global.node.cleanup_dead_nodes_on_destruction = true;
    config.global.service.cleanup_dead_nodes_on_open = true;
    let node_name = NodeName::new(name).map_err(|e| node_err(format!("node name: {e:?}")))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<IoxService>()
        .map_err(|e| node_err(format!("{e:?}")))?;
    // Explicit pass as well (creation already does one): a run after a
    // kill -9 must not trip over the dead node's services.
    let _ = node.try_cleanup_dead_nodes();
    Ok((node, config))
}

impl Iox {
    /// Create the node of `opts.role` in `opts.domain`, after removing the
    /// stale resources of dead nodes of that domain.
    pub fn open(opts: &TransportOptions) -> Result<Self, NodeError> {
        super::validate_domain(&opts.domain)?;
        iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
        let (node, config) = domain_node(&opts.domain, opts.role.process_name())?;
        Ok(Iox {
            opts: opts.clone(),
            hello: None,
            node,
            config,
        })
    }

    /// This role's port is taken: another process of the role runs in the
    /// domain (its pid unknown here).
    fn busy(&self) -> NodeError {
        NodeError::DomainBusy {
            domain: self.opts.domain.clone(),
            role: self.opts.role,
            pid: 0,
        }
    }

    fn open_err(&self, what: &'static str, service: &'static str, reason: String) -> NodeError {
        NodeError::Open {
            what,
            service,
            domain: self.opts.domain.clone(),
            reason,
        }
    }

    fn data_service<T: Wire>(&self, link: &'static Link) -> Result<PsFactory<T>, NodeError> {
        let name = service_name(link.service, &self.opts.domain)?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(SAFE_OVERFLOW)
            .history_size(DATA_HISTORY)
            .subscriber_max_buffer_size(buffer_size(self.opts.mode, Role::Plant))
            .subscriber_max_borrowed_samples(MAX_BORROWED)
            .max_publishers(DATA_PUBLISHERS)
            .max_subscribers(max_subscribers(link))
            .max_nodes(MAX_NODES)
            .open_or_create()
            .map_err(|e| self.open_err("service", link.service, format!("{e:?}")))
    }

    fn event_service(&self, link: &'static Link) -> Result<EvFactory, NodeError> {
        let name = format!("{}/event", link.service);
        let sn = ServiceName::new(&name)
            .map_err(|e| self.open_err("event service", link.service, format!("{e:?}")))?;
        self.node
            .service_builder(&sn)
            .event()
            .max_notifiers(1)
            .max_listeners(max_subscribers(link))
            .max_nodes(MAX_NODES)
            .open_or_create()
            .map_err(|e| self.open_err("event service", link.service, format!("{e:?}")))
    }
}

/// iceoryx2 sending end.
#[derive(Debug)]
pub struct IoxTx<T: Wire> {
    service: PsFactory<T>,
    publisher: iceoryx2::port::publisher::Publisher<IoxService, T, ()>,
    notifier: Option<iceoryx2::port::notifier::Notifier<IoxService>>,
    _event: Option<EvFactory>,
    link: &'static Link,
}

/// iceoryx2 receiving end.
#[derive(Debug)]
pub struct IoxRx<T: Wire> {
    service: PsFactory<T>,
    subscriber: iceoryx2::port::subscriber::Subscriber<IoxService, T, ()>,
    listener: Option<iceoryx2::port::listener::Listener<IoxService>>,
    _event: Option<EvFactory>,
    link: &'static Link,
    config: Config,
    /// The publisher's node id (0 until the handshake named it).
    publisher_node: u128,
}

impl<T: Wire> Tx<T> for IoxTx<T> {
    #[inline]
    fn send_with<F: FnOnce(&mut T)>(&mut self, fill: F) -> Result<(), NodeError> {
        let service = self.link.service;
        let err = |op: &'static str, reason: String| NodeError::Transport {
            op,
            service,
            reason,
        };
        let publisher = &self.publisher;
        let mut sample = match ipc_scope(|| publisher.loan_uninit()) {
            Ok(s) => s,
            Err(e) => return Err(err("loan", format!("{e:?}"))),
        };
        let slot = sample.payload_mut().write(T::zeroed());
        fill(slot);
        // SAFETY: the payload was fully written by `write` above.
        let sample = unsafe { sample.assume_init() };
        if let Err(e) = ipc_scope(|| sample.send()) {
            return Err(err("send", format!("{e:?}")));
        }
        if let Some(n) = &self.notifier {
            if let Err(e) = ipc_scope(|| n.notify()) {
                return Err(err("notify", format!("{e:?}")));
            }
        }
        Ok(())
    }

    fn wait_connected(&mut self, timeout: Duration) -> Result<(), NodeError> {
        let want = self.link.subscribers.len();
        let service = &self.service;
        let link = self.link;
        poll_until(
            timeout,
            || Ok(service.dynamic_config().number_of_subscribers() >= want),
            || NodeError::ConnectTimeout {
                peer: link.subscribers[0],
                service: link.service,
                timeout,
            },
        )?;
        self.publisher
            .update_connections()
            .map_err(|e| NodeError::Transport {
                op: "connect",
                service: link.service,
                reason: format!("{e:?}"),
            })
    }
}

impl<T: Wire> Rx<T> for IoxRx<T> {
    #[inline]
    fn try_recv(&mut self) -> Result<Option<T>, NodeError> {
        let subscriber = &self.subscriber;
        match ipc_scope(|| subscriber.receive().map(|o| o.map(|s| *s.payload()))) {
            Ok(Some(v)) => Ok(Some(v)),
            Ok(None) => Ok(None),
            Err(e) => Err(NodeError::Transport {
                op: "receive",
                service: self.link.service,
                reason: format!("{e:?}"),
            }),
        }
    }

    fn block(&mut self, max: Duration) -> Result<(), NodeError> {
        use iceoryx2::port::listener::ListenerWaitError;
        // iceoryx2 0.10 waits on a Unix datagram socket with SO_RCVTIMEO
        // set to `max` cut to whole µs, and a zero timeval means "no
        // timeout": below 1 µs the wait would last until the next event,
        // forever if the publisher is dead. Nothing is left to wait for.
        if max < MIN_WAIT {
            return Ok(());
        }
        match &self.listener {
            Some(l) => match l.timed_wait(|_| {}, max) {
                Ok(_) => Ok(()),
                // A signal woke the wait: ours to stop on (SIGINT/SIGTERM),
                // or another one (a wake-up like any other).
                Err(ListenerWaitError::InterruptSignal) => match stop_requested() {
                    Some(sig) => Err(NodeError::Interrupted(sig)),
                    None => Ok(()),
                },
                Err(e) => Err(NodeError::Transport {
                    op: "wait",
                    service: self.link.service,
                    reason: format!("{e:?}"),
                }),
            },
            None => {
                std::thread::sleep(max.min(Duration::from_micros(50)));
                Ok(())
            }
        }
    }

    fn wait_connected(&mut self, timeout: Duration) -> Result<(), NodeError> {
        let service = &self.service;
        let link = self.link;
        poll_until(
            timeout,
            || Ok(service.dynamic_config().number_of_publishers() >= 1),
            || NodeError::ConnectTimeout {
                peer: link.publisher,
                service: link.service,
                timeout,
            },
        )
    }

    fn publisher_alive(&mut self) -> bool {
        if self.publisher_node == 0 {
            return true;
        }
        let id = self.publisher_node;
        let mut state = None;
        let listed = ipc_scope(|| {
            Node::<IoxService>::list(&self.config, |n| {
                if n.node_id().value() == id {
                    state = Some(matches!(n, NodeState::Alive(_)));
                    CallbackProgression::Stop
                } else {
                    CallbackProgression::Continue
                }
            })
        });
        match (listed, state) {
            // A node that is gone from the list, or dead, is not alive.
            (Ok(()), s) => s.unwrap_or(false),
            // The list could not be read: do not call a peer dead for that.
            (Err(_), _) => true,
        }
    }

    fn set_publisher(&mut self, hello: &Hello) {
        self.publisher_node = u128::from(hello.node_id[0]) | (u128::from(hello.node_id[1]) << 64);
    }
}

impl Transport for Iox {
    type Tx<T: Wire> = IoxTx<T>;
    type Rx<T: Wire> = IoxRx<T>;

    fn publisher<T: Wire>(&mut self, link: &'static Link) -> Result<IoxTx<T>, NodeError> {
        let service = self.data_service::<T>(link)?;
        let timeout = self.opts.timeout;
        // With safe overflow (both modes) a full subscriber buffer loses its
        // oldest sample and the strategy is not consulted; it is kept for a
        // service created without overflow.
        let strategy = match self.opts.mode {
            Mode::Lockstep => iceoryx2::prelude::BackpressureStrategy::RetryUntilDelivered,
            Mode::Realtime => iceoryx2::prelude::BackpressureStrategy::DiscardData,
        };
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(MAX_LOANED)
            .backpressure_strategy(strategy)
            .set_backpressure_handler(move |info: &iceoryx2::port::BackpressureInfo| {
                if info.elapsed_time >= timeout {
                    iceoryx2::port::BackpressureAction::DiscardDataAndFail
                } else {
                    iceoryx2::port::BackpressureAction::Retry
                }
            })
            .create()
            .map_err(|e| match e {
                iceoryx2::port::publisher::PublisherCreateError::ExceedsMaxSupportedPublishers => {
                    self.busy()
                }
                e => self.open_err("publisher", link.service, format!("{e:?}")),
            })?;
        // Always notify: whether a subscriber blocks is its own choice.
        let ev = self.event_service(link)?;
        let n = ev
            .notifier_builder()
            .create()
            .map_err(|e| self.open_err("notifier", link.service, format!("{e:?}")))?;
        let (notifier, event) = (Some(n), Some(ev));
        Ok(IoxTx {
            service,
            publisher,
            notifier,
            _event: event,
            link,
        })
    }

    fn subscriber<T: Wire>(&mut self, link: &'static Link) -> Result<IoxRx<T>, NodeError> {
        let service = self.data_service::<T>(link)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer_size(self.opts.mode, self.opts.role))
            .create()
            .map_err(|e| match e {
                iceoryx2::port::subscriber::SubscriberCreateError::ExceedsMaxSupportedSubscribers => self.busy(),
                e => self.open_err("subscriber", link.service, format!("{e:?}")),
            })?;
        let (listener, event) = if self.opts.blocking {
            let ev = self.event_service(link)?;
            let l = ev
                .listener_builder()
                .create()
                .map_err(|e| self.open_err("listener", link.service, format!("{e:?}")))?;
            (Some(l), Some(ev))
        } else {
            (None, None)
        };
        Ok(IoxRx {
            service,
            subscriber,
            listener,
            _event: event,
            link,
            config: self.config.clone(),
            publisher_node: 0,
        })
    }

    fn handshake(&mut self, me: &Hello) -> Result<Peers, NodeError> {
        let name = service_name(services::HELLO, &self.opts.domain)?;
        let service = self
            .node
            .service_builder(&name)
            .publish_subscribe::<Hello>()
            .enable_safe_overflow(SAFE_OVERFLOW)
            .history_size(HELLO_HISTORY)
            .subscriber_max_buffer_size(HELLO_SLOTS)
            .max_publishers(HELLO_SLOTS)
            .max_subscribers(HELLO_SLOTS)
            .max_nodes(MAX_NODES)
            .open_or_create()
            .map_err(|e| self.open_err("service", services::HELLO, format!("{e:?}")))?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(HELLO_SLOTS)
            .history_request(HELLO_HISTORY)
            .create()
            .map_err(|e| self.open_err("subscriber", services::HELLO, format!("{e:?}")))?;
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(|e| self.open_err("publisher", services::HELLO, format!("{e:?}")))?;
        let tr = |op: &'static str, reason: String| NodeError::Transport {
            op,
            service: services::HELLO,
            reason,
        };
        let mut me = *me;
        let id = self.node.id().value();
        me.node_id = [id as u64, (id >> 64) as u64];
        let me = &me;
        publisher
            .send_copy(*me)
            .map_err(|e| tr("send", format!("{e:?}")))?;
        let mut col = HelloCollector::new(me, &self.opts.domain);
        let timeout = self.opts.timeout;
        let start = Instant::now();
        let peers = loop {
            // Deliver our Hello (history) to subscribers that joined since.
            publisher
                .update_connections()
                .map_err(|e| tr("connect", format!("{e:?}")))?;
            while let Some(s) = subscriber
                .receive()
                .map_err(|e| tr("receive", format!("{e:?}")))?
            {
                if let Err(e) = col.add(s.payload()) {
                    // Let the peers see our Hello too, so that every process
                    // reports the mismatch (not a timeout) -- including a
                    // peer that has not started yet: wait (up to the
                    // timeout) until both peers have been heard from, so
                    // their subscribers exist and get our Hello's history.
                    drop(s);
                    while !col.heard_all() && start.elapsed() < timeout {
                        if stop_requested().is_some() {
                            break;
                        }
                        let _ = publisher.update_connections();
                        while let Ok(Some(s)) = subscriber.receive() {
                            let _ = col.add(s.payload());
                        }
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    let linger = Instant::now();
                    while linger.elapsed() < HELLO_LINGER {
                        let _ = publisher.update_connections();
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    return Err(e);
                }
            }
            if let Some(p) = col.done() {
                break p;
            }
            col.pause(start, timeout)?;
        };
        check_peers(me, &peers.hellos)?;
        // Both peers' subscribers exist now (they are created before their
        // Hello is sent): make sure our Hello reaches them. The hello ports
        // stay open until this transport is dropped, so a slower peer can
        // still read our Hello.
        publisher
            .update_connections()
            .map_err(|e| tr("connect", format!("{e:?}")))?;
        self.hello = Some(HelloPorts {
            _subscriber: subscriber,
            _publisher: publisher,
            _service: service,
        });
        Ok(peers)
    }

    fn name(&self) -> &'static str {
        "iceoryx2"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wait shorter than 1 µs with no publisher at all returns (it used
    /// to become a wait without a timeout, and a plant whose actuator was
    /// SIGKILLed hung in it instead of naming the dead peer).
    #[test]
    fn a_sub_microsecond_block_returns_without_a_publisher() {
        let domain = format!("t-block-{}", std::process::id());
        let opts = TransportOptions {
            role: Role::Plant,
            domain: domain.clone(),
            timeout: Duration::from_secs(1),
            mode: Mode::Realtime,
            blocking: true,
            zenoh: Default::default(),
        };
        let (done_tx, done) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut tr = Iox::open(&opts).expect("a node");
            let link = &crate::services::LINKS[2];
            let mut rx = tr
                .subscriber::<crate::wire::ActuatorSample>(link)
                .expect("a subscriber");
            for ns in [0, 1, 999] {
                rx.block(Duration::from_nanos(ns)).expect("a wait");
            }
            rx.block(Duration::from_micros(50)).expect("a timed wait");
            // The ports and the node go (with their files) before we say so.
            drop(rx);
            drop(tr);
            let _ = done_tx.send(());
        });
        let returned = done.recv_timeout(Duration::from_secs(30)).is_ok();
        // What iceoryx2 keeps of the domain after its node left.
        let prefix = format!("{}{domain}_", services::DOMAIN_PREFIX);
        for dir in ["/dev/shm".to_string(), services::iceoryx2_root()] {
            for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        assert!(returned, "block(< 1 µs) did not return");
    }
}
