//! Where the agents run: the scenario's `[[hosts]]` and each agent's `host`. Without hosts every
//! agent runs on this machine (one implicit host), so every file without them keeps working.
//! Links between agents on one host go over shared memory; links between hosts over Zenoh, on
//! the endpoints named here (docs/architecture.md 4.6).
//!
//! ```toml
//! [[hosts]]
//! name = "lab-a"
//! listen = ["tcp/10.0.0.1:7447"]
//!
//! [[hosts]]
//! name = "lab-b"
//! listen = ["tcp/10.0.0.2:7447"]
//! connect = ["tcp/10.0.0.1:7447"]
//!
//! [[agents]]
//! name = "panda"
//! host = "lab-a"
//! ```

use crate::error::{ScenarioError, Source};
use serde::Deserialize;
use std::collections::HashMap;
use std::net::IpAddr;
use std::path::PathBuf;
use toml::Spanned;

/// `[[hosts]]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHost {
    pub name: Spanned<String>,
    /// Endpoints this host listens on (default: an ephemeral loopback port).
    #[serde(default)]
    pub listen: Vec<Spanned<String>>,
    /// Endpoints of other hosts (or of a Zenoh router) to connect to.
    #[serde(default)]
    pub connect: Vec<Spanned<String>>,
    /// Allow an unspecified listening address (`0.0.0.0`, `[::]`: every interface).
    #[serde(default)]
    pub listen_on_all_interfaces: bool,
    /// Mutual TLS: this host's certificate and key, and the authority all hosts trust.
    pub tls: Option<RawTls>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTls {
    pub root_ca: Spanned<String>,
    pub certificate: Spanned<String>,
    pub private_key: Spanned<String>,
}

/// A checked host.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HostSpec {
    pub name: String,
    pub listen: Vec<String>,
    pub connect: Vec<String>,
    pub tls: Option<TlsSpec>,
}

/// Certificate files of a host (relative paths resolved against the scenario's folder).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TlsSpec {
    pub root_ca: PathBuf,
    pub certificate: PathBuf,
    pub private_key: PathBuf,
}

/// Most hosts in one scenario.
pub const MAX_HOSTS: usize = 64;

/// One endpoint, checked: `tcp/HOST:PORT` or `tls/HOST:PORT`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Endpoint {
    pub protocol: &'static str,
    pub host: String,
    pub port: u16,
}

impl Endpoint {
    /// Parses `text`; the error says what is wrong with it.
    pub fn parse(text: &str) -> Result<Self, String> {
        let (proto, address) = text
            .split_once('/')
            .ok_or_else(|| "expected PROTOCOL/HOST:PORT, e.g. tcp/10.0.0.1:7447".to_string())?;
        let protocol = match proto {
            "tcp" => "tcp",
            "tls" => "tls",
            other => return Err(format!("protocol {other:?}: coop links use tcp or tls")),
        };
        if address.contains(['?', '#', ' ', '/']) {
            return Err("write only HOST:PORT, no endpoint options".into());
        }
        let (host, port) = address
            .rsplit_once(':')
            .ok_or_else(|| format!("{address:?}: expected HOST:PORT"))?;
        let port: u16 = port
            .parse()
            .map_err(|_| format!("port {port:?}: expected a number 0..65535"))?;
        let bracketed = host.starts_with('[') && host.ends_with(']');
        let host = if bracketed {
            &host[1..host.len() - 1]
        } else {
            host
        };
        if host.is_empty() {
            return Err("empty host".into());
        }
        // An IPv6 address needs its brackets: in `::1:7447` the port is ambiguous.
        if host.contains(':') && (!bracketed || host.parse::<IpAddr>().is_err()) {
            return Err(format!(
                "{host:?} is not an address; write IPv6 as [ADDRESS]:PORT"
            ));
        }
        Ok(Self {
            protocol,
            host: host.to_string(),
            port,
        })
    }

    /// An unspecified address: listening there means every interface.
    pub fn is_unspecified(&self) -> bool {
        self.host
            .parse::<IpAddr>()
            .is_ok_and(|ip| ip.is_unspecified())
    }

    /// The endpoint as Zenoh writes it.
    pub fn to_zenoh(&self) -> String {
        match self.host.parse::<IpAddr>() {
            Ok(IpAddr::V6(ip)) => format!("{}/[{ip}]:{}", self.protocol, self.port),
            _ => format!("{}/{}:{}", self.protocol, self.host, self.port),
        }
    }
}

/// Checks `raw` hosts and the agents' `host` names (`agent_hosts[i]` of agent `i`). Returns
/// the hosts and each agent's host index. No hosts: one implicit host, every agent on it.
pub fn check(
    src: &Source<'_>,
    raw: &[RawHost],
    agent_hosts: &[Option<&Spanned<String>>],
    base_dir: &std::path::Path,
) -> Result<(Vec<HostSpec>, Vec<usize>), ScenarioError> {
    if raw.is_empty() {
        if let Some((i, h)) = agent_hosts
            .iter()
            .enumerate()
            .find_map(|(i, h)| h.map(|h| (i, h)))
        {
            return Err(src.error(
                Some(h.span()),
                format!("agents[{i}].host"),
                h.get_ref(),
                "no [[hosts]] are declared; declare the host or leave `host` out",
            ));
        }
        return Ok((Vec::new(), vec![0; agent_hosts.len()]));
    }
    if raw.len() > MAX_HOSTS {
        return Err(src.error(
            Some(raw[MAX_HOSTS].name.span()),
            "hosts",
            raw.len().to_string(),
            format!("at most {MAX_HOSTS} hosts"),
        ));
    }
    let mut hosts = Vec::with_capacity(raw.len());
    let mut by_name: HashMap<&str, usize> = HashMap::new();
    let mut listened: HashMap<String, (usize, usize)> = HashMap::new();
    for (h, r) in raw.iter().enumerate() {
        let name = r.name.get_ref().trim();
        let field = |f: &str| format!("hosts[{h}].{f}");
        if name.is_empty()
            || name.len() > 64
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(src.error(
                Some(r.name.span()),
                field("name"),
                r.name.get_ref(),
                "must be 1-64 letters, digits, '-' or '_' (it names keys and files)",
            ));
        }
        if let Some(first) = by_name.insert(name, h) {
            return Err(src.error(
                Some(r.name.span()),
                field("name"),
                name,
                format!("hosts[{first}] has the same name"),
            ));
        }
        let tls = r.tls.as_ref().map(|t| {
            let file = |s: &Spanned<String>| base_dir.join(s.get_ref());
            TlsSpec {
                root_ca: file(&t.root_ca),
                certificate: file(&t.certificate),
                private_key: file(&t.private_key),
            }
        });
        let mut endpoints = |list: &[Spanned<String>], what: &str| {
            let mut out = Vec::with_capacity(list.len());
            for (j, e) in list.iter().enumerate() {
                let at = format!("{what}[{j}]");
                let ep = Endpoint::parse(e.get_ref())
                    .map_err(|m| src.error(Some(e.span()), field(&at), e.get_ref(), m))?;
                if what == "listen" && ep.is_unspecified() && !r.listen_on_all_interfaces {
                    return Err(src.error(
                        Some(e.span()),
                        field(&at),
                        e.get_ref(),
                        "an unspecified address listens on every interface; name the interface's address, or set listen_on_all_interfaces = true",
                    ));
                }
                if (ep.protocol == "tls") != tls.is_some() {
                    return Err(src.error(
                        Some(e.span()),
                        field(&at),
                        e.get_ref(),
                        if tls.is_some() {
                            "this host uses TLS: every endpoint must be tls/HOST:PORT"
                        } else {
                            "a tls/ endpoint needs the host's `tls` certificates"
                        },
                    ));
                }
                if what == "listen" && ep.port != 0 {
                    let key = format!("{}:{}", ep.host, ep.port);
                    if let Some((other, _)) = listened.insert(key, (h, j)) {
                        return Err(src.error(
                            Some(e.span()),
                            field(&at),
                            e.get_ref(),
                            format!("hosts[{other}] listens on the same endpoint"),
                        ));
                    }
                }
                out.push(ep.to_zenoh());
            }
            Ok(out)
        };
        let listen = endpoints(&r.listen, "listen")?;
        let connect = endpoints(&r.connect, "connect")?;
        // Across hosts the others must find this one (and its own emulator its launcher):
        // it needs an endpoint at a known port.
        if raw.len() > 1
            && !r
                .listen
                .iter()
                .any(|e| Endpoint::parse(e.get_ref()).is_ok_and(|ep| ep.port != 0))
        {
            return Err(src.error(
                Some(r.name.span()),
                field("listen"),
                format!("{:?}", listen),
                "a host of a run across hosts needs a listen endpoint with a fixed port (e.g. tcp/10.0.0.1:7447)",
            ));
        }
        hosts.push(HostSpec {
            name: name.to_string(),
            listen: if listen.is_empty() {
                vec!["tcp/127.0.0.1:0".into()]
            } else {
                listen
            },
            connect,
            tls,
        });
    }
    let names: Vec<&str> = hosts.iter().map(|h| h.name.as_str()).collect();
    let mut placement = Vec::with_capacity(agent_hosts.len());
    for (i, h) in agent_hosts.iter().enumerate() {
        let Some(h) = h else {
            return Err(src.error(
                None,
                format!("agents[{i}].host"),
                "",
                format!(
                    "missing: the scenario declares hosts {names:?}; say which one runs this agent"
                ),
            ));
        };
        match by_name.get(h.get_ref().trim()) {
            Some(index) => placement.push(*index),
            None => {
                return Err(src.error(
                    Some(h.span()),
                    format!("agents[{i}].host"),
                    h.get_ref(),
                    format!("no such host; the scenario declares {names:?}"),
                ))
            }
        }
    }
    Ok((hosts, placement))
}

impl crate::Scenario {
    /// Whether the agents run on more than one declared host.
    pub fn spans_hosts(&self) -> bool {
        self.hosts.len() > 1
    }

    /// The index of host `name`.
    pub fn host_index(&self, name: &str) -> Option<usize> {
        self.hosts.iter().position(|h| h.name == name)
    }

    /// The agents host `host` runs, in scenario order.
    pub fn agents_on(&self, host: usize) -> Vec<usize> {
        (0..self.agents.len())
            .filter(|i| self.agents[*i].host == host)
            .collect()
    }

    /// The name of the host that runs agent `agent` (`"local"` without declared hosts).
    pub fn host_name_of(&self, agent: usize) -> &str {
        self.hosts
            .get(self.agents[agent].host)
            .map_or("local", |h| h.name.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::Endpoint;

    #[test]
    fn endpoints_parse_or_say_why_not() {
        let e = Endpoint::parse("tcp/10.0.0.1:7447").unwrap();
        assert_eq!(
            (e.protocol, e.host.as_str(), e.port),
            ("tcp", "10.0.0.1", 7447)
        );
        assert_eq!(
            Endpoint::parse("tls/[::1]:7447").unwrap().to_zenoh(),
            "tls/[::1]:7447"
        );
        assert!(Endpoint::parse("tcp/0.0.0.0:1").unwrap().is_unspecified());
        for bad in [
            "10.0.0.1:7447",
            "udp/10.0.0.1:7447",
            "tcp/10.0.0.1",
            "tcp/10.0.0.1:99999",
            "tcp/:7447",
            "tcp/::1:7447",
            "tcp/10.0.0.1:7447?iface=eth0",
        ] {
            assert!(Endpoint::parse(bad).is_err(), "{bad} accepted");
        }
    }
}
