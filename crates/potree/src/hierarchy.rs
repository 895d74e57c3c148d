//! hierarchy.bin: 22-byte node records (u8 type, u8 child mask, u32 points, u64 byte offset,
//! u64 byte size) in chunks of `STEP` levels, breadth-first. A node at a chunk's last level
//! that has descendants is a proxy (type 2) whose offset and size locate its own chunk, which
//! begins with the node again as a normal record.

use std::collections::VecDeque;

use rustc_hash::FxHashMap;

use crate::geometry::NodeKey;
use crate::octree::NodeRecord;

/// Levels per hierarchy chunk (Potree's stepSize).
pub const STEP: u32 = 4;
/// Bytes per record.
pub const RECORD: usize = 22;

pub const NORMAL: u8 = 0;
pub const LEAF: u8 = 1;
pub const PROXY: u8 = 2;

/// The nodes of one chunk in file order, each with its record type.
fn chunk_of(root: NodeKey, records: &FxHashMap<NodeKey, NodeRecord>) -> Vec<(NodeKey, u8)> {
    let mut nodes = Vec::new();
    let mut queue = VecDeque::from([root]);
    while let Some(key) = queue.pop_front() {
        let mask = records[&key].child_mask;
        let depth = key.level - root.level;
        let kind = match (mask, depth) {
            (0, _) => LEAF,
            (_, d) if d == STEP && key != root => PROXY,
            _ => NORMAL,
        };
        nodes.push((key, kind));
        if kind == NORMAL {
            queue.extend((0..8).filter(|i| mask & (1 << i) != 0).map(|i| key.child(i)));
        }
    }
    nodes
}

/// Serialises every chunk, the root chunk first; returns the bytes and the root chunk's size.
pub fn encode(records: &FxHashMap<NodeKey, NodeRecord>) -> (Vec<u8>, u64) {
    // Lay the chunks out first: a proxy's record needs its chunk's offset and size.
    let mut chunks = Vec::new();
    let mut roots = VecDeque::from([NodeKey::ROOT]);
    while let Some(root) = roots.pop_front() {
        let nodes = chunk_of(root, records);
        roots.extend(nodes.iter().filter(|(_, kind)| *kind == PROXY).map(|(key, _)| *key));
        chunks.push((root, nodes));
    }
    let mut location = FxHashMap::default();
    let mut offset = 0u64;
    for (root, nodes) in &chunks {
        let size = (nodes.len() * RECORD) as u64;
        location.insert(*root, (offset, size));
        offset += size;
    }
    let mut bytes = Vec::with_capacity(offset as usize);
    for (_, nodes) in &chunks {
        for (key, kind) in nodes {
            let record = &records[key];
            let (byte_offset, byte_size) = if *kind == PROXY {
                location[key]
            } else {
                (record.byte_offset, record.byte_size)
            };
            bytes.push(*kind);
            bytes.push(record.child_mask);
            bytes.extend_from_slice(&record.num_points.to_le_bytes());
            bytes.extend_from_slice(&byte_offset.to_le_bytes());
            bytes.extend_from_slice(&byte_size.to_le_bytes());
        }
    }
    (bytes, location[&NodeKey::ROOT].1)
}

/// One parsed record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    pub kind: u8,
    pub record: NodeRecord,
}

/// Parses a chunk the way the loaders do: record i belongs to the i-th node met when expanding
/// child masks breadth-first from the chunk's root. Errors name the byte offset.
pub fn decode_chunk(bytes: &[u8], root: NodeKey) -> Result<Vec<(NodeKey, Entry)>, String> {
    if !bytes.len().is_multiple_of(RECORD) {
        return Err(format!(
            "chunk of {} bytes is not a whole number of records",
            bytes.len()
        ));
    }
    let count = bytes.len() / RECORD;
    let mut keys = vec![root];
    let mut out = Vec::with_capacity(count);
    for i in 0..count {
        let r = &bytes[i * RECORD..(i + 1) * RECORD];
        let key = *keys
            .get(i)
            .ok_or_else(|| format!("record at byte {} has no parent", i * RECORD))?;
        let u64_at = |at: usize| u64::from_le_bytes(r[at..at + 8].try_into().expect("8 bytes"));
        let entry = Entry {
            kind: r[0],
            record: NodeRecord {
                child_mask: r[1],
                num_points: u32::from_le_bytes(r[2..6].try_into().expect("4 bytes")),
                byte_offset: u64_at(6),
                byte_size: u64_at(14),
            },
        };
        if entry.kind > PROXY {
            return Err(format!(
                "record at byte {}: unknown node type {}",
                i * RECORD,
                entry.kind
            ));
        }
        // A proxy's children are listed in its own chunk, not here.
        if entry.kind != PROXY {
            keys.extend(
                (0..8)
                    .filter(|b| entry.record.child_mask & (1 << b) != 0)
                    .map(|b| key.child(b)),
            );
        }
        out.push((key, entry));
    }
    if keys.len() != count {
        return Err(format!(
            "child masks name {} nodes but the chunk holds {count} records",
            keys.len()
        ));
    }
    Ok(out)
}
