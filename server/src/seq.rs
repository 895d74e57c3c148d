//! A message's `seq` in SQLite: every u64 from 0 to 2^64 - 1, in order.
//!
//! SQLite integers are signed 64-bit. Storing `seq as i64` would turn 2^64 - 1 into -1 and sort
//! it before 0, so `MAX(seq)` and `ORDER BY seq` (the replay order) would be wrong. Flipping the
//! top bit maps 0..=u64::MAX onto i64::MIN..=i64::MAX monotonically: SQL order is seq order.

/// The stored form of `seq`.
pub fn to_sql(seq: u64) -> i64 {
    (seq ^ (1 << 63)) as i64
}

/// `seq` back from its stored form.
pub fn from_sql(stored: i64) -> u64 {
    (stored as u64) ^ (1 << 63)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stored_form_keeps_every_seq_and_its_order() {
        let seqs = [0, 1, 4, 1 << 62, (1 << 63) - 1, 1 << 63, u64::MAX - 1, u64::MAX];
        for pair in seqs.windows(2) {
            assert!(to_sql(pair[0]) < to_sql(pair[1]), "{pair:?}");
        }
        for s in seqs {
            assert_eq!(from_sql(to_sql(s)), s);
        }
        assert_eq!(to_sql(0), i64::MIN);
        assert_eq!(to_sql(u64::MAX), i64::MAX);
    }
}
