#!/usr/bin/env python3
"""Checks a fleet built with `--features rerun`: a run streamed live, and one exported to a file.

    check_rerun.py FLEET

1. Runs `four_agents` (lockstep) with `--rerun rerun+http://127.0.0.1:PORT/proxy`, where PORT is
   a listener of this script standing in for the viewer: the run must end normally and its
   monitor must have opened an HTTP/2 (gRPC) connection there and sent the run through it (more
   than the preface).
2. `fleet export DIR --rerun FILE.rrd` on that run: exit 0, a file in Rerun's framing (`RRF2`)
   of a sensible size, and the counts it prints.
3. The same without a run directory: exit 2, naming the file it looked for.

Standard library only; the exporter's own tests (`cargo test -p export --features rerun`) read
the file back entity by entity.
"""

import pathlib
import socket
import subprocess
import sys
import tempfile
import threading

PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n"


def listen() -> tuple[socket.socket, dict]:
    """A listener on a free loopback port; what its first connection sends goes into `got`."""
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    got = {"bytes": b""}

    def serve() -> None:
        try:
            conn, _ = server.accept()
        except OSError:
            return
        conn.settimeout(30)
        with conn:
            while True:
                try:
                    chunk = conn.recv(65536)
                except OSError:
                    return
                if not chunk:
                    return
                got["bytes"] += chunk

    threading.Thread(target=serve, daemon=True).start()
    return server, got


def main() -> None:
    fleet = sys.argv[1]
    with tempfile.TemporaryDirectory(prefix="fleet-rerun-") as tmp:
        out = pathlib.Path(tmp) / "run"
        server, got = listen()
        port = server.getsockname()[1]
        run = subprocess.run(
            [fleet, "run", "four_agents", "--out", str(out), "--progress", "plain",
             "--rerun", f"rerun+http://127.0.0.1:{port}/proxy"],
            capture_output=True, text=True, timeout=600,
        )
        if run.returncode != 0:
            raise SystemExit(f"the streamed run failed ({run.returncode}):\n{run.stderr[-3000:]}")
        sent = got["bytes"]
        if not sent.startswith(PREFACE):
            raise SystemExit(f"the monitor did not open a gRPC connection: {sent[:64]!r}")
        if len(sent) < 10_000:
            raise SystemExit(f"only {len(sent)} bytes reached the viewer's address")
        print(f"streamed: {len(sent)} bytes to the viewer's address")

        rrd = pathlib.Path(tmp) / "run.rrd"
        export = subprocess.run([fleet, "export", str(out), "--rerun", str(rrd)],
                                capture_output=True, text=True, timeout=300)
        if export.returncode != 0:
            raise SystemExit(f"export failed ({export.returncode}):\n{export.stderr}")
        data = rrd.read_bytes()
        if not data.startswith(b"RRF2") or len(data) < 10_000:
            raise SystemExit(f"{rrd}: not a Rerun file of a run ({len(data)} bytes, {data[:8]!r})")
        if "frames" not in export.stdout or "sim_time" not in export.stdout:
            raise SystemExit(f"export did not say what it wrote: {export.stdout!r}")
        print(f"exported: {export.stdout.strip()} ({len(data)} bytes)")

        missing = subprocess.run(
            [fleet, "export", tmp, "--rerun", str(rrd)], capture_output=True, text=True)
        if missing.returncode != 2 or "recording.bin" not in missing.stderr:
            raise SystemExit(f"a folder without a run: exit {missing.returncode}, "
                             f"{missing.stderr!r}")
    print("rerun: ok")


if __name__ == "__main__":
    main()
