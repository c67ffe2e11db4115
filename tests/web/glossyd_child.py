# SPDX-License-Identifier: MIT
"""glossyd as a child process of the web tests: started from the repository root (the default
configuration names config/worlds/tank.json), its stderr and stdout drained by threads and kept
as tails, its status port read from the line `glossyd: status at http://127.0.0.1:PORT/`, and
ended by its own PID only."""

import collections
import os
import re
import signal
import subprocess
import threading

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PORT_LINE = re.compile(r"^glossyd: status at http://127\.0\.0\.1:(\d+)/$")


class GlossydChild:
    def __init__(self, argv):
        self.argv = argv
        self.stderr_tail = collections.deque(maxlen=60)
        self.stdout_lines = collections.deque(maxlen=20)
        self.port = None
        self.port_event = threading.Event()
        self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, cwd=REPO_ROOT)
        for target in (self._drain_stderr, self._drain_stdout):
            threading.Thread(target=target, daemon=True).start()

    def _drain_stderr(self):
        for raw in self.proc.stderr:
            line = raw.decode("utf-8", "replace").rstrip("\r\n")
            self.stderr_tail.append(line)
            m = PORT_LINE.match(line)
            if m and self.port is None:
                self.port = int(m.group(1))
                self.port_event.set()
        self.port_event.set()  # EOF: stop waiting

    def _drain_stdout(self):
        for raw in self.proc.stdout:
            self.stdout_lines.append(raw.decode("utf-8", "replace").rstrip("\r\n"))

    def wait_port(self, timeout, error):
        """The port, or raises error(message) when the line did not come within `timeout` s."""
        self.port_event.wait(timeout)
        if self.port is None:
            rc = self.proc.poll()
            state = f"exited with {rc}" if rc is not None else "still running"
            raise error(f"no 'glossyd: status at http://127.0.0.1:PORT/' line on stderr within "
                        f"{timeout} s (glossyd {state})")
        return self.port

    def tail(self):
        return "\n".join("    " + line for line in self.stderr_tail)

    def terminate(self, timeout=15):
        """SIGTERM to this child (by its PID); its exit code, or None when it still runs after
        `timeout` s."""
        self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def kill(self):
        if self.proc.poll() is None:
            try:
                self.proc.kill()  # this child only, by its PID
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
