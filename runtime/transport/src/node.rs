//! The per-process iceoryx2 node: the factory of every channel and wake-up of the process.
//! Every node lives in a [`TransportDomain`] (this user's unless told otherwise), which keeps
//! its files out of other users' reach.

use std::fmt::Debug;

use iceoryx2::prelude::*;

use super::channel::ChannelBuilder;
use super::domain::TransportDomain;
use super::error::TransportError;
use super::wakeup::WakeupBuilder;

/// Builds a [`TransportNode`]: `TransportNode::named("agent-a").create()?`, or in a run's
/// domain `TransportNode::named("agent-a").domain(&TransportDomain::for_run(&run)?).create()?`.
#[derive(Debug, Clone)]
pub struct TransportNodeBuilder {
    name: String,
    domain: Option<TransportDomain>,
}

/// One process's iceoryx2 node. Create it in the process that uses it; it may move between
/// threads, the ports it makes may not (iceoryx2 `ipc` ports are single-threaded).
pub struct TransportNode {
    node: Node<ipc::Service>,
    name: String,
    stale_cleaned: u64,
    domain: TransportDomain,
}

impl Debug for TransportNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TransportNode")
            .field("name", &self.name)
            .field("stale_cleaned", &self.stale_cleaned)
            .field("domain", &self.domain)
            .finish()
    }
}

impl TransportNode {
    /// Starts building a node labelled `name` (a label only: iceoryx2 gives each node a unique id).
    pub fn named(name: &str) -> TransportNodeBuilder {
        TransportNodeBuilder {
            name: name.to_string(),
            domain: None,
        }
    }

    /// A publish-subscribe channel of `T` on service `service`; finish with `.sender()` or
    /// `.receiver()`.
    pub fn channel<T>(&self, service: &str) -> ChannelBuilder<'_, T>
    where
        T: ZeroCopySend + Debug + Copy + 'static,
    {
        ChannelBuilder::new(&self.node, &self.domain, service)
    }

    /// A wake-up event on service `service`; finish with `.ringer()` or `.waiter()`.
    pub fn wakeup(&self, service: &str) -> WakeupBuilder<'_> {
        WakeupBuilder::new(&self.node, &self.domain, service)
    }

    /// The domain this node lives in.
    pub fn domain(&self) -> &TransportDomain {
        &self.domain
    }

    /// Dead nodes (processes killed without cleanup) whose resources this node removed when it
    /// was created.
    pub fn stale_cleaned(&self) -> u64 {
        self.stale_cleaned
    }

    /// Removes the resources of nodes whose process died since; returns how many were removed.
    /// Also what a supervisor calls after it saw a child die.
    pub fn cleanup_dead_nodes(&self) -> u64 {
        self.node.try_cleanup_dead_nodes().cleanups
    }

    /// The underlying iceoryx2 node, for what this module does not wrap (WaitSets, listing).
    pub fn raw(&self) -> &Node<ipc::Service> {
        &self.node
    }
}

impl TransportNodeBuilder {
    /// Puts the node into `domain` (default: [`TransportDomain::for_user`]). All processes of a
    /// run must use the same domain.
    pub fn domain(mut self, domain: &TransportDomain) -> Self {
        self.domain = Some(domain.clone());
        self
    }

    /// Creates the node and removes stale resources of dead nodes left by crashed runs.
    /// Signal handling is left to the process (iceoryx2's own handler is disabled), and
    /// iceoryx2's log is limited to errors (it warns about a missing config file otherwise).
    pub fn create(self) -> Result<TransportNode, TransportError> {
        set_log_level(LogLevel::Error);
        let node_error = |reason: String| TransportError::Node {
            node: self.name.clone(),
            reason,
        };
        let node_name = NodeName::new(&self.name).map_err(|e| node_error(format!("{e:?}")))?;
        let domain = match self.domain {
            Some(d) => d,
            None => TransportDomain::for_user()?,
        };
        domain.prepare_shared_memory()?;
        let config = domain.config()?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| node_error(e.to_string()))?;
        domain.check_shared_memory()?;
        let stale_cleaned = node.try_cleanup_dead_nodes().cleanups;
        Ok(TransportNode {
            node,
            name: self.name,
            stale_cleaned,
            domain,
        })
    }
}
