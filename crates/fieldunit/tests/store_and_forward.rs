//! The uploader against a real HTTP listener on localhost that fails on cue.

use fieldunit::{Backoff, Endpoint, UploadError, Uploader};
use navshoe_message::{NavShoeMessage, Stairs};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// What the server saw: (authorization header, body) per request.
type Seen = Arc<Mutex<Vec<(String, String)>>>;

/// Serves `script` in order, one status per request (`0` = drop the connection unanswered),
/// then 200 for ever, acknowledging every 2xx with the highest `seq` of the body.
fn server(script: Vec<u16>) -> (String, Seen) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let seen: Seen = Arc::default();
    let log = seen.clone();
    std::thread::spawn(move || {
        for status in script.into_iter().chain(std::iter::repeat(200)) {
            let (stream, _) = listener.accept().unwrap();
            let mut reader = BufReader::new(stream.try_clone().unwrap());
            let (mut auth, mut length) = (String::new(), 0);
            loop {
                let mut line = String::new();
                reader.read_line(&mut line).unwrap();
                let lower = line.to_lowercase();
                if let Some(v) = lower.strip_prefix("content-length:") {
                    length = v.trim().parse().unwrap();
                }
                if lower.starts_with("authorization:") {
                    auth = line["authorization:".len()..].trim().to_string();
                }
                if line == "\r\n" || line.is_empty() {
                    break;
                }
            }
            let mut body = vec![0; length];
            reader.read_exact(&mut body).unwrap();
            let body = String::from_utf8(body).unwrap();
            log.lock().unwrap().push((auth, body.clone()));
            if status == 0 {
                continue; // the link drops: no answer at all
            }
            let v: serde_json::Value = serde_json::from_str(&body).unwrap();
            let seqs: Vec<u64> = match v.as_array() {
                Some(a) => a.iter().map(|m| m["seq"].as_u64().unwrap()).collect(),
                None => vec![v["seq"].as_u64().unwrap()],
            };
            let answer = format!(
                "{{\"accepted\":{},\"duplicates\":0,\"last_seq\":{}}}",
                seqs.len(),
                seqs.iter().max().unwrap()
            );
            let mut stream = stream;
            write!(
                stream,
                "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{answer}",
                answer.len()
            )
            .unwrap();
        }
    });
    (url, seen)
}

fn message(seq: u64) -> NavShoeMessage {
    NavShoeMessage {
        seq,
        t: seq as f64,
        x: seq as f64 * 0.7,
        y: 0.0,
        z: 0.0,
        heading: 0.0,
        stairs: Stairs::None,
    }
}

fn uploader(url: &str) -> Uploader {
    let endpoint = Endpoint {
        base_url: url.into(),
        incident: "inc-1".into(),
        responder: "r7".into(),
        token: "secret".into(),
        ca: None,
    };
    Uploader::new(
        &endpoint,
        Duration::from_millis(500),
        Backoff::new(Duration::from_millis(20), Duration::from_millis(80)),
    )
    .expect("uploader")
}

#[test]
fn backlog_survives_failures_and_goes_as_one_batch_when_the_link_returns() {
    // The link works, then fails three ways (503, dropped, 502), then returns.
    let (url, seen) = server(vec![200, 503, 0, 502, 200]);
    let mut up = uploader(&url);
    let t0 = Instant::now();
    up.offer(message(0), t0).unwrap();
    assert_eq!(up.pending(), 0);
    // One message every 25 ms (the clock is passed in): back-off waits 20, 40, then 80 ms, so
    // messages 1, 2 and 4 try the link and 3 and 5 only queue.
    for seq in 1..6 {
        up.offer(message(seq), t0 + Duration::from_millis(25 * seq)).unwrap();
    }
    assert_eq!(up.pending(), 5);
    up.drain(Instant::now() + Duration::from_secs(5)).unwrap();
    assert_eq!(up.pending(), 0);
    let seen = seen.lock().unwrap();
    assert!(seen.iter().all(|(auth, _)| auth == "Bearer secret"));
    // The last, successful POST carried every message queued during the outage, as one array.
    let last: serde_json::Value = serde_json::from_str(&seen.last().unwrap().1).unwrap();
    let seqs: Vec<u64> = last
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["seq"].as_u64().unwrap())
        .collect();
    assert_eq!(seqs, [1, 2, 3, 4, 5]);
    let stats = up.stats();
    assert_eq!((stats.posts, stats.failures, stats.delivered), (5, 3, 6));
    assert_eq!(stats.largest_batch, 5);
}

#[test]
fn a_refused_token_is_an_error_not_a_retry() {
    let (url, _) = server(vec![401]);
    let mut up = uploader(&url);
    let err = up.offer(message(0), Instant::now()).unwrap_err();
    assert!(matches!(err, UploadError::Rejected { status: 401, .. }), "{err}");
    assert_eq!(up.pending(), 1);
}

#[test]
fn a_dead_server_ends_in_a_deadline_error_with_the_backlog_kept() {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    drop(listener); // nothing listens: connection refused
    let mut up = uploader(&url);
    for seq in 0..3 {
        up.offer(message(seq), Instant::now()).unwrap();
    }
    let err = up.drain(Instant::now() + Duration::from_millis(200)).unwrap_err();
    assert!(matches!(err, UploadError::Deadline { pending: 3, .. }), "{err}");
    assert!(up.stats().failures >= 2);
}
