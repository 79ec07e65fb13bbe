//! What one client may hold of the server (issue 32): open connections, in all and per
//! address, and a request body that must keep up a minimum rate. Headers, then 1 byte every
//! 5 s, once kept a connection past 100 s: the body timeout is reset by every chunk.

use crate::web::limits::{Place, Places};
use axum::body::{Body, Bytes};
use http_body::{Body as HttpBody, Frame, SizeHint};
use std::future::Future;
use std::net::IpAddr;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::time::{Instant, Sleep};

/// Open connections, counted in all and per address ([`Places`] under two keys).
pub(crate) struct ConnCaps {
    total: usize,
    per_ip: usize,
    trusted: Vec<ipnet::IpNet>,
    places: Arc<Places>,
}

impl ConnCaps {
    pub(crate) fn new(total: usize, per_ip: usize, trusted: Vec<ipnet::IpNet>) -> Self {
        Self {
            total,
            per_ip,
            trusted,
            places: Arc::new(Places::default()),
        }
    }

    /// A place for a connection from `ip`, or `None` when the total or the address's share
    /// is taken. A trusted proxy carries many clients: only the total applies to it.
    pub(crate) fn admit(&self, ip: IpAddr) -> Option<Place> {
        let mut wants = vec![("all".to_string(), self.total)];
        if !self.trusted.iter().any(|n| n.contains(&ip)) {
            wants.push((format!("ip:{ip}"), self.per_ip));
        }
        self.places.take(&wants)
    }

    /// Open connections now (all, and from `ip`).
    #[cfg(test)]
    pub(crate) fn open(&self, ip: IpAddr) -> (usize, usize) {
        (
            self.places.held("all"),
            self.places.held(&format!("ip:{ip}")),
        )
    }
}

/// The answer to a connection over its cap, written before it is closed.
pub(crate) const BUSY: &[u8] = b"HTTP/1.1 503 Service Unavailable\r\nconnection: close\r\nretry-after: 5\r\ncontent-type: text/plain; charset=utf-8\r\ncontent-length: 39\r\n\r\nToo many connections; try again soon.\r\n";

/// A request body that must have delivered `rate` bytes a second since `grace` after it
/// started: byte n is due by start + grace + n / rate. A body that falls behind ends in an
/// error, which the handler answers (400) and the connection closes.
pub(crate) struct MinRate {
    inner: Body,
    start: Instant,
    grace: Duration,
    rate: u64,
    got: u64,
    /// Made on the first wait only: most bodies (GETs, small forms) never wait.
    timer: Option<Pin<Box<Sleep>>>,
}

/// The error a slow body ends in.
#[derive(Debug, thiserror::Error)]
#[error("the body arrived slower than {0} bytes a second")]
pub(crate) struct TooSlow(u64);

impl MinRate {
    pub(crate) fn wrap(body: Body, grace: Duration, rate: u64) -> Body {
        if body.is_end_stream() || rate == 0 {
            return body;
        }
        Body::new(Self {
            inner: body,
            start: Instant::now(),
            grace,
            rate,
            got: 0,
            timer: None,
        })
    }

    fn due(&self) -> Instant {
        self.start + self.grace + Duration::from_secs_f64(self.got as f64 / self.rate as f64)
    }
}

impl HttpBody for MinRate {
    type Data = Bytes;
    type Error = axum::BoxError;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Self::Error>>> {
        let this = self.get_mut();
        match Pin::new(&mut this.inner).poll_frame(cx) {
            Poll::Ready(Some(Ok(f))) => {
                if let Some(d) = f.data_ref() {
                    this.got += d.len() as u64;
                    let due = this.due();
                    if let Some(t) = this.timer.as_mut() {
                        t.as_mut().reset(due);
                    }
                }
                Poll::Ready(Some(Ok(f)))
            }
            Poll::Ready(Some(Err(e))) => Poll::Ready(Some(Err(e.into()))),
            Poll::Ready(None) => Poll::Ready(None),
            Poll::Pending => {
                let due = this.due();
                let t = this
                    .timer
                    .get_or_insert_with(|| Box::pin(tokio::time::sleep_until(due)));
                if t.as_mut().poll(cx).is_ready() {
                    return Poll::Ready(Some(Err(Box::new(TooSlow(this.rate)))));
                }
                Poll::Pending
            }
        }
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.inner.size_hint()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(s: &str) -> IpAddr {
        s.parse().unwrap()
    }

    #[test]
    fn connections_are_capped_in_all_and_per_address_but_a_proxy_counts_in_all_only() {
        let caps = ConnCaps::new(5, 2, vec!["10.0.0.0/8".parse().unwrap()]);
        let a1 = caps.admit(ip("192.0.2.1")).unwrap();
        let _a2 = caps.admit(ip("192.0.2.1")).unwrap();
        assert!(
            caps.admit(ip("192.0.2.1")).is_none(),
            "third from one address"
        );
        let _p: Vec<_> = (0..3)
            .map(|_| caps.admit(ip("10.0.0.2")).unwrap())
            .collect();
        assert!(
            caps.admit(ip("198.51.100.1")).is_none(),
            "the total is taken"
        );
        drop(a1);
        assert_eq!(caps.open(ip("192.0.2.1")), (4, 1));
        assert!(caps.admit(ip("192.0.2.1")).is_some());
    }

    #[tokio::test(start_paused = true)]
    async fn a_body_that_falls_behind_the_rate_ends_in_an_error() {
        use http_body_util::BodyExt;
        let (tx, rx) = tokio::sync::mpsc::channel::<Result<Frame<Bytes>, std::io::Error>>(4);
        let body = Body::new(http_body_util::StreamBody::new(
            tokio_stream::wrappers::ReceiverStream::new(rx),
        ));
        let mut body = MinRate::wrap(body, Duration::from_secs(10), 100);
        // 1 byte every 5 s: due by 10.01 s for the first, 10.02 s for the second…
        let feeder = tokio::spawn(async move {
            for _ in 0..10 {
                if tx
                    .send(Ok(Frame::data(Bytes::from_static(b"x"))))
                    .await
                    .is_err()
                {
                    return;
                }
                tokio::time::sleep(Duration::from_secs(5)).await;
            }
        });
        let t = Instant::now();
        let mut got = 0;
        let err = loop {
            match body.frame().await {
                Some(Ok(_)) => got += 1,
                Some(Err(e)) => break e,
                None => panic!("the slow body was let through"),
            }
        };
        assert!(err.to_string().contains("slower than 100 bytes"), "{err}");
        assert_eq!(got, 3, "bytes at 0, 5 and 10 s");
        let took = t.elapsed();
        assert!(
            took > Duration::from_secs(10) && took < Duration::from_secs(11),
            "{took:?}"
        );
        feeder.abort();
    }

    #[tokio::test]
    async fn a_body_that_keeps_up_arrives_whole() {
        use http_body_util::BodyExt;
        let body = MinRate::wrap(Body::from(vec![7u8; 100_000]), Duration::ZERO, 1);
        let b = body.collect().await.unwrap().to_bytes();
        assert_eq!(b.len(), 100_000);
    }
}
