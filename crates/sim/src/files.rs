//! Walk files and ground-truth files: JSON Lines, one record per line (`docs/formats.md`).
//!
//! A walk file holds exactly the NavShoe messages `{seq, t, x, y, z, heading, stairs}`; a
//! ground-truth file holds the GTP visits `{t, name, x, y, z}`. Blank lines are skipped; any other
//! line that is not one record is an error naming its line number.

use crate::walks::GtpVisit;
use footslam::NavShoeMessage;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A line of a JSON Lines file that is not a valid record.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("line {line}: {message}")]
pub struct LineError {
    /// 1-based line number.
    pub line: usize,
    pub message: String,
}

/// One JSON object per line, each line ending in a newline.
fn to_lines<T: Serialize>(records: &[T]) -> String {
    let mut out = String::new();
    for r in records {
        // Our records are plain structs of numbers and strings: serialising cannot fail.
        out.push_str(&serde_json::to_string(r).expect("record serialises"));
        out.push('\n');
    }
    out
}

fn from_lines<T: DeserializeOwned>(text: &str) -> Result<Vec<T>, LineError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let record = serde_json::from_str(line).map_err(|e| LineError {
            line: i + 1,
            message: e.to_string(),
        })?;
        out.push(record);
    }
    Ok(out)
}

/// The walk file for these messages.
pub fn walk_to_string(messages: &[NavShoeMessage]) -> String {
    to_lines(messages)
}

/// Read a walk file.
pub fn walk_from_str(text: &str) -> Result<Vec<NavShoeMessage>, LineError> {
    from_lines(text)
}

/// The ground-truth file for these visits.
pub fn truth_to_string(visits: &[GtpVisit]) -> String {
    to_lines(visits)
}

/// Read a ground-truth file.
pub fn truth_from_str(text: &str) -> Result<Vec<GtpVisit>, LineError> {
    from_lines(text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::building::office;
    use crate::sensor::SensorModel;
    use crate::walks::short_walk;
    use footslam::Stairs;

    #[test]
    fn walk_and_truth_round_trip() {
        let walk = short_walk(&office()).unwrap();
        let messages = SensorModel::mtw(3).messages(&walk);
        let text = walk_to_string(&messages);
        assert_eq!(text.lines().count(), messages.len());
        assert!(
            walk_from_str(&text).unwrap() == messages,
            "walk file round trip is exact"
        );
        let truth = truth_to_string(&walk.gtp_visits);
        assert!(
            truth_from_str(&truth).unwrap() == walk.gtp_visits,
            "truth file round trip is exact"
        );
        assert!(truth.lines().next().unwrap().contains("\"name\":\"S1\""));
    }

    #[test]
    fn exact_message_schema() {
        let m = NavShoeMessage {
            seq: 7,
            t: 7.0,
            x: 1.5,
            y: -2.0,
            z: 3.0,
            heading: 0.25,
            stairs: Stairs::Up,
        };
        assert_eq!(
            walk_to_string(&[m]),
            "{\"seq\":7,\"t\":7.0,\"x\":1.5,\"y\":-2.0,\"z\":3.0,\"heading\":0.25,\"stairs\":\"up\"}\n"
        );
    }

    #[test]
    fn errors_name_the_line() {
        let text = "{\"t\":1.0,\"name\":\"S1\",\"x\":0,\"y\":0,\"z\":0}\n\n{\"t\":2.0,\"name\":\"A1\",\"x\":0}\n";
        let err = truth_from_str(text).unwrap_err();
        assert_eq!(err.line, 3);
        assert!(err.message.contains("missing field `y`"), "{}", err.message);
        let err = walk_from_str("{\"seq\":0,\"t\":0,\"x\":0,\"y\":0,\"z\":0,\"heading\":0,\"stairs\":\"sideways\"}")
            .unwrap_err();
        assert_eq!(err.line, 1);
        assert!(err.message.contains("sideways"), "{}", err.message);
    }
}
