//! Sleeping until this process's wake-up rings or an absolute `CLOCK_MONOTONIC` deadline
//! passes, with nanosecond resolution.
//!
//! iceoryx2's `Listener::timed_wait` sleeps in a socket receive with a timeout, which the kernel
//! rounds to jiffies: an emulator waiting that way for a due time woke ~0.5 ms late. The
//! listener is a Unix datagram socket, so this polls its file descriptor with `ppoll(2)`, whose
//! timeout is an hrtimer (set the thread's timer slack to 1 ns for the precision to show), then
//! collects the rings without blocking.

use crate::{TransportError, Waiter};
use coop_rt::MonotonicClock;
use iceoryx2::prelude::FileDescriptorBased;

/// Blocks until `waiter` is rung or `deadline_ns` passed (returns at once when rings are
/// pending or the deadline is past). Returns the rings collected (0: the deadline passed).
/// `service` names the wake-up in errors. RT-safe: one `ppoll` and the non-blocking drain.
pub fn wait_until(waiter: &Waiter, deadline_ns: u64, service: &str) -> Result<u64, TransportError> {
    wait_until_either(waiter, None, deadline_ns, service)
}

/// As [`wait_until`], and also woken by `arrival` (frames from another host, rung on Zenoh's
/// threads): returns the rings of both (iceoryx2's and the arrival signal's).
pub fn wait_until_either(
    waiter: &Waiter,
    arrival: Option<&crate::zenoh::ArrivalSignal>,
    deadline_ns: u64,
    service: &str,
) -> Result<u64, TransportError> {
    let now = MonotonicClock::read();
    if deadline_ns > now {
        let rel = deadline_ns - now;
        let timeout = libc::timespec {
            tv_sec: (rel / 1_000_000_000) as libc::time_t,
            tv_nsec: (rel % 1_000_000_000) as libc::c_long,
        };
        // SAFETY: the descriptor belongs to the listener, which outlives this call; we neither
        // store nor close it.
        let fd = unsafe { waiter.raw().file_descriptor().native_handle() };
        let mut pfd = [
            libc::pollfd {
                fd,
                events: libc::POLLIN,
                revents: 0,
            },
            libc::pollfd {
                fd: arrival.map_or(-1, |a| a.raw_fd()),
                events: libc::POLLIN,
                revents: 0,
            },
        ];
        let count = if arrival.is_some() { 2 } else { 1 };
        // SAFETY: `count` valid pollfds, a valid timespec, no signal mask change.
        let rc = unsafe { libc::ppoll(pfd.as_mut_ptr(), count, &timeout, std::ptr::null()) };
        if rc < 0 {
            let err = std::io::Error::last_os_error();
            if err.kind() != std::io::ErrorKind::Interrupted {
                return Err(TransportError::Wait {
                    service: service.to_string(),
                    reason: format!("ppoll on the listener: {err}"),
                });
            }
        }
    }
    let arrived = arrival.map_or(0, |a| a.drain());
    Ok(waiter.try_wait()? + arrived)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RunId, ServiceNames, TransportNode};

    #[test]
    fn returns_on_a_ring_and_on_the_deadline() {
        let run = RunId::fresh();
        let names = ServiceNames::for_run(&run);
        let service = names.wake("wait-test").unwrap();
        let node = TransportNode::named("wait-test").create().unwrap();
        let waiter = node.wakeup(&service).waiter().unwrap();
        let ringer = node.wakeup(&service).ringer().unwrap();
        // Deadline: no ring, returns 0 once the deadline passed.
        let deadline = MonotonicClock::read() + 2_000_000;
        assert_eq!(wait_until(&waiter, deadline, &service).unwrap(), 0);
        assert!(MonotonicClock::read() >= deadline);
        // A pending ring returns at once, long before a far deadline.
        ringer.ring().unwrap();
        let far = MonotonicClock::read() + 10_000_000_000;
        assert!(wait_until(&waiter, far, &service).unwrap() >= 1);
        assert!(MonotonicClock::read() < far);
        // A past deadline does not block.
        assert_eq!(wait_until(&waiter, 0, &service).unwrap(), 0);
    }
}
