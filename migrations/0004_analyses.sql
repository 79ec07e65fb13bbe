-- A performer's clip analysed into a message (issue 13): the upload, what was said, and the
-- files the analysis made (media keys), beside the job that does the work.
CREATE TABLE analyses (
    id TEXT PRIMARY KEY,
    job_id INTEGER NOT NULL UNIQUE REFERENCES jobs(id),
    source_key TEXT NOT NULL,
    text TEXT NOT NULL DEFAULT '',
    lang TEXT NOT NULL DEFAULT '',
    -- Track 43 blue markers too (paper §7) into an expression track.
    markers INTEGER NOT NULL DEFAULT 0 CHECK (markers IN (0, 1)),
    created_at INTEGER NOT NULL,
    -- Set when the job is done: {"frames", "fps", "bridged", "duration", "message", "voice",
    -- "overlay", "tracks_png", "tracks_csv"} (the last five are media keys).
    result TEXT
);
