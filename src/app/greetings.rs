//! Making a greeting, looking at it, retrying its render.

use super::{Ctx, Error, Result};
use crate::domain::{CharacterState, Format, MessageState, PersonName, RenderState};
use crate::store::{GreetingRow, MessageRow, RenderRow};
use std::net::IpAddr;

/// A request to make a greeting (the form and the JSON API alike).
#[derive(Debug, Default, serde::Deserialize)]
pub struct CreateRequest {
    /// Message id.
    pub message_id: Option<i64>,
    /// Character id.
    pub character_id: Option<i64>,
    /// `pc` (default) or `mobile`.
    pub format: Option<String>,
    /// From.
    pub sender_name: Option<String>,
    /// To.
    pub recipient_name: Option<String>,
}

/// A greeting with its render and message.
pub struct View {
    /// The greeting.
    pub greeting: GreetingRow,
    /// Its render.
    pub render: RenderRow,
    /// Its message.
    pub message: MessageRow,
}

/// Make a greeting: its render is queued unless an identical one exists.
pub async fn create(ctx: &Ctx, ip: IpAddr, r: CreateRequest) -> Result<(GreetingRow, RenderRow)> {
    let mid = r
        .message_id
        .ok_or_else(|| Error::Invalid("message_id is required".into()))?;
    let cid = r
        .character_id
        .ok_or_else(|| Error::Invalid("character_id is required".into()))?;
    let format = Format::parse(r.format.as_deref().unwrap_or("pc"))
        .map_err(|e| Error::Invalid(format!("format: {}", e.0)))?;
    let sender = PersonName::parse(r.sender_name.as_deref().unwrap_or(""), "sender_name")?;
    let recipient = PersonName::parse(r.recipient_name.as_deref().unwrap_or(""), "recipient_name")?;
    let m = ctx
        .store
        .message(mid)
        .await?
        .filter(|m| m.state == MessageState::Published)
        .ok_or_else(|| Error::Invalid(format!("message_id {mid} does not exist")))?;
    let c = ctx
        .store
        .character(cid)
        .await?
        .filter(|c| c.state == CharacterState::Published)
        .ok_or_else(|| Error::Invalid(format!("character_id {cid} does not exist")))?;
    if !ctx.creations.allow(ip) {
        return Err(Error::TooMany(
            "Too many greetings from your address in the last minute; please wait a little.".into(),
        ));
    }
    let (g, r) = ctx
        .store
        .create_greeting(
            &c,
            &m,
            format,
            sender.as_ref().map(PersonName::as_str),
            recipient.as_ref().map(PersonName::as_str),
        )
        .await?;
    if r.state == RenderState::Queued {
        ctx.jobs.kick();
    }
    Ok((g, r))
}

/// A greeting by id.
pub async fn by_id(ctx: &Ctx, id: &str) -> Result<View> {
    let g = ctx.store.greeting(id).await?;
    view(ctx, g, id).await
}

/// A greeting by share token.
pub async fn by_token(ctx: &Ctx, token: &str) -> Result<View> {
    let g = ctx.store.greeting_by_token(token).await?;
    view(ctx, g, "with that link").await
}

async fn view(ctx: &Ctx, g: Option<GreetingRow>, what: &str) -> Result<View> {
    let greeting = g.ok_or_else(|| Error::NotFound(format!("There is no greeting {what}.")))?;
    let render = ctx
        .store
        .render(greeting.render_id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("render {} missing", greeting.render_id))?;
    let message = ctx
        .store
        .message(greeting.message_id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("message {} missing", greeting.message_id))?;
    Ok(View {
        greeting,
        render,
        message,
    })
}

/// Queue a failed render again (limited per client like creations).
pub async fn retry(ctx: &Ctx, ip: IpAddr, id: &str) -> Result<()> {
    let v = by_id(ctx, id).await?;
    if v.render.state != RenderState::Failed {
        return Err(Error::Conflict(
            "only a failed render can be retried".into(),
        ));
    }
    if !ctx.retries.allow(ip) {
        return Err(Error::TooMany(
            "Too many retries from your address in the last minute; please wait a little.".into(),
        ));
    }
    if ctx.store.retry_job(v.render.job_id).await? {
        ctx.jobs.kick();
    }
    Ok(())
}
