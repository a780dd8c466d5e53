//! The network: the scattering impedance, every directed link (the default `network.link` and
//! its per-direction overrides, each with its own seed) and how every edge end receives.

use super::graph::Pairs;
use super::Check;
use crate::error::ScenarioError;
use crate::limits::{MAX_LINK_PACKETS, MAX_NETWORK_BYTES};
use crate::schema::*;
use crate::spec::{link_seed, AgentSpec, EdgeSpec};
use coop_network::config::{ConfigError, LinkConfig, ReceiverConfig};
use coop_network::fixed_playout::FixedPlayout;
use coop_network::Link;
use std::collections::HashMap;
use toml::Spanned;

impl Check<'_> {
    /// `None` is matched (b = A_ab per edge).
    pub(super) fn impedance(&self, net: &RawNetwork) -> Result<Option<[f64; 2]>, ScenarioError> {
        let Some(s) = &net.impedance else {
            return Ok(None);
        };
        match s.get_ref() {
            RawImpedance::Named(n) if n == "matched" => Ok(None),
            RawImpedance::Named(n) => self.err(
                s.span(),
                "network.impedance",
                n,
                "use \"matched\" or a vector of 2 positive values",
            ),
            RawImpedance::PerDimension(v) => {
                let v = self.positive_diagonal(
                    &Spanned::new(s.span(), v.clone()),
                    2,
                    "network.impedance",
                )?;
                Ok(Some(Self::pair(&v)))
            }
        }
    }

    /// `links[e] = [a -> b, b -> a]` for every edge: the default link, replaced per direction by
    /// `network.links`, each direction's seed mixed with the scenario's. Each configuration's
    /// delay trace is read once, its in-flight buffer bounded by [`MAX_LINK_PACKETS`], and all
    /// buffers with the receivers' playout rings by [`MAX_NETWORK_BYTES`].
    #[allow(clippy::too_many_arguments)]
    pub(super) fn links(
        &self,
        raw: &RawScenario,
        names: &HashMap<String, usize>,
        pairs: &Pairs,
        agents: &[AgentSpec],
        edges: &[EdgeSpec],
        period_s: f64,
        receiver: &ReceiverConfig,
    ) -> Result<Vec<[LinkConfig; 2]>, ScenarioError> {
        // Every link is built at the control period (coop-engine's `links`), its buffer sized
        // for it.
        let (default_link, default_packets) = match &raw.network.link {
            Some(l) => self.link(l, "network.link", period_s)?,
            None => (
                LinkConfig::default(),
                self.packets(&LinkConfig::default(), period_s),
            ),
        };
        let mut links: Vec<[LinkConfig; 2]> = (0..edges.len())
            .map(|_| [default_link.clone(), default_link.clone()])
            .collect();
        let mut packets = vec![[default_packets; 2]; edges.len()];
        // Which configuration each link has: None the default, Some(k) network.links[k].
        let mut source: Vec<[Option<usize>; 2]> = vec![[None; 2]; edges.len()];
        for (k, o) in raw.network.links.iter().enumerate() {
            let field = |f: &str| format!("network.links[{k}].{f}");
            let find = |n: &Spanned<String>, f: &str| match names.get(n.get_ref()) {
                Some(&i) => Ok(i),
                None => self.err(n.span(), &field(f), n.get_ref(), "no agent has this name"),
            };
            let (from, to) = (find(&o.from, "from")?, find(&o.to, "to")?);
            let found = match (pairs.get(&(from, to)), pairs.get(&(to, from))) {
                (Some(&e), _) => Some((e, 0)),
                (None, Some(&e)) => Some((e, 1)),
                (None, None) => None,
            };
            let Some((e, dir)) = found else {
                return self.err(
                    o.from.span(),
                    &field("from"),
                    format!("{} -> {}", o.from.get_ref(), o.to.get_ref()),
                    "no edge joins these agents",
                );
            };
            let (link, n) = self.link(&o.link, &field("link"), period_s)?;
            links[e][dir] = link;
            packets[e][dir] = n;
            source[e][dir] = Some(k);
        }
        self.network_bytes(raw, agents, edges, period_s, receiver, &packets, &source)?;
        for (e, pair) in links.iter_mut().enumerate() {
            for (dir, l) in pair.iter_mut().enumerate() {
                l.seed = link_seed(raw.seed, e, dir, l.seed);
            }
        }
        Ok(links)
    }

    /// One link table (`table` names it): checked, its trace read, its buffer bounded. Returns
    /// the configuration and the packets its buffer holds.
    fn link(
        &self,
        l: &Spanned<LinkConfig>,
        table: &str,
        period_s: f64,
    ) -> Result<(LinkConfig, usize), ScenarioError> {
        let located = |e: ConfigError| self.config_error(l.span(), table, e);
        let mut link = l.get_ref().clone();
        link.validate().map_err(located)?;
        link.load_trace(self.base_dir).map_err(located)?;
        let packets = link.in_flight_packets(period_s).map_err(located)?;
        Ok((link, packets))
    }

    /// Packets of a configuration that passed its checks (the default link).
    fn packets(&self, link: &LinkConfig, period_s: f64) -> usize {
        link.in_flight_packets(period_s).unwrap_or(MAX_LINK_PACKETS)
    }

    /// The links' buffers and the playout rings of every edge end (the ring at the edge's
    /// network period, the slower end's) within [`MAX_NETWORK_BYTES`]; beyond it, the error
    /// names the link table or receiver setting that takes the most.
    #[allow(clippy::too_many_arguments)]
    fn network_bytes(
        &self,
        raw: &RawScenario,
        agents: &[AgentSpec],
        edges: &[EdgeSpec],
        period_s: f64,
        receiver: &ReceiverConfig,
        packets: &[[usize; 2]],
        source: &[[Option<usize>; 2]],
    ) -> Result<(), ScenarioError> {
        let slot = Link::SLOT_BYTES as u64;
        let ring_slot = FixedPlayout::SLOT_BYTES as u64;
        // Bytes per configuration: index 0 the default link, k + 1 network.links[k].
        let mut by_source = vec![0u64; raw.network.links.len() + 1];
        for (p, s) in packets.iter().zip(source) {
            for dir in 0..2 {
                by_source[s[dir].map_or(0, |k| k + 1)] += p[dir] as u64 * slot;
            }
        }
        let mut rings = 0u64;
        for e in edges {
            let every = agents[e.a].every.max(agents[e.b].every);
            let slots = receiver
                .playout_slots(period_s * every as f64)
                .map_err(|err| {
                    let span = raw.network.receiver.as_ref().map(|r| r.span());
                    self.src.error(
                        span,
                        format!("network.receiver.{}", err.field()),
                        err.value(),
                        err.reason(),
                    )
                })?;
            rings += 2 * slots as u64 * ring_slot;
        }
        let links: u64 = by_source.iter().sum();
        let total = links + rings;
        if total <= MAX_NETWORK_BYTES {
            return Ok(());
        }
        let (worst, worst_bytes) = by_source
            .iter()
            .copied()
            .enumerate()
            .max_by_key(|&(_, b)| b)
            .unwrap_or((0, 0));
        let (span, field) = if rings > worst_bytes {
            (
                raw.network.receiver.as_ref().map(|r| r.span()),
                "network.receiver.playout_delay_s".to_string(),
            )
        } else if worst == 0 {
            (
                raw.network.link.as_ref().map(|l| l.span()),
                "network.link".to_string(),
            )
        } else {
            (
                Some(raw.network.links[worst - 1].link.span()),
                format!("network.links[{}].link", worst - 1),
            )
        };
        let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
        Err(self.src.error(
            span,
            field,
            "",
            format!(
                "the network of {} edges needs {:.0} MiB of buffers ({:.0} MiB for packets in flight, {:.0} MiB of playout rings): more than {} MiB for one run (MAX_NETWORK_BYTES); shorten the delays, lengthen control.period_s or use fewer edges",
                edges.len(),
                mib(total),
                mib(links),
                mib(rings),
                MAX_NETWORK_BYTES >> 20
            ),
        ))
    }

    /// A network configuration error of table `table` (at `span`), as `table.field = value`.
    fn config_error(
        &self,
        span: std::ops::Range<usize>,
        table: &str,
        e: ConfigError,
    ) -> ScenarioError {
        self.src.error(
            Some(span),
            format!("{table}.{}", e.field()),
            e.value(),
            e.reason(),
        )
    }

    /// How every edge end treats arrivals (default: energy budget, newest packet wins).
    pub(super) fn receiver(&self, net: &RawNetwork) -> Result<ReceiverConfig, ScenarioError> {
        match &net.receiver {
            Some(r) => {
                r.get_ref()
                    .validate()
                    .map_err(|e| self.config_error(r.span(), "network.receiver", e))?;
                Ok(*r.get_ref())
            }
            None => Ok(ReceiverConfig::default()),
        }
    }
}
