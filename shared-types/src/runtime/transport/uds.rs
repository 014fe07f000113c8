//! The Unix-datagram-socket transport: the same three processes, the same
//! loops and the same wait strategy, wired the way a user would otherwise
//! write it. It exists as the baseline of the benchmark.
//!
//! Layout: `$TMPDIR/cosim-uds-<domain>/`, one socket bound by each
//! subscriber per link (`<link>.<role>.sock`) and one hello socket per
//! process (`hello.<role>.sock`). A sample is one datagram of the wire
//! type's bytes ([`Pod`]); the sender copies it into the kernel and the
//! receiver copies it out (two copies per hop, plus two syscalls).

use super::{Peers, Rx, Transport, TransportOptions, Tx, Wire};
use crate::runtime::args::Mode;
use crate::runtime::error::check_stop;
use crate::runtime::error::NodeError;
use crate::runtime::handshake::{check_peers, HelloCollector};
use crate::runtime::signals::{process_alive, stop_requested};
use crate::services::{Link, Role};
use crate::wire::{Hello, Pod, Zeroed};
use std::io::ErrorKind;
use std::marker::PhantomData;
use std::os::fd::AsRawFd;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The Unix datagram transport of one process.
#[derive(Debug)]
pub struct Uds {
    opts: TransportOptions,
    dir: PathBuf,
    owned: Vec<PathBuf>,
    hello: Option<UnixDatagram>,
}

fn sanitize(service: &str) -> String {
    service.replace('/', "_")
}

impl Uds {
    /// Create the socket folder of the domain.
    pub fn open(opts: &TransportOptions) -> Result<Self, NodeError> {
        super::validate_domain(&opts.domain)?;
        let dir = std::env::temp_dir().join(format!("cosim-uds-{}", opts.domain));
        std::fs::create_dir_all(&dir).map_err(|e| NodeError::Open {
            what: "socket folder",
            service: "uds",
            domain: opts.domain.clone(),
            reason: format!("{}: {e}", dir.display()),
        })?;
        Ok(Uds {
            opts: opts.clone(),
            dir,
            owned: Vec::new(),
            hello: None,
        })
    }

    fn path(&self, name: &str, role: Role) -> PathBuf {
        self.dir
            .join(format!("{name}.{}.sock", role.process_name()))
    }

    fn bind(&mut self, path: &Path, service: &'static str) -> Result<UnixDatagram, NodeError> {
        // A stale file of a killed run would make bind fail: replace it.
        let _ = std::fs::remove_file(path);
        let sock = UnixDatagram::bind(path).map_err(|e| NodeError::Open {
            what: "socket",
            service,
            domain: self.opts.domain.clone(),
            reason: format!("{}: {e}", path.display()),
        })?;
        self.owned.push(path.to_path_buf());
        Ok(sock)
    }
}

impl Drop for Uds {
    fn drop(&mut self) {
        for p in &self.owned {
            let _ = std::fs::remove_file(p);
        }
        let _ = std::fs::remove_dir(&self.dir); // succeeds for the last one out
    }
}

/// Sending end: one connected socket per subscriber.
#[derive(Debug)]
pub struct UdsTx<T> {
    dests: Vec<(PathBuf, Role)>,
    socks: Vec<UnixDatagram>,
    link: &'static Link,
    realtime: bool,
    _t: PhantomData<T>,
}

/// Receiving end: the bound socket of this subscriber.
#[derive(Debug)]
pub struct UdsRx<T> {
    sock: UnixDatagram,
    link: &'static Link,
    /// The publisher's pid (0 until the handshake named it).
    publisher_pid: u32,
    _t: PhantomData<T>,
}

fn transport_err(op: &'static str, service: &'static str, e: std::io::Error) -> NodeError {
    NodeError::Transport {
        op,
        service,
        reason: e.to_string(),
    }
}

/// Non-blocking receive of one datagram into a `T`.
fn recv_dontwait<T: Pod + Zeroed>(
    sock: &UnixDatagram,
    service: &'static str,
) -> Result<Option<T>, NodeError> {
    let mut v = T::zeroed();
    let size = std::mem::size_of::<T>();
    // SAFETY: `v` is a valid, writable Pod of `size` bytes; any bytes
    // written into it form a valid T. The length is checked below.
    let n = unsafe {
        libc::recv(
            sock.as_raw_fd(),
            (&mut v as *mut T).cast::<libc::c_void>(),
            size,
            libc::MSG_DONTWAIT,
        )
    };
    if n < 0 {
        let e = std::io::Error::last_os_error();
        return match e.kind() {
            ErrorKind::WouldBlock | ErrorKind::Interrupted => Ok(None),
            _ => Err(transport_err("receive", service, e)),
        };
    }
    if n as usize != size {
        return Err(NodeError::Transport {
            op: "receive",
            service,
            reason: format!("datagram of {n} bytes, expected {size}"),
        });
    }
    Ok(Some(v))
}

/// Longest wait of a real-time send for room in a full receive queue.
const FULL_QUEUE_WAIT: Duration = Duration::from_millis(1);

/// Wait up to `max` (at least 1 ms: poll's unit) for `events` on `sock`:
/// whether they came. An interrupted wait counts as a wake-up without
/// them; another poll error is returned.
fn poll_fd(sock: &UnixDatagram, events: libc::c_short, max: Duration) -> std::io::Result<bool> {
    let mut fd = libc::pollfd {
        fd: sock.as_raw_fd(),
        events,
        revents: 0,
    };
    let ms = max.as_millis().clamp(1, i32::MAX as u128) as i32;
    // SAFETY: one valid pollfd.
    let r = unsafe { libc::poll(&mut fd, 1, ms) };
    if r < 0 {
        let e = std::io::Error::last_os_error();
        return if e.kind() == ErrorKind::Interrupted {
            Ok(false)
        } else {
            Err(e)
        };
    }
    Ok(r > 0 && fd.revents & events != 0)
}

impl<T: Wire> Tx<T> for UdsTx<T> {
    #[inline]
    fn send_with<F: FnOnce(&mut T)>(&mut self, fill: F) -> Result<(), NodeError> {
        let mut v = T::zeroed();
        fill(&mut v);
        let bytes = v.as_bytes();
        for (s, (_, to)) in self.socks.iter().zip(&self.dests) {
            let mut r = s.send(bytes);
            if *to == Role::Plant && matches!(&r, Err(e) if e.kind() == ErrorKind::WouldBlock) {
                // Real time, the plant's queue full (the kernel holds
                // net.unix.max_dgram_qlen datagrams, 10 by default, where
                // iceoryx2 keeps 64 for it): a burst after a stall, sent at
                // a higher priority than the plant's on its CPU, so that the
                // plant cannot drain it until we wait. Losing it would lose
                // the skip chains the samples carry. Wait for room,
                // [`FULL_QUEUE_WAIT`] at most, then drop it. (The plant's own
                // sends never wait: its tick comes first.)
                if matches!(poll_fd(s, libc::POLLOUT, FULL_QUEUE_WAIT), Ok(true)) {
                    r = s.send(bytes);
                }
            }
            match r {
                Ok(_) => {}
                // A subscriber that went away, or (real time) one whose
                // queue stayed full: as with iceoryx2, not an error of the
                // sender (the waits notice the silent peer).
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::ConnectionRefused | ErrorKind::NotFound | ErrorKind::WouldBlock
                    ) => {}
                Err(e) => return Err(transport_err("send", self.link.service, e)),
            }
        }
        Ok(())
    }

    fn wait_connected(&mut self, timeout: Duration) -> Result<(), NodeError> {
        let start = Instant::now();
        self.socks.clear();
        for (path, role) in &self.dests {
            loop {
                let s = UnixDatagram::unbound()
                    .map_err(|e| transport_err("socket", self.link.service, e))?;
                if s.connect(path).is_ok() {
                    // Real time: a full receive queue drops the sample
                    // rather than block the sender's tick.
                    if self.realtime {
                        s.set_nonblocking(true)
                            .map_err(|e| transport_err("socket", self.link.service, e))?;
                    }
                    self.socks.push(s);
                    break;
                }
                check_stop()?;
                if start.elapsed() >= timeout {
                    return Err(NodeError::ConnectTimeout {
                        peer: *role,
                        service: self.link.service,
                        timeout,
                    });
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        Ok(())
    }
}

impl<T: Wire> Rx<T> for UdsRx<T> {
    #[inline]
    fn try_recv(&mut self) -> Result<Option<T>, NodeError> {
        recv_dontwait::<T>(&self.sock, self.link.service)
    }

    fn block(&mut self, max: Duration) -> Result<(), NodeError> {
        poll_fd(&self.sock, libc::POLLIN, max)
            .map(|_| ())
            .map_err(|e| transport_err("wait", self.link.service, e))
    }

    fn wait_connected(&mut self, _timeout: Duration) -> Result<(), NodeError> {
        Ok(()) // the socket is bound; publishers connect to it
    }

    fn publisher_alive(&mut self) -> bool {
        process_alive(self.publisher_pid)
    }

    fn set_publisher(&mut self, hello: &Hello) {
        self.publisher_pid = hello.pid;
    }
}

impl Transport for Uds {
    type Tx<T: Wire> = UdsTx<T>;
    type Rx<T: Wire> = UdsRx<T>;

    fn publisher<T: Wire>(&mut self, link: &'static Link) -> Result<UdsTx<T>, NodeError> {
        let dests = link
            .subscribers
            .iter()
            .map(|r| (self.path(&sanitize(link.service), *r), *r))
            .collect();
        Ok(UdsTx {
            dests,
            socks: Vec::new(),
            link,
            realtime: self.opts.mode == Mode::Realtime,
            _t: PhantomData,
        })
    }

    fn subscriber<T: Wire>(&mut self, link: &'static Link) -> Result<UdsRx<T>, NodeError> {
        let path = self.path(&sanitize(link.service), self.opts.role);
        let sock = self.bind(&path, link.service)?;
        Ok(UdsRx {
            sock,
            link,
            publisher_pid: 0,
            _t: PhantomData,
        })
    }

    fn handshake(&mut self, me: &Hello) -> Result<Peers, NodeError> {
        const SVC: &str = crate::services::HELLO;
        let role = self.opts.role;
        let own = self.path("hello", role);
        let sock = self.bind(&own, SVC)?;
        let timeout = self.opts.timeout;
        let start = Instant::now();
        let mut col = HelloCollector::new(me, &self.opts.domain);
        let peers = role.peers();
        let mut sent = [false; 2];
        let peers_hellos = loop {
            for (i, p) in peers.iter().enumerate() {
                if !sent[i] {
                    sent[i] = sock.send_to(me.as_bytes(), self.path("hello", *p)).is_ok();
                }
            }
            while let Some(h) = recv_dontwait::<Hello>(&sock, SVC)? {
                if let Err(e) = col.add(&h) {
                    // Make sure the peers get our Hello and refuse too,
                    // including a peer that has not bound its socket yet:
                    // keep trying (up to the timeout) until our Hello is in
                    // both peers' sockets, where it waits for them.
                    // A peer we have heard from whose socket is gone has
                    // left: it needs nothing more.
                    loop {
                        while let Ok(Some(h)) = recv_dontwait::<Hello>(&sock, SVC) {
                            let _ = col.add(&h);
                        }
                        for (i, p) in peers.iter().enumerate() {
                            if !sent[i] {
                                let ok =
                                    sock.send_to(me.as_bytes(), self.path("hello", *p)).is_ok();
                                sent[i] = ok || col.heard(i);
                            }
                        }
                        if sent == [true, true]
                            || start.elapsed() >= timeout
                            || stop_requested().is_some()
                        {
                            break;
                        }
                        std::thread::sleep(Duration::from_millis(1));
                    }
                    return Err(e);
                }
            }
            if let (Some(p), [true, true]) = (col.done(), sent) {
                break p;
            }
            col.pause(start, timeout)?;
        };
        check_peers(me, &peers_hellos.hellos)?;
        self.hello = Some(sock);
        Ok(peers_hellos)
    }

    fn name(&self) -> &'static str {
        "uds"
    }
}
