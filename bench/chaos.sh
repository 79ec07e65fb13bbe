#!/usr/bin/env bash
# Issue 10's chaos run (not part of `cargo test`): 30 greetings and 10 mails to a real SMTP sink
# on loopback; the server is killed with SIGKILL at random moments 25 times and restarted. At
# the end every greeting must be done exactly once, every mail must have arrived exactly once,
# every media file's SHA-256 must equal its name and no temp file may be left.
# Needs python3-aiosmtpd and curl. Usage: bash bench/chaos.sh [KILLS] [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
exec python3 bench/chaos.py "${1:-25}" "${2:-$RANDOM}"
