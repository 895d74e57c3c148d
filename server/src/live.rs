//! The live stream of an incident over a websocket: the hub's (`crate::hub`) snapshot, then its
//! updates.
//!
//! A client first gets a snapshot, then an update per fused message. Each client has a writer
//! that sends as fast as the client reads: what arrived while it was sending is taken together,
//! and of one responder only the newest update is sent (each carries the responder's trail, so
//! a viewer loses nothing). A client that keeps reading therefore keeps up with any burst (a unit
//! catching up after a radio gap posts minutes at once) with at most one frame per responder.
//! The channel holds a bounded number of updates (`live.channel`): a client that falls further
//! behind is not buffered for, it gets a fresh snapshot instead (the stale updates are
//! skipped). One that takes no byte for `live.send_timeout_ms` while a frame waits is
//! disconnected: progress is the socket's count of bytes the client acknowledged (Linux
//! `TCP_INFO`), not a time per frame, because the kernel lets a sender go on only once a good
//! part of its buffer (megabytes) is free again, so a frame can wait for seconds behind what a
//! steadily reading client is still working through. (Elsewhere a frame gets the timeout plus
//! its size at [`MIN_READ_RATE`].) A separate reader notices a client that leaves. Trackers
//! never wait for clients.

use std::sync::Arc;
use std::time::Duration;

use axum::extract::ws::{Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::response::Response;
use futures_util::{SinkExt, StreamExt};
use tokio::sync::broadcast;

use crate::auth::Caller;
use crate::error::ApiResult;
use crate::hub::{IncidentHub, Update};
use crate::lookup;
use crate::state::AppState;

/// Without the socket's counters: the slowest reading, bytes per second, that a client is
/// allowed on top of `live.send_timeout_ms` per frame (a 640 kB snapshot gets 5 s + 10 s).
pub const MIN_READ_RATE: f64 = 65_536.0;

/// How long one frame may wait for the client: the timeout, plus its size at [`MIN_READ_RATE`].
pub fn frame_deadline(timeout: Duration, bytes: usize) -> Duration {
    timeout + Duration::from_secs_f64(bytes as f64 / MIN_READ_RATE)
}

/// A connection as accepted: the peer's address and, on Linux, its socket, so that the live
/// stream can tell a client that reads slowly from one that does not read (the router's
/// connect info, `crate::serve`).
#[derive(Clone, Copy, Debug)]
pub struct Peer {
    pub addr: std::net::SocketAddr,
    socket: Option<i32>,
}

impl axum::extract::connect_info::Connected<axum::serve::IncomingStream<'_, tokio::net::TcpListener>> for Peer {
    fn connect_info(stream: axum::serve::IncomingStream<'_, tokio::net::TcpListener>) -> Peer {
        #[cfg(unix)]
        let socket = Some(std::os::fd::AsRawFd::as_raw_fd(stream.io()));
        #[cfg(not(unix))]
        let socket = None;
        Peer {
            addr: *stream.remote_addr(),
            socket,
        }
    }
}

impl axum::extract::connect_info::Connected<axum::serve::IncomingStream<'_, crate::tls::TlsListener>> for Peer {
    fn connect_info(stream: axum::serve::IncomingStream<'_, crate::tls::TlsListener>) -> Peer {
        // The TCP socket under the TLS session: its acknowledged bytes count the same way.
        #[cfg(unix)]
        let socket = Some(std::os::fd::AsRawFd::as_raw_fd(stream.io().get_ref().0));
        #[cfg(not(unix))]
        let socket = None;
        Peer {
            addr: *stream.remote_addr(),
            socket,
        }
    }
}

/// The bytes of a connection its peer has acknowledged so far (Linux `TCP_INFO`), `None` where
/// unknown. The peer's kernel acknowledges only what fits its receive buffer: once a client
/// stops reading, the count stops.
fn bytes_acked(socket: i32) -> Option<u64> {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: `info` is a plain C struct that getsockopt fills up to `len` bytes; `socket` is
        // the descriptor of a connection this task holds open (the upgraded websocket).
        let mut info: libc::tcp_info = unsafe { std::mem::zeroed() };
        let mut len = std::mem::size_of::<libc::tcp_info>() as libc::socklen_t;
        let ok = unsafe {
            libc::getsockopt(
                socket,
                libc::IPPROTO_TCP,
                libc::TCP_INFO,
                (&raw mut info).cast(),
                &raw mut len,
            )
        };
        let whole = std::mem::offset_of!(libc::tcp_info, tcpi_bytes_acked) + std::mem::size_of::<u64>();
        (ok == 0 && len as usize >= whole).then_some(info.tcpi_bytes_acked)
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        let _ = socket;
        None
    }
}

/// `GET /api/v1/incidents/{incident}/live`: the websocket.
#[utoipa::path(get, path = "/api/v1/incidents/{incident}/live", tag = "live",
    params(("incident" = i64, Path, description = "incident id")),
    responses((status = 101, description = "websocket: snapshot, then updates"), (status = 403, description = "not a reader")))]
pub async fn websocket(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
    extensions: axum::http::Extensions,
    upgrade: WebSocketUpgrade,
) -> ApiResult<Response> {
    caller.require_reader_of(incident)?;
    lookup::incident_exists(&app.store, incident).await?;
    let hub = app.hubs.get(incident);
    let timeout = Duration::from_millis(app.config.live.send_timeout_ms);
    let socket = extensions
        .get::<axum::extract::ConnectInfo<Peer>>()
        .and_then(|peer| peer.0.socket)
        .filter(|&s| bytes_acked(s).is_some());
    Ok(upgrade.on_upgrade(move |ws| follow(ws, hub, timeout, socket)))
}

/// Why a frame was not delivered.
enum Undelivered {
    /// The connection failed or closed.
    Gone,
    /// The client took nothing for this long.
    Stalled(Duration),
}

/// Sends one frame. With the socket's counters it may wait as long as the client keeps taking
/// bytes and fails once the client took none for `timeout`: the kernel lets a sender go on only
/// when a good part of its buffer (megabytes) is free again, so a frame can wait far longer
/// than the client takes to read it. Without them it has [`frame_deadline`].
async fn deliver(
    sink: &mut futures_util::stream::SplitSink<WebSocket, Message>,
    frame: Utf8Bytes,
    timeout: Duration,
    socket: Option<i32>,
) -> Result<(), Undelivered> {
    let deadline = frame_deadline(timeout, frame.len());
    let send = sink.send(Message::Text(frame));
    tokio::pin!(send);
    let Some(socket) = socket else {
        return match tokio::time::timeout(deadline, send).await {
            Ok(Ok(())) => Ok(()),
            Ok(Err(_)) => Err(Undelivered::Gone),
            Err(_) => Err(Undelivered::Stalled(deadline)),
        };
    };
    let mut acked = bytes_acked(socket);
    let mut moved = tokio::time::Instant::now();
    let mut check = tokio::time::interval((timeout / 20).max(Duration::from_millis(10)));
    check.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            sent = &mut send => return sent.map_err(|_| Undelivered::Gone),
            _ = check.tick() => {
                let now = bytes_acked(socket);
                if now != acked {
                    (acked, moved) = (now, tokio::time::Instant::now());
                } else if moved.elapsed() >= timeout {
                    return Err(Undelivered::Stalled(moved.elapsed()));
                }
            }
        }
    }
}

/// Serves one client until it leaves, stops reading, or the server shuts down.
async fn follow(ws: WebSocket, hub: Arc<IncidentHub>, timeout: Duration, socket: Option<i32>) {
    let (mut updates, snapshot) = hub.subscribe();
    let clients = metrics::gauge!("lantern_live_clients");
    clients.increment(1.0);
    let (mut sink, mut stream) = ws.split();
    // The reader only watches for the client leaving (pings are answered as frames are read).
    let mut reader = tokio::spawn(async move {
        while let Some(Ok(incoming)) = stream.next().await {
            if matches!(incoming, Message::Close(_)) {
                break;
            }
        }
    });
    let sending = metrics::histogram!("lantern_live_send_seconds");
    let mut frames = vec![(snapshot, None::<std::time::Instant>)];
    'client: loop {
        for (frame, published) in frames.drain(..) {
            tokio::select! {
                sent = deliver(&mut sink, frame, timeout, socket) => match sent {
                    Ok(()) => {
                        if let Some(published) = published {
                            sending.record(published.elapsed().as_secs_f64());
                        }
                    }
                    Err(Undelivered::Gone) => break 'client,
                    Err(Undelivered::Stalled(waited)) => {
                        metrics::counter!("lantern_live_dropped_total").increment(1);
                        tracing::info!(
                            incident = hub.incident,
                            "live client took nothing for {waited:?}: disconnected"
                        );
                        break 'client;
                    }
                },
                _ = &mut reader => break 'client,
            }
        }
        tokio::select! {
            next = next_frames(&mut updates, &hub) => match next {
                Some(next) => frames = next,
                None => break 'client,
            },
            _ = &mut reader => break 'client,
        }
    }
    reader.abort();
    clients.decrement(1.0);
}

/// Waits for the next update, then takes every update already waiting: the newest frame of each
/// responder, in the order they first came. A snapshot instead if the channel dropped updates
/// this client had not taken. Each with when it was published (none for a snapshot). `None` once
/// the channel is closed.
async fn next_frames(
    updates: &mut broadcast::Receiver<Update>,
    hub: &IncidentHub,
) -> Option<Vec<(Utf8Bytes, Option<std::time::Instant>)>> {
    let mut newest: Vec<Update> = Vec::new();
    let mut next = updates.recv().await;
    let mut taken = 0u64;
    loop {
        match next {
            Ok(update) => {
                taken += 1;
                match newest.iter_mut().find(|u| u.responder == update.responder) {
                    Some(older) => *older = update,
                    None => newest.push(update),
                }
            }
            // Too far behind: the missed updates are gone. A snapshot replaces them, and the
            // updates still waiting (older than it) are skipped.
            Err(broadcast::error::RecvError::Lagged(missed)) => {
                let (snapshot, skipped) = hub.resnapshot(updates)?;
                metrics::counter!("lantern_live_resnapshots_total").increment(1);
                tracing::debug!(
                    incident = hub.incident,
                    missed,
                    skipped,
                    "live client lagged: fresh snapshot"
                );
                return Some(vec![(snapshot, None)]);
            }
            Err(broadcast::error::RecvError::Closed) => return None,
        }
        next = match updates.try_recv() {
            Ok(update) => Ok(update),
            Err(broadcast::error::TryRecvError::Lagged(n)) => Err(broadcast::error::RecvError::Lagged(n)),
            // Closed: send what was taken; the next wait ends the client.
            Err(broadcast::error::TryRecvError::Empty | broadcast::error::TryRecvError::Closed) => break,
        };
    }
    let merged = taken - newest.len() as u64;
    if merged > 0 {
        metrics::counter!("lantern_live_merged_total").increment(merged);
    }
    Some(newest.into_iter().map(|u| (u.frame, Some(u.published))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::incidents::ResponderMeta;

    fn hub(channel: usize) -> IncidentHub {
        let hub = IncidentHub::new(1, channel, 60);
        for id in ["r1", "r2"] {
            hub.register(&ResponderMeta {
                incident: 1,
                id: id.into(),
                callsign: id.into(),
                team: String::new(),
                grade: "mtw".into(),
                start: footslam::StartPose {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    heading: 0.0,
                    level: 0,
                    sigma_xy: 0.0,
                    sigma_heading: 0.0,
                },
            });
        }
        hub
    }

    fn publish(hub: &IncidentHub, responder: &str, seq: u64) {
        let e = footslam::Estimate {
            seq,
            t: seq as f64,
            x: seq as f64,
            y: 0.0,
            z: 0.0,
            level: 0,
            heading: 0.0,
            radius95: 1.0,
            converged: true,
            modes: 1,
            mode_weight: 1.0,
            mode_radius95: 1.0,
        };
        hub.publish(responder, &e, 1_700_000_000_000);
    }

    /// (type, responder of an update, its seq or r1's seq in a snapshot)
    fn read(frame: &Utf8Bytes) -> (String, String, u64) {
        let v: serde_json::Value = serde_json::from_str(frame.as_str()).unwrap();
        let kind = v["type"].as_str().unwrap().to_string();
        let r = if kind == "snapshot" {
            &v["responders"][0]
        } else {
            &v["responder"]
        };
        (kind, r["id"].as_str().unwrap().into(), r["seq"].as_u64().unwrap())
    }

    #[tokio::test]
    async fn waiting_updates_are_merged_to_the_newest_of_each_responder() {
        let hub = hub(64);
        let (mut updates, _) = hub.subscribe();
        for seq in 0..5 {
            publish(&hub, "r1", seq);
        }
        publish(&hub, "r2", 0);
        publish(&hub, "r1", 5);
        let frames = next_frames(&mut updates, &hub).await.unwrap();
        let seen: Vec<_> = frames.iter().map(|f| read(&f.0)).collect();
        assert_eq!(
            seen,
            [("update".into(), "r1".into(), 5), ("update".into(), "r2".into(), 0)]
        );
        // The trail of the newest holds the merged ones.
        let v: serde_json::Value = serde_json::from_str(frames[0].0.as_str()).unwrap();
        assert_eq!(v["responder"]["trail"].as_array().unwrap().len(), 6);
        publish(&hub, "r1", 6);
        let frames = next_frames(&mut updates, &hub).await.unwrap();
        assert_eq!(
            frames.iter().map(|f| read(&f.0)).collect::<Vec<_>>(),
            [("update".into(), "r1".into(), 6)]
        );
    }

    #[tokio::test]
    async fn an_event_is_never_merged_into_a_responders_update() {
        let hub = hub(64);
        let (mut updates, _) = hub.subscribe();
        publish(&hub, "r1", 0);
        hub.announce_event(7, r#"{"type":"event","event":{"id":7,"kind":"no_motion"}}"#.into());
        hub.announce_event(8, r#"{"type":"event","event":{"id":8,"kind":"no_motion"}}"#.into());
        publish(&hub, "r1", 1);
        // Event 7 acknowledged before the client took it: only its newer frame goes.
        hub.announce_event(7, r#"{"type":"event","event":{"id":7,"acknowledged_at":5}}"#.into());
        let frames = next_frames(&mut updates, &hub).await.unwrap();
        let kinds: Vec<serde_json::Value> = frames
            .iter()
            .map(|f| serde_json::from_str(f.0.as_str()).unwrap())
            .collect();
        assert_eq!(kinds.len(), 3, "{kinds:?}");
        assert_eq!(
            (kinds[0]["type"].as_str(), kinds[0]["responder"]["seq"].as_u64()),
            (Some("update"), Some(1))
        );
        assert_eq!(kinds[1]["event"]["id"], 7);
        assert_eq!(kinds[1]["event"]["acknowledged_at"], 5);
        assert_eq!(kinds[2]["event"]["id"], 8);
    }

    #[tokio::test]
    async fn a_client_past_the_channel_gets_a_snapshot_and_no_older_update_after_it() {
        let hub = hub(4);
        let (mut updates, _) = hub.subscribe();
        for seq in 0..10 {
            publish(&hub, "r1", seq);
        }
        let frames = next_frames(&mut updates, &hub).await.unwrap();
        assert_eq!(
            frames.iter().map(|f| read(&f.0)).collect::<Vec<_>>(),
            [("snapshot".into(), "r1".into(), 9)]
        );
        // The channel's older updates were skipped: the next frame is the next update.
        publish(&hub, "r1", 10);
        let frames = next_frames(&mut updates, &hub).await.unwrap();
        assert_eq!(
            frames.iter().map(|f| read(&f.0)).collect::<Vec<_>>(),
            [("update".into(), "r1".into(), 10)]
        );
    }

    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[test]
    fn the_socket_counts_the_bytes_the_peer_took() {
        use std::io::{Read, Write};
        use std::os::fd::AsRawFd;
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let mut client = std::net::TcpStream::connect(listener.local_addr().unwrap()).unwrap();
        let (mut server, _) = listener.accept().unwrap();
        let socket = server.as_raw_fd();
        let before = bytes_acked(socket).expect("TCP_INFO on Linux");
        server.write_all(&[7u8; 100_000]).unwrap();
        let mut taken = vec![0u8; 100_000];
        client.read_exact(&mut taken).unwrap();
        // The acknowledgements are the kernel's, a moment after the data.
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        while bytes_acked(socket).unwrap() < before + 100_000 {
            assert!(
                std::time::Instant::now() < deadline,
                "acknowledged {:?}",
                bytes_acked(socket)
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(bytes_acked(-1).is_none(), "no socket, no count");
    }

    #[test]
    fn a_large_frame_gets_the_time_to_read_it_at_the_floor_rate() {
        let timeout = Duration::from_secs(5);
        assert_eq!(frame_deadline(timeout, 0), timeout);
        let snapshot = frame_deadline(timeout, 655_360);
        assert!((snapshot.as_secs_f64() - 15.0).abs() < 1e-9, "{snapshot:?}");
    }
}
