//! A read-only tap on a running run: one subscriber on each of the three
//! data services, in the spare slot every data service keeps
//! (`super::iox::SPARE_SUBSCRIBERS`). It opens the services (it never
//! creates one), so it joins a run that is there and finds nothing
//! otherwise; it publishes nothing and sends no Hello, so the ring does not
//! know it is there. The services have safe overflow: a tap that reads too
//! slowly loses its own oldest samples and never holds up a publisher.
//! Data path: the run's publishers → the tap's subscriber buffers →
//! [`Tap::drain`] → the caller (`cosim top`).

use super::iox::{domain_node, IoxService};
use crate::runtime::error::NodeError;
use crate::services::{ACTUATOR, CONTROL, PLANT_STATE};
use crate::wire::{ActuatorSample, ControlSample, PlantSample};
use iceoryx2::prelude::{PortFactory as _, ServiceName};
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;

type Factory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<IoxService, T, ()>;
type Sub<T> = iceoryx2::port::subscriber::Subscriber<IoxService, T, ()>;

/// One sample the tap saw.
#[derive(Debug, Clone, Copy)]
pub enum Tapped {
    /// x_k from the plant.
    Plant(PlantSample),
    /// v_k from the controller.
    Control(ControlSample),
    /// u_k from the actuator.
    Actuator(ActuatorSample),
}

/// One data service, subscribed.
#[derive(Debug)]
struct Port<T: super::Wire> {
    name: &'static str,
    service: Factory<T>,
    sub: Sub<T>,
}

/// The tap: subscribed to the three data services of one domain.
#[derive(Debug)]
pub struct Tap {
    plant: Port<PlantSample>,
    ctrl: Port<ControlSample>,
    act: Port<ActuatorSample>,
    _node: iceoryx2::node::Node<IoxService>,
}

fn open<T: super::Wire>(
    node: &iceoryx2::node::Node<IoxService>,
    service: &'static str,
    domain: &str,
) -> Result<Option<Port<T>>, NodeError> {
    let err = |what: &'static str, reason: String| NodeError::Open {
        what,
        service,
        domain: domain.to_string(),
        reason,
    };
    let name = ServiceName::new(service).map_err(|e| err("service", format!("{e:?}")))?;
    let service_port = match node.service_builder(&name).publish_subscribe::<T>().open() {
        Ok(s) => s,
        Err(PublishSubscribeOpenError::DoesNotExist) => return Ok(None),
        Err(e) => return Err(err("service", format!("{e:?}"))),
    };
    // As deep a buffer as the service allows: the tap reads in bursts.
    let depth = service_port.static_config().subscriber_max_buffer_size();
    let sub = service_port
        .subscriber_builder()
        .buffer_size(depth)
        .create()
        .map_err(|e| {
            err(
                "subscriber",
                format!("{e:?} (is another tap already attached?)"),
            )
        })?;
    Ok(Some(Port {
        name: service,
        service: service_port,
        sub,
    }))
}

impl<T: super::Wire> Port<T> {
    fn drain(&self, mut f: impl FnMut(T)) -> Result<(), NodeError> {
        loop {
            match self.sub.receive() {
                Ok(Some(s)) => f(*s.payload()),
                Ok(None) => return Ok(()),
                Err(e) => {
                    return Err(NodeError::Transport {
                        op: "receive",
                        service: self.name,
                        reason: format!("{e:?}"),
                    })
                }
            }
        }
    }
}

impl Tap {
    /// Join the run of `domain` as node `name`: `Ok(None)` while the
    /// domain has no run (its data services do not exist).
    pub fn join(domain: &str, name: &str) -> Result<Option<Tap>, NodeError> {
        super::validate_domain(domain)?;
        iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
        let (node, _config) = domain_node(domain, name)?;
        let Some(plant) = open(&node, PLANT_STATE, domain)? else {
            return Ok(None);
        };
        let Some(ctrl) = open(&node, CONTROL, domain)? else {
            return Ok(None);
        };
        let Some(act) = open(&node, ACTUATOR, domain)? else {
            return Ok(None);
        };
        Ok(Some(Tap {
            plant,
            ctrl,
            act,
            _node: node,
        }))
    }

    /// Every sample waiting, service by service (x, then v, then u), each
    /// service's oldest first.
    pub fn drain(&self, mut f: impl FnMut(Tapped)) -> Result<(), NodeError> {
        self.plant.drain(|s| f(Tapped::Plant(s)))?;
        self.ctrl.drain(|s| f(Tapped::Control(s)))?;
        self.act.drain(|s| f(Tapped::Actuator(s)))
    }

    /// Whether the plant still publishes (false once it ended or died).
    pub fn plant_is_there(&self) -> bool {
        self.plant.service.dynamic_config().number_of_publishers() > 0
    }
}

impl Tap {
    /// The plant service's subscriber buffer: [`super::iox::LOCKSTEP_BUFFER`]
    /// in lockstep, [`super::iox::RT_BUFFER_PLANT`] in real time.
    pub fn plant_buffer(&self) -> usize {
        self.plant
            .service
            .static_config()
            .subscriber_max_buffer_size()
    }

    /// Whether the run is a lockstep run (told by the plant service's
    /// buffer, which the two modes set apart: docs/WIRE.md §6).
    pub fn lockstep(&self) -> bool {
        self.plant_buffer() == super::iox::LOCKSTEP_BUFFER
    }
}

/// The domains that have services under [`crate::services::iceoryx2_root`]
/// (a run, or what a dead one left), sorted. iceoryx2 0.10 keeps a
/// service of domain D as `services/cosim_D_<hash>.service` (the prefix of
/// `domain_node`).
pub fn domains_in_use() -> Vec<String> {
    let dir = std::path::Path::new(&crate::services::iceoryx2_root()).join("services");
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let rest = name
                .strip_prefix(crate::services::DOMAIN_PREFIX)?
                .strip_suffix(".service")?;
            let (domain, _hash) = rest.rsplit_once('_')?;
            (!domain.is_empty()).then(|| domain.to_string())
        })
        .collect();
    names.sort();
    names.dedup();
    names
}
