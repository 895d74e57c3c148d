//! One rule for a message's fields (`navshoe_message::check_fields`) at the server's door and in
//! the engine: what one takes the other takes, what one refuses the other refuses.

mod common;

use common::{FIELD_R1, Server};

fn messages_path(incident: i64, responder: &str) -> String {
    format!("/api/v1/incidents/{incident}/responders/{responder}/messages")
}

/// A heading a rounding above pi is taken by both, one clearly above pi is refused by both.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_door_and_the_engine_agree_on_which_headings_are_out_of_range() {
    use footslam::{FilterConfig, FootSlam, InputError, NavShoeMessage, Stairs, StartPose};
    let rounded = std::f64::consts::PI + 1e-10;
    let beyond = std::f64::consts::PI + 1e-6;
    let message = |seq: u64, heading: f64| NavShoeMessage {
        seq,
        t: seq as f64,
        x: seq as f64,
        y: 0.0,
        z: 0.0,
        heading,
        stairs: Stairs::None,
    };
    let mut slam = FootSlam::new(
        FilterConfig {
            particles: 64,
            seed: 1,
            ..FilterConfig::default()
        },
        StartPose::exact(0.0, 0.0, 0.0, 0.0, 0),
        None,
    );
    assert!(slam.update(&message(0, 0.0)).is_ok());
    assert!(slam.update(&message(1, rounded)).is_ok(), "the engine takes pi + 1e-10");
    assert_eq!(
        slam.update(&message(2, beyond)),
        Err(InputError::HeadingOutOfRange { value: beyond })
    );

    let server = Server::start("");
    let incident = server.incident(None).await;
    let path = messages_path(incident, "r1");
    let post = |m: NavShoeMessage| serde_json::to_value(m).unwrap();
    let (status, reply) = server.post(&path, FIELD_R1, post(message(0, 0.0))).await;
    assert_eq!((status, reply["accepted"].as_u64()), (200, Some(1)), "{reply}");
    let (status, reply) = server.post(&path, FIELD_R1, post(message(1, rounded))).await;
    assert_eq!(
        (status, reply["accepted"].as_u64()),
        (200, Some(1)),
        "the door takes pi + 1e-10: {reply}"
    );
    let fused = server.wait_fused(incident, "r1", 1).await;
    assert_eq!(fused["seq"].as_u64(), Some(1));
    let (status, reply) = server.post(&path, FIELD_R1, post(message(2, beyond))).await;
    assert_eq!(status, 400, "{reply}");
    let said = reply["message"].as_str().unwrap_or_default();
    assert!(
        said.contains("message (seq 2)") && said.contains("field `heading` = 3.14159") && said.contains("outside"),
        "{reply}"
    );
}
