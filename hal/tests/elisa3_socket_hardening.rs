//! The Elisa-3 emulator's socket against hostile clients (one that connects and sends nothing,
//! one that sends and never reads, one that floods malformed packets): a well-behaved client is
//! served while each is connected. And `--socket PATH` replaces only a stale socket of its own.

use std::io::Write;
use std::os::unix::net::{UnixDatagram, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use coop_hal::elisa3::command_packet::{encode_command_packet, RobotAddress, RobotCommand};
use coop_hal::elisa3::emulator::{EmulatedBaseStation, EmulatorConfig};
use coop_hal::elisa3::socket_link::{
    connect_seqpacket, BindError, ServeStats, SocketLink, SocketServer,
};
use coop_hal::elisa3::transport::BaseStationTransport;

fn socket_path(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!(
        "coop-elisa3-hostile-{tag}-{}.sock",
        std::process::id()
    ))
}

struct Served {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<ServeStats>,
}

fn serve(path: &Path) -> Served {
    let station = EmulatedBaseStation::new(EmulatorConfig::line(1, 3533)).unwrap();
    let server = SocketServer::bind(path).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = stop.clone();
    let thread = std::thread::spawn(move || {
        server
            .serve(&station, || stop2.load(Ordering::Relaxed), |_| {})
            .unwrap()
    });
    Served { stop, thread }
}

impl Served {
    fn stop(self) -> ServeStats {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap()
    }
}

fn packet(counter: u8) -> [u8; 64] {
    let mut out = [0u8; 64];
    let c = RobotCommand::stopped(RobotAddress::new(3533).unwrap());
    encode_command_packet(&[Some(c), None, None, None], counter, &mut out);
    out
}

/// A hostile client's connection, which it never reads.
fn hostile(path: &Path) -> UnixStream {
    let s = connect_seqpacket(path).unwrap();
    s.set_nonblocking(true).unwrap();
    s
}

/// `n` exchanges of a well-behaved client, each within `timeout`; the count that succeeded.
fn good_exchanges(path: &Path, n: usize, timeout: Duration) -> usize {
    let mut link = SocketLink::connect(path).unwrap();
    let mut reply = [0u8; 64];
    (0..n)
        .filter(|i| {
            link.exchange(&packet(*i as u8), &mut reply, timeout)
                .is_ok()
        })
        .count()
}

#[test]
fn a_client_that_sends_and_never_reads_does_not_block_the_others() {
    let path = socket_path("noread");
    let served = serve(&path);
    let mut bad = hostile(&path);
    // Far more requests than a connection's buffers hold: the emulator's answers pile up at the
    // hostile client and must be dropped, not waited for.
    let mut sent = 0u32;
    let deadline = Instant::now() + Duration::from_secs(5);
    while sent < 5000 && Instant::now() < deadline {
        match bad.write(&packet(sent as u8)) {
            Ok(64) => sent += 1,
            Ok(n) => panic!("a message of {n} bytes"),
            Err(_) => std::thread::sleep(Duration::from_micros(200)),
        }
    }
    assert!(sent >= 2000, "hostile client sent only {sent}");
    let ok = good_exchanges(&path, 50, Duration::from_millis(500));
    assert_eq!(
        ok, 50,
        "well-behaved client served {ok}/50 while the other never reads"
    );
    drop(bad);
    let stats = served.stop();
    println!("{stats:?}");
    assert!(stats.replies_dropped > 0, "{stats:?}");
}

#[test]
fn a_flood_of_malformed_packets_is_counted_and_the_others_are_served() {
    let path = socket_path("flood");
    let served = serve(&path);
    let mut bad = hostile(&path);
    let flooding = Arc::new(AtomicBool::new(true));
    let f2 = flooding.clone();
    let flooder = std::thread::spawn(move || {
        let mut n = 0u64;
        while f2.load(Ordering::Relaxed) {
            if bad.write(&[0x55; 17]).is_ok_and(|n| n == 17) {
                n += 1;
            } else {
                std::thread::yield_now();
            }
        }
        n
    });
    std::thread::sleep(Duration::from_millis(50));
    let ok = good_exchanges(&path, 50, Duration::from_millis(500));
    flooding.store(false, Ordering::Relaxed);
    let flooded = flooder.join().unwrap();
    assert_eq!(ok, 50, "well-behaved client served {ok}/50 during a flood");
    let stats = served.stop();
    assert!(
        stats.refused > 0 && flooded > 0,
        "{stats:?}, flooded {flooded}"
    );
}

#[test]
fn a_client_that_connects_and_sends_nothing_holds_nothing() {
    let path = socket_path("silent");
    let served = serve(&path);
    let _silent = hostile(&path);
    let ok = good_exchanges(&path, 20, Duration::from_millis(500));
    assert_eq!(ok, 20);
    served.stop();
}

#[test]
fn bind_replaces_only_a_stale_socket_of_its_own() {
    // A regular file is refused and left as it was.
    let file = socket_path("regular");
    std::fs::write(&file, b"precious").unwrap();
    match SocketServer::bind(&file) {
        Err(BindError::NotASocket { kind, .. }) => assert_eq!(kind, "a regular file"),
        other => panic!("regular file: {:?}", other.err()),
    }
    assert_eq!(std::fs::read(&file).unwrap(), b"precious");
    let text = SocketServer::bind(&file).err().unwrap().to_string();
    assert!(
        text.contains("regular file") && text.contains("refusing"),
        "{text}"
    );

    // A symlink (even to a stale socket) is refused; link and target stay.
    let target = socket_path("target");
    drop(UnixDatagram::bind(&target).unwrap()); // leaves a stale socket file
    let link = socket_path("symlink");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&target, &link).unwrap();
    match SocketServer::bind(&link) {
        Err(BindError::NotASocket { kind, .. }) => assert_eq!(kind, "a symbolic link"),
        other => panic!("symlink: {:?}", other.err()),
    }
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(target.exists());

    // A directory is refused.
    let dir = socket_path("dir");
    let _ = std::fs::remove_dir(&dir);
    std::fs::create_dir(&dir).unwrap();
    assert!(matches!(
        SocketServer::bind(&dir),
        Err(BindError::NotASocket { .. })
    ));

    // A live emulator's socket is refused, and it keeps serving.
    let live = socket_path("live");
    let served = serve(&live);
    assert!(matches!(
        SocketServer::bind(&live),
        Err(BindError::InUse { .. })
    ));
    assert_eq!(good_exchanges(&live, 3, Duration::from_millis(500)), 3);
    served.stop();

    // A stale socket (nobody bound to it any more) is replaced.
    let server = SocketServer::bind(&target).expect("stale socket replaced");
    drop(server);
    assert!(!target.exists());

    let _ = std::fs::remove_file(&file);
    let _ = std::fs::remove_file(&link);
    let _ = std::fs::remove_dir(&dir);
}
