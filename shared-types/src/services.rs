//! Every service name and the protocol version, in one place (like the
//! `_examples_common` module of the iceoryx2 examples): the three processes
//! open exactly these.
//!
//! Names are the same in every domain; domains are kept apart by the
//! iceoryx2 `global.prefix` (see the runtime's iceoryx2 transport), so concurrent runs never
//! see each other's services.

/// Version of the wire protocol (layouts of [`crate::wire`] and the order of
/// messages). Peers with a different version refuse to start. Bump it with
/// the `.vN` of the wire type names.
///
/// v2: [`crate::wire::Stamps`] carries the compute time of the controller
/// and the actuator (real-time mode). v3: the header carries the peers'
/// previous steps (skips), ActuatorSample carries v_k, replayed skips,
/// Hello v2 carries the sender's real-time hygiene.
pub const PROTOCOL_VERSION: u32 = 3;

/// Start-up handshake: every process publishes one [`crate::wire::Hello`].
/// Its name does not change with the protocol version (see
/// [`crate::wire::Hello`]).
pub const HELLO: &str = "cosim/v1/hello";
/// plant → controller: [`crate::wire::PlantSample`].
pub(crate) const PLANT_STATE: &str = "cosim/v3/plant/state";
/// controller → actuator and plant: [`crate::wire::ControlSample`].
pub const CONTROL: &str = "cosim/v3/ctrl/control";
/// actuator → plant: [`crate::wire::ActuatorSample`].
pub(crate) const ACTUATOR: &str = "cosim/v3/act/output";

/// Prefix of the iceoryx2 file names of a domain: `cosim_<domain>_`.
pub const DOMAIN_PREFIX: &str = "cosim_";

/// The folder where iceoryx2 keeps its node and service files for this
/// user: one per user, so that a run as one user never trips over another
/// user's files (iceoryx2's default, `/tmp/iceoryx2/`, is created by the
/// first user with rights only for itself).
pub fn iceoryx2_root() -> String {
    // SAFETY: getuid has no preconditions and cannot fail.
    let uid = unsafe { libc::getuid() };
    format!("/tmp/cosim-iceoryx2-{uid}/")
}

/// The three processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Role {
    /// plant-proc: the world (time, noise, switching) and the recorder.
    Plant = 1,
    /// ctrl-proc: the adaptive fuzzy backstepping controller.
    Ctrl = 2,
    /// hysteresis-proc: the Bouc–Wen actuator.
    Actuator = 3,
}

impl Role {
    /// All roles, in ring order.
    pub const ALL: [Role; 3] = [Role::Plant, Role::Ctrl, Role::Actuator];

    /// The executable name, used in every message about a peer.
    pub fn process_name(self) -> &'static str {
        match self {
            Role::Plant => "plant-proc",
            Role::Ctrl => "ctrl-proc",
            Role::Actuator => "hysteresis-proc",
        }
    }

    /// From the wire value.
    pub fn from_u32(v: u32) -> Option<Role> {
        Role::ALL.into_iter().find(|r| *r as u32 == v)
    }

    /// The other two roles.
    pub fn peers(self) -> [Role; 2] {
        match self {
            Role::Plant => [Role::Ctrl, Role::Actuator],
            Role::Ctrl => [Role::Plant, Role::Actuator],
            Role::Actuator => [Role::Plant, Role::Ctrl],
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.process_name())
    }
}

/// Who publishes and who subscribes each data service (for connection
/// checks and messages).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Link {
    /// Service name.
    pub service: &'static str,
    /// The one publisher.
    pub publisher: Role,
    /// The subscribers.
    pub subscribers: &'static [Role],
}

/// The three data links of the ring.
pub const LINKS: [Link; 3] = [
    Link {
        service: PLANT_STATE,
        publisher: Role::Plant,
        subscribers: &[Role::Ctrl],
    },
    Link {
        service: CONTROL,
        publisher: Role::Ctrl,
        subscribers: &[Role::Actuator, Role::Plant],
    },
    Link {
        service: ACTUATOR,
        publisher: Role::Actuator,
        subscribers: &[Role::Plant],
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_round_trip() {
        for r in Role::ALL {
            assert_eq!(Role::from_u32(r as u32), Some(r));
            assert!(!r.peers().contains(&r));
        }
        assert_eq!(Role::from_u32(0), None);
    }
}
