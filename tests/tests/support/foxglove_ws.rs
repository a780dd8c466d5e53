//! A minimal Foxglove WebSocket protocol client for the live-view tests. It offers the
//! subprotocol `foxglove.sdk.v1`: the foxglove crate's server (0.30) negotiates only that one and
//! `foxglove.sdk.v1.1`, and answers the older `foxglove.websocket.v1` with a 400. The client
//! connects, waits for the advertised channels, subscribes to every one and counts what arrives
//! on each, keeping the first message of each.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::Message;

/// One advertised channel.
#[derive(Clone, Debug)]
pub struct Advertised {
    pub id: u64,
    pub topic: String,
    pub encoding: String,
    pub schema_name: String,
    pub schema_encoding: String,
}

/// What a client saw on one channel.
#[derive(Clone, Debug, Default)]
pub struct Received {
    pub count: u64,
    pub first: Vec<u8>,
    /// Log times (ns) of the first and last message.
    pub first_ns: u64,
    pub last_ns: u64,
}

pub struct Seen {
    pub channels: Vec<Advertised>,
    /// By channel id.
    pub received: BTreeMap<u64, Received>,
    pub subprotocol: Option<String>,
    /// Wall time from the subscription to the last message read.
    pub listened: Duration,
}

/// Connects to `addr` (retrying for `connect_within`), subscribes to every channel of the first
/// advertisement, and reads for `listen` (or until the server closes).
pub fn watch(addr: SocketAddr, connect_within: Duration, listen: Duration) -> Seen {
    let end = Instant::now() + connect_within;
    let stream = loop {
        match TcpStream::connect(addr) {
            Ok(s) => break s,
            Err(e) if Instant::now() < end => {
                let _ = e;
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(e) => panic!("cannot connect to the live view at {addr}: {e}"),
        }
    };
    stream
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, response) = tungstenite::client(request, stream).expect("WebSocket handshake");
    let subprotocol = response
        .headers()
        .get("Sec-WebSocket-Protocol")
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    let mut channels: Vec<Advertised> = Vec::new();
    let mut received: BTreeMap<u64, Received> = BTreeMap::new();
    let mut sub_to_channel: BTreeMap<u32, u64> = BTreeMap::new();
    let mut subscribed = false;
    let mut listen_end = Instant::now() + listen;
    let mut started = Instant::now();
    let mut last_read = started;
    loop {
        // Every channel exists before the server starts: one advertise names them all.
        if !subscribed && !channels.is_empty() {
            let subs: Vec<serde_json::Value> = channels
                .iter()
                .enumerate()
                .map(|(i, c)| serde_json::json!({"id": i as u32 + 1, "channelId": c.id}))
                .collect();
            for (i, c) in channels.iter().enumerate() {
                sub_to_channel.insert(i as u32 + 1, c.id);
            }
            let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
            ws.send(Message::Text(msg.to_string().into())).unwrap();
            subscribed = true;
            started = Instant::now();
            listen_end = started + listen;
        }
        if subscribed && Instant::now() >= listen_end {
            break;
        }
        match ws.read() {
            Ok(Message::Text(t)) => {
                let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        channels.push(Advertised {
                            id: c["id"].as_u64().unwrap(),
                            topic: c["topic"].as_str().unwrap().to_string(),
                            encoding: c["encoding"].as_str().unwrap().to_string(),
                            schema_name: c["schemaName"].as_str().unwrap_or("").to_string(),
                            schema_encoding: c["schemaEncoding"].as_str().unwrap_or("").to_string(),
                        });
                    }
                }
            }
            Ok(Message::Binary(b)) => {
                // Message data: opcode 1, subscription id (u32 LE), log time (u64 LE), payload.
                if b.len() >= 13 && b[0] == 1 {
                    let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                    let ns = u64::from_le_bytes(b[5..13].try_into().unwrap());
                    if let Some(ch) = sub_to_channel.get(&sub) {
                        let r = received.entry(*ch).or_default();
                        if r.count == 0 {
                            r.first = b[13..].to_vec();
                            r.first_ns = ns;
                        }
                        r.last_ns = ns;
                        r.count += 1;
                        last_read = Instant::now();
                    }
                }
            }
            Ok(Message::Close(_)) => break,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            // The run ended and the server went away.
            Err(_) => break,
        }
    }
    Seen {
        channels,
        received,
        subprotocol,
        listened: last_read.saturating_duration_since(started),
    }
}

impl Seen {
    /// The channel advertised under `topic`.
    pub fn channel(&self, topic: &str) -> &Advertised {
        self.channels
            .iter()
            .find(|c| c.topic == topic)
            .unwrap_or_else(|| panic!("{topic} not advertised: {:?}", self.topics()))
    }

    pub fn topics(&self) -> Vec<&str> {
        self.channels.iter().map(|c| c.topic.as_str()).collect()
    }

    /// What arrived on `topic`.
    pub fn on(&self, topic: &str) -> Received {
        let id = self.channel(topic).id;
        self.received.get(&id).cloned().unwrap_or_default()
    }

    /// Checks that every advertised channel got at least one message in its advertised
    /// encoding: JSON parses, protobuf decodes as Foxglove's well-known message its schema names.
    pub fn assert_every_channel_decodes(&self) {
        use foxglove::messages::{FrameTransforms, Log, SceneUpdate};
        use foxglove::Decode;
        for c in &self.channels {
            let r = self.on(&c.topic);
            assert!(
                r.count >= 1,
                "no message on {} ({:?})",
                c.topic,
                self.counts()
            );
            match c.encoding.as_str() {
                "json" => {
                    assert_eq!(c.schema_encoding, "jsonschema", "{c:?}");
                    let v: serde_json::Value = serde_json::from_slice(&r.first)
                        .unwrap_or_else(|e| panic!("{}: not JSON: {e}", c.topic));
                    assert!(v["t"].is_number(), "{}: {v}", c.topic);
                }
                "protobuf" => {
                    assert_eq!(c.schema_encoding, "protobuf", "{c:?}");
                    let ok = match c.schema_name.as_str() {
                        "foxglove.SceneUpdate" => SceneUpdate::decode(&r.first[..]).is_ok(),
                        "foxglove.FrameTransforms" => FrameTransforms::decode(&r.first[..]).is_ok(),
                        "foxglove.Log" => Log::decode(&r.first[..]).is_ok(),
                        other => panic!("{}: unexpected schema {other}", c.topic),
                    };
                    assert!(ok, "{}: does not decode as {}", c.topic, c.schema_name);
                }
                other => panic!("{}: unexpected encoding {other}", c.topic),
            }
        }
    }

    pub fn counts(&self) -> Vec<(String, u64)> {
        self.channels
            .iter()
            .map(|c| (c.topic.clone(), self.on(&c.topic).count))
            .collect()
    }
}

/// Connects, subscribes to every channel of the first advertisement, and returns the socket
/// without reading from it again: a client that has stalled.
pub fn subscribe_and_stall(
    addr: SocketAddr,
    connect_within: Duration,
) -> tungstenite::WebSocket<TcpStream> {
    let end = Instant::now() + connect_within;
    let stream = loop {
        match TcpStream::connect(addr) {
            Ok(s) => break s,
            Err(_) if Instant::now() < end => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => panic!("cannot connect to the live view at {addr}: {e}"),
        }
    };
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, _) = tungstenite::client(request, stream).expect("WebSocket handshake");
    loop {
        if let Message::Text(t) = ws.read().expect("the advertisement") {
            let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
            if v["op"] == "advertise" {
                let subs: Vec<serde_json::Value> = v["channels"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .enumerate()
                    .map(|(i, c)| serde_json::json!({"id": i as u32 + 1, "channelId": c["id"]}))
                    .collect();
                let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                ws.send(Message::Text(msg.to_string().into())).unwrap();
                return ws;
            }
        }
    }
}
