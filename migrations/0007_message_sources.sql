-- Messages from a recorded voice or a performer's video (issue 14): the request keeps the
-- uploaded file until its job has made the draft; the message keeps what the review page shows
-- of how it was made (a note, the analysis overlay and its plot).
ALTER TABLE tts_requests ADD COLUMN source TEXT NOT NULL DEFAULT 'text'
    CHECK (source IN ('text', 'voice', 'video'));
ALTER TABLE tts_requests ADD COLUMN upload_key TEXT;
-- The upload's extension as sent (`mp3`, `ogg`…): a hint for the decoder's probe.
ALTER TABLE tts_requests ADD COLUMN upload_ext TEXT NOT NULL DEFAULT '';

ALTER TABLE messages ADD COLUMN note TEXT NOT NULL DEFAULT '';
ALTER TABLE messages ADD COLUMN source_key TEXT;
ALTER TABLE messages ADD COLUMN overlay_key TEXT;
ALTER TABLE messages ADD COLUMN plot_key TEXT;

-- A category thumbnail an admin uploaded (it wins over a rendered one until a render is chosen).
ALTER TABLE categories ADD COLUMN thumb_upload_key TEXT;
