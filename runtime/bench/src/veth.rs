//! `coop bench ipc --across-veth`: the peer in a network namespace of its own, joined to the
//! driver's by a veth pair, so that UDP and the Zenoh links cross a real (virtual) Ethernet link
//! with its own addresses, as between two hosts, instead of loopback.
//!
//! Needs root (`ip netns`, `ip link`). The namespace and the pair exist for the bench only:
//! [`Veth`] removes them when dropped, also after a failed measurement.

use std::process::Command;

use crate::BenchError;

/// Where the bench's peer runs and the addresses the two ends use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PeerPlace {
    /// The peer's network namespace (None: the driver's own).
    pub netns: Option<String>,
    /// The driver's address, which the peer reaches it at.
    pub driver_ip: String,
    /// The peer's address, which the driver reaches it at.
    pub peer_ip: String,
}

impl Default for PeerPlace {
    /// Both ends on this namespace's loopback.
    fn default() -> Self {
        Self {
            netns: None,
            driver_ip: "127.0.0.1".into(),
            peer_ip: "127.0.0.1".into(),
        }
    }
}

/// A network namespace `coopb<pid>` with one end of a veth pair, the other end here:
/// 10.203.<n>.1 here, 10.203.<n>.2 there.
#[derive(Debug)]
pub struct Veth {
    netns: String,
    here: String,
    place: PeerPlace,
}

fn ip(args: &[&str]) -> Result<(), BenchError> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| veth_error(format!("ip {}: {e}", args.join(" "))))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(veth_error(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        )))
    }
}

fn veth_error(reason: String) -> BenchError {
    BenchError::Argument {
        arg: "--across-veth",
        reason,
    }
}

impl Veth {
    /// Makes the namespace and the pair (root only; the error says why not).
    pub fn create() -> Result<Self, BenchError> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err(veth_error(
                "a network namespace and a veth pair need root".into(),
            ));
        }
        let id = std::process::id();
        let net = id % 250;
        let netns = format!("coopb{id}");
        let (here, there) = (format!("cb{id}a"), format!("cb{id}b"));
        let driver_ip = format!("10.203.{net}.1");
        let peer_ip = format!("10.203.{net}.2");
        ip(&["netns", "add", &netns])?;
        // From here on, Drop removes what exists.
        let veth = Veth {
            netns: netns.clone(),
            here: here.clone(),
            place: PeerPlace {
                netns: Some(netns.clone()),
                driver_ip: driver_ip.clone(),
                peer_ip: peer_ip.clone(),
            },
        };
        ip(&["link", "add", &here, "type", "veth", "peer", "name", &there])?;
        ip(&["link", "set", &there, "netns", &netns])?;
        ip(&["addr", "add", &format!("{driver_ip}/24"), "dev", &here])?;
        ip(&["link", "set", &here, "up"])?;
        ip(&[
            "-n",
            &netns,
            "addr",
            "add",
            &format!("{peer_ip}/24"),
            "dev",
            &there,
        ])?;
        ip(&["-n", &netns, "link", "set", &there, "up"])?;
        ip(&["-n", &netns, "link", "set", "lo", "up"])?;
        Ok(veth)
    }

    pub fn place(&self) -> PeerPlace {
        self.place.clone()
    }
}

impl Drop for Veth {
    fn drop(&mut self) {
        // Deleting one end of a veth pair deletes both; the namespace goes with its processes.
        let _ = ip(&["link", "del", &self.here]);
        let _ = ip(&["netns", "del", &self.netns]);
    }
}
