-- Admins write the catalogue (issue 14): categories that can be hidden and renamed (old slugs
-- redirect), messages made from text by a `tts` job (the request kept beside the job until the
-- message exists), translations grouped.
ALTER TABLE categories ADD COLUMN hidden INTEGER NOT NULL DEFAULT 0 CHECK (hidden IN (0, 1));
-- The thumbnail an admin chose: a render (thumb format) of one of its messages with a character.
ALTER TABLE categories ADD COLUMN thumb_render_id INTEGER REFERENCES renders(id);
CREATE TABLE category_redirects (
    old_slug TEXT PRIMARY KEY,
    category_id INTEGER NOT NULL REFERENCES categories(id)
);

-- How a message was made: the demo catalogue, text (eSpeak), a voice, a video.
ALTER TABLE messages ADD COLUMN origin TEXT NOT NULL DEFAULT 'demo'
    CHECK (origin IN ('demo', 'text', 'voice', 'video'));
-- "The same greeting" in other languages share a group (the first message's id).
ALTER TABLE messages ADD COLUMN group_id INTEGER;

CREATE TABLE tts_requests (
    id INTEGER PRIMARY KEY,
    job_id INTEGER NOT NULL UNIQUE REFERENCES jobs(id),
    category_id INTEGER NOT NULL REFERENCES categories(id),
    text TEXT NOT NULL,
    -- Our language code (the catalogue's) and the eSpeak voice identifier that speaks it.
    lang TEXT NOT NULL,
    voice TEXT NOT NULL,
    rate INTEGER NOT NULL,
    pitch INTEGER NOT NULL,
    actor TEXT NOT NULL DEFAULT '',
    message_id INTEGER REFERENCES messages(id),
    created_at INTEGER NOT NULL
);
