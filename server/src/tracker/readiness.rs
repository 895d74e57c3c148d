//! How far the rebuild of the trackers from the stored messages has come (`GET /readyz`).
//!
//! At start every responder's stored messages are queued to its tracker, oldest first; new posts
//! wait until that is done, so they queue behind them. The server is ready only once every
//! replayed message is back in its tracker (fused, or refused by the filter as it was live):
//! before that the positions it serves are from before the restart's catch-up.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::watch;

use crate::error::{ApiError, ApiResult};

/// Where the replay is.
#[derive(Clone, Debug, PartialEq)]
pub enum Stage {
    /// Stored messages are being read and queued.
    Queueing,
    /// Every stored message is queued; the trackers are fusing them.
    Queued,
    /// The replay could not read the store: the server serves, but is never ready.
    Failed(String),
}

pub struct Replay {
    stage: watch::Sender<Stage>,
    /// Messages to hand back, known once each responder's are read.
    total: AtomicUsize,
    /// Messages the trackers have taken back so far.
    done: Arc<AtomicUsize>,
    started: Mutex<std::time::Instant>,
}

/// How long a post waits for the replay to be queued before it is answered 503.
const POST_WAIT: Duration = Duration::from_secs(30);

impl Default for Replay {
    fn default() -> Self {
        Replay {
            stage: watch::Sender::new(Stage::Queueing),
            total: AtomicUsize::new(0),
            done: Arc::default(),
            started: Mutex::new(std::time::Instant::now()),
        }
    }
}

/// What `/readyz` tells.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    pub stage: Stage,
    pub done: usize,
    pub total: usize,
    pub seconds: f64,
}

impl Progress {
    pub fn ready(&self) -> bool {
        self.stage == Stage::Queued && self.done >= self.total
    }
}

impl Replay {
    /// The counter a tracker thread adds each replayed message to.
    pub fn counter(&self) -> Arc<AtomicUsize> {
        self.done.clone()
    }

    pub fn add_total(&self, messages: usize) {
        self.total.fetch_add(messages, Ordering::AcqRel);
    }

    pub fn set(&self, stage: Stage) {
        self.stage.send_replace(stage);
    }

    pub fn progress(&self) -> Progress {
        Progress {
            stage: self.stage.borrow().clone(),
            done: self.done.load(Ordering::Acquire),
            total: self.total.load(Ordering::Acquire),
            seconds: self.started.lock().expect("replay clock").elapsed().as_secs_f64(),
        }
    }

    /// Waits until every stored message is queued (new messages must come after them).
    pub async fn queued(&self) -> ApiResult<()> {
        let mut stage = self.stage.subscribe();
        let waited = tokio::time::timeout(POST_WAIT, stage.wait_for(|s| *s != Stage::Queueing)).await;
        match waited.as_ref().map(|r| r.as_ref().map(|s| (**s).clone())) {
            Ok(Ok(Stage::Queued)) => Ok(()),
            Ok(Ok(Stage::Failed(e))) => Err(ApiError::unavailable(format!(
                "the stored messages could not be replayed ({e}): messages are not taken"
            ))),
            _ => Err(ApiError::unavailable(
                "the stored messages are still being queued to the trackers: retry later".into(),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ready_only_once_queued_and_every_message_is_back() {
        let replay = Replay::default();
        replay.add_total(3);
        assert!(!replay.progress().ready());
        replay.set(Stage::Queued);
        assert!(!replay.progress().ready());
        replay.counter().fetch_add(3, Ordering::AcqRel);
        assert!(replay.progress().ready());
        replay.set(Stage::Failed("disk".into()));
        assert!(!replay.progress().ready());
    }
}
