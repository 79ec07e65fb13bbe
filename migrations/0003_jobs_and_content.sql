-- One queue for every kind of background work (jobs with leases), renders as the outputs of a
-- render job, and content as data (characters point at their head, messages have a state and a
-- version). Rebuilding `renders` (SQLite's 12-step ALTER TABLE procedure) needs foreign keys
-- off: `Store::open` runs migrations on a connection without them and checks every foreign key
-- afterwards.

CREATE TABLE jobs (
    id INTEGER PRIMARY KEY,
    kind TEXT NOT NULL CHECK (kind IN ('render', 'fit', 'analyse', 'tts')),
    -- Identical work shares a row (for renders: renderer, character + version, message, format).
    content_key TEXT NOT NULL UNIQUE,
    state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'done', 'failed')),
    priority INTEGER NOT NULL DEFAULT 0,
    progress REAL NOT NULL DEFAULT 0,
    attempts INTEGER NOT NULL DEFAULT 0,
    error TEXT,
    -- Who runs it ("host:pid:random") and until when (unix ms), renewed by a heartbeat.
    lease_owner TEXT,
    lease_expires_at INTEGER,
    created_at INTEGER NOT NULL,
    updated_at INTEGER NOT NULL
);
CREATE INDEX jobs_claim ON jobs(state, priority DESC, id);

-- Existing renders become jobs with the same ids; one left `rendering` by the old code is queued.
INSERT INTO jobs (id, kind, content_key, state, priority, progress, attempts, error, created_at, updated_at)
SELECT id, 'render', content_key,
       CASE state WHEN 'rendering' THEN 'queued' ELSE state END,
       priority, CASE state WHEN 'done' THEN 1 ELSE 0 END, attempts, error, created_at, updated_at
FROM renders;

CREATE TABLE renders_new (
    id INTEGER PRIMARY KEY,
    job_id INTEGER NOT NULL UNIQUE REFERENCES jobs(id),
    message_id INTEGER NOT NULL REFERENCES messages(id),
    message_version INTEGER NOT NULL DEFAULT 1,
    character_id INTEGER NOT NULL REFERENCES characters(id),
    character_version INTEGER NOT NULL DEFAULT 1,
    format TEXT NOT NULL CHECK (format IN ('pc', 'mobile', 'thumb')),
    mp4_key TEXT REFERENCES media(key),
    gif_key TEXT REFERENCES media(key),
    poster_key TEXT REFERENCES media(key),
    created_at INTEGER NOT NULL
);
INSERT INTO renders_new (id, job_id, message_id, character_id, format, mp4_key, gif_key, poster_key, created_at)
SELECT id, id, message_id, character_id, format, mp4_key, gif_key, poster_key, created_at FROM renders;
DROP TABLE renders;
ALTER TABLE renders_new RENAME TO renders;
CREATE INDEX renders_by_character ON renders(character_id, format);

-- Characters are rows that point at their head: `builtin:<generator id>` or `glb:<media key>`.
ALTER TABLE characters ADD COLUMN head_source TEXT NOT NULL DEFAULT '';
UPDATE characters SET head_source = 'builtin:' || slug;
-- The landmarks JSON the rig is placed from (none: the generator's own).
ALTER TABLE characters ADD COLUMN landmarks TEXT;
ALTER TABLE characters ADD COLUMN state TEXT NOT NULL DEFAULT 'published'
    CHECK (state IN ('draft', 'fitting', 'ready', 'published', 'retired'));

ALTER TABLE messages ADD COLUMN state TEXT NOT NULL DEFAULT 'published'
    CHECK (state IN ('draft', 'published', 'retired'));
ALTER TABLE messages ADD COLUMN version INTEGER NOT NULL DEFAULT 1;

-- The outbox takes the same lease as jobs: no row stuck in `sending`.
ALTER TABLE deliveries ADD COLUMN lease_owner TEXT;
ALTER TABLE deliveries ADD COLUMN lease_expires_at INTEGER;

-- The form nonce that made a delivery: a resubmitted form finds its deliveries again.
CREATE TABLE send_requests (
    idempotency_key TEXT PRIMARY KEY,
    greeting_id TEXT NOT NULL REFERENCES greetings(id),
    -- SHA-256 of what was asked (recipients, name, note): the same key with another body is refused.
    request_hash TEXT NOT NULL,
    -- 'accepted' with the delivery ids as JSON, or 'refused' with the reason.
    outcome TEXT NOT NULL CHECK (outcome IN ('accepted', 'refused')),
    status INTEGER NOT NULL,
    body TEXT NOT NULL,
    created_at INTEGER NOT NULL
);
