//! What a request names and must exist: an incident, a responder, a building. Each lookup is a
//! store read that turns "no row" into the 404 naming what is missing.

use crate::error::{ApiError, ApiResult};
use crate::store::Store;
use crate::store::buildings::BuildingRow;
use crate::store::incidents::{IncidentRow, ResponderMeta};

pub async fn incident_exists(store: &Store, incident: i64) -> ApiResult<()> {
    if store.incident_exists(incident).await? {
        Ok(())
    } else {
        Err(no_incident(incident))
    }
}

pub async fn incident(store: &Store, incident: i64) -> ApiResult<IncidentRow> {
    store.incident(incident).await?.ok_or_else(|| no_incident(incident))
}

pub async fn responder(store: &Store, incident: i64, id: &str) -> ApiResult<ResponderMeta> {
    store
        .responder(incident, id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("responder `{id}` is not in incident {incident}")))
}

pub async fn building(store: &Store, id: &str) -> ApiResult<BuildingRow> {
    store
        .building(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("building `{id}` does not exist")))
}

fn no_incident(incident: i64) -> ApiError {
    ApiError::not_found(format!("incident {incident} does not exist"))
}
