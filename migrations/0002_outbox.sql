-- Email delivery (issue 5): the durable outbox, persistent abuse counters, and settings.
ALTER TABLE deliveries ADD COLUMN from_name TEXT NOT NULL DEFAULT '';
ALTER TABLE deliveries ADD COLUMN note TEXT NOT NULL DEFAULT '';
ALTER TABLE deliveries ADD COLUMN next_attempt_at INTEGER NOT NULL DEFAULT 0;
ALTER TABLE deliveries ADD COLUMN sent_at INTEGER;
ALTER TABLE deliveries ADD COLUMN message_id TEXT;
CREATE INDEX deliveries_due ON deliveries(state, next_attempt_at);
CREATE INDEX deliveries_by_greeting ON deliveries(greeting_id);

-- Counters per (scope, subject, day), e.g. ('ip', '203.0.113.7', 20500).
CREATE TABLE send_counts (
    scope TEXT NOT NULL,
    subject TEXT NOT NULL,
    day INTEGER NOT NULL,
    count INTEGER NOT NULL,
    PRIMARY KEY (scope, subject, day)
);

CREATE TABLE settings (
    key TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
