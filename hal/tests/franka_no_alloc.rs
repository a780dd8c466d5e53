//! The 1 kHz path of the FCI client allocates nothing: a counting global allocator (per thread)
//! watches ~1000 control cycles of `control_torques` against the emulator.

mod franka_support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use coop_hal::franka::emulator::{panda_model, spawn, EmulatorConfig};
use coop_hal::franka::{ProtocolVersion, Robot, Torques};
use franka_support::{hold_torque, options};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: forwarding the caller's layout to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn control_loop_does_not_allocate() {
    let before = allocations();
    let probe = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before, "the counter must see allocations");
    drop(probe);
    let emulator = spawn(EmulatorConfig::loopback(0), panda_model().unwrap()).unwrap();
    for version in [ProtocolVersion::V5, ProtocolVersion::V10] {
        assert!(emulator.wait_free(std::time::Duration::from_secs(2)));
        let mut robot = Robot::connect_with(emulator.local_addr(), version, options()).unwrap();
        let q0 = robot.read_once().unwrap().q;
        let (mut n, mut at_10, mut at_1010) = (0u64, 0u64, 0u64);
        robot
            .control_torques(|s, _| {
                n += 1;
                if n == 10 {
                    at_10 = allocations();
                }
                if n == 1010 {
                    at_1010 = allocations();
                }
                Torques {
                    tau_j: hold_torque(&q0, &s.q, &s.dq),
                    finished: n >= 1020,
                }
            })
            .unwrap();
        assert_eq!(
            at_1010 - at_10,
            0,
            "{version}: {} allocations in 1000 cycles",
            at_1010 - at_10
        );
    }
    emulator.stop().unwrap();
}
