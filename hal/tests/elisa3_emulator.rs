//! The emulated base station on its own, with a fixed step per exchange (deterministic): reply
//! format, rotating sensor groups one exchange old, radio loss, seeded odometry noise.

use std::time::Duration;

use coop_hal::elisa3::command_packet::{encode_command_packet, RobotAddress, RobotCommand};
use coop_hal::elisa3::emulator::{
    EmulatedBaseStation, EmulatorClock, EmulatorConfig, EmulatorError,
};
use coop_hal::elisa3::reply_packet::{decode_reply_packet, ReplyBlock};
use coop_hal::elisa3::speed::WheelSpeed;

fn config(n: usize) -> EmulatorConfig {
    let mut c = EmulatorConfig::line(n, 3533);
    c.clock = EmulatorClock::FixedStep(Duration::from_millis(4));
    c
}

fn command(a: u16, left: i32, right: i32) -> RobotCommand {
    let mut c = RobotCommand::stopped(RobotAddress::new(a).unwrap());
    c.left = WheelSpeed::from_units_clamped(left);
    c.right = WheelSpeed::from_units_clamped(right);
    c
}

fn exchange(
    e: &EmulatedBaseStation,
    blocks: [Option<RobotCommand>; 4],
    counter: u8,
) -> [ReplyBlock; 4] {
    let mut out = [0u8; 64];
    encode_command_packet(&blocks, counter, &mut out);
    let mut reply = [0u8; 64];
    e.handle_packet(&out, &mut reply).unwrap();
    decode_reply_packet(&reply).unwrap()
}

#[test]
fn groups_rotate_and_ride_one_exchange_late() {
    let e = EmulatedBaseStation::new(config(2)).unwrap();
    let c = command(3533, 20, 20);
    let ids: Vec<u8> = (0..11)
        .map(|k| exchange(&e, [Some(c), None, Some(command(9999, 0, 0)), None], k)[0].id())
        .collect();
    assert_eq!(ids, vec![1, 3, 4, 5, 6, 7, 3, 4, 5, 6, 7]);
    let r = exchange(&e, [Some(c), None, Some(command(9999, 0, 0)), None], 11);
    assert_eq!(r[1], ReplyBlock::NoAck, "empty slot");
    assert_eq!(r[2], ReplyBlock::Failed, "no robot 9999");
}

#[test]
fn odometry_reports_the_driven_distance() {
    let mut cfg = config(1);
    cfg.sim.odometry_noise = 0.0;
    let e = EmulatedBaseStation::new(cfg).unwrap();
    let a = RobotAddress::new(3533).unwrap();
    // 20 units = 0.1 m/s straight for 250 exchanges of 4 ms = 1 s.
    let mut last_odometry = None;
    for k in 0..=250u32 {
        if let ReplyBlock::Odometry(o) =
            exchange(&e, [Some(command(3533, 20, 20)), None, None, None], k as u8)[0]
        {
            last_odometry = Some(o);
        }
    }
    let probe = e.view().probe(a).unwrap();
    assert!(
        (probe.true_pose.x_m - 0.1).abs() < 1e-9,
        "{:?}",
        probe.true_pose
    );
    let o = last_odometry.unwrap();
    assert!((o.x_mm as f64 - 100.0).abs() <= 2.0, "{o:?}");
    assert_eq!(o.y_mm, 0);
    assert!((o.left_steps - 100).abs() <= 2);

    // Turning: the odometry's 39.5 mm wheel base over-reads the true 40.8 mm turn by 3.3 %.
    for k in 0..250u32 {
        exchange(
            &e,
            [Some(command(3533, -10, 10)), None, None, None],
            k as u8,
        );
    }
    let p = e.view().probe(a).unwrap();
    let ratio = p.odometry.theta_rad / p.true_pose.theta_rad;
    assert!((ratio - 40.8 / 39.5).abs() < 1e-3, "{ratio}");
}

#[test]
fn duplicate_packets_are_dropped_like_the_radio() {
    let e = EmulatedBaseStation::new(config(1)).unwrap();
    let a = RobotAddress::new(3533).unwrap();
    let c = command(3533, 5, 5);
    exchange(&e, [Some(c), None, None, None], 7);
    exchange(&e, [Some(c), None, None, None], 7);
    assert_eq!(e.view().probe(a).unwrap().commands_applied, 1);
    exchange(&e, [Some(c), None, None, None], 8);
    assert_eq!(e.view().probe(a).unwrap().commands_applied, 2);
}

#[test]
fn radio_loss_and_noise_are_seeded() {
    let run = |seed| {
        let mut cfg = config(4);
        cfg.radio_loss = 0.25;
        cfg.seed = seed;
        let e = EmulatedBaseStation::new(cfg).unwrap();
        let blocks = [3533, 3534, 3535, 3536].map(|a| Some(command(a, 30, 25)));
        let mut failed = 0;
        for k in 0..400u32 {
            failed += exchange(&e, blocks, k as u8)
                .iter()
                .filter(|b| **b == ReplyBlock::Failed)
                .count();
        }
        (
            failed,
            e.view()
                .probe(RobotAddress::new(3533).unwrap())
                .unwrap()
                .odometry,
        )
    };
    let (f1, o1) = run(5);
    let (f2, o2) = run(5);
    let (f3, o3) = run(6);
    assert_eq!((f1, o1), (f2, o2));
    assert_ne!(o1, o3);
    // 1600 blocks at 25 % loss: 400 expected, 4.3 sigma band.
    for f in [f1, f3] {
        assert!((300..=500).contains(&f), "{f} lost");
    }
}

#[test]
fn bad_configurations_are_refused() {
    let mut c = config(1);
    c.radio_loss = 1.5;
    assert_eq!(
        EmulatedBaseStation::new(c).err(),
        Some(EmulatorError::RadioLoss(1.5))
    );
    let mut c = config(1);
    c.robots.push(c.robots[0]);
    assert!(matches!(
        EmulatedBaseStation::new(c),
        Err(EmulatorError::DuplicateAddress(_))
    ));
    let e = EmulatedBaseStation::new(config(1)).unwrap();
    let mut reply = [0u8; 64];
    assert!(e.handle_packet(&[0x27; 12], &mut reply).is_err());
    assert_eq!(e.view().counters(), (0, 1));
}
