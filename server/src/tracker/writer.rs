//! The estimate writer: every tracker's estimates, stored in batches by one task.

use std::sync::Mutex;
use std::time::Duration;

use tokio::sync::mpsc;

use crate::error::{ApiError, ApiResult};
use crate::store::Store;
use crate::store::estimates::EstimateRow;

/// The trackers' way to the writer. Taken away at shutdown, so the writer ends once the
/// trackers are gone.
pub struct EstimateWriter {
    sender: Mutex<Option<mpsc::Sender<EstimateRow>>>,
}

impl EstimateWriter {
    pub fn new(sender: mpsc::Sender<EstimateRow>) -> EstimateWriter {
        EstimateWriter {
            sender: Mutex::new(Some(sender)),
        }
    }

    /// A sender for a new tracker; 503 once the server is shutting down.
    pub fn sender(&self) -> ApiResult<mpsc::Sender<EstimateRow>> {
        let sender = self.sender.lock().expect("writer lock");
        sender
            .clone()
            .ok_or_else(|| ApiError::unavailable("the server is shutting down".into()))
    }

    /// Drops this handle's sender (the trackers hold the others).
    pub fn close(&self) {
        self.sender.lock().expect("writer lock").take();
    }
}

/// How long the estimate writer gathers rows before one commit. Estimates are derived data
/// (a restart rebuilds them); one commit per `FLUSH` instead of one per fused message leaves
/// the database's write lock, and the disk's syncs, to the acknowledged messages.
const FLUSH: Duration = Duration::from_millis(250);

/// Stores estimates in batches (one transaction per batch) until every sender is gone.
pub async fn write_estimates(store: Store, mut rows: mpsc::Receiver<EstimateRow>) {
    let mut batch = Vec::with_capacity(4096);
    while rows.recv_many(&mut batch, 4096).await > 0 {
        let gathering = tokio::time::sleep(FLUSH);
        tokio::pin!(gathering);
        // Gather until the interval is over, the batch is full or every sender is gone.
        while batch.len() < 4096 {
            let room = 4096 - batch.len();
            tokio::select! {
                _ = &mut gathering => break,
                n = rows.recv_many(&mut batch, room) => if n == 0 { break },
            }
        }
        if let Err(e) = store.insert_estimates(&batch).await {
            tracing::error!("storing {} estimates: {e}", batch.len());
        }
        batch.clear();
    }
}
