//! The plant's ports: connecting them (data ports first, then the
//! handshake — a peer's Hello implies its ports exist — then the connection
//! counts, so nothing is sent before both peers listen) and shutting them
//! down (END to the peers, then their acknowledgements, briefly, so that all
//! three leave together; a peer at fault is not waited for, and the actuator
//! learns the END through the controller).

use super::outcome::{fault, End};
use shared_types::runtime::transport::{Peers, Rx, Transport, Tx, Wire};
use shared_types::runtime::wait::{Expect, Waiter};
use shared_types::runtime::NodeError;
use shared_types::services::{Role, LINKS};
use shared_types::wire::{ActuatorSample, ControlSample, Flags, HasHeader, Hello, PlantSample};
use std::time::Duration;

/// The plant's three ports and its peers.
pub(crate) struct Ports<Tr: Transport> {
    /// x_k to the controller.
    pub tx: Tr::Tx<PlantSample>,
    /// ControlSample k (the record).
    pub rx_ctrl: Tr::Rx<ControlSample>,
    /// ActuatorSample k (u_k).
    pub rx_act: Tr::Rx<ActuatorSample>,
    /// The peers' Hellos.
    pub peers: Peers,
}

impl<Tr: Transport> std::fmt::Debug for Ports<Tr> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ports").finish_non_exhaustive()
    }
}

/// Open, shake hands, wait for every connection.
pub(crate) fn connect<Tr: Transport>(
    tr: &mut Tr,
    hello: &Hello,
    timeout: Duration,
) -> Result<Ports<Tr>, NodeError> {
    let mut tx = tr.publisher::<PlantSample>(&LINKS[0])?;
    let mut rx_ctrl = tr.subscriber::<ControlSample>(&LINKS[1])?;
    let mut rx_act = tr.subscriber::<ActuatorSample>(&LINKS[2])?;
    let peers = tr.handshake(hello)?;
    rx_ctrl.set_publisher(peers.hello(Role::Ctrl));
    rx_act.set_publisher(peers.hello(Role::Actuator));
    tx.wait_connected(timeout)?;
    rx_ctrl.wait_connected(timeout)?;
    rx_act.wait_connected(timeout)?;
    Ok(Ports {
        tx,
        rx_ctrl,
        rx_act,
        peers,
    })
}

impl<Tr: Transport> Ports<Tr> {
    /// Tell the peers the run is over (`steps` completed) and wait briefly
    /// for their END acknowledgements.
    pub(crate) fn shutdown(&mut self, end: &End, steps: u64, n: u32, waiter: &Waiter) {
        let fl = match end {
            End::Completed | End::Diverged(_) => Flags::END,
            End::Failed(e) => e.abort_flags(Role::Plant),
        };
        let _ = self.tx.send_with(|p| {
            p.header.k = steps;
            p.header.n = n;
            p.header.set_flags(fl);
        });
        let ack = waiter.timeout.min(Duration::from_secs(1));
        let at_fault = fault(end);
        let (ctrl_pid, act_pid) = (self.peers.pid(Role::Ctrl), self.peers.pid(Role::Actuator));
        if at_fault != Some(Role::Ctrl) {
            drain_until_end(waiter, &mut self.rx_ctrl, ctrl_pid, ack);
            if at_fault != Some(Role::Actuator) {
                drain_until_end(waiter, &mut self.rx_act, act_pid, ack);
            }
        }
    }
}

/// Receive until the peer's END (or its death, or the timeout).
fn drain_until_end<T: Wire + HasHeader, R: Rx<T>>(
    waiter: &Waiter,
    rx: &mut R,
    pid: u32,
    timeout: Duration,
) {
    let e = Expect {
        peer: T::SENDER,
        pid,
        what: "END",
        k: 0,
    };
    for _ in 0..(shared_types::runtime::transport::iox::RT_BUFFER_PLANT + 8) {
        match waiter.recv_within(rx, e, timeout) {
            Ok(v) if v.header().is_end() => return,
            Ok(_) => continue,
            Err(_) => return,
        }
    }
}

/// An END from a peer aborts the run; any other step than `k` is a
/// protocol error.
pub(crate) fn check_seq<T: HasHeader>(sample: &T, k: u64) -> Result<(), NodeError> {
    let (h, peer, what) = (sample.header(), T::SENDER, T::NAME);
    if h.is_end() {
        return Err(NodeError::from_abort(peer, k, h.flags()));
    }
    if h.k != k {
        return Err(NodeError::Sequence {
            peer,
            what,
            expected: k,
            got: h.k,
        });
    }
    Ok(())
}
