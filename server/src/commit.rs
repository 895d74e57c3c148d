//! Group commit of ingested messages: one transaction, and so one sync of the disk, for all the
//! posts that arrive while the previous commit is being synced.
//!
//! With synchronous = FULL (and PostgreSQL's synchronous commit) each commit waits for the disk;
//! SQLite takes one writer at a time.
//! Committed one by one, a hundred posts a second queue behind each other's syncs, and on a
//! busy disk (a sync of 20-100 ms) the queue never empties. Here the posts waiting are taken
//! together: the acknowledgement of each still follows the commit that holds its messages.

use tokio::sync::{mpsc, oneshot};

use crate::admit::Admission;
use crate::error::{ApiError, ApiResult};
use crate::store::Store;
use crate::store::messages::{GreatestStored, Post};

struct Request {
    post: Post,
    /// When the handler asked: from then to the end of its group's commit is
    /// `lantern_commit_wait_seconds` (the group's own transaction, `lantern_commit_seconds`).
    asked: std::time::Instant,
    reply: oneshot::Sender<Result<Admission, String>>,
}

/// The handle the ingest handlers send their messages through.
pub struct Committer {
    requests: mpsc::Sender<Request>,
}

/// Most posts in one transaction (a bound on the time one commit holds the write lock).
const GROUP: usize = 256;

impl Committer {
    /// Starts the committing task (from within the runtime).
    pub fn start(store: Store) -> Committer {
        let (requests, rx) = mpsc::channel(4 * GROUP);
        tokio::spawn(run(store, rx));
        Committer { requests }
    }

    /// Admits and stores the messages of a post; returns once they are committed.
    pub async fn store(&self, post: Post) -> ApiResult<Admission> {
        let (reply, answer) = oneshot::channel();
        let request = Request {
            post,
            asked: std::time::Instant::now(),
            reply,
        };
        let stopped = || ApiError::unavailable("the message store has stopped".into());
        self.requests.send(request).await.map_err(|_| stopped())?;
        answer
            .await
            .map_err(|_| stopped())?
            .map_err(|e| ApiError::internal(format!("storing the messages: {e}")))
    }
}

async fn run(store: Store, mut rx: mpsc::Receiver<Request>) {
    let mut group = Vec::with_capacity(GROUP);
    let mut known = GreatestStored::default();
    while rx.recv_many(&mut group, GROUP).await > 0 {
        metrics::histogram!("lantern_commit_group_posts").record(group.len() as f64);
        let posts: Vec<&Post> = group.iter().map(|r| &r.post).collect();
        let began = std::time::Instant::now();
        let committed = store.commit_posts_knowing(&posts, &mut known).await;
        metrics::histogram!("lantern_commit_seconds").record(began.elapsed().as_secs_f64());
        match committed {
            Ok(results) => {
                let waited = metrics::histogram!("lantern_commit_wait_seconds");
                for (request, stored) in group.drain(..).zip(results) {
                    waited.record(request.asked.elapsed().as_secs_f64());
                    let _ = request.reply.send(Ok(stored));
                }
            }
            // Nothing of the group is stored: every poster gets the error (and retries).
            Err(e) => {
                tracing::error!(posts = group.len(), "committing messages: {e}");
                for request in group.drain(..) {
                    let _ = request.reply.send(Err(e.to_string()));
                }
            }
        }
    }
}
