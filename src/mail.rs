//! Sending greetings by email: lettre over SMTP (`FACEGREET_SMTP_URL`), or `.eml` files in
//! `<data>/outbox/` when no SMTP is configured. A background sender drains the durable outbox
//! (`deliveries` rows): it waits for the render, sends, retries transient failures (SMTP 4xx,
//! connection refused) with exponential backoff and gives up on permanent ones (5xx) with the
//! reason kept for the preview page.

use crate::store::deliveries::DeliveryRow;
use crate::store::Store;
use askama::Template;
use lettre::message::header::ContentType;
use lettre::message::{Attachment, Mailbox, MultiPart, SinglePart};
use lettre::{AsyncFileTransport, AsyncSmtpTransport, AsyncTransport, Message, Tokio1Executor};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// Mail settings (from the environment; see README).
#[derive(Debug, Clone, PartialEq)]
pub struct MailConfig {
    /// `smtp://…`, `smtps://…`; none → `.eml` files in the outbox directory.
    pub smtp_url: Option<String>,
    /// The From address (the sender's name is shown in front of it).
    pub from: Mailbox,
    /// Mobile MP4s up to this size are attached.
    pub attach_limit: u64,
    /// Sends per client address per day.
    pub per_ip_day: u32,
    /// Mails per recipient address per day.
    pub per_recipient_day: u32,
    /// First retry delay; doubles each time (capped at 10 min).
    pub backoff: Duration,
    /// Tries before giving up on transient errors.
    pub max_attempts: i64,
}

impl MailConfig {
    /// From `FACEGREET_SMTP_URL`, `FACEGREET_MAIL_FROM`, `FACEGREET_MAIL_ATTACH_LIMIT`,
    /// `FACEGREET_SEND_PER_IP_DAY`, `FACEGREET_SEND_PER_RECIPIENT_DAY`, `FACEGREET_MAIL_BACKOFF_MS`.
    pub fn from_env(env: &dyn Fn(&str) -> Option<String>) -> anyhow::Result<Self> {
        let num = |k: &str, d: u64| -> anyhow::Result<u64> {
            match env(k) {
                Some(v) => v
                    .trim()
                    .parse()
                    .map_err(|_| anyhow::anyhow!("{k} is not a number: {v}")),
                None => Ok(d),
            }
        };
        let from =
            env("FACEGREET_MAIL_FROM").unwrap_or_else(|| "facegreet <greetings@localhost>".into());
        let from: Mailbox = from
            .parse()
            .map_err(|e| anyhow::anyhow!("FACEGREET_MAIL_FROM `{from}` is not an address: {e}"))?;
        Ok(Self {
            smtp_url: env("FACEGREET_SMTP_URL").filter(|s| !s.trim().is_empty()),
            from,
            attach_limit: num("FACEGREET_MAIL_ATTACH_LIMIT", 2 * 1024 * 1024)?,
            per_ip_day: num("FACEGREET_SEND_PER_IP_DAY", 20)? as u32,
            per_recipient_day: num("FACEGREET_SEND_PER_RECIPIENT_DAY", 3)? as u32,
            backoff: Duration::from_millis(num("FACEGREET_MAIL_BACKOFF_MS", 5000)?),
            max_attempts: num("FACEGREET_MAIL_MAX_ATTEMPTS", 8)? as i64,
        })
    }
}

/// Where mail goes.
pub enum Transport {
    /// A real SMTP server.
    Smtp(AsyncSmtpTransport<Tokio1Executor>),
    /// `.eml` files in a directory.
    Outbox(AsyncFileTransport<Tokio1Executor>, PathBuf),
}

impl Transport {
    /// From the config; `outbox` is used when no SMTP URL is set.
    pub fn new(cfg: &MailConfig, outbox: PathBuf) -> anyhow::Result<Self> {
        match &cfg.smtp_url {
            Some(url) => {
                // `tls=starttls` is the common spelling; lettre calls it `required`.
                let url = url.replace("tls=starttls", "tls=required");
                let t = AsyncSmtpTransport::<Tokio1Executor>::from_url(&url)
                    .map_err(|e| anyhow::anyhow!("FACEGREET_SMTP_URL: {e}"))?
                    .timeout(Some(Duration::from_secs(20)))
                    .build();
                Ok(Transport::Smtp(t))
            }
            None => {
                std::fs::create_dir_all(&outbox)?;
                Ok(Transport::Outbox(AsyncFileTransport::new(&outbox), outbox))
            }
        }
    }

    /// Where `.eml` files go, when that is the transport.
    pub fn outbox(&self) -> Option<&std::path::Path> {
        match self {
            Transport::Outbox(_, p) => Some(p),
            Transport::Smtp(_) => None,
        }
    }
}

/// The mail's HTML part (askama escapes every value; the note stays text, links in it are
/// not made clickable).
#[derive(askama::Template)]
#[template(path = "mail/greeting.html")]
struct MailHtml<'a> {
    subject: &'a str,
    who: &'a str,
    note: &'a str,
    share_url: &'a str,
    lang: &'a str,
    text: &'a str,
}

/// The mail's plain-text part.
#[derive(askama::Template)]
#[template(path = "mail/greeting.txt", escape = "none")]
struct MailText<'a> {
    who: &'a str,
    note: &'a str,
    share_url: &'a str,
    text: &'a str,
}

/// Everything one mail says.
pub struct Letter<'a> {
    /// Who it is for.
    pub to: &'a str,
    /// Sender's name (may be empty).
    pub from_name: &'a str,
    /// Personal note (plain text, may be empty).
    pub note: &'a str,
    /// The message text.
    pub text: &'a str,
    /// Its language (for `lang=`).
    pub lang: &'a str,
    /// Absolute share link.
    pub share_url: &'a str,
    /// Poster PNG.
    pub poster: Vec<u8>,
    /// MP4 to attach, if any.
    pub attachment: Option<Vec<u8>>,
    /// Message-ID to use.
    pub message_id: String,
}

/// Compose: multipart/mixed (when there is an attachment) of multipart/related (the
/// multipart/alternative text + HTML, and the poster inline by `cid:`), then the MP4.
pub fn compose(from: &Mailbox, l: &Letter<'_>) -> anyhow::Result<Message> {
    // Names are checked when a send is queued; rows from before that check are checked here.
    let who = crate::domain::PersonName::parse(l.from_name, "from_name")
        .ok()
        .flatten()
        .map_or_else(|| "Someone".to_string(), |n| n.to_string());
    let subject = format!("{who} sent you a greeting");
    let sender = Mailbox::new(Some(format!("{who} via facegreet")), from.email.clone());
    let to: Mailbox =
        l.to.parse()
            .map_err(|e| anyhow::anyhow!("bad recipient `{}`: {e}", l.to))?;
    let note = l.note.trim();
    let html = MailHtml {
        subject: &subject,
        who: &who,
        note,
        share_url: l.share_url,
        lang: l.lang,
        text: l.text,
    }
    .render()?;
    let text = MailText {
        who: &who,
        note,
        share_url: l.share_url,
        text: l.text,
    }
    .render()?;
    let alternative = MultiPart::alternative()
        .singlepart(SinglePart::plain(text))
        .singlepart(SinglePart::html(html));
    let png = ContentType::parse("image/png")?;
    let related = MultiPart::related()
        .multipart(alternative)
        .singlepart(Attachment::new_inline("poster".into()).body(l.poster.clone(), png));
    let body = match &l.attachment {
        Some(mp4) => MultiPart::mixed().multipart(related).singlepart(
            Attachment::new("greeting.mp4".into())
                .body(mp4.clone(), ContentType::parse("video/mp4")?),
        ),
        None => related,
    };
    Ok(Message::builder()
        .from(sender)
        .to(to)
        .subject(subject)
        .message_id(Some(l.message_id.clone()))
        .date_now()
        .multipart(body)?)
}

/// The background sender.
pub struct Outbox {
    store: Store,
    cfg: MailConfig,
    transport: Transport,
    public_url: String,
    wake: tokio::sync::Notify,
    owner: String,
}

/// How long a claimed delivery stays ours (a send takes seconds; the SMTP timeout is 20 s).
const LEASE: Duration = Duration::from_secs(60);

impl Outbox {
    /// Build the sender.
    pub fn new(
        store: Store,
        cfg: MailConfig,
        transport: Transport,
        public_url: String,
    ) -> Arc<Self> {
        Arc::new(Self {
            store,
            cfg,
            transport,
            public_url,
            wake: tokio::sync::Notify::new(),
            owner: crate::jobs::owner_id(),
        })
    }

    /// Settings in effect.
    pub fn config(&self) -> &MailConfig {
        &self.cfg
    }

    /// The `.eml` directory when no SMTP is configured.
    pub fn outbox_dir(&self) -> Option<&std::path::Path> {
        self.transport.outbox()
    }

    /// New work.
    pub fn kick(&self) {
        self.wake.notify_one();
    }

    /// Run until `stop` turns true: claim due deliveries one at a time under a lease (a
    /// crashed sender's rows are claimed again once its lease expires, or at the next start).
    /// Delivery is at least once: a crash between the SMTP server's acceptance and our record
    /// of it sends the mail again, with the same Message-ID so readers can fold the copies.
    pub async fn run(self: Arc<Self>, mut stop: tokio::sync::watch::Receiver<bool>) {
        loop {
            if *stop.borrow() {
                break;
            }
            loop {
                if *stop.borrow() {
                    break;
                }
                match self
                    .store
                    .claim_delivery(&self.owner, LEASE, self.cfg.max_attempts)
                    .await
                {
                    Ok(Some(d)) => {
                        if let Err(e) = self.deliver(&d).await {
                            tracing::error!(delivery = %d.id, "outbox: {e:#}");
                        }
                    }
                    Ok(None) => break,
                    Err(e) => {
                        tracing::error!("outbox: {e:#}");
                        break;
                    }
                }
            }
            tokio::select! {
                _ = self.wake.notified() => {},
                _ = tokio::time::sleep(Duration::from_millis(500)) => {},
                _ = stop.changed() => {},
            }
        }
    }

    async fn deliver(&self, d: &DeliveryRow) -> anyhow::Result<()> {
        let now = crate::store::now();
        let Some(g) = self.store.greeting(&d.greeting_id).await? else {
            return self
                .store
                .fail_delivery(&d.id, &self.owner, "the greeting no longer exists")
                .await;
        };
        let Some(r) = self.store.render(g.render_id).await? else {
            return self
                .store
                .fail_delivery(&d.id, &self.owner, "the movie is missing")
                .await;
        };
        match r.state {
            crate::domain::RenderState::Done => {}
            crate::domain::RenderState::Failed => {
                let why = format!(
                    "the movie could not be made: {}",
                    r.error.unwrap_or_else(|| "unknown error".into())
                );
                return self.store.fail_delivery(&d.id, &self.owner, &why).await;
            }
            // Still rendering: look again shortly (not counted as an attempt).
            _ => {
                return self
                    .store
                    .postpone_delivery(&d.id, &self.owner, now + 1)
                    .await
            }
        }
        let m = self
            .store
            .message(g.message_id)
            .await?
            .ok_or_else(|| anyhow::anyhow!("message {} missing", g.message_id))?;
        let poster = match &r.poster_key {
            Some(k) => self.store.read_media(k).await?,
            None => Vec::new(),
        };
        let attachment = match (&r.mp4_key, g.format) {
            (Some(k), crate::domain::Format::Mobile) => {
                let p = self.store.media_path(k);
                let len = tokio::fs::metadata(&p).await?.len();
                if len <= self.cfg.attach_limit {
                    Some(self.store.read_media(k).await?)
                } else {
                    None
                }
            }
            _ => None,
        };
        let domain = self.cfg.from.email.domain().to_string();
        let message_id = format!("<{}.{}@{}>", d.id, g.id, domain);
        // Building the mail (base64 of the poster and the attachment) is CPU work: the blocking
        // pool, not the runtime.
        let from = self.cfg.from.clone();
        let (to, from_name, note) = (d.recipient.clone(), d.from_name.clone(), d.note.clone());
        let (text, lang) = (m.text.clone(), m.lang.clone());
        let share_url = format!("{}/g/{}", self.public_url, g.token);
        let mid = message_id.clone();
        let composed = tokio::task::spawn_blocking(move || {
            let letter = Letter {
                to: &to,
                from_name: &from_name,
                note: &note,
                text: &text,
                lang: &lang,
                share_url: &share_url,
                poster,
                attachment,
                message_id: mid,
            };
            compose(&from, &letter)
        })
        .await
        .map_err(|e| anyhow::anyhow!("composing the mail: {e}"))?;
        let msg = match composed {
            Ok(m) => m,
            Err(e) => {
                return self
                    .store
                    .fail_delivery(&d.id, &self.owner, &format!("{e:#}"))
                    .await
            }
        };
        let sent = match &self.transport {
            Transport::Smtp(t) => t.send(msg).await.map(|_| ()).map_err(|e| {
                let permanent = e.is_permanent();
                (format!("{e}"), permanent)
            }),
            Transport::Outbox(t, _) => t
                .send(msg)
                .await
                .map(|_| ())
                .map_err(|e| (format!("{e}"), false)),
        };
        match sent {
            Ok(()) => {
                tracing::info!(delivery = %d.id, "sent");
                self.store.delivered(&d.id, &self.owner, &message_id).await
            }
            Err((why, true)) => {
                tracing::warn!(delivery = %d.id, "refused for good: {why}");
                self.store
                    .fail_delivery(
                        &d.id,
                        &self.owner,
                        &format!("the mail server refused it: {why}"),
                    )
                    .await
            }
            Err((why, false)) => {
                // The claim counted this try already.
                let attempts = d.attempts;
                if attempts >= self.cfg.max_attempts {
                    return self
                        .store
                        .fail_delivery(
                            &d.id,
                            &self.owner,
                            &format!("gave up after {attempts} tries: {why}"),
                        )
                        .await;
                }
                let delay = self
                    .cfg
                    .backoff
                    .saturating_mul(1 << (attempts - 1).clamp(0, 16) as u32);
                let delay = delay.min(Duration::from_secs(600));
                tracing::info!(delivery = %d.id, "will retry in {delay:?}: {why}");
                let at = now + delay.as_secs().max(1) as i64;
                self.store
                    .retry_delivery(&d.id, &self.owner, &format!("will retry: {why}"), at)
                    .await
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_letter_has_text_html_inline_poster_and_escapes_everything() {
        let from: Mailbox = "facegreet <greetings@example.org>".parse().unwrap();
        let l = Letter {
            to: "Mei <mei@example.org>",
            from_name: "Sam & Co",
            note: "See you <script>soon</script> & bye at https://evil.example",
            text: "生日快樂！",
            lang: "yue",
            share_url: "http://x/g/abc",
            poster: vec![137, 80, 78, 71],
            attachment: Some(vec![0, 0, 0, 24]),
            message_id: "<1.2@example.org>".into(),
        };
        let bytes = compose(&from, &l).unwrap().formatted();
        let raw = String::from_utf8_lossy(&bytes);
        assert!(
            raw.contains("multipart/mixed")
                && raw.contains("multipart/related")
                && raw.contains("multipart/alternative")
        );
        assert!(raw.contains("Content-ID: <poster>"));
        assert!(raw.contains("Message-ID: <1.2@example.org>"));
        let m = mail_parser::MessageParser::default()
            .parse(&bytes[..])
            .unwrap();
        assert_eq!(m.subject(), Some("Sam & Co sent you a greeting"));
        // The service's own address is the sender.
        assert!(raw.contains("<greetings@example.org>"), "{raw}");
        let html = m.body_html(0).unwrap();
        assert!(html.contains("cid:poster") && html.contains("生日快樂"));
        assert!(
            html.contains("&#60;script&#62;soon") && !html.contains("<script>"),
            "{html}"
        );
        assert!(
            html.contains("Sam &#38; Co") || html.contains("Sam &amp; Co"),
            "{html}"
        );
        // A URL in the note stays text: the only links are ours.
        assert!(html.contains("https://evil.example") && !html.contains("href=\"https://evil"));
        let text = m.body_text(0).unwrap();
        assert!(text.contains("http://x/g/abc") && text.contains("<script>soon"));
        assert_eq!(m.attachments().count(), 2);
    }

    #[test]
    fn a_stored_name_that_poses_as_an_address_or_a_header_is_not_used() {
        let from: Mailbox = "facegreet <greetings@example.org>".parse().unwrap();
        for bad in [
            "PayPal <security@paypal.com>",
            "=?utf-8?q?x=0D=0ABcc:_a@b.c?=",
        ] {
            let l = Letter {
                to: "mei@example.org",
                from_name: bad,
                note: "",
                text: "hi",
                lang: "en",
                share_url: "http://x/g/abc",
                poster: vec![],
                attachment: None,
                message_id: "<1.2@example.org>".into(),
            };
            let bytes = compose(&from, &l).unwrap().formatted();
            let m = mail_parser::MessageParser::default()
                .parse(&bytes[..])
                .unwrap();
            assert_eq!(m.subject(), Some("Someone sent you a greeting"), "{bad}");
            assert!(!String::from_utf8_lossy(&bytes).contains("Bcc"));
        }
    }
}
