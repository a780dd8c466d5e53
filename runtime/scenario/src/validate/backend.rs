//! The robot an agent drives in `coop run`, checked against the agent's model: a Panda over FCI
//! only for a Panda, an Elisa-3 only for the unit point mass of its feedback linearisation.

use super::Check;
use crate::error::ScenarioError;
use crate::schema::*;
use crate::spec::{BackendSpec, ModelSpec};

impl Check<'_> {
    /// The robot of agent `i`, checked against its model.
    pub(super) fn backend(
        &self,
        b: &RawBackend,
        model: &ModelSpec,
        i: usize,
    ) -> Result<BackendSpec, ScenarioError> {
        let field = |f: &str| format!("agents[{i}].backend.{f}");
        let kind = b.kind.get_ref().as_str();
        let unused = |present: bool, span: Option<std::ops::Range<usize>>, name: &str| {
            if present {
                self.err(
                    span.unwrap_or(b.kind.span()),
                    &field(name),
                    "",
                    format!("is not a setting of backend kind \"{kind}\""),
                )
            } else {
                Ok(())
            }
        };
        match kind {
            "sim" => {
                unused(
                    b.robot.is_some(),
                    b.robot.as_ref().map(|v| v.span()),
                    "robot",
                )?;
                unused(
                    b.station.is_some(),
                    b.station.as_ref().map(|v| v.span()),
                    "station",
                )?;
                Ok(BackendSpec::Sim)
            }
            "panda-fci" => {
                if !matches!(model, ModelSpec::Panda { .. }) {
                    return self.err(
                        b.kind.span(),
                        &field("kind"),
                        kind,
                        format!("drives a Panda; this agent's model is {}", model.kind()),
                    );
                }
                unused(
                    b.station.is_some(),
                    b.station.as_ref().map(|v| v.span()),
                    "station",
                )?;
                unused(
                    b.address.is_some(),
                    b.address.as_ref().map(|v| v.span()),
                    "address",
                )?;
                let Some(robot) = &b.robot else {
                    return self.err(
                        b.kind.span(),
                        &field("robot"),
                        "",
                        "panda-fci needs `robot = \"host:port\"` (the robot's FCI address, port 1337)",
                    );
                };
                let addr = robot.get_ref().parse::<std::net::SocketAddr>();
                let Ok(addr) = addr else {
                    return self.err(
                        robot.span(),
                        &field("robot"),
                        robot.get_ref(),
                        "must be an IP address with port, e.g. \"172.16.0.2:1337\"",
                    );
                };
                use coop_hal::franka::wire::ProtocolVersion;
                let protocol = match b.protocol.as_ref().map(|p| (p.get_ref().as_str(), p)) {
                    None | Some(("v5", _)) => ProtocolVersion::V5,
                    Some(("v10", _)) => ProtocolVersion::V10,
                    Some((other, p)) => return self.err(
                        p.span(),
                        &field("protocol"),
                        other,
                        "must be \"v5\" (Panda, libfranka 0.9) or \"v10\" (FR3, libfranka 0.21)",
                    ),
                };
                Ok(BackendSpec::PandaFci {
                    robot: addr,
                    protocol,
                })
            }
            "elisa3" => {
                if !matches!(model, ModelSpec::PointMass { mass } if *mass == 1.0) {
                    return self.err(
                        b.kind.span(),
                        &field("kind"),
                        kind,
                        "drives the feedback-linearised point of an Elisa-3: the agent's model must be a point-mass with mass = 1 (M = I_2, Section 7)",
                    );
                }
                unused(
                    b.robot.is_some(),
                    b.robot.as_ref().map(|v| v.span()),
                    "robot",
                )?;
                let Some(address) = &b.address else {
                    return self.err(
                        b.kind.span(),
                        &field("address"),
                        "",
                        "elisa3 needs `address = N`, the robot's 4-digit number",
                    );
                };
                let a = *address.get_ref();
                if !(1..=u16::MAX as i64).contains(&a) {
                    return self.err(
                        address.span(),
                        &field("address"),
                        a,
                        "must be a robot number from 1 to 65535",
                    );
                }
                let station = match &b.station {
                    None => None,
                    Some(s) if s.get_ref() == "usb" => None,
                    Some(s) if s.get_ref().trim().is_empty() => {
                        return self.err(
                            s.span(),
                            &field("station"),
                            s.get_ref(),
                            "must be \"usb\" or the socket path of `coop emulate elisa3`",
                        )
                    }
                    Some(s) => Some(std::path::PathBuf::from(s.get_ref())),
                };
                let origin = match &b.origin {
                    Some(o) => {
                        let v = self.vector(o, 3, &field("origin"))?;
                        [v[0], v[1], v[2]]
                    }
                    None => [0.0; 3],
                };
                let watchdog_ms = match &b.watchdog_ms {
                    Some(w) => {
                        let ms = self.positive(w, &field("watchdog_ms"))?;
                        if ms > 10_000.0 {
                            return self.err(
                                w.span(),
                                &field("watchdog_ms"),
                                ms,
                                "must be at most 10000 ms: a robot must stop when its controller is gone",
                            );
                        }
                        ms
                    }
                    None => 50.0,
                };
                Ok(BackendSpec::Elisa3 {
                    station,
                    address: a as u16,
                    origin,
                    watchdog_ms,
                })
            }
            other => self.err(
                b.kind.span(),
                &field("kind"),
                other,
                "must be \"sim\", \"panda-fci\" or \"elisa3\"",
            ),
        }
    }
}
