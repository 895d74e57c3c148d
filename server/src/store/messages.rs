//! The `messages` table: every acknowledged NavShoe message, keyed by (incident, responder, seq),
//! with why it was not fused (`skipped`, NULL for the fused ones). Written only by the group
//! commit; read back in seq order for the trackers and the exports.

use std::collections::{BTreeMap, HashMap};

use footslam::{NavShoeMessage, Stairs};

use super::{Store, from_row, row_struct, with_db};
use crate::admit::{self, Admission, Rules, Skip};
use crate::seq;

/// A message as stored: what the unit sent and when the server acknowledged it.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredMessage {
    pub message: NavShoeMessage,
    pub received_at: i64,
}

/// One post on its way to the store.
pub struct Post {
    pub incident: i64,
    pub responder: String,
    pub messages: Vec<NavShoeMessage>,
    /// The responder's last accepted message before this post, as ingest knows it.
    pub last: Option<NavShoeMessage>,
    pub rules: Rules,
    pub received_at: i64,
}

/// The greatest stored seq of each responder the group commit has seen (`None`: none stored),
/// kept between its groups. Only this server writes the messages of a database of its own, so
/// no seq above it is stored. On a shared database it stays empty.
#[derive(Default)]
pub struct GreatestStored(HashMap<(i64, String), Option<u64>>);

row_struct! {
    /// A row of `messages` (the columns every read selects).
    struct Row {
        seq: i64,
        t: f64,
        x: f64,
        y: f64,
        z: f64,
        heading: f64,
        stairs: String,
        received_at: i64,
    }
}

impl Row {
    fn message(&self) -> NavShoeMessage {
        NavShoeMessage {
            seq: seq::from_sql(self.seq),
            t: self.t,
            x: self.x,
            y: self.y,
            z: self.z,
            heading: self.heading,
            stairs: stairs_from_str(&self.stairs),
        }
    }

    fn stored(&self) -> StoredMessage {
        StoredMessage {
            message: self.message(),
            received_at: self.received_at,
        }
    }
}

/// A row of `messages` with its responder (reads over a whole incident).
struct ResponderRow {
    responder: String,
    row: Row,
}

from_row!(ResponderRow, |row| Ok(Self {
    responder: row.try_get("responder")?,
    row: sqlx::FromRow::from_row(row)?,
}));

macro_rules! columns {
    () => {
        "seq, t, x, y, z, heading, stairs, received_at"
    };
}

/// The stored form of the stairs flag.
pub fn stairs_str(s: Stairs) -> &'static str {
    match s {
        Stairs::Up => "up",
        Stairs::Down => "down",
        Stairs::None => "none",
    }
}

pub fn stairs_from_str(s: &str) -> Stairs {
    match s {
        "up" => Stairs::Up,
        "down" => Stairs::Down,
        _ => Stairs::None,
    }
}

/// The key of a responder's advisory lock on PostgreSQL (FNV-1a of the ids): posts for one
/// responder through different servers are admitted one after the other.
fn lock_key(incident: i64, responder: &str) -> i64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in incident.to_le_bytes().iter().chain(responder.as_bytes()) {
        hash = (hash ^ u64::from(*byte)).wrapping_mul(0x0100_0000_01b3);
    }
    hash as i64
}

/// The stored messages of one responder with any of the given seqs (a post's), read in the
/// transaction that admits the post; one form per backend, because the planners differ.
trait StoredSeqs {
    fn stored_seqs<'a>(
        &'a mut self,
        incident: i64,
        responder: &'a str,
        seqs: &'a [i64],
    ) -> impl Future<Output = sqlx::Result<Vec<Row>>> + Send + 'a;
}

impl StoredSeqs for sqlx::SqliteConnection {
    /// `seq IN (...)`, a thousand at a time (SQLite allows 32766 bound values per statement):
    /// one primary-key look-up per value.
    async fn stored_seqs(&mut self, incident: i64, responder: &str, seqs: &[i64]) -> sqlx::Result<Vec<Row>> {
        let mut rows = Vec::new();
        for chunk in seqs.chunks(1000) {
            let mut query = sqlx::QueryBuilder::new(concat!("SELECT ", columns!(), " FROM messages WHERE incident = "));
            query.push_bind(incident).push(" AND responder = ").push_bind(responder);
            query.push(" AND seq IN (");
            let mut list = query.separated(", ");
            for seq in chunk {
                list.push_bind(*seq);
            }
            list.push_unseparated(")");
            rows.extend(query.build_query_as::<Row>().fetch_all(&mut *self).await?);
        }
        Ok(rows)
    }
}

impl StoredSeqs for sqlx::PgConnection {
    /// The seqs as one array, bounded by their least and greatest: an index range on the primary
    /// key. With the list alone PostgreSQL plans a scan of the whole table, each row looked up in
    /// a hash of the list (cheaper, in its cost model, than a thousand descents of the index):
    /// 0.9 s a post of 1,000 in the ingest bench, growing with the table; the range makes it a
    /// fraction of a millisecond.
    async fn stored_seqs(&mut self, incident: i64, responder: &str, seqs: &[i64]) -> sqlx::Result<Vec<Row>> {
        let (Some(&least), Some(&greatest)) = (seqs.iter().min(), seqs.iter().max()) else {
            return Ok(Vec::new());
        };
        let sql = concat!(
            "SELECT ",
            columns!(),
            " FROM messages WHERE incident = $1 AND responder = $2 AND seq BETWEEN $3 AND $4 AND seq = ANY($5)"
        );
        sqlx::query_as(sql)
            .bind(incident)
            .bind(responder)
            .bind(least)
            .bind(greatest)
            .bind(seqs)
            .fetch_all(&mut *self)
            .await
    }
}

impl Store {
    /// The last accepted (not skipped) message of a responder.
    pub async fn last_accepted(&self, incident: i64, responder: &str) -> sqlx::Result<Option<NavShoeMessage>> {
        let sql = concat!(
            "SELECT ",
            columns!(),
            " FROM messages WHERE incident = $1 AND responder = $2 AND skipped IS NULL
             ORDER BY seq DESC LIMIT 1"
        );
        let row: Option<Row> = with_db!(self, pool => {
            sqlx::query_as(sql).bind(incident).bind(responder).fetch_optional(pool).await?
        });
        Ok(row.map(|r| r.message()))
    }

    /// Admits each post's messages against what is stored and stores them, all in one
    /// transaction: one sync of the disk for the whole group. Nothing is stored on an error.
    pub async fn commit_posts(&self, posts: &[&Post]) -> sqlx::Result<Vec<Admission>> {
        self.commit_posts_knowing(posts, &mut GreatestStored::default()).await
    }

    /// As [`Store::commit_posts`], with what the committer knows of the stored seqs from its
    /// earlier groups (`known`, brought up to date once this group is committed). A database of
    /// this server's own: a post's seqs above the responder's greatest stored one are looked up
    /// in no statement, and the whole group's rows go in one insert. So a group of posts, each a
    /// message after the last, costs two statements and one sync instead of two statements per
    /// post: each statement is a round trip to the database's thread, which on a busy host waits
    /// for the CPU. On a shared database each post is read under its lock, as other servers write.
    pub async fn commit_posts_knowing(
        &self,
        posts: &[&Post],
        known: &mut GreatestStored,
    ) -> sqlx::Result<Vec<Admission>> {
        let shared = self.is_shared();
        // SQLite: IMMEDIATE, because admission reads before it writes and a read lock cannot
        // wait to become a write lock (SQLite answers "database is locked" at once).
        let begin = if shared { "BEGIN" } else { "BEGIN IMMEDIATE" };
        let mut learned: HashMap<(i64, String), Option<u64>> = HashMap::new();
        let results = with_db!(self, pool => {
            let mut tx = pool.begin_with(begin).await?;
            let mut results = Vec::with_capacity(posts.len());
            for post in posts {
                let mut last = post.last.clone();
                let key = (post.incident, post.responder.clone());
                let mut greatest = None;
                if shared {
                    // Another server may have stored this responder's messages since.
                    sqlx::query("SELECT pg_advisory_xact_lock($1)")
                        .bind(lock_key(post.incident, &post.responder))
                        .execute(&mut *tx)
                        .await?;
                    let sql = concat!("SELECT ", columns!(), " FROM messages WHERE incident = $1 AND responder = $2 AND skipped IS NULL
                         ORDER BY seq DESC LIMIT 1");
                    let row: Option<Row> = sqlx::query_as(sql)
                        .bind(post.incident)
                        .bind(&post.responder)
                        .fetch_optional(&mut *tx)
                        .await?;
                    last = row.map(|r| r.message());
                } else {
                    greatest = match learned.get(&key).or_else(|| known.0.get(&key)) {
                        Some(&g) => Some(g),
                        None => {
                            let row: (Option<i64>,) = sqlx::query_as(
                                "SELECT MAX(seq) FROM messages WHERE incident = $1 AND responder = $2",
                            )
                            .bind(post.incident)
                            .bind(&post.responder)
                            .fetch_one(&mut *tx)
                            .await?;
                            Some(row.0.map(seq::from_sql))
                        }
                    };
                }
                // The stored messages with this post's seqs: duplicates, or a counter that
                // started again. Above the greatest stored seq there are none.
                let seqs: Vec<i64> = post
                    .messages
                    .iter()
                    .filter(|m| greatest.is_none_or(|g: Option<u64>| g.is_some_and(|g| m.seq <= g)))
                    .map(|m| seq::to_sql(m.seq))
                    .collect();
                let mut stored = HashMap::new();
                if !seqs.is_empty() {
                    for row in StoredSeqs::stored_seqs(&mut *tx, post.incident, &post.responder, &seqs).await? {
                        let m = row.message();
                        stored.insert(m.seq, m);
                    }
                }
                let admission = admit::admit(last.as_ref(), post.messages.clone(), &stored, post.rules);
                if let Some(greatest) = greatest {
                    // A post of seq jumps only stores nothing.
                    let newest = (!admission.only_seq_jumps())
                        .then(|| admission.store.iter().map(|(m, _)| m.seq).max())
                        .flatten();
                    learned.insert(key, greatest.max(newest));
                }
                results.push(admission);
            }
            // Every post's rows, 11 values a row, a thousand rows a statement.
            let rows: Vec<(&Post, &NavShoeMessage, Option<Skip>)> = posts
                .iter()
                .zip(&results)
                .filter(|(_, a)| !a.only_seq_jumps())
                .flat_map(|(post, a)| a.store.iter().map(move |(m, skipped)| (*post, m, *skipped)))
                .collect();
            for chunk in rows.chunks(1000) {
                let mut query = sqlx::QueryBuilder::new(
                    "INSERT INTO messages (incident, responder, seq, t, x, y, z, heading, stairs, received_at, skipped) ",
                );
                query.push_values(chunk, |mut b, (post, m, skipped)| {
                    b.push_bind(post.incident)
                        .push_bind(&post.responder)
                        .push_bind(seq::to_sql(m.seq))
                        .push_bind(m.t)
                        .push_bind(m.x)
                        .push_bind(m.y)
                        .push_bind(m.z)
                        .push_bind(m.heading)
                        .push_bind(stairs_str(m.stairs))
                        .push_bind(post.received_at)
                        .push_bind(skipped.map(Skip::code));
                });
                query.build().execute(&mut *tx).await?;
            }
            tx.commit().await?;
            results
        });
        known.0.extend(learned);
        Ok(results)
    }

    /// The messages a tracker fuses after seq `after` (all with `None`): those handed to a filter
    /// (`skipped` NULL), in seq order, which is the order they were fused in (each accepted seq
    /// is after the last). At most `limit`.
    pub async fn fusable_after(
        &self,
        incident: i64,
        responder: &str,
        after: Option<u64>,
        limit: i64,
    ) -> sqlx::Result<Vec<StoredMessage>> {
        let from = match after {
            None => 0,
            Some(u64::MAX) => return Ok(Vec::new()),
            Some(seq) => seq + 1,
        };
        let sql = concat!(
            "SELECT ",
            columns!(),
            " FROM messages WHERE incident = $1 AND responder = $2 AND skipped IS NULL AND seq >= $3
             ORDER BY seq LIMIT $4"
        );
        let rows: Vec<Row> = with_db!(self, pool => {
            sqlx::query_as(sql)
                .bind(incident)
                .bind(responder)
                .bind(seq::to_sql(from))
                .bind(limit)
                .fetch_all(pool)
                .await?
        });
        Ok(rows.iter().map(Row::stored).collect())
    }

    /// Every stored message of an incident, fused or not, by responder then seq.
    pub async fn incident_messages(&self, incident: i64) -> sqlx::Result<BTreeMap<String, Vec<StoredMessage>>> {
        let sql = concat!(
            "SELECT responder, ",
            columns!(),
            " FROM messages WHERE incident = $1 ORDER BY responder, seq"
        );
        let rows: Vec<ResponderRow> = with_db!(self, pool => sqlx::query_as(sql).bind(incident).fetch_all(pool).await?);
        let mut out: BTreeMap<String, Vec<StoredMessage>> = BTreeMap::new();
        for r in rows {
            out.entry(r.responder.clone()).or_default().push(r.row.stored());
        }
        Ok(out)
    }
}
