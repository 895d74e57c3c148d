//! The tracker thread's side of streaming a responder's filter to a Rerun viewer
//! ([`super::live`] starts and stops it): the connection, and the recorder while it is on.

use ::rerun::{RecordingStream, RecordingStreamBuilder};
use footslam::{Estimate, FootSlam, InputError, NavShoeMessage, StartPose};

use super::filter::{FilterRecorder, RecorderOptions};

/// What the tracker thread is handed to start streaming.
pub struct Start {
    pub stream: RecordingStream,
    pub start: StartPose,
}

/// The tracker thread's side: the recorder while a stream is on.
#[derive(Default)]
pub struct Live {
    recorder: Option<FilterRecorder>,
    responder: String,
}

impl Live {
    pub fn new(responder: &str) -> Live {
        Live {
            recorder: None,
            responder: responder.to_string(),
        }
    }

    /// Starts (Some) or stops (None) streaming this tracker's filter.
    pub fn set(&mut self, start: Option<Start>, slam: &FootSlam) {
        if let Some(old) = self.recorder.take() {
            let _ = old.stream().flush_blocking();
        }
        self.recorder = start.map(|s| {
            // Every message: a responder sends one a second, the viewer wants to see each.
            FilterRecorder::new(s.stream, &s.start, slam.config(), RecorderOptions::default())
        });
    }

    pub fn is_on(&self) -> bool {
        self.recorder.is_some()
    }

    /// After each update: what the filter did with `m`.
    pub fn record(&mut self, slam: &FootSlam, m: &NavShoeMessage, result: &Result<Estimate, InputError>) {
        let Some(recorder) = &mut self.recorder else { return };
        if let Err(e) = recorder.message(slam, m, result) {
            tracing::warn!(responder = %self.responder, "Rerun stream ended: {e}");
            self.recorder = None;
        }
    }
}

/// A stream to the configured viewer, named after the responder.
pub fn connect(address: &str, incident: i64, responder: &str) -> anyhow::Result<RecordingStream> {
    RecordingStreamBuilder::new(super::APP_ID)
        .recording_name(format!("incident {incident}, responder {responder}"))
        .connect_grpc_opts(address)
        .map_err(|e| anyhow::anyhow!("Rerun viewer address `{address}`: {e}"))
}
