#!/usr/bin/env bash
# Issue 4 figures against 127.0.0.1 only: catalogue throughput/latency (wrk), first byte of a
# cached greeting's MP4, and 20 different greetings at once (all finish, peak RSS).
# Needs Debian `wrk` and curl. Usage: bash bench/site.sh
set -euo pipefail
cd "$(dirname "$0")/.."
# BIN=path/to/facegreet measures another build (A/B); default: this tree's release build.
if [ -z "${BIN:-}" ]; then cargo build --release -q; BIN=./target/release/facegreet; fi
DATA=$(mktemp -d)
PORT=${PORT:-8199}
BASE=http://127.0.0.1:$PORT
FACEGREET_CREATE_PER_MINUTE=100000 "$BIN" serve --data-dir "$DATA" --addr 127.0.0.1:$PORT >"$DATA/log" 2>&1 &
PID=$!
trap 'kill $PID 2>/dev/null; rm -rf "$DATA"' EXIT
until curl -sf $BASE/healthz >/dev/null; do sleep 0.2; done
# Let the demo thumbnails finish so the load test measures serving, not rendering.
until curl -s $BASE/healthz | grep -q '"renders_pending":0'; do sleep 0.5; done
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
for c in 32 64; do
  for u in / /categories/birthday "/categories/birthday?lang=yue" /api/v1/categories "/api/v1/messages?category=love"; do
    r=$(wrk -t2 -c$c -d10s --latency "$BASE$u")
    echo "catalogue c=$c $u: $(echo "$r" | awk '/Requests\/sec/{print $2" req/s"} /^ +50%/{print "p50 "$2} /^ +99%/{print "p99 "$2}' | tr '\n' ' ')"
  done
done
# A cached greeting: render once, then a new greeting for the same thing is done at once.
MID=$(curl -s "$BASE/api/v1/messages?category=thanks&lang=en" | python3 -c 'import json,sys; print(json.load(sys.stdin)["messages"][0]["id"])')
body='{"message_id":'$MID',"character_id":2,"format":"pc"}'
st=$(curl -s -XPOST $BASE/api/v1/greetings -H 'content-type: application/json' -d "$body" | python3 -c 'import json,sys; print(json.load(sys.stdin)["status_url"])')
until curl -s "$st" | grep -q '"state":"done"'; do sleep 0.2; done
python3 - "$BASE" "$body" <<'PY'
import json, sys, time, http.client, statistics
base, body = sys.argv[1], sys.argv[2]
host = base.split("//")[1]
ttfb = []
for i in range(200):
    t0 = time.perf_counter()
    c = http.client.HTTPConnection(host)
    c.request("POST", "/api/v1/greetings", body, {"content-type": "application/json"})
    st = json.loads(c.getresponse().read())["status_url"].split(host)[1]
    c.request("GET", st)
    mp4 = json.loads(c.getresponse().read())["media"]["mp4"].split(host)[1]
    c.request("GET", mp4)
    r = c.getresponse()
    r.read(1)
    ttfb.append((time.perf_counter() - t0) * 1000)
    r.read()
    c.close()
ttfb.sort()
print(f"cached greeting (POST + status + MP4 first byte, new connection): p50 {statistics.median(ttfb):.2f} ms, p99 {ttfb[int(len(ttfb)*0.99)-1]:.2f} ms")
PY
# 20 different greetings at once.
python3 - "$BASE" <<'PY'
import json, sys, time, urllib.request
base = sys.argv[1]
msgs = json.load(urllib.request.urlopen(base + "/api/v1/messages"))["messages"]
combos = [(m["id"], ch, f) for f in ("pc", "mobile") for ch in (1, 2, 3) for m in msgs][:200]
seen, reqs = set(), []
for m, ch, f in combos:
    if len(reqs) == 20: break
    if (m, ch, f) in seen: continue
    seen.add((m, ch, f))
    reqs.append({"message_id": m, "character_id": ch, "format": f})
t0 = time.time()
urls = []
for b in reqs:
    r = urllib.request.Request(base + "/api/v1/greetings", json.dumps(b).encode(), {"content-type": "application/json"})
    urls.append(json.load(urllib.request.urlopen(r))["status_url"])
states = {}
while True:
    states = [json.load(urllib.request.urlopen(u))["state"] for u in urls]
    if all(s in ("done", "failed") for s in states): break
    time.sleep(0.5)
print(f"20 greetings at once: {states.count('done')} done, {states.count('failed')} failed, {time.time()-t0:.1f} s")
PY
echo "peak RSS of the server: $(grep VmHWM /proc/$PID/status | awk '{print $2/1024 " MiB"}')"
