//! How `cosim launch --transport zenoh` wires the three: a star with the
//! plant as its router. The plant listens (on `--zenoh-listen`, or on a
//! free loopback port the supervisor picks), the controller and the
//! actuator connect to it; `--zenoh-connect` alone sends all three to a
//! router of the user's; `--zenoh-config` hands the one file to all three.
//! Data path: the launch flags → one [`ZenohOptions`] per role → each
//! process's `--zenoh-*` flags.

use super::{LaunchError, LaunchSpec};
use shared_types::runtime::args::TransportKind;
use shared_types::runtime::transport::ZenohOptions;
use shared_types::services::Role;

/// The endpoint a local peer connects to for a listen endpoint: the
/// wildcard addresses become loopback.
fn local_endpoint(listen: &str) -> String {
    listen
        .replacen("/0.0.0.0:", "/127.0.0.1:", 1)
        .replacen("/[::]:", "/[::1]:", 1)
}

/// A TCP port on loopback that was free a moment ago.
fn free_port() -> Result<u16, LaunchError> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").map_err(LaunchError::ZenohPort)?;
    Ok(l.local_addr().map_err(LaunchError::ZenohPort)?.port())
}

impl LaunchSpec {
    /// The zenoh options of plant, controller and actuator (all default
    /// unless the transport is zenoh).
    pub fn zenoh_wiring(&self) -> Result<[ZenohOptions; 3], LaunchError> {
        let c = &self.common;
        if c.transport != TransportKind::Zenoh {
            return Ok(Default::default());
        }
        let given = c.zenoh_options();
        if given.config.is_some() || (given.listen.is_empty() && !given.connect.is_empty()) {
            return Ok([given.clone(), given.clone(), given]);
        }
        let listen = if given.listen.is_empty() {
            vec![format!("tcp/127.0.0.1:{}", free_port()?)]
        } else {
            given.listen.clone()
        };
        let mut connect: Vec<String> = listen.iter().map(|l| local_endpoint(l)).collect();
        connect.extend(given.connect.iter().cloned());
        let plant = ZenohOptions {
            listen,
            connect: given.connect,
            config: None,
        };
        let peer = ZenohOptions {
            listen: Vec::new(),
            connect,
            config: None,
        };
        Ok([plant, peer.clone(), peer])
    }
}

/// Parse `--remote ctrl|act`.
pub fn parse_remote(s: &str) -> Result<Role, String> {
    match s {
        "ctrl" | "ctrl-proc" => Ok(Role::Ctrl),
        "act" | "hysteresis-proc" => Ok(Role::Actuator),
        _ => Err(format!(
            "`{s}`: expected ctrl or act (the plant is the one that records)"
        )),
    }
}

impl LaunchSpec {
    /// A `--remote` launch needs zenoh and an endpoint the other host can
    /// reach, and no foreign command in that role.
    pub fn check_remote(&self) -> Result<(), LaunchError> {
        let Some(role) = self.remote else {
            return Ok(());
        };
        let bad = |reason: &str| LaunchError::Remote {
            role,
            reason: reason.to_string(),
        };
        if self.common.transport != TransportKind::Zenoh {
            return Err(bad("needs --transport zenoh"));
        }
        if self.common.zenoh_listen.is_empty() && self.common.zenoh_config.is_none() {
            return Err(bad(
                "needs --zenoh-listen ENDPOINT that the other host can reach, e.g. tcp/0.0.0.0:7447",
            ));
        }
        if self.foreign.of(role).is_some() {
            return Err(bad("conflicts with a foreign command in that role"));
        }
        Ok(())
    }

    /// The command line the other host runs for the `--remote` role:
    /// the shared flags, the peer's own, and a connect to our listen
    /// endpoint (its host part left for the user where it is a wildcard).
    pub fn remote_command(&self, role: Role, wiring: &[ZenohOptions; 3]) -> String {
        let mut a = vec![role.process_name().to_string()];
        let mut shared = self.common.to_args_shared();
        // The scenario by name or path as given; the other host needs the
        // same file (the fingerprint refuses any other).
        a.append(&mut shared);
        a.extend(self.peer.to_args());
        let z = of(wiring, Role::Plant);
        match &z.config {
            Some(c) => a.extend(["--zenoh-config".into(), c.display().to_string()]),
            None => {
                for l in &z.listen {
                    a.extend([
                        "--zenoh-connect".into(),
                        l.replacen("/0.0.0.0:", "/SIM_HOST:", 1).replacen(
                            "/[::]:",
                            "/SIM_HOST:",
                            1,
                        ),
                    ]);
                }
            }
        }
        shell_words::join(a)
    }
}

/// The options of `role` out of [`LaunchSpec::zenoh_wiring`]'s three.
pub(super) fn of(w: &[ZenohOptions; 3], role: Role) -> &ZenohOptions {
    match role {
        Role::Plant => &w[0],
        Role::Ctrl => &w[1],
        Role::Actuator => &w[2],
    }
}

#[cfg(test)]
mod tests {
    use super::local_endpoint;

    #[test]
    fn a_wildcard_listen_is_reached_on_loopback() {
        assert_eq!(local_endpoint("tcp/0.0.0.0:7447"), "tcp/127.0.0.1:7447");
        assert_eq!(local_endpoint("tcp/[::]:7447"), "tcp/[::1]:7447");
        assert_eq!(local_endpoint("tcp/10.0.0.1:7447"), "tcp/10.0.0.1:7447");
    }
}
