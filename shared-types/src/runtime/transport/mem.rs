//! The in-memory transport: the three roles as threads of one process,
//! wired through queues in a shared [`MemDomain`]. The same loops run over
//! it as over iceoryx2, so the protocol (lockstep equality, sequence, END,
//! wait strategies, replayed skips) is tested in milliseconds without
//! starting processes. A sample is copied as bytes ([`Pod`](crate::wire::Pod)); a real-time
//! subscriber keeps at most as many samples as the iceoryx2 one and loses
//! the oldest, as iceoryx2's safe overflow does.

use super::{Peers, Rx, Transport, TransportOptions, Tx, Wire};
use crate::runtime::args::Mode;
use crate::runtime::error::NodeError;
use crate::runtime::handshake::{check_peers, HelloCollector};
use crate::services::{Link, Role};
use crate::wire::Hello;
use std::collections::{HashMap, VecDeque};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// One subscriber's queue.
#[derive(Debug, Default)]
struct Queue {
    items: Mutex<VecDeque<Vec<u8>>>,
    ready: Condvar,
}

#[derive(Debug, Default)]
struct State {
    hellos: Vec<Hello>,
    queues: HashMap<(&'static str, u32), Arc<Queue>>,
    alive: HashMap<u32, Arc<AtomicBool>>,
}

/// The shared "domain" of one in-memory run (clone it into each role).
#[derive(Debug, Clone, Default)]
pub struct MemDomain {
    state: Arc<Mutex<State>>,
    changed: Arc<Condvar>,
}

impl MemDomain {
    /// A fresh domain.
    pub fn new() -> Self {
        Self::default()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The in-memory transport of one role.
#[derive(Debug)]
pub struct Mem {
    opts: TransportOptions,
    domain: MemDomain,
    alive: Arc<AtomicBool>,
}

impl Mem {
    /// Join `domain` as `opts.role`.
    pub fn open(domain: &MemDomain, opts: &TransportOptions) -> Result<Self, NodeError> {
        let alive = Arc::new(AtomicBool::new(true));
        domain
            .lock()
            .alive
            .insert(opts.role as u32, Arc::clone(&alive));
        Ok(Mem {
            opts: opts.clone(),
            domain: domain.clone(),
            alive,
        })
    }
}

impl Drop for Mem {
    fn drop(&mut self) {
        self.alive.store(false, Ordering::Release);
        // Wake every waiter so it notices.
        let st = self.domain.lock();
        for q in st.queues.values() {
            q.ready.notify_all();
        }
        self.domain.changed.notify_all();
    }
}

/// Sending end.
#[derive(Debug)]
pub struct MemTx<T> {
    domain: MemDomain,
    link: &'static Link,
    /// Each subscriber's queue and capacity.
    queues: Vec<(Arc<Queue>, usize)>,
    mode: Mode,
    _t: PhantomData<T>,
}

/// Receiving end.
#[derive(Debug)]
pub struct MemRx<T> {
    queue: Arc<Queue>,
    publisher: Option<Arc<AtomicBool>>,
    domain: MemDomain,
    link: &'static Link,
    _t: PhantomData<T>,
}

fn capacity(mode: Mode, role: Role) -> usize {
    match (mode, role) {
        (Mode::Lockstep, _) => usize::MAX,
        (Mode::Realtime, Role::Plant) => 64,
        (Mode::Realtime, _) => 4,
    }
}

impl<T: Wire> Tx<T> for MemTx<T> {
    fn send_with<F: FnOnce(&mut T)>(&mut self, fill: F) -> Result<(), NodeError> {
        let mut v = <T as crate::wire::Zeroed>::zeroed();
        fill(&mut v);
        for (q, cap) in &self.queues {
            let mut items = q.items.lock().unwrap_or_else(|e| e.into_inner());
            if items.len() >= *cap {
                items.pop_front();
            }
            items.push_back(v.as_bytes().to_vec());
            q.ready.notify_all();
        }
        Ok(())
    }

    fn wait_connected(&mut self, timeout: Duration) -> Result<(), NodeError> {
        let start = Instant::now();
        loop {
            {
                let st = self.domain.lock();
                let qs: Vec<(Arc<Queue>, usize)> = self
                    .link
                    .subscribers
                    .iter()
                    .filter_map(|r| {
                        st.queues
                            .get(&(self.link.service, *r as u32))
                            .map(|q| (Arc::clone(q), capacity(self.mode, *r)))
                    })
                    .collect();
                if qs.len() == self.link.subscribers.len() {
                    self.queues = qs;
                    return Ok(());
                }
            }
            if start.elapsed() >= timeout {
                return Err(NodeError::ConnectTimeout {
                    peer: self.link.subscribers[0],
                    service: self.link.service,
                    timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

impl<T: Wire> Rx<T> for MemRx<T> {
    fn try_recv(&mut self) -> Result<Option<T>, NodeError> {
        let mut items = self.queue.items.lock().unwrap_or_else(|e| e.into_inner());
        match items.pop_front() {
            Some(b) => T::from_bytes(&b).map(Some).ok_or(NodeError::Transport {
                op: "receive",
                service: self.link.service,
                reason: format!("sample of {} bytes", b.len()),
            }),
            None => Ok(None),
        }
    }

    fn block(&mut self, max: Duration) -> Result<(), NodeError> {
        let items = self.queue.items.lock().unwrap_or_else(|e| e.into_inner());
        if items.is_empty() {
            let _ = self.queue.ready.wait_timeout(items, max);
        }
        Ok(())
    }

    fn wait_connected(&mut self, _timeout: Duration) -> Result<(), NodeError> {
        Ok(())
    }

    fn publisher_alive(&mut self) -> bool {
        self.publisher
            .as_ref()
            .is_none_or(|a| a.load(Ordering::Acquire))
    }

    fn set_publisher(&mut self, hello: &Hello) {
        self.publisher = self.domain.lock().alive.get(&hello.role).cloned();
    }
}

impl Transport for Mem {
    type Tx<T: Wire> = MemTx<T>;
    type Rx<T: Wire> = MemRx<T>;

    fn publisher<T: Wire>(&mut self, link: &'static Link) -> Result<MemTx<T>, NodeError> {
        Ok(MemTx {
            domain: self.domain.clone(),
            link,
            queues: Vec::new(),
            mode: self.opts.mode,
            _t: PhantomData,
        })
    }

    fn subscriber<T: Wire>(&mut self, link: &'static Link) -> Result<MemRx<T>, NodeError> {
        let queue = Arc::new(Queue::default());
        self.domain
            .lock()
            .queues
            .insert((link.service, self.opts.role as u32), Arc::clone(&queue));
        Ok(MemRx {
            queue,
            publisher: None,
            domain: self.domain.clone(),
            link,
            _t: PhantomData,
        })
    }

    fn handshake(&mut self, me: &Hello) -> Result<Peers, NodeError> {
        self.domain.lock().hellos.push(*me);
        self.domain.changed.notify_all();
        let start = Instant::now();
        let timeout = self.opts.timeout;
        loop {
            let mut col = HelloCollector::new(me, &self.opts.domain);
            let hellos = self.domain.lock().hellos.clone();
            for h in &hellos {
                col.add(h)?;
            }
            if let Some(p) = col.done() {
                check_peers(me, &p.hellos)?;
                return Ok(p);
            }
            col.pause(start, timeout)?;
        }
    }

    fn name(&self) -> &'static str {
        "memory"
    }
}
