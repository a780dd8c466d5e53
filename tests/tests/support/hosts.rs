//! Several "hosts" on this one machine, for the tests of runs across hosts: each host is a
//! network namespace of its own with a private `/dev/shm` and `/tmp` (fresh tmpfs mounted in
//! the mount namespace `ip netns exec` creates), so shared memory cannot carry the traffic;
//! the hosts are joined by veth pairs on a bridge in a switch namespace, with addresses that
//! exist only inside those namespaces. Everything is removed when the value is dropped.
//!
//! Needs root (network namespaces); [`Hosts::create`] returns why not otherwise, and the tests
//! skip outside CI (`CI` set: they must run).

#![allow(dead_code)]

use std::path::Path;
use std::process::{Child, Command, Stdio};

pub struct Hosts {
    /// Namespace names, host i = `names[i]`.
    pub names: Vec<String>,
    /// Host i's address: 10.201.<net>.<i + 1>.
    pub addrs: Vec<String>,
    switch: String,
    tag: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl Hosts {
    /// `count` hosts on one bridge. `tag` keeps the names of concurrent tests apart.
    pub fn create(tag: &str, count: usize) -> Result<Self, String> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err("network namespaces need root".into());
        }
        let id = std::process::id() % 100_000;
        let net = (id % 250) as u8;
        let t = format!("{tag}{id}");
        let switch = format!("cs{t}");
        let mut hosts = Self {
            names: Vec::new(),
            addrs: Vec::new(),
            switch: switch.clone(),
            tag: t.clone(),
        };
        ip(&["netns", "add", &switch])?;
        ip(&["-n", &switch, "link", "add", "br0", "type", "bridge"])?;
        ip(&["-n", &switch, "link", "set", "br0", "up"])?;
        for i in 0..count {
            let ns = format!("ch{t}-{i}");
            let addr = format!("10.201.{net}.{}", i + 1);
            ip(&["netns", "add", &ns])?;
            hosts.names.push(ns.clone());
            hosts.addrs.push(addr.clone());
            // Interface names are at most 15 bytes.
            let (a, b) = (format!("v{i}{}", id), format!("w{i}{}", id));
            ip(&["link", "add", &a, "type", "veth", "peer", "name", &b])?;
            ip(&["link", "set", &a, "netns", &ns])?;
            ip(&["link", "set", &b, "netns", &switch])?;
            ip(&["-n", &switch, "link", "set", &b, "master", "br0"])?;
            ip(&["-n", &switch, "link", "set", &b, "up"])?;
            ip(&["-n", &ns, "addr", "add", &format!("{addr}/24"), "dev", &a])?;
            ip(&["-n", &ns, "link", "set", &a, "up"])?;
            ip(&["-n", &ns, "link", "set", "lo", "up"])?;
        }
        Ok(hosts)
    }

    /// Host i's interface to the bridge (for partitions).
    pub fn interface(&self, i: usize) -> String {
        format!("v{i}{}", std::process::id() % 100_000)
    }

    /// Brings host i's link down or up.
    pub fn set_link(&self, i: usize, up: bool) -> Result<(), String> {
        ip(&[
            "-n",
            &self.names[i],
            "link",
            "set",
            &self.interface(i),
            if up { "up" } else { "down" },
        ])
    }

    /// Starts `program args` inside host i: its network namespace, with a fresh tmpfs on
    /// `/dev/shm` and on `/tmp` in that namespace's own mounts. stderr is piped. A checkout,
    /// target directory or program below `/tmp` stays in view: each is held open before the
    /// mounts and bound back at its path on the fresh `/tmp`.
    pub fn spawn(&self, i: usize, program: &Path, args: &[&str]) -> Child {
        let keep = kept_below_tmp(&[
            Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap(),
            Path::new(env!("CARGO_TARGET_TMPDIR")),
            program.parent().unwrap_or(program),
        ]);
        let mut script = String::new();
        for (j, dir) in keep.iter().enumerate() {
            script += &format!("exec {}<{} && ", 3 + j, quoted(dir));
        }
        script += "mount -t tmpfs -o size=512m,mode=1777 coop-shm /dev/shm \
                   && mount -t tmpfs -o size=512m,mode=1777 coop-tmp /tmp";
        for (j, dir) in keep.iter().enumerate() {
            // --no-canonicalize: mount(8) would resolve the descriptor's link to its path,
            // which now names a fresh, empty directory.
            script += &format!(
                " && mkdir -p {d} && mount --no-canonicalize --bind /proc/self/fd/{fd} {d} \
                 && exec {fd}<&-",
                d = quoted(dir),
                fd = 3 + j
            );
        }
        script += " && exec \"$@\"";
        let mut cmd = Command::new("ip");
        cmd.args(["netns", "exec", &self.names[i], "sh", "-c"])
            .arg(script)
            .arg("coop-host")
            .arg(program)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        cmd.spawn().expect("starting a process in a host namespace")
    }

    /// SIGKILL of every process in host i (a machine that dies).
    pub fn kill_all(&self, i: usize) {
        if let Ok(out) = Command::new("ip")
            .args(["netns", "pids", &self.names[i]])
            .output()
        {
            for pid in String::from_utf8_lossy(&out.stdout).split_whitespace() {
                let _ = Command::new("kill").args(["-KILL", pid]).status();
            }
        }
    }

    /// Files in `/dev/shm` as the process `pid` (in some host) sees them.
    pub fn shm_of(pid: u32) -> Vec<String> {
        let out = Command::new("nsenter")
            .args(["-t", &pid.to_string(), "-m", "ls", "-1", "/dev/shm"])
            .output()
            .expect("nsenter");
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(str::to_string)
            .collect()
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in self.names.iter().chain(std::iter::once(&self.switch)) {
            // Kill what is left in the namespace, then remove it (its veth ends go with it).
            if let Ok(out) = Command::new("ip").args(["netns", "pids", ns]).output() {
                for pid in String::from_utf8_lossy(&out.stdout).split_whitespace() {
                    let _ = Command::new("kill").args(["-KILL", pid]).status();
                }
            }
            let _ = ip(&["netns", "del", ns]);
        }
        let _ = &self.tag;
    }
}

impl Hosts {
    /// [`Hosts::create`], or None for a test to skip where namespaces cannot be made (outside
    /// CI only: in CI it panics, saying why).
    pub fn create_or_skip(tag: &str, count: usize) -> Option<Self> {
        match Self::create(tag, count) {
            Ok(h) => Some(h),
            Err(e) if skip_outside_ci(&e) => None,
            Err(e) => panic!("{e}"),
        }
    }

    /// Every host's Zenoh endpoint `tcp/<its address>:port`, host i at i.
    pub fn tcp_endpoints(&self, port: u16) -> Vec<String> {
        self.addrs
            .iter()
            .map(|a| format!("tcp/{a}:{port}"))
            .collect()
    }
}

/// Whether a test that cannot make namespaces may skip: outside CI only.
pub fn skip_outside_ci(why: &str) -> bool {
    if std::env::var_os("CI").is_some() {
        panic!("CI must run the multi-host tests, but: {why}");
    }
    eprintln!("skipping: {why} (set CI=1 to make this a failure)");
    true
}

/// The directories of `paths` that lie below `/tmp`, without those inside another one (at most
/// seven: the shell's descriptors 3 to 9).
fn kept_below_tmp(paths: &[&Path]) -> Vec<std::path::PathBuf> {
    let mut dirs: Vec<std::path::PathBuf> = paths
        .iter()
        .filter_map(|p| std::fs::canonicalize(p).ok())
        .filter(|p| p.starts_with("/tmp") && p != Path::new("/tmp"))
        .collect();
    dirs.sort();
    dirs.dedup_by(|inner, outer| inner.starts_with(&*outer));
    assert!(dirs.len() <= 7, "too many directories below /tmp to keep: {dirs:?}");
    dirs
}

/// `p` as one word of a shell command.
fn quoted(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}
