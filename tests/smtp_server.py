"""A real SMTP server on loopback for tests/mail.rs (aiosmtpd, Debian python3-aiosmtpd).
Stores each accepted message in a maildir; refuses recipients at reject.test with 550.
Usage: python3 tests/smtp_server.py PORT MAILDIR"""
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


port, maildir = int(sys.argv[1]), sys.argv[2]
# The default 5 s to come up is short on a 2-core CI machine busy with renders.
c = Controller(Handler(maildir), hostname="127.0.0.1", port=port, ready_timeout=60)
c.start()
print("ready", flush=True)
try:
    while True:
        time.sleep(3600)
except KeyboardInterrupt:
    c.stop()
