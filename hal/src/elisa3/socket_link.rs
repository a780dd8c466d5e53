//! The emulated USB link between a controller process and `coop emulate elisa3`: a Unix
//! `SOCK_SEQPACKET` socket (connection-oriented, message boundaries kept) carrying exactly the
//! 64-byte USB packets, one message per bulk transfer.
//!
//! * The emulator listens on the socket path given on its command line (default
//!   `/tmp/coop-elisa3.sock`). An existing path is replaced only if it is a stale socket of this
//!   user (a socket nobody listens on); a regular file, a symlink, a directory, another user's
//!   socket or a live emulator's socket is refused with [`BindError`].
//! * A client connects to the path; each client has its own connection.
//! * Exchange: the client sends one 64-byte message (the PC -> station packet); the emulator
//!   answers on that connection with one 64-byte message (the station -> PC packet). A message
//!   of any other length or a malformed packet gets no answer (the client times out, as on USB)
//!   and is counted by the emulator.
//! * Before sending, the client drains answers that arrived after an earlier timeout, so a late
//!   answer is never taken for the current one.
//! * The emulator never blocks on a client. Every connection has its own kernel buffers (with
//!   datagrams, unread answers stay charged to the sender, so one client that never reads would
//!   starve every other one); an answer that does not fit is dropped and counted. At most
//!   [`MAX_CLIENTS`] connections are kept: when full, the longest-silent one is closed if it has
//!   been silent for [`EVICT_AFTER`], else the newcomer is; a connection silent for
//!   [`IDLE_TIMEOUT`] is closed.

use std::io::{ErrorKind, Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::command_packet::PACKET_LEN;
use super::emulator::EmulatedBaseStation;
use super::transport::{BaseStationTransport, StationLinkError};

/// Default socket path of `coop emulate elisa3`.
pub const DEFAULT_SOCKET_PATH: &str = "/tmp/coop-elisa3.sock";
/// Connections the emulator keeps at once.
pub const MAX_CLIENTS: usize = 16;
/// A connection silent this long may be closed to make room for a new one.
pub const EVICT_AFTER: Duration = Duration::from_secs(1);
/// A connection silent this long is closed.
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(60);

/// A `SOCK_SEQPACKET` Unix socket, close-on-exec.
fn seqpacket_socket() -> std::io::Result<OwnedFd> {
    // SAFETY: plain socket(2) call; the returned descriptor is checked and owned exactly once.
    let fd = unsafe { libc::socket(libc::AF_UNIX, libc::SOCK_SEQPACKET | libc::SOCK_CLOEXEC, 0) };
    if fd < 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: `fd` is a fresh, valid descriptor nobody else owns.
    Ok(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// `sockaddr_un` for a filesystem path.
fn unix_address(path: &Path) -> std::io::Result<(libc::sockaddr_un, libc::socklen_t)> {
    use std::os::unix::ffi::OsStrExt;
    let bytes = path.as_os_str().as_bytes();
    // SAFETY: sockaddr_un is plain old data; all-zero is a valid value.
    let mut addr: libc::sockaddr_un = unsafe { std::mem::zeroed() };
    if bytes.is_empty() || bytes.len() >= addr.sun_path.len() || bytes.contains(&0) {
        return Err(std::io::Error::new(
            ErrorKind::InvalidInput,
            format!(
                "socket path must be 1..{} bytes without NUL",
                addr.sun_path.len() - 1
            ),
        ));
    }
    addr.sun_family = libc::AF_UNIX as libc::sa_family_t;
    for (dst, src) in addr.sun_path.iter_mut().zip(bytes) {
        *dst = *src as libc::c_char;
    }
    let len = std::mem::size_of::<libc::sa_family_t>() + bytes.len() + 1;
    Ok((addr, len as libc::socklen_t))
}

fn check(rc: libc::c_int) -> std::io::Result<()> {
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Connect a `SOCK_SEQPACKET` socket to `path`. Also usable by tests that need to send
/// malformed messages.
pub fn connect_seqpacket(path: &Path) -> std::io::Result<UnixStream> {
    let (addr, len) = unix_address(path)?;
    let fd = seqpacket_socket()?;
    // SAFETY: `addr` is an initialised sockaddr_un of `len` bytes; `fd` is open.
    check(unsafe {
        libc::connect(
            fd.as_raw_fd(),
            (&addr as *const libc::sockaddr_un).cast(),
            len,
        )
    })?;
    // A connected SOCK_SEQPACKET socket reads and writes whole messages through the std type.
    Ok(UnixStream::from(fd))
}

fn listen_seqpacket(path: &Path) -> std::io::Result<UnixListener> {
    let (addr, len) = unix_address(path)?;
    let fd = seqpacket_socket()?;
    // SAFETY: as in `connect_seqpacket`; listen(2) on the bound descriptor.
    check(unsafe {
        libc::bind(
            fd.as_raw_fd(),
            (&addr as *const libc::sockaddr_un).cast(),
            len,
        )
    })?;
    // SAFETY: `fd` is a bound socket.
    check(unsafe { libc::listen(fd.as_raw_fd(), MAX_CLIENTS as libc::c_int) })?;
    Ok(UnixListener::from(fd))
}

/// Client side: a [`BaseStationTransport`] to an emulator process.
pub struct SocketLink {
    socket: UnixStream,
    description: String,
    timeout: Option<Duration>,
}

impl SocketLink {
    /// Connect to the emulator listening at `path`.
    pub fn connect(path: &Path) -> Result<Self, StationLinkError> {
        let socket = connect_seqpacket(path).map_err(|source| StationLinkError::Io {
            stage: if matches!(
                source.kind(),
                ErrorKind::NotFound | ErrorKind::ConnectionRefused
            ) {
                "connect (is `coop emulate elisa3` running?)"
            } else {
                "connect"
            },
            source,
        })?;
        Ok(SocketLink {
            socket,
            description: format!("emulated base station at {}", path.display()),
            timeout: None,
        })
    }
}

impl BaseStationTransport for SocketLink {
    fn describe(&self) -> &str {
        &self.description
    }

    fn exchange(
        &mut self,
        out: &[u8; PACKET_LEN],
        reply: &mut [u8; PACKET_LEN],
        timeout: Duration,
    ) -> Result<(), StationLinkError> {
        let io = |stage| move |source| StationLinkError::Io { stage, source };
        let mut scratch = [0u8; PACKET_LEN + 1];
        self.socket.set_nonblocking(true).map_err(io("drain"))?;
        while matches!(self.socket.read(&mut scratch), Ok(n) if n > 0) {}
        self.socket.set_nonblocking(false).map_err(io("drain"))?;
        if self.timeout != Some(timeout) {
            self.socket
                .set_read_timeout(Some(timeout.max(Duration::from_micros(1))))
                .map_err(io("set timeout"))?;
            self.timeout = Some(timeout);
        }
        let sent = self
            .socket
            .write(out)
            .map_err(|source| match source.kind() {
                ErrorKind::BrokenPipe | ErrorKind::ConnectionReset | ErrorKind::NotConnected => {
                    StationLinkError::Disconnected
                }
                _ => StationLinkError::Io {
                    stage: "send",
                    source,
                },
            })?;
        if sent != PACKET_LEN {
            return Err(StationLinkError::ShortTransfer {
                stage: "send",
                got: sent,
            });
        }
        match self.socket.read(&mut scratch) {
            Ok(0) => Err(StationLinkError::Disconnected),
            Ok(n) if n == PACKET_LEN => {
                reply.copy_from_slice(&scratch[..PACKET_LEN]);
                Ok(())
            }
            Ok(n) => Err(StationLinkError::ShortTransfer {
                stage: "receive",
                got: n,
            }),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                Err(StationLinkError::Timeout {
                    stage: "receive",
                    timeout_ms: timeout.as_secs_f64() * 1e3,
                })
            }
            Err(e) if e.kind() == ErrorKind::ConnectionReset => Err(StationLinkError::Disconnected),
            Err(source) => Err(StationLinkError::Io {
                stage: "receive",
                source,
            }),
        }
    }
}

/// What the emulator process served.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ServeStats {
    pub exchanges: u64,
    /// Messages that were not a valid 64-byte command packet.
    pub refused: u64,
    /// Answers dropped because the client's connection was full (it does not read).
    pub replies_dropped: u64,
    /// Connections accepted.
    pub clients: u64,
    /// Connections closed for silence ([`IDLE_TIMEOUT`], or evicted for a newcomer).
    pub clients_idle_closed: u64,
    /// Newcomers turned away because [`MAX_CLIENTS`] busy connections were open.
    pub clients_refused: u64,
}

/// Why the emulator could not bind its socket path.
#[derive(Debug, thiserror::Error)]
pub enum BindError {
    #[error("{path}: exists and is {kind}, not a socket; refusing to replace it (remove it or choose another --socket)")]
    NotASocket { path: PathBuf, kind: &'static str },
    #[error("{path}: a socket of another user (uid {owner}); refusing to replace it")]
    ForeignSocket { path: PathBuf, owner: u32 },
    #[error("{path}: another program is listening on this socket")]
    InUse { path: PathBuf },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn kind_of(t: std::fs::FileType) -> &'static str {
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_file() {
        "a regular file"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_block_device() || t.is_char_device() {
        "a device"
    } else {
        "not a socket"
    }
}

/// Remove `path` if it is a stale socket of this user; refuse anything else.
fn clear_stale_socket(path: &Path) -> Result<(), BindError> {
    let io = |source| BindError::Io {
        path: path.to_path_buf(),
        source,
    };
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io(e)),
    };
    let t = meta.file_type();
    if !t.is_socket() {
        return Err(BindError::NotASocket {
            path: path.to_path_buf(),
            kind: kind_of(t),
        });
    }
    // SAFETY: geteuid has no preconditions and cannot fail.
    let me = unsafe { libc::geteuid() };
    if meta.uid() != me {
        return Err(BindError::ForeignSocket {
            path: path.to_path_buf(),
            owner: meta.uid(),
        });
    }
    match connect_seqpacket(path) {
        Ok(_) => Err(BindError::InUse {
            path: path.to_path_buf(),
        }),
        // Nobody listens: stale.
        Err(e) if e.kind() == ErrorKind::ConnectionRefused => {
            std::fs::remove_file(path).map_err(io)
        }
        // Somebody is bound there with another socket type: not ours to remove.
        Err(e) if e.raw_os_error() == Some(libc::EPROTOTYPE) => Err(BindError::InUse {
            path: path.to_path_buf(),
        }),
        Err(e) => Err(io(e)),
    }
}

/// Wait until one of `fds` is readable or `timeout` passes.
fn wait_readable(fds: &mut [libc::pollfd], timeout: Duration) -> std::io::Result<()> {
    let ms = timeout.as_millis().min(i32::MAX as u128) as libc::c_int;
    // SAFETY: `fds` is a valid, initialised slice of pollfd for open descriptors that outlive
    // the call.
    let rc = unsafe { libc::poll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, ms) };
    if rc < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() != ErrorKind::Interrupted {
            return Err(e);
        }
    }
    Ok(())
}

struct Client {
    stream: UnixStream,
    last_heard: Instant,
}

/// The emulator's side of the link, listening at a path; removes the socket file when dropped.
pub struct SocketServer {
    listener: UnixListener,
    path: PathBuf,
}

impl SocketServer {
    /// Listen at `path`, replacing only a stale socket of this user.
    pub fn bind(path: &Path) -> Result<Self, BindError> {
        clear_stale_socket(path)?;
        let io = |source| BindError::Io {
            path: path.to_path_buf(),
            source,
        };
        let listener = listen_seqpacket(path).map_err(io)?;
        let server = SocketServer {
            listener,
            path: path.to_path_buf(),
        };
        server.listener.set_nonblocking(true).map_err(io)?;
        Ok(server)
    }

    /// Serve `station` until `should_stop()` (polled at least every 50 ms) returns true.
    /// `on_refused` is told about each refused message.
    pub fn serve(
        &self,
        station: &EmulatedBaseStation,
        should_stop: impl Fn() -> bool,
        mut on_refused: impl FnMut(&str),
    ) -> std::io::Result<ServeStats> {
        let mut stats = ServeStats::default();
        let mut clients: Vec<Client> = Vec::with_capacity(MAX_CLIENTS);
        let mut fds: Vec<libc::pollfd> = Vec::with_capacity(MAX_CLIENTS + 1);
        let mut buf = [0u8; 256];
        let mut reply = [0u8; PACKET_LEN];
        let pollfd = |fd: RawFd| libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        while !should_stop() {
            fds.clear();
            fds.push(pollfd(self.listener.as_raw_fd()));
            fds.extend(clients.iter().map(|c| pollfd(c.stream.as_raw_fd())));
            wait_readable(&mut fds, Duration::from_millis(50))?;
            let now = Instant::now();

            loop {
                match self.listener.accept() {
                    Ok((stream, _)) => {
                        stats.clients += 1;
                        if clients.len() >= MAX_CLIENTS {
                            let quietest = (0..clients.len())
                                .min_by_key(|&i| clients[i].last_heard)
                                .filter(|&i| now - clients[i].last_heard >= EVICT_AFTER);
                            match quietest {
                                Some(i) => {
                                    clients.swap_remove(i);
                                    stats.clients_idle_closed += 1;
                                }
                                None => {
                                    stats.clients_refused += 1;
                                    continue;
                                }
                            }
                        }
                        stream.set_nonblocking(true)?;
                        clients.push(Client {
                            stream,
                            last_heard: now,
                        });
                    }
                    Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                    Err(e) if e.kind() == ErrorKind::Interrupted => {}
                    Err(e) if e.kind() == ErrorKind::ConnectionAborted => {}
                    Err(e) => return Err(e),
                }
            }

            let mut i = 0;
            while i < clients.len() {
                let mut open = true;
                // A bounded number of messages per client per pass, so a flood cannot starve
                // the others.
                for _ in 0..64 {
                    let n = match clients[i].stream.read(&mut buf) {
                        Ok(0) => {
                            open = false;
                            break;
                        }
                        Ok(n) => n,
                        Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                        Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                        Err(_) => {
                            open = false;
                            break;
                        }
                    };
                    clients[i].last_heard = now;
                    if n != PACKET_LEN {
                        stats.refused += 1;
                        on_refused(&format!("message of {n} bytes, expected {PACKET_LEN}"));
                        continue;
                    }
                    if let Err(e) = station.handle_packet(&buf[..n], &mut reply) {
                        stats.refused += 1;
                        on_refused(&e.to_string());
                        continue;
                    }
                    match clients[i].stream.write(&reply) {
                        Ok(_) => stats.exchanges += 1,
                        // The client does not read: its connection is full. Never wait for it.
                        Err(e) if e.kind() == ErrorKind::WouldBlock => stats.replies_dropped += 1,
                        Err(_) => {
                            open = false;
                            break;
                        }
                    }
                }
                if open && now - clients[i].last_heard > IDLE_TIMEOUT {
                    stats.clients_idle_closed += 1;
                    open = false;
                }
                if open {
                    i += 1;
                } else {
                    clients.swap_remove(i);
                }
            }
        }
        Ok(stats)
    }
}

impl Drop for SocketServer {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
