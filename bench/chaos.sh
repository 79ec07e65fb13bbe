#!/usr/bin/env bash
# Issue 10/32 chaos run (not part of `cargo test`): 30 greetings and 10 mails to a real SMTP sink
# on loopback that holds each 250 for 1 s; the server is killed with SIGKILL 25 times, spread over
# the run (each kill waits for a render to finish since the last; every third for a mail in
# flight), and restarted. At the end every greeting must be done exactly once, every mail must
# have arrived (duplicates are counted, and must carry their original's Message-ID), every
# media file's SHA-256 must equal its name and no temp file may be left.
# Needs python3-aiosmtpd and curl. Usage: bash bench/chaos.sh [KILLS] [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
exec python3 bench/chaos.py "${1:-25}" "${2:-$RANDOM}"
