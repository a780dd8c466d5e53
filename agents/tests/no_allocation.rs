//! One control step of each law on each model allocates nothing: a counting global allocator
//! (after copper-rs) counts every allocation made while the step runs.

mod common;

use common::*;
use coop_agents::laws::r_pbc::NullSpace;
use coop_agents::laws::{
    ConstantInertia, GravityCompensation, IdaPbc, JointQuadratic, RPbc, SingularityGuard,
    Theorem6Form, UavJ2, UavSolution,
};
use coop_agents::models::PointMass;
use coop_agents::plant::{rk4, PlantState};
use coop_agents::potentials::{EdgePotential, Scaled, ScaledProfile};
use coop_agents::Vector;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn control_steps_allocate_nothing() {
    let arm = paper_arm();
    let uav = uav_assumption1();
    let point = PointMass::<2> { mass: 1.0 };
    let (q, q_dot) = (
        Vector::<3>::new(2.02, -0.59, -1.46),
        Vector::<3>::new(0.1, -0.2, 0.3),
    );
    let coop = Vector::<2>::new(0.3, -0.4);
    let scaled = Scaled {
        gain: 6.0,
        profile: ScaledProfile::new(0.05, 0.5).unwrap(),
    };
    let ida_arm = IdaPbc::new(GravityCompensation::<3> {
        damping: Vector::repeat(5.0),
    });
    let (k1, k2, k3) = UAV_GAINS;
    let ida_uav = IdaPbc::new(UavSolution {
        k1,
        k2,
        k3,
        epsilon: 0.1,
        gravity: G,
        damping: Vector::repeat(1.0),
        j2: UavJ2::Corrected,
    });
    let ida_point = IdaPbc::new(GravityCompensation::<2> {
        damping: Vector::repeat(2.0),
    });
    let rpbc_arm = RPbc {
        lambda: 1.0,
        gamma: 3.0,
        inertia: ConstantInertia::identity(),
        null_space: Some(NullSpace {
            xi: 1.0,
            subtask: JointQuadratic {
                joint: 0,
                stiffness: 30.0,
                reference: 0.7,
            },
        }),
        guard: SingularityGuard::default(),
        form: Theorem6Form::Corrected,
    };
    let rpbc_point = RPbc {
        lambda: 1.0,
        gamma: 3.0,
        inertia: ConstantInertia::identity(),
        null_space: None::<NullSpace<coop_agents::laws::NoSubtask>>,
        guard: SingularityGuard::default(),
        form: Theorem6Form::Corrected,
    };
    let n = allocations_during(|| {
        let p = ida_arm.prepare(&arm, &q, &q_dot);
        std::hint::black_box(ida_arm.torque(&arm, &p, &(coop + scaled.gradient(&coop))));
        let qu = Vector::<3>::new(0.8, 1.5, 0.15);
        let p = ida_uav.prepare(&uav, &qu, &q_dot);
        std::hint::black_box(ida_uav.torque(&uav, &p, &coop));
        let p = ida_point.prepare(&point, &coop, &coop);
        std::hint::black_box(ida_point.torque(&point, &p, &coop));
        let p = rpbc_arm.prepare(&arm, &q, &q_dot);
        std::hint::black_box(rpbc_arm.torque(&p, &coop, 0.5));
        let p = rpbc_point.prepare(&point, &coop, &coop);
        std::hint::black_box(rpbc_point.torque(&p, &coop, 0.5));
        let x = PlantState::from_velocity(&arm, q, q_dot);
        std::hint::black_box(rk4(&arm, &x, &q, 1e-3, 2));
    });
    assert_eq!(n, 0, "a control step allocated {n} times");
}
