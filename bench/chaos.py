"""The chaos run's driver (see chaos.sh): everything against 127.0.0.1 only."""
import hashlib, json, os, random, shutil, signal, socket, sqlite3, subprocess, sys, tempfile, time
import urllib.request, urllib.error

KILLS, SEED = int(sys.argv[1]), int(sys.argv[2])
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
smtp = subprocess.Popen(["/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable, "tests/smtp_server.py", str(smtp_port), maildir],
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

kills = 0
while kills < KILLS:
    time.sleep(rng.uniform(0.05, 1.2))
    srv.send_signal(signal.SIGKILL)
    srv.wait()
    kills += 1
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
    "temp_files_left": temp_left,
}
print(json.dumps(summary))
ok = lost == 0 and failed_mail == 0 and missing_mail == 0 and bad_media == 0 and temp_left == 0
if ok:
    shutil.rmtree(data)
else:
    print(f"kept {data} for a look", file=sys.stderr)
# Duplicated mail is reported, not failed: delivery is at least once (see ARCHITECTURE.md).
sys.exit(0 if ok else 1)
