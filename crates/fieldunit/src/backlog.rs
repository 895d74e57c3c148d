//! Messages waiting for the server's acknowledgement, oldest first.

use navshoe_message::NavShoeMessage;
use std::collections::VecDeque;

/// A bounded queue: when full, the oldest messages go first (the newest position matters most
/// to the commander), and the count of dropped ones is kept.
pub struct Backlog {
    messages: VecDeque<NavShoeMessage>,
    capacity: usize,
    dropped: u64,
}

impl Backlog {
    /// `capacity` messages: 86,400 is a day at one message per second (about 10 MB).
    pub fn new(capacity: usize) -> Self {
        Backlog {
            messages: VecDeque::new(),
            capacity: capacity.max(1),
            dropped: 0,
        }
    }

    pub fn push(&mut self, message: NavShoeMessage) {
        if self.messages.len() == self.capacity {
            self.messages.pop_front();
            self.dropped += 1;
        }
        self.messages.push_back(message);
    }

    /// The JSON body for everything waiting: one object for one message, else one array.
    pub fn body(&self) -> String {
        let result = if self.messages.len() == 1 {
            serde_json::to_string(&self.messages[0])
        } else {
            serde_json::to_string(&self.messages)
        };
        result.expect("messages serialise")
    }

    /// Forgets the messages the server holds: every `seq <= last_seq`.
    pub fn acknowledge(&mut self, last_seq: u64) -> usize {
        let before = self.messages.len();
        self.messages.retain(|m| m.seq > last_seq);
        before - self.messages.len()
    }

    /// Forgets the first `n` messages (when the server's answer names no `last_seq`).
    pub fn acknowledge_first(&mut self, n: usize) {
        self.messages.drain(..n.min(self.messages.len()));
    }

    pub fn len(&self) -> usize {
        self.messages.len()
    }

    pub fn is_empty(&self) -> bool {
        self.messages.is_empty()
    }

    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(seq: u64) -> NavShoeMessage {
        NavShoeMessage {
            seq,
            t: seq as f64,
            x: 0.0,
            y: 0.0,
            z: 0.0,
            heading: 0.0,
            stairs: navshoe_message::Stairs::None,
        }
    }

    #[test]
    fn one_message_is_an_object_several_are_an_array() {
        let mut b = Backlog::new(10);
        b.push(message(0));
        assert!(b.body().starts_with("{\"seq\":0"));
        b.push(message(1));
        let v: serde_json::Value = serde_json::from_str(&b.body()).unwrap();
        assert_eq!(v.as_array().unwrap().len(), 2);
        assert_eq!(b.acknowledge(0), 1);
        assert_eq!(b.len(), 1);
    }

    #[test]
    fn a_full_backlog_drops_the_oldest() {
        let mut b = Backlog::new(3);
        for seq in 0..5 {
            b.push(message(seq));
        }
        assert_eq!(b.dropped(), 2);
        let v: serde_json::Value = serde_json::from_str(&b.body()).unwrap();
        assert_eq!(v[0]["seq"], 2);
    }
}
