-- Admins (issue 11): accounts, sessions, API tokens, login attempts and the audit log; and what
-- an uploaded character carries (licence, attribution, the validation report, the fit).
-- Secrets are stored hashed: argon2id for passwords, SHA-256 for session ids and tokens (they
-- are 256-bit random, so a fast hash is enough).

CREATE TABLE admins (
    id INTEGER PRIMARY KEY,
    email TEXT NOT NULL UNIQUE COLLATE NOCASE,
    password_hash TEXT NOT NULL,
    created_at INTEGER NOT NULL,
    password_changed_at INTEGER NOT NULL
);

CREATE TABLE admin_sessions (
    id_hash TEXT PRIMARY KEY,
    admin_id INTEGER NOT NULL REFERENCES admins(id) ON DELETE CASCADE,
    created_at INTEGER NOT NULL,
    last_seen_at INTEGER NOT NULL,
    -- Absolute expiry; the idle expiry is last_seen_at + idle.
    expires_at INTEGER NOT NULL,
    address TEXT NOT NULL DEFAULT ''
);
CREATE INDEX admin_sessions_by_admin ON admin_sessions(admin_id);

CREATE TABLE admin_tokens (
    id INTEGER PRIMARY KEY,
    admin_id INTEGER NOT NULL REFERENCES admins(id) ON DELETE CASCADE,
    token_hash TEXT NOT NULL UNIQUE,
    label TEXT NOT NULL DEFAULT '',
    created_at INTEGER NOT NULL,
    last_used_at INTEGER,
    revoked_at INTEGER
);

-- Every attempt, kept for the delays (per address and per account) and for the audit.
CREATE TABLE login_attempts (
    id INTEGER PRIMARY KEY,
    address TEXT NOT NULL,
    email TEXT NOT NULL COLLATE NOCASE,
    ok INTEGER NOT NULL CHECK (ok IN (0, 1)),
    at INTEGER NOT NULL
);
CREATE INDEX login_attempts_by_address ON login_attempts(address, at);
CREATE INDEX login_attempts_by_email ON login_attempts(email, at);

-- Who did what when. `actor` is kept as text so the log outlives a removed admin.
CREATE TABLE audit_log (
    id INTEGER PRIMARY KEY,
    actor TEXT NOT NULL,
    action TEXT NOT NULL,
    subject TEXT NOT NULL DEFAULT '',
    detail TEXT NOT NULL DEFAULT '',
    address TEXT NOT NULL DEFAULT '',
    at INTEGER NOT NULL
);
CREATE INDEX audit_log_by_time ON audit_log(at);

-- Uploaded characters: where the file came from, its licence, the validation report and the
-- fit (contact sheet, test movie), all JSON or media keys.
ALTER TABLE characters ADD COLUMN licence TEXT NOT NULL DEFAULT '';
ALTER TABLE characters ADD COLUMN attribution TEXT NOT NULL DEFAULT '';
ALTER TABLE characters ADD COLUMN report TEXT;
-- Which landmarks the admin placed (JSON list of names): guesses never overwrite them.
ALTER TABLE characters ADD COLUMN placed TEXT NOT NULL DEFAULT '[]';
-- Part kinds the admin corrected: JSON [[part index, "hair"], …], applied at every load.
ALTER TABLE characters ADD COLUMN corrections TEXT NOT NULL DEFAULT '[]';
-- The fit's outputs: {"sheet", "movie", "front", "side", "triangles", "seconds"}.
ALTER TABLE characters ADD COLUMN fit TEXT;
ALTER TABLE characters ADD COLUMN fit_job_id INTEGER REFERENCES jobs(id);
