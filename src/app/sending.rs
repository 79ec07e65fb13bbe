//! Sending a greeting by email: every field parsed, every limit checked before anything is
//! queued (all recipients or none), and a repeated request (same key) answered as before.

use super::{Ctx, Error, Result};
use crate::domain::{IdempotencyKey, Note, PersonName, Recipients};
use crate::store::deliveries::{SendBatch, SendOutcome};
use std::net::IpAddr;

/// A send request (the form and the JSON API alike).
#[derive(Debug, Default, serde::Deserialize)]
pub struct SendRequest {
    /// Addresses.
    pub to: Option<Vec<String>>,
    /// The sender's name.
    pub from_name: Option<String>,
    /// A note.
    pub note: Option<String>,
    /// The client's idempotency key (the API's header, the form's nonce).
    pub idempotency_key: Option<String>,
}

/// Queue one mail per recipient; returns the delivery ids.
pub async fn send(
    ctx: &Ctx,
    ip: IpAddr,
    greeting_id: &str,
    req: SendRequest,
) -> Result<Vec<String>> {
    let key = match req.idempotency_key.as_deref() {
        Some(k) => IdempotencyKey::parse(k).map_err(|e| Error::BadRequest(e.0))?,
        None => IdempotencyKey::random(),
    };
    let g = ctx
        .store
        .greeting(greeting_id)
        .await?
        .ok_or_else(|| Error::NotFound(format!("no greeting {greeting_id}")))?;
    let to = Recipients::parse(req.to.as_deref().unwrap_or(&[]))?;
    let from_name = PersonName::parse(req.from_name.as_deref().unwrap_or(""), "from_name")?;
    let from_name = from_name.as_ref().map_or("", PersonName::as_str);
    let note = Note::parse(req.note.as_deref().unwrap_or(""))?;
    let recipients: Vec<(String, String)> = to
        .iter()
        .map(|a| (a.as_str().to_string(), a.key()))
        .collect();
    let hash = crate::store::sha256_hex(
        serde_json::json!([recipients, from_name, note.as_str()])
            .to_string()
            .as_bytes(),
    );
    let cfg = ctx.outbox.config();
    let ip = ip.to_string();
    let outcome = ctx
        .store
        .queue_send(&SendBatch {
            greeting_id: &g.id,
            key: key.as_str(),
            request_hash: &hash,
            ip: &ip,
            recipients,
            from_name,
            note: note.as_str(),
            per_ip_day: cfg.per_ip_day,
            per_recipient_day: cfg.per_recipient_day,
        })
        .await?;
    match outcome {
        SendOutcome::Accepted(ids) => {
            ctx.outbox.kick();
            Ok(ids)
        }
        SendOutcome::Refused { message, .. } => Err(Error::TooMany(message)),
        SendOutcome::KeyReused => Err(Error::Invalid(
            "This Idempotency-Key was already used for a different request.".into(),
        )),
    }
}
