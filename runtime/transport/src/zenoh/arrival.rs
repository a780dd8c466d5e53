//! A wake-up that any thread may ring: an `eventfd(2)`. Zenoh delivers frames on its own
//! threads; they ring this, and the reading process polls its descriptor beside its iceoryx2
//! wake-up ([`crate::wait_until_either`]), so it sleeps until the first of either.

use crate::TransportError;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::sync::Arc;

/// A shareable eventfd; clones ring the same one.
#[derive(Clone, Debug)]
pub struct ArrivalSignal {
    fd: Arc<OwnedFd>,
}

impl ArrivalSignal {
    /// A fresh, non-blocking eventfd.
    pub fn new() -> Result<Self, TransportError> {
        // SAFETY: eventfd with constant flags; the result is checked before use.
        let fd = unsafe { libc::eventfd(0, libc::EFD_NONBLOCK | libc::EFD_CLOEXEC) };
        if fd < 0 {
            return Err(TransportError::Node {
                node: "arrival eventfd".into(),
                reason: std::io::Error::last_os_error().to_string(),
            });
        }
        // SAFETY: a descriptor we just created and own.
        Ok(Self {
            fd: Arc::new(unsafe { OwnedFd::from_raw_fd(fd) }),
        })
    }

    /// Rings it (from any thread). Never blocks.
    pub fn notify(&self) {
        let one: u64 = 1;
        // SAFETY: writes 8 bytes from a valid u64 to our eventfd; a full counter (EAGAIN)
        // already means "rung".
        unsafe {
            libc::write(
                self.fd.as_raw_fd(),
                (&one as *const u64).cast(),
                std::mem::size_of::<u64>(),
            );
        }
    }

    /// Collects the rings since the last call (0 when none).
    pub fn drain(&self) -> u64 {
        let mut n: u64 = 0;
        // SAFETY: reads 8 bytes into a valid u64 from our non-blocking eventfd.
        let r = unsafe {
            libc::read(
                self.fd.as_raw_fd(),
                (&mut n as *mut u64).cast(),
                std::mem::size_of::<u64>(),
            )
        };
        if r == 8 {
            n
        } else {
            0
        }
    }

    /// The descriptor, to poll.
    pub fn raw_fd(&self) -> RawFd {
        self.fd.as_raw_fd()
    }
}
