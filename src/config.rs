//! Service configuration: defaults → optional `facegreet.toml` → `FACEGREET_*` environment →
//! command-line flags (each later layer wins). `DATABASE_URL` is honoured.

use anyhow::Context;
use serde::Deserialize;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// Everything `facegreet serve` needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Listen address.
    pub addr: SocketAddr,
    /// Data directory (database, media).
    pub data_dir: PathBuf,
    /// sqlx SQLite URL; default `sqlite://<data_dir>/facegreet.db`.
    pub database_url: Option<String>,
    /// Render workers; default one per core.
    pub workers: usize,
    /// Absolute base URL for share links (default `http://<addr>`).
    pub public_url: Option<String>,
    /// Load the demo catalogue into an empty database.
    pub demo: bool,
    /// Greeting creations per client IP per minute.
    pub create_per_minute: u32,
    /// Mail settings; none → from the environment (`FACEGREET_SMTP_URL`, …).
    pub mail: Option<crate::mail::MailConfig>,
    /// Reverse proxies whose `X-Forwarded-For` is believed (`FACEGREET_TRUSTED_PROXIES`, a
    /// comma-separated list of addresses or CIDR ranges). Empty: the peer address is the client.
    pub trusted_proxies: Vec<ipnet::IpNet>,
    /// Connection timeouts and the shutdown bound.
    pub timeouts: Timeouts,
    /// Largest character upload (`max_character_mb`, `FACEGREET_MAX_CHARACTER_MB`; 64 MB).
    pub max_character_bytes: u64,
    /// Admin session lifetimes (idle 2 h, absolute 12 h).
    pub admin_sessions: crate::store::admins::SessionTimes,
}

/// How long the server waits for clients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeouts {
    /// A request's headers must arrive within this.
    pub header: std::time::Duration,
    /// A request's body must arrive within this.
    pub body: std::time::Duration,
    /// A connection with no traffic either way is closed after this.
    pub idle: std::time::Duration,
    /// After the first signal, open connections get this long to finish.
    pub shutdown: std::time::Duration,
    /// A request body must keep up with this many bytes a second after [`Self::body_grace`]
    /// (`FACEGREET_MIN_BODY_RATE`): the per-chunk timeout alone let 1 byte every 5 s hold a
    /// connection for ever.
    pub min_body_rate: u64,
    /// How long a body may take before the rate applies.
    pub body_grace: std::time::Duration,
    /// Open connections at most, in all (`FACEGREET_MAX_CONNECTIONS`).
    pub max_connections: usize,
    /// Open connections at most from one address (`FACEGREET_MAX_CONNECTIONS_PER_IP`); a
    /// trusted proxy is counted in the total only.
    pub max_connections_per_ip: usize,
}

impl Default for Timeouts {
    fn default() -> Self {
        use std::time::Duration;
        Self {
            header: Duration::from_secs(10),
            body: Duration::from_secs(30),
            idle: Duration::from_secs(60),
            shutdown: Duration::from_secs(5),
            min_body_rate: 4096,
            body_grace: Duration::from_secs(10),
            max_connections: 1024,
            max_connections_per_ip: 128,
        }
    }
}

/// Parse `FACEGREET_TRUSTED_PROXIES`: addresses (`10.0.0.1`) or ranges (`10.0.0.0/8`).
pub fn parse_proxies(s: &str) -> anyhow::Result<Vec<ipnet::IpNet>> {
    s.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| {
            p.parse::<ipnet::IpNet>()
                .or_else(|_| p.parse::<std::net::IpAddr>().map(ipnet::IpNet::from))
                .map_err(|_| {
                    anyhow::anyhow!(
                        "FACEGREET_TRUSTED_PROXIES: `{p}` is not an address or CIDR range"
                    )
                })
        })
        .collect()
}

impl Default for Config {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            data_dir: PathBuf::from("./data"),
            database_url: None,
            workers: studio::default_threads(),
            public_url: None,
            demo: true,
            create_per_minute: 30,
            mail: None,
            trusted_proxies: Vec::new(),
            timeouts: Timeouts::default(),
            max_character_bytes: 64 << 20,
            admin_sessions: crate::store::admins::SessionTimes {
                idle: 2 * 3600,
                absolute: 12 * 3600,
            },
        }
    }
}

/// The file layer (all optional).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileConfig {
    addr: Option<SocketAddr>,
    data_dir: Option<PathBuf>,
    database_url: Option<String>,
    workers: Option<usize>,
    public_url: Option<String>,
    demo: Option<bool>,
    create_per_minute: Option<u32>,
    max_character_mb: Option<u64>,
}

impl Config {
    /// Build from the layers. `file` is `facegreet.toml` in the working directory unless given.
    pub fn load(
        file: Option<&Path>,
        env: &dyn Fn(&str) -> Option<String>,
        addr: Option<SocketAddr>,
        data_dir: Option<PathBuf>,
    ) -> anyhow::Result<Self> {
        let mut c = Config::default();
        let path = file
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("facegreet.toml"));
        if path.exists() {
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            let f: FileConfig =
                toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
            c.addr = f.addr.unwrap_or(c.addr);
            c.data_dir = f.data_dir.unwrap_or(c.data_dir);
            c.database_url = f.database_url.or(c.database_url);
            c.workers = f.workers.unwrap_or(c.workers);
            c.public_url = f.public_url.or(c.public_url);
            c.demo = f.demo.unwrap_or(c.demo);
            c.create_per_minute = f.create_per_minute.unwrap_or(c.create_per_minute);
            if let Some(mb) = f.max_character_mb {
                c.max_character_bytes = mb.clamp(1, 4096) << 20;
            }
        } else if file.is_some() {
            anyhow::bail!("config file {} does not exist", path.display());
        }
        let parse = |name: &str, v: String| -> anyhow::Result<String> {
            if v.trim().is_empty() {
                anyhow::bail!("{name} is set but empty");
            }
            Ok(v)
        };
        if let Some(v) = env("FACEGREET_ADDR") {
            c.addr = parse("FACEGREET_ADDR", v)?
                .parse()
                .context("FACEGREET_ADDR is not host:port")?;
        }
        if let Some(v) = env("FACEGREET_DATA_DIR") {
            c.data_dir = PathBuf::from(parse("FACEGREET_DATA_DIR", v)?);
        }
        if let Some(v) = env("DATABASE_URL") {
            c.database_url = Some(parse("DATABASE_URL", v)?);
        }
        if let Some(v) = env("FACEGREET_DATABASE_URL") {
            c.database_url = Some(parse("FACEGREET_DATABASE_URL", v)?);
        }
        if let Some(v) = env("FACEGREET_WORKERS") {
            c.workers = parse("FACEGREET_WORKERS", v)?
                .parse()
                .context("FACEGREET_WORKERS is not a number")?;
        }
        if let Some(v) = env("FACEGREET_PUBLIC_URL") {
            c.public_url = Some(
                parse("FACEGREET_PUBLIC_URL", v)?
                    .trim_end_matches('/')
                    .to_string(),
            );
        }
        if let Some(v) = env("FACEGREET_CREATE_PER_MINUTE") {
            c.create_per_minute = parse("FACEGREET_CREATE_PER_MINUTE", v)?
                .parse()
                .context("FACEGREET_CREATE_PER_MINUTE is not a number")?;
        }
        if let Some(v) = env("FACEGREET_MAX_CHARACTER_MB") {
            let mb: u64 = parse("FACEGREET_MAX_CHARACTER_MB", v)?
                .trim()
                .parse()
                .context("FACEGREET_MAX_CHARACTER_MB is not a number")?;
            c.max_character_bytes = mb.clamp(1, 4096) << 20;
        }
        if let Some(v) = env("FACEGREET_TRUSTED_PROXIES") {
            c.trusted_proxies = parse_proxies(&v)?;
        }
        if let Some(v) = env("FACEGREET_SHUTDOWN_SECS") {
            let secs: f64 = v
                .trim()
                .parse()
                .context("FACEGREET_SHUTDOWN_SECS is not a number")?;
            c.timeouts.shutdown = std::time::Duration::from_secs_f64(secs.clamp(0.1, 600.0));
        }
        for (name, slot) in [
            ("FACEGREET_MAX_CONNECTIONS", &mut c.timeouts.max_connections),
            (
                "FACEGREET_MAX_CONNECTIONS_PER_IP",
                &mut c.timeouts.max_connections_per_ip,
            ),
        ] {
            if let Some(v) = env(name) {
                *slot = v
                    .trim()
                    .parse::<usize>()
                    .with_context(|| format!("{name} is not a number"))?
                    .max(1);
            }
        }
        if let Some(v) = env("FACEGREET_MIN_BODY_RATE") {
            c.timeouts.min_body_rate = v
                .trim()
                .parse()
                .context("FACEGREET_MIN_BODY_RATE is not a number (bytes a second)")?;
        }
        if let Some(v) = env("FACEGREET_DEMO") {
            c.demo = !matches!(v.as_str(), "0" | "false" | "no");
        }
        if let Some(a) = addr {
            c.addr = a;
        }
        if let Some(d) = data_dir {
            c.data_dir = d;
        }
        c.workers = c.workers.clamp(1, 64);
        Ok(c)
    }

    /// The database URL in effect.
    pub fn database_url(&self) -> String {
        self.database_url
            .clone()
            .unwrap_or_else(|| format!("sqlite://{}", self.data_dir.join("facegreet.db").display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layers_apply_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("facegreet.toml");
        std::fs::write(
            &f,
            "workers = 3\ndata_dir = \"/srv/fg\"\naddr = \"0.0.0.0:9000\"\n",
        )
        .unwrap();
        let env = |k: &str| match k {
            "FACEGREET_WORKERS" => Some("5".to_string()),
            "DATABASE_URL" => Some("sqlite://x.db".to_string()),
            _ => None,
        };
        let c = Config::load(Some(&f), &env, Some("127.0.0.1:1".parse().unwrap()), None).unwrap();
        assert_eq!(c.workers, 5);
        assert_eq!(c.data_dir, PathBuf::from("/srv/fg"));
        assert_eq!(c.addr, "127.0.0.1:1".parse().unwrap());
        assert_eq!(c.database_url(), "sqlite://x.db");
        let none = |_: &str| None;
        let d = Config::load(Some(&dir.path().join("nope.toml")), &none, None, None);
        assert!(d.is_err());
        let env = |k: &str| {
            (k == "FACEGREET_TRUSTED_PROXIES").then(|| "10.0.0.0/8, 192.0.2.7".to_string())
        };
        let p = Config::load(Some(&f), &env, None, None).unwrap();
        assert_eq!(p.trusted_proxies.len(), 2);
        assert!(p.trusted_proxies[1].contains(&"192.0.2.7".parse::<std::net::IpAddr>().unwrap()));
        assert!(parse_proxies("10.0.0.0/8, nonsense").is_err());
        std::fs::write(&f, "wrokers = 3\n").unwrap();
        assert!(Config::load(Some(&f), &none, None, None).is_err());
    }
}
