//! Who the client is (for limits): the peer address, or, when the peer is a trusted reverse
//! proxy, the nearest untrusted address in `X-Forwarded-For`. Also the caps on event streams.

use super::AppState;
use crate::web::error::AppError;
use axum::extract::{ConnectInfo, FromRequestParts};
use axum::http::request::Parts;
use axum::http::StatusCode;
use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Mutex};

/// The client's address as far as we can tell.
#[derive(Debug, Clone, Copy)]
pub struct ClientIp(pub IpAddr);

/// The client behind `peer` given the `X-Forwarded-For` values (in header order).
pub fn client_ip(peer: IpAddr, forwarded: &[&str], trusted: &[ipnet::IpNet]) -> IpAddr {
    if !trusted.iter().any(|n| n.contains(&peer)) {
        return peer;
    }
    // Right to left: each hop appended the address it saw; the first untrusted one is the
    // client (anything further left could have been made up by it).
    // A hop we cannot read ends the walk at the proxy that wrote it: skipping it would
    // believe the hop to its left, which the client wrote.
    let hops: Vec<&str> = forwarded.iter().flat_map(|h| h.split(',')).collect();
    let mut client = peer;
    for hop in hops.into_iter().rev() {
        let Some(ip) = hop_address(hop) else {
            break;
        };
        client = ip;
        if !trusted.iter().any(|n| n.contains(&ip)) {
            break;
        }
    }
    client
}

/// One `X-Forwarded-For` hop: `1.2.3.4`, `1.2.3.4:5678`, `2001:db8::1` or `[2001:db8::1]:443`.
fn hop_address(hop: &str) -> Option<IpAddr> {
    let h = hop.trim();
    if let Ok(ip) = h.parse() {
        return Some(ip);
    }
    if let Ok(sa) = h.parse::<SocketAddr>() {
        return Some(sa.ip());
    }
    h.strip_prefix('[')
        .and_then(|r| r.strip_suffix(']'))
        .and_then(|r| r.parse().ok())
}

impl FromRequestParts<AppState> for ClientIp {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, s: &AppState) -> Result<Self, AppError> {
        let peer = parts
            .extensions
            .get::<ConnectInfo<SocketAddr>>()
            .map(|c| c.0.ip())
            .unwrap_or(IpAddr::from([127, 0, 0, 1]));
        let xff: Vec<&str> = parts
            .headers
            .get_all("x-forwarded-for")
            .iter()
            .filter_map(|v| v.to_str().ok())
            .collect();
        Ok(ClientIp(client_ip(peer, &xff, &s.trusted_proxies)))
    }
}

/// Places counted under keys, each key with its own cap: taken together or not at all, and
/// given back when the [`Place`] is dropped. Event streams (per greeting, per client) and
/// connections (in all, per address) are both counted this way.
#[derive(Default)]
pub struct Places {
    open: Mutex<HashMap<String, usize>>,
}

/// Places held under some keys; dropping it frees them.
pub struct Place {
    places: Arc<Places>,
    keys: Vec<String>,
}

impl Places {
    /// One place under each `(key, cap)`, or `None` if any key is at its cap.
    pub fn take(self: &Arc<Self>, wants: &[(String, usize)]) -> Option<Place> {
        let mut m = self.open.lock().unwrap_or_else(|p| p.into_inner());
        if wants
            .iter()
            .any(|(k, cap)| m.get(k).copied().unwrap_or(0) >= *cap)
        {
            return None;
        }
        for (k, _) in wants {
            *m.entry(k.clone()).or_insert(0) += 1;
        }
        Some(Place {
            places: Arc::clone(self),
            keys: wants.iter().map(|(k, _)| k.clone()).collect(),
        })
    }

    /// How many places are held under `key`.
    #[cfg(test)]
    pub fn held(&self, key: &str) -> usize {
        let m = self.open.lock().unwrap_or_else(|p| p.into_inner());
        m.get(key).copied().unwrap_or(0)
    }
}

impl Drop for Place {
    fn drop(&mut self) {
        let mut m = self.places.open.lock().unwrap_or_else(|p| p.into_inner());
        for k in &self.keys {
            if let Some(n) = m.get_mut(k) {
                *n = n.saturating_sub(1);
                if *n == 0 {
                    m.remove(k);
                }
            }
        }
    }
}

/// Open event streams per greeting and per client, capped.
pub type StreamCaps = Places;
/// One open stream; closing it (drop) frees its places.
pub type StreamSlot = Place;

/// Streams one greeting may have open.
pub const STREAMS_PER_GREETING: usize = 16;
/// Streams one client may have open.
pub const STREAMS_PER_CLIENT: usize = 8;

impl Places {
    /// A place for a stream of `greeting` from `ip`, or 429.
    pub fn open(self: &Arc<Self>, greeting: &str, ip: IpAddr) -> Result<StreamSlot, AppError> {
        self.take(&[
            (format!("g:{greeting}"), STREAMS_PER_GREETING),
            (format!("ip:{ip}"), STREAMS_PER_CLIENT),
        ])
        .ok_or_else(|| {
            AppError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "Too many progress streams open; close some tabs or poll the JSON API instead.",
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(s: &str) -> IpAddr {
        s.parse().unwrap()
    }

    #[test]
    fn forwarded_for_is_believed_only_from_trusted_proxies() {
        let trusted: Vec<ipnet::IpNet> = vec!["10.0.0.0/8".parse().unwrap()];
        // Not from a proxy: the header is the client's own invention.
        assert_eq!(
            client_ip(ip("203.0.113.9"), &["1.2.3.4"], &trusted),
            ip("203.0.113.9")
        );
        // From the proxy: the nearest untrusted hop.
        assert_eq!(
            client_ip(
                ip("10.0.0.2"),
                &["6.6.6.6, 198.51.100.4", "10.0.0.3"],
                &trusted
            ),
            ip("198.51.100.4")
        );
        // From the proxy without a header: the proxy.
        assert_eq!(client_ip(ip("10.0.0.2"), &[], &trusted), ip("10.0.0.2"));
        assert_eq!(client_ip(ip("10.0.0.2"), &["1.1.1.1"], &[]), ip("10.0.0.2"));
        // A hop written with a port is that address, not skipped for the one to its left.
        assert_eq!(
            client_ip(ip("10.0.0.2"), &["6.6.6.6, 198.51.100.4:5123"], &trusted),
            ip("198.51.100.4")
        );
        assert_eq!(
            client_ip(ip("10.0.0.2"), &["6.6.6.6, [2001:db8::7]:443"], &trusted),
            ip("2001:db8::7")
        );
        // A hop we cannot read stops the walk at the proxy that wrote it.
        assert_eq!(
            client_ip(ip("10.0.0.2"), &["6.6.6.6, unknown"], &trusted),
            ip("10.0.0.2")
        );
    }

    #[test]
    fn stream_caps_free_their_places_when_closed() {
        let caps = Arc::new(StreamCaps::default());
        let a = ip("192.0.2.1");
        let slots: Vec<_> = (0..STREAMS_PER_CLIENT)
            .map(|i| caps.open(&format!("g{i}"), a).unwrap())
            .collect();
        assert!(caps.open("other", a).is_err());
        drop(slots);
        assert!(caps.open("other", a).is_ok());
    }
}
