//! metadata.json: what the loaders read first (version, bounds, scale, offset, attributes).

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Hierarchy {
    pub first_chunk_size: u64,
    pub step_size: u32,
    pub depth: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Attribute {
    pub name: String,
    pub description: String,
    pub size: u32,
    pub num_elements: u32,
    pub element_size: u32,
    #[serde(rename = "type")]
    pub kind: String,
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub scale: Vec<f64>,
    pub offset: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metadata {
    pub version: String,
    pub name: String,
    pub description: String,
    pub points: u64,
    pub projection: String,
    pub hierarchy: Hierarchy,
    pub offset: [f64; 3],
    pub scale: [f64; 3],
    pub spacing: f64,
    #[serde(rename = "boundingBox")]
    pub bounding_box: BoundingBox,
    pub encoding: String,
    pub attributes: Vec<Attribute>,
}

impl Metadata {
    /// Bytes per point: the sum of the attribute sizes.
    pub fn bytes_per_point(&self) -> usize {
        self.attributes.iter().map(|a| a.size as usize).sum()
    }
}

/// The position attribute: int32 x3, min/max the tight bounds in metres.
pub fn position(min: [f64; 3], max: [f64; 3]) -> Attribute {
    Attribute {
        name: "position".into(),
        description: String::new(),
        size: 12,
        num_elements: 3,
        element_size: 4,
        kind: "int32".into(),
        min: min.to_vec(),
        max: max.to_vec(),
        scale: vec![1.0; 3],
        offset: vec![0.0; 3],
    }
}

/// The colour attribute: uint16 x3 (the viewers divide values above 255 by 256).
pub fn rgb(min: [u16; 3], max: [u16; 3]) -> Attribute {
    Attribute {
        name: "rgb".into(),
        description: String::new(),
        size: 6,
        num_elements: 3,
        element_size: 2,
        kind: "uint16".into(),
        min: min.iter().map(|&v| f64::from(v)).collect(),
        max: max.iter().map(|&v| f64::from(v)).collect(),
        scale: vec![1.0; 3],
        offset: vec![0.0; 3],
    }
}
