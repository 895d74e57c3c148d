//! Pushes every responder's latest position as Cursor on Target to a configured TAK server:
//! TCP (a kept connection, re-opened after a failure) or UDP (one event per datagram).

use std::sync::Arc;
use std::time::Duration;

use tokio::io::AsyncWriteExt;
use tokio::net::{TcpStream, UdpSocket};
use tokio::sync::watch;

use crate::config::{Tak, TakProtocol};
use crate::state::AppState;

enum Link {
    Tcp(Option<TcpStream>),
    Udp(Option<UdpSocket>),
}

impl Link {
    async fn send(&mut self, tak: &Tak, events: &[&str]) -> std::io::Result<()> {
        match self {
            Link::Tcp(stream) => {
                if stream.is_none() {
                    *stream = Some(TcpStream::connect(tak.address).await?);
                }
                let s = stream.as_mut().expect("connected above");
                let mut payload = String::new();
                for e in events {
                    payload.push_str(e);
                    payload.push('\n');
                }
                if let Err(e) = s.write_all(payload.as_bytes()).await {
                    // Reconnect on the next push.
                    *stream = None;
                    return Err(e);
                }
                Ok(())
            }
            Link::Udp(socket) => {
                if socket.is_none() {
                    let bind = if tak.address.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
                    *socket = Some(UdpSocket::bind(bind).await?);
                }
                let s = socket.as_ref().expect("bound above");
                for e in events {
                    s.send_to(e.as_bytes(), tak.address).await?;
                }
                Ok(())
            }
        }
    }
}

/// Runs until `stop` changes.
pub async fn push(app: Arc<AppState>, tak: Tak, mut stop: watch::Receiver<bool>) {
    let mut link = match tak.protocol {
        TakProtocol::Tcp => Link::Tcp(None),
        TakProtocol::Udp => Link::Udp(None),
    };
    let mut every = tokio::time::interval(Duration::from_secs_f64(tak.interval_s.max(0.1)));
    loop {
        tokio::select! {
            _ = every.tick() => {}
            _ = stop.changed() => return,
        }
        let incidents: Vec<i64> = match app.store.incident_ids().await {
            Ok(ids) => ids,
            Err(e) => {
                tracing::warn!("TAK push: {e}");
                continue;
            }
        };
        // On a shared database each incident is pushed by the server that tracks it.
        for incident in incidents.into_iter().filter(|&i| app.trackers.holds(i)) {
            // Incidents without a geo-reference cannot be placed on a map: skipped.
            let Ok(text) = crate::reads::cot_events(&app.store, incident, tak.stale_s).await else {
                continue;
            };
            let events: Vec<&str> = text.lines().collect();
            if events.is_empty() {
                continue;
            }
            match link.send(&tak, &events).await {
                Ok(()) => metrics::counter!("lantern_tak_events_total").increment(events.len() as u64),
                Err(e) => tracing::warn!(address = %tak.address, "TAK push failed: {e}"),
            }
        }
    }
}
