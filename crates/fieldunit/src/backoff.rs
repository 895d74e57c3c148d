//! Exponential back-off between attempts, reset by a success.

use std::time::{Duration, Instant};

pub struct Backoff {
    first: Duration,
    max: Duration,
    current: Duration,
    next_attempt: Option<Instant>,
}

impl Backoff {
    /// Waits `first`, then twice as long after each further failure, never more than `max`.
    pub fn new(first: Duration, max: Duration) -> Self {
        Backoff {
            first,
            max,
            current: first,
            next_attempt: None,
        }
    }

    /// May we try now?
    pub fn ready(&self, now: Instant) -> bool {
        self.next_attempt.is_none_or(|t| now >= t)
    }

    /// When the next attempt may be made (now, if no failure is pending).
    pub fn next_attempt(&self) -> Option<Instant> {
        self.next_attempt
    }

    pub fn failed(&mut self, now: Instant) {
        self.next_attempt = Some(now + self.current);
        self.current = (self.current * 2).min(self.max);
    }

    pub fn succeeded(&mut self) {
        self.current = self.first;
        self.next_attempt = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_up_to_the_cap_and_resets() {
        let t0 = Instant::now();
        let mut b = Backoff::new(Duration::from_secs(1), Duration::from_secs(5));
        assert!(b.ready(t0));
        let waits: Vec<u64> = (0..5)
            .map(|_| {
                b.failed(t0);
                (b.next_attempt().unwrap() - t0).as_secs()
            })
            .collect();
        assert_eq!(waits, [1, 2, 4, 5, 5]);
        assert!(!b.ready(t0 + Duration::from_secs(4)));
        b.succeeded();
        assert!(b.ready(t0));
        b.failed(t0);
        assert_eq!(b.next_attempt().unwrap() - t0, Duration::from_secs(1));
    }
}
