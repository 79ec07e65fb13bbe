"""A real SMTP server on loopback for tests/mail.rs (aiosmtpd, Debian python3-aiosmtpd).
Stores each accepted message in a maildir; refuses recipients at reject.test with 550.
With DELAY (seconds), each message is stored and then its 250 waits that long: the window in
which a sender that dies has delivered a mail it has not recorded (bench/chaos.py aims there).
Usage: python3 tests/smtp_server.py PORT MAILDIR [DELAY]"""
import asyncio
import sys
import time
from aiosmtpd.controller import Controller
from aiosmtpd.handlers import Mailbox


class Handler(Mailbox):
    async def handle_RCPT(self, server, session, envelope, address, rcpt_options):
        if address.lower().endswith("@reject.test"):
            return "550 5.1.1 No such user here"
        envelope.rcpt_tos.append(address)
        return "250 OK"

    async def handle_DATA(self, server, session, envelope):
        answer = await super().handle_DATA(server, session, envelope)
        if DELAY > 0:
            await asyncio.sleep(DELAY)
        return answer


port, maildir = int(sys.argv[1]), sys.argv[2]
DELAY = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
# The default 5 s to come up is short on a 2-core CI machine busy with renders.
c = Controller(Handler(maildir), hostname="127.0.0.1", port=port, ready_timeout=60)
c.start()
print("ready", flush=True)
try:
    while True:
        time.sleep(3600)
except KeyboardInterrupt:
    c.stop()
