//! Server-sent progress of a greeting's render. A stream sends the state now, then every
//! change, and ends after the final state (or at shutdown); streams are capped per greeting
//! and per client.

use super::limits::ClientIp;
use super::AppState;
use crate::app::greetings;
use crate::jobs::Progress;
use crate::web::error::AppError;
use axum::extract::{Path, State};
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::StreamExt;
use std::convert::Infallible;

pub(super) async fn greeting_events(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Path(id): Path<String>,
) -> Result<Sse<impl futures_util::Stream<Item = Result<Event, Infallible>>>, AppError> {
    let slot = s.streams.open(&id, ip)?;
    let rx = s.ctx.jobs.subscribe();
    let v = greetings::by_id(&s.ctx, &id).await?;
    let rid = v.render.id;
    let now = Progress {
        render: rid,
        state: v.render.state,
        progress: v.render.progress,
    };
    let first = futures_util::stream::iter([now]);
    let live = tokio_stream::wrappers::BroadcastStream::new(rx)
        .filter_map(move |e| async move { e.ok().filter(|p| p.render == rid) });
    let mut stop = s.shutdown.clone();
    let stopping = async move {
        let _ = stop.wait_for(|s| *s).await;
    };
    // Up to and including the first final state: a final event is followed at once by an end
    // marker, so the stream closes without waiting for another event. The slot is freed when
    // the stream is dropped.
    let stream = first
        .chain(live)
        .flat_map(|p| {
            let end = p.state.is_final().then_some(None);
            futures_util::stream::iter(std::iter::once(Some(p)).chain(end))
        })
        .take_while(|p| futures_util::future::ready(p.is_some()))
        .filter_map(futures_util::future::ready)
        .take_until(stopping)
        .map(move |p| {
            let _keep = &slot;
            Ok(Event::default()
                .event("progress")
                .data(serde_json::to_string(&p).unwrap_or_default()))
        });
    Ok(Sse::new(stream).keep_alive(KeepAlive::default()))
}
