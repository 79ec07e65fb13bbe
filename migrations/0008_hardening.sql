-- Issue 32. A sign-in attempt is recorded before its password is checked ('pending'), then
-- becomes 'ok' or 'failed'. Throttled and busy attempts ran no check: they are kept for the
-- audit but do not count as failures, so hammering a closed door does not keep it shut.
-- 'cleared' is a failure an admin forgave (`facegreet admin unlock`).
ALTER TABLE login_attempts ADD COLUMN state TEXT NOT NULL DEFAULT 'failed'
    CHECK (state IN ('pending', 'ok', 'failed', 'throttled', 'busy', 'cleared'));
UPDATE login_attempts SET state = 'ok' WHERE ok = 1;
CREATE INDEX login_attempts_by_email_id ON login_attempts(email, id);
CREATE INDEX login_attempts_by_address_id ON login_attempts(address, id);
