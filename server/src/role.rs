//! What a token may do: the roles of the configuration's and the database's tokens.

use serde::{Deserialize, Serialize};

/// What a token may do; each role includes the ones before it, except that `field` units
/// only post messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    #[serde(alias = "field-unit")]
    Field,
    Commander,
    Operator,
    Admin,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Field => "field",
            Role::Commander => "commander",
            Role::Operator => "operator",
            Role::Admin => "admin",
        }
    }

    /// `field` (or `field-unit`), `commander`, `operator` or `admin`.
    pub fn parse(s: &str) -> Option<Role> {
        match s {
            "field" | "field-unit" => Some(Role::Field),
            "commander" => Some(Role::Commander),
            "operator" => Some(Role::Operator),
            "admin" => Some(Role::Admin),
            _ => None,
        }
    }
}
