"""The chaos run's driver (see chaos.sh): everything against 127.0.0.1 only."""
import hashlib, json, os, random, shutil, signal, socket, sqlite3, subprocess, sys, tempfile, time
import urllib.request, urllib.error

KILLS, SEED = int(sys.argv[1]), int(sys.argv[2])
# Every MAIL_EVERY-th kill waits for a mail in flight: the sink stores each message and then
# holds its 250 for SMTP_DELAY s, the window in which a sender that dies has delivered a mail
# it has not recorded.
MAIL_EVERY, SMTP_DELAY = 3, 1.0
rng = random.Random(SEED)
BIN = os.path.abspath("target/release/facegreet")


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


data = tempfile.mkdtemp(prefix="facegreet-chaos-")
maildir = os.path.join(data, "maildir")
port, smtp_port = free_port(), free_port()
base = f"http://127.0.0.1:{port}"
smtp = subprocess.Popen(["/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable, "tests/smtp_server.py", str(smtp_port), maildir, str(SMTP_DELAY)],
                        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
assert smtp.stdout.readline().strip() == b"ready"
env = dict(os.environ, FACEGREET_WORKERS="1", FACEGREET_CREATE_PER_MINUTE="100000",
           FACEGREET_SMTP_URL=f"smtp://127.0.0.1:{smtp_port}", FACEGREET_MAIL_BACKOFF_MS="200",
           FACEGREET_MAIL_FROM="facegreet <greetings@chaos.test>", RUST_LOG="warn")
log = open(os.path.join(data, "server.log"), "ab")


def start():
    p = subprocess.Popen([BIN, "serve", "--addr", f"127.0.0.1:{port}", "--data-dir", data],
                         env=env, stdout=log, stderr=log)
    for _ in range(600):
        try:
            urllib.request.urlopen(base + "/healthz", timeout=1).read()
            return p
        except Exception:
            time.sleep(0.05)
    raise SystemExit("server did not come up")


def call(method, path, body=None, headers=None):
    """An API call that survives the server being killed: retried until it answers."""
    for _ in range(600):
        try:
            req = urllib.request.Request(base + path, method=method,
                                         data=None if body is None else json.dumps(body).encode(),
                                         headers={"content-type": "application/json", **(headers or {})})
            with urllib.request.urlopen(req, timeout=5) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read() or b"{}")
        except Exception:
            time.sleep(0.1)
    raise SystemExit(f"{method} {path} never answered")


t0 = time.time()
srv = start()
messages = call("GET", "/api/v1/messages")[1]["messages"]
greetings = []
for i in range(30):
    m = messages[i % len(messages)]
    s, v = call("POST", "/api/v1/greetings",
                {"message_id": m["id"], "character_id": 1 + (i // len(messages)) % 3,
                 "format": "mobile" if i % 2 else "pc"})
    assert s == 202, v
    greetings.append(v["id"])
sends = []
for i in range(10):
    s, v = call("POST", f"/api/v1/greetings/{greetings[i]}/send",
                {"to": [f"friend{i}@chaos.test"], "from_name": "Chaos"},
                {"Idempotency-Key": f"chaos-{i}"})
    assert s == 202, v
    sends.append(v["delivery_ids"][0])

def db_now(sql):
    """A read of the server's database while it runs (WAL: readers never block it)."""
    for _ in range(50):
        try:
            c = sqlite3.connect(f"file:{os.path.join(data, 'facegreet.db')}?mode=ro", uri=True, timeout=5)
            try:
                return c.execute(sql).fetchall()
            finally:
                c.close()
        except sqlite3.OperationalError:
            time.sleep(0.05)
    return []


def done_renders():
    return db_now("SELECT COUNT(*) FROM jobs WHERE kind = 'render' AND state = 'done'")[0][0]


# Kills spread over the whole run: each one waits until the work has moved on since the last
# (a render finished, or a mail is in flight for the kills aimed at mail), then a random
# moment more. Killed at random moments alone, all 25 hit the first render.
kills, hit_jobs, hit_mail, hit_render, hit_idle = 0, set(), 0, 0, 0
last_done = -1
while kills < KILLS:
    aim_mail = kills % MAIL_EVERY == MAIL_EVERY - 1
    t_wait = time.time()
    while time.time() - t_wait < 5:
        if aim_mail:
            if db_now("SELECT COUNT(*) FROM deliveries WHERE state = 'sending'")[0][0] > 0:
                time.sleep(rng.uniform(0.05, 0.6))
                break
        elif done_renders() > last_done:
            time.sleep(rng.uniform(0.02, 0.8))
            break
        time.sleep(0.03)
    running = db_now("SELECT id FROM jobs WHERE state = 'running'")
    sending = db_now("SELECT COUNT(*) FROM deliveries WHERE state = 'sending'")[0][0]
    srv.send_signal(signal.SIGKILL)
    srv.wait()
    kills += 1
    hit_jobs.update(r[0] for r in running)
    hit_mail += sending > 0
    hit_render += len(running) > 0
    hit_idle += not running and not sending
    last_done = done_renders()
    # Now and then a request arrives while it is down, and is retried by the client.
    srv = start()

deadline = time.time() + 600
while True:
    states = [call("GET", f"/api/v1/greetings/{g}")[1]["state"] for g in greetings]
    mails = [call("GET", f"/api/v1/deliveries/{d}")[1]["state"] for d in sends]
    if all(s in ("done", "failed") for s in states) and all(m in ("sent", "failed") for m in mails):
        break
    if time.time() > deadline:
        raise SystemExit(f"not finished: {states} {mails}")
    time.sleep(0.3)
srv.send_signal(signal.SIGTERM)
srv.wait(timeout=30)
smtp.kill()

db = sqlite3.connect(os.path.join(data, "facegreet.db"))
jobs = db.execute("SELECT j.id, j.state, j.attempts FROM jobs j JOIN renders r ON r.job_id = j.id "
                  "JOIN greetings g ON g.render_id = r.id").fetchall()
received = {}
for sub in ("new", "cur"):
    d = os.path.join(maildir, sub)
    for f in os.listdir(d) if os.path.isdir(d) else []:
        raw = open(os.path.join(d, f), "rb").read()
        mid = next((l.split(b":", 1)[1].strip() for l in raw.splitlines() if l.lower().startswith(b"message-id:")), b"?")
        to = next((l.split(b":", 1)[1].strip() for l in raw.splitlines() if l.lower().startswith(b"to:")), b"?")
        received.setdefault(to, []).append(mid)
# A duplicate must carry its original's Message-ID (at least once, never two different mails).
dup_other_id = sum(len(set(v)) > 1 for v in received.values())
bad_media = 0
media = 0
for root, _, files in os.walk(os.path.join(data, "media")):
    for f in files:
        media += 1
        h = hashlib.sha256(open(os.path.join(root, f), "rb").read()).hexdigest()
        bad_media += f.split(".")[0] != h
temp_left = len(os.listdir(os.path.join(data, "tmp")))
lost = sum(s != "done" for s in states)
failed_mail = sum(m != "sent" for m in mails)
dup_mail = sum(len(v) - 1 for v in received.values())
missing_mail = 10 - len(received)
rerenders = sum(a - 1 for (_, _, a) in jobs)
summary = {
    "seed": SEED, "kills": kills, "seconds": round(time.time() - t0, 1),
    "greetings": len(greetings), "renders_lost": lost, "renders_repeated_after_a_kill": rerenders,
    "mails": len(sends), "mails_failed": failed_mail, "mails_missing": missing_mail,
    "mails_duplicated": dup_mail, "media_files": media, "media_not_whole": bad_media,
    "temp_files_left": temp_left, "kills_during_a_render": hit_render,
    "kills_during_a_mail": hit_mail, "kills_idle": hit_idle, "jobs_hit": len(hit_jobs),
    "renders_failed_by_attempt_cap": sum(1 for (_, st, _) in jobs if st == "failed"),
    "duplicates_with_another_message_id": dup_other_id,
}
print(json.dumps(summary))
ok = (lost == 0 and failed_mail == 0 and missing_mail == 0 and bad_media == 0 and temp_left == 0
      and dup_other_id == 0)
if ok:
    shutil.rmtree(data)
else:
    print(f"kept {data} for a look", file=sys.stderr)
# Duplicated mail is reported, not failed: delivery is at least once (see ARCHITECTURE.md).
sys.exit(0 if ok else 1)
