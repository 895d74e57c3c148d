//! Reads a recording back with rerun's own decoder (`re_log_encoding`): which entities it holds,
//! how many rows (log calls) and instances (points, strips, scalars) each, and, for the entities
//! asked for, their values. The tests check recordings with it; the picture draws from it.

use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;
use std::path::Path;

use ::rerun::components::{Color, LineStrip3D, Position3D, Scalar, Text};
use ::rerun::log::{Chunk, LogMsg};
use ::rerun::{LineStrips3D, Points3D, Scalars, TextLog};
use anyhow::Context;
use re_log_encoding::Decoder;

/// One row of an entity: its time on the `seq` timeline (None for static rows) and its values.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Row {
    pub seq: Option<i64>,
    pub positions: Vec<[f32; 3]>,
    pub strips: Vec<Vec<[f32; 3]>>,
    pub colours: Vec<[u8; 4]>,
    pub scalars: Vec<f64>,
    pub texts: Vec<String>,
}

/// What one entity holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EntitySummary {
    pub static_rows: usize,
    pub temporal_rows: usize,
    /// Per component (e.g. `Points3D:positions`): the number of instances in each row.
    pub instances: BTreeMap<String, Vec<usize>>,
    /// Values, only for the entities [`Recording::read_with`] was asked to keep.
    pub rows: Vec<Row>,
}

impl EntitySummary {
    /// Instances of `component` over all rows.
    pub fn total(&self, component: &str) -> usize {
        self.instances.get(component).map_or(0, |v| v.iter().sum())
    }

    /// Rows sorted by `seq` (static rows first).
    pub fn sorted_rows(&self) -> Vec<&Row> {
        let mut rows: Vec<&Row> = self.rows.iter().collect();
        rows.sort_by_key(|r| r.seq);
        rows
    }
}

/// A recording's recording-store contents (blueprints are skipped).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    pub entities: BTreeMap<String, EntitySummary>,
    pub timelines: BTreeSet<String>,
    /// The application id of the recording store.
    pub application: Option<String>,
}

impl Recording {
    /// Counts only.
    pub fn read(path: &Path) -> anyhow::Result<Recording> {
        Self::read_with(path, |_| false)
    }

    /// Counts of everything, values of the entities for which `keep` says yes.
    pub fn read_with(path: &Path, keep: impl Fn(&str) -> bool) -> anyhow::Result<Recording> {
        let file = std::fs::File::open(path).with_context(|| format!("opening recording {}", path.display()))?;
        let mut out = Recording::default();
        for msg in Decoder::<LogMsg>::decode_lazy(BufReader::new(file)) {
            let msg = msg.with_context(|| format!("decoding {}", path.display()))?;
            let LogMsg::ArrowMsg(store, arrow) = msg else { continue };
            if store.is_blueprint() {
                continue;
            }
            out.application
                .get_or_insert_with(|| store.application_id().to_string());
            let chunk = Chunk::from_arrow_msg(&arrow).with_context(|| format!("a chunk of {}", path.display()))?;
            out.add(&chunk, &keep);
        }
        Ok(out)
    }

    fn add(&mut self, chunk: &Chunk, keep: &impl Fn(&str) -> bool) {
        let entity = chunk.entity_path().to_string().trim_start_matches('/').to_string();
        let summary = self.entities.entry(entity.clone()).or_default();
        if chunk.is_static() {
            summary.static_rows += chunk.num_rows();
        } else {
            summary.temporal_rows += chunk.num_rows();
        }
        self.timelines.extend(chunk.timelines().keys().map(|t| t.to_string()));
        for component in chunk.components_identifiers() {
            let lengths = chunk.iter_component_offsets(component).map(|s| s.len);
            summary
                .instances
                .entry(component.to_string())
                .or_default()
                .extend(lengths);
        }
        if !keep(&entity) {
            return;
        }
        let seqs: Vec<Option<i64>> = match chunk
            .timelines()
            .iter()
            .find(|(name, _)| name.as_str() == super::paths::SEQ)
        {
            Some((_, column)) => column.times_raw().iter().map(|&t| Some(t)).collect(),
            None => vec![None; chunk.num_rows()],
        };
        let mut rows: Vec<Row> = seqs.into_iter().map(|seq| Row { seq, ..Row::default() }).collect();
        let positions = Points3D::descriptor_positions().component;
        for (row, values) in rows.iter_mut().zip(chunk.iter_component::<Position3D>(positions)) {
            row.positions = values.iter().map(|p| p.0.0).collect();
        }
        let strips = LineStrips3D::descriptor_strips().component;
        for (row, values) in rows.iter_mut().zip(chunk.iter_component::<LineStrip3D>(strips)) {
            row.strips = values.iter().map(|s| s.0.iter().map(|v| v.0).collect()).collect();
        }
        let colours = Points3D::descriptor_colors().component;
        for (row, values) in rows.iter_mut().zip(chunk.iter_component::<Color>(colours)) {
            row.colours = values.iter().map(|c| c.to_array()).collect();
        }
        let scalars = Scalars::descriptor_scalars().component;
        for (row, values) in rows.iter_mut().zip(chunk.iter_component::<Scalar>(scalars)) {
            row.scalars = values.iter().map(|s| s.0.0).collect();
        }
        let texts = TextLog::descriptor_text().component;
        for (row, values) in rows.iter_mut().zip(chunk.iter_component::<Text>(texts)) {
            row.texts = values.iter().map(|t| t.as_str().to_string()).collect();
        }
        summary.rows.extend(rows);
    }

    pub fn entity(&self, path: &str) -> anyhow::Result<&EntitySummary> {
        self.entities
            .get(path)
            .with_context(|| format!("the recording has no entity `{path}`"))
    }
}
