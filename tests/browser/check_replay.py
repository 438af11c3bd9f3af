#!/usr/bin/env python3
"""Opens a real run's replay.html in headless Chromium and checks that it plays.

    check_replay.py FLEET CHROMIUM

Runs `four_agents` (lockstep) with FLEET into a scratch directory, then loads the run's
replay.html at several times (`#t=SECONDS`) with `CHROMIUM --headless --dump-dom`, and reads
what the page reports on its <body>: `data-status` ("ok", or "error: ..." after any script
error), `data-cars-drawn`, `data-car-pixel` (the colour in the middle of the first car drawn)
and `data-time`. Fails (exit 1) with what it saw when the page did not draw every car in its
own colour at the time asked for. Standard library only; `.ci/run` installs Chromium.
"""

import html
import pathlib
import re
import subprocess
import sys
import tempfile

# The first car's colour, as in paths.svg (tab10 blue, #1f77b4).
FIRST_CAR = "31,119,180"


def body_data(dom: str) -> dict:
    """The data-* attributes of the dumped page's <body>."""
    m = re.search(r"<body([^>]*)>", dom)
    if not m:
        raise SystemExit(f"no <body> in what Chromium dumped:\n{dom[:2000]}")
    return {k: html.unescape(v) for k, v in re.findall(r'data-([a-z-]+)="([^"]*)"', m.group(1))}


def load(chromium: str, page: pathlib.Path, t: float, profile: str) -> dict:
    url = page.resolve().as_uri() + f"#t={t}"
    done = subprocess.run(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         f"--user-data-dir={profile}", "--window-size=1200,800",
         "--virtual-time-budget=3000", "--dump-dom", url],
        capture_output=True, text=True, timeout=120,
    )
    if done.returncode != 0:
        raise SystemExit(f"chromium exited {done.returncode}:\n{done.stderr[-3000:]}")
    return body_data(done.stdout)


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    fleet, chromium = sys.argv[1], sys.argv[2]
    with tempfile.TemporaryDirectory(prefix="fleet-replay-check-") as tmp:
        out = pathlib.Path(tmp) / "run"
        ran = subprocess.run([fleet, "run", "four_agents", "--out", str(out), "--progress", "off"],
                             capture_output=True, text=True, timeout=900)
        if ran.returncode != 0:
            print(ran.stdout, ran.stderr, sep="\n", file=sys.stderr)
            raise SystemExit(f"fleet run four_agents exited {ran.returncode}")
        page = out / "replay.html"
        if not page.is_file():
            raise SystemExit(f"the run wrote no {page}")
        failures = []
        for t in (0.0, 5.0, 12.0):
            seen = load(chromium, page, t, str(pathlib.Path(tmp) / "profile"))
            print(f"t={t}: {seen}")
            if seen.get("status") != "ok":
                failures.append(f"t={t}: status {seen.get('status')!r}")
            if seen.get("cars-drawn") != "4":
                failures.append(f"t={t}: {seen.get('cars-drawn')!r} cars drawn, not 4")
            if seen.get("car-pixel") != FIRST_CAR:
                failures.append(f"t={t}: the first car's middle is {seen.get('car-pixel')!r}")
            if abs(float(seen.get("time", "nan")) - t) > 0.11:
                failures.append(f"t={t}: drawn at {seen.get('time')!r}")
        # `fleet replay` writes the same page again for an old run.
        page.unlink()
        again = subprocess.run([fleet, "replay", str(out)], capture_output=True, text=True)
        if again.returncode != 0 or not page.is_file():
            failures.append(f"fleet replay exited {again.returncode}: {again.stderr}")
        if failures:
            print("replay check failed:\n  " + "\n  ".join(failures), file=sys.stderr)
            return 1
    print("replay check: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
