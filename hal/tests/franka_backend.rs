//! `PandaFci` as a `RobotBackend<7, 7>` against the FCI emulator (simulated Panda).

mod franka_support;

use coop_agents::Vector;
use coop_hal::franka::emulator::{panda_model, spawn, EmulatorConfig, READY_POSE};
use coop_hal::franka::{PandaFci, ProtocolVersion};
use coop_hal::{BackendError, ClockSource, JointCommand, Lifecycle, RobotBackend};
use franka_support::{hold_torque, options};

fn hold_cycles(backend: &mut PandaFci, q0: &[f64; 7], cycles: usize) -> Result<(), BackendError> {
    for _ in 0..cycles {
        let s = backend.read()?;
        let tau = hold_torque(q0, &s.q.into(), &s.q_dot.into());
        backend.write(&JointCommand {
            tau: Vector::<7>::from(tau),
        })?;
    }
    Ok(())
}

#[test]
fn lifecycle_maps_to_the_robot() {
    let emulator = spawn(EmulatorConfig::loopback(0), panda_model().unwrap()).unwrap();
    for version in [ProtocolVersion::V5, ProtocolVersion::V10] {
        assert!(emulator.wait_free(std::time::Duration::from_secs(2)));
        let mut b = PandaFci::new(emulator.local_addr(), version, options());
        assert_eq!(b.lifecycle(), Lifecycle::Unconfigured);
        assert_eq!(b.clock(), ClockSource::Backend { period_s: 0.001 });
        assert!(matches!(
            b.write(&JointCommand {
                tau: Vector::<7>::zeros()
            }),
            Err(BackendError::WrongState { .. })
        ));
        b.configure().unwrap();
        assert_eq!(b.lifecycle(), Lifecycle::Configured);
        let idle = b.read().unwrap();
        assert!((idle.q[3] - READY_POSE[3]).abs() < 1e-6);
        let start = b.activate().unwrap();
        assert_eq!(b.lifecycle(), Lifecycle::Active);
        let q0: [f64; 7] = start.q.into();
        hold_cycles(&mut b, &q0, 500).unwrap();
        let t_before = b.read().unwrap().t_s;
        b.write(&JointCommand {
            tau: Vector::<7>::zeros(),
        })
        .unwrap();
        b.stop().unwrap();
        assert_eq!(b.lifecycle(), Lifecycle::Stopped);
        b.stop().unwrap(); // repeatable
                           // Stopped: state still readable, time moves on at the robot's 1 kHz.
        assert!(b.read().unwrap().t_s > t_before);
        // Re-activate from Stopped.
        b.activate().unwrap();
        hold_cycles(&mut b, &q0, 100).unwrap();
        b.stop().unwrap();
    }
    let report = emulator.stop().unwrap();
    for s in &report.sessions {
        assert!(s.reflexes.is_empty(), "{:?}", s.reflexes);
        assert_eq!(s.motions_finished, 2);
    }
}

#[test]
fn a_fault_is_an_error_until_recovered() {
    let emulator = spawn(EmulatorConfig::loopback(0), panda_model().unwrap()).unwrap();
    let mut b = PandaFci::new(emulator.local_addr(), ProtocolVersion::V10, options());
    b.configure().unwrap();
    b.activate().unwrap();
    // Full torque on joint 7 until something (coop's velocity check or the robot's reflex) stops it.
    let mut tau = Vector::<7>::zeros();
    tau[6] = 12.0;
    let err = loop {
        if let Err(e) = b.read().and_then(|_| b.write(&JointCommand { tau })) {
            break e;
        }
    };
    assert_eq!(b.lifecycle(), Lifecycle::Error, "{err}");
    assert!(err.to_string().contains("velocity"), "{err}");
    b.stop().unwrap();
    assert_eq!(
        b.lifecycle(),
        Lifecycle::Error,
        "stop does not clear a fault"
    );
    b.recover().unwrap();
    assert_eq!(b.lifecycle(), Lifecycle::Stopped);
    b.activate().unwrap();
    b.stop().unwrap();
    drop(b);
    emulator.stop().unwrap();
}
