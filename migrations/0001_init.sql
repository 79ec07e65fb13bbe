-- The catalogue, greetings and the durable render queue. Times are unix seconds.

CREATE TABLE categories (
    id INTEGER PRIMARY KEY,
    slug TEXT NOT NULL UNIQUE,
    title TEXT NOT NULL,
    blurb TEXT NOT NULL DEFAULT '',
    position INTEGER NOT NULL DEFAULT 0
);

CREATE TABLE languages (
    code TEXT PRIMARY KEY,
    name TEXT NOT NULL
);

CREATE TABLE characters (
    id INTEGER PRIMARY KEY,
    slug TEXT NOT NULL UNIQUE,
    name TEXT NOT NULL,
    -- Bumped whenever the mesh changes; part of every render's content key.
    version INTEGER NOT NULL DEFAULT 1,
    triangles INTEGER NOT NULL,
    poster_key TEXT,
    created_at INTEGER NOT NULL
);

-- Media files live under data/media, named by the SHA-256 of their content.
CREATE TABLE media (
    key TEXT PRIMARY KEY,
    mime TEXT NOT NULL,
    bytes INTEGER NOT NULL,
    created_at INTEGER NOT NULL
);

CREATE TABLE messages (
    id INTEGER PRIMARY KEY,
    slug TEXT NOT NULL UNIQUE,
    category_id INTEGER NOT NULL REFERENCES categories(id),
    lang TEXT NOT NULL REFERENCES languages(code),
    text TEXT NOT NULL,
    duration REAL NOT NULL,
    voice_key TEXT NOT NULL REFERENCES media(key),
    -- The message file (tracks included), as JSON.
    tracks TEXT NOT NULL,
    created_at INTEGER NOT NULL
);
CREATE INDEX messages_by_category ON messages(category_id, lang);

CREATE TABLE renders (
    id INTEGER PRIMARY KEY,
    -- SHA-256 of renderer version, character and version, message content, format.
    content_key TEXT NOT NULL UNIQUE,
    message_id INTEGER NOT NULL REFERENCES messages(id),
    character_id INTEGER NOT NULL REFERENCES characters(id),
    format TEXT NOT NULL CHECK (format IN ('pc', 'mobile', 'thumb')),
    state TEXT NOT NULL CHECK (state IN ('queued', 'rendering', 'done', 'failed')),
    priority INTEGER NOT NULL DEFAULT 0,
    progress REAL NOT NULL DEFAULT 0,
    attempts INTEGER NOT NULL DEFAULT 0,
    error TEXT,
    mp4_key TEXT REFERENCES media(key),
    gif_key TEXT REFERENCES media(key),
    poster_key TEXT REFERENCES media(key),
    created_at INTEGER NOT NULL,
    updated_at INTEGER NOT NULL
);
CREATE INDEX renders_queue ON renders(state, priority DESC, id);

CREATE TABLE greetings (
    id TEXT PRIMARY KEY,
    token TEXT NOT NULL UNIQUE,
    message_id INTEGER NOT NULL REFERENCES messages(id),
    character_id INTEGER NOT NULL REFERENCES characters(id),
    format TEXT NOT NULL CHECK (format IN ('pc', 'mobile')),
    render_id INTEGER NOT NULL REFERENCES renders(id),
    sender_name TEXT,
    recipient_name TEXT,
    created_at INTEGER NOT NULL
);

-- Room for the next issue (email): one row per recipient.
CREATE TABLE deliveries (
    id TEXT PRIMARY KEY,
    greeting_id TEXT NOT NULL REFERENCES greetings(id),
    recipient TEXT NOT NULL,
    state TEXT NOT NULL DEFAULT 'queued',
    attempts INTEGER NOT NULL DEFAULT 0,
    error TEXT,
    idempotency_key TEXT UNIQUE,
    created_at INTEGER NOT NULL,
    updated_at INTEGER NOT NULL
);
