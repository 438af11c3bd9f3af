#!/usr/bin/env python3
"""Writes workspace-hack/Cargo.toml: for every dependency that the default build and the
`rerun` build share but would compile with different features, the union of both (see
workspace-hack/src/lib.rs).

    scripts/workspace-hack.py            # from the repository root, after a dependency changed
    scripts/workspace-hack.py --check    # exit 1 if the file is not what it would write

The builds compared are the ones CI runs: `cargo test --workspace` against `cargo test -p export
-p fleet --features export/rerun,fleet/rerun --lib --bins --test docs`, and the two clippy runs
likewise. Cargo's unit graph (`--unit-graph`,
unstable, so through RUSTC_BOOTSTRAP=1; nothing is compiled) says which features each
dependency is compiled with, for the target and for the host (build scripts and proc macros,
pinned in [build-dependencies]) apart. Pins are added until both builds agree.
"""

import json
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "workspace-hack" / "Cargo.toml"
LOCK = ROOT / "Cargo.lock"
RERUN = ["-p", "export", "-p", "fleet", "--features", "export/rerun,fleet/rerun"]
# The pairs of builds that must agree: CI's default steps, then its Rerun step's.
PAIRS = [
    (["test", "--workspace", "--no-run"],
     ["test", *RERUN, "--lib", "--bins", "--test", "docs", "--no-run"]),
    # and what a developer lints the feature with (CONTRIBUTING.md).
    (["clippy", "--workspace", "--all-targets"], ["clippy", *RERUN, "--all-targets"]),
]

HEADER = """[package]
name = "workspace-hack"
description = "No code: pins the features of shared dependencies so every build in the workspace compiles them once (see src/lib.rs)."
version.workspace = true
edition.workspace = true
license.workspace = true
publish = false

# Each entry: the union of the features that the default build and the `rerun` build ask of a
# dependency both share. Written by scripts/workspace-hack.py; regenerate after a dependency
# changes.
"""


def units(args):
    """{(name, version, side): the feature sets it is compiled with} for the registry crates one
    build compiles (side is "host" for build scripts, proc macros and what they use, else
    "target"). One crate can be compiled more than once on a side: a build that has one variant
    more than the other compiles what depends on it again."""
    env = dict(os.environ, RUSTC_BOOTSTRAP="1")
    cmd = ["cargo", *args, "-Z", "unstable-options", "--unit-graph"]
    text = subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True, text=True).stdout
    out = {}
    for u in json.loads(text)["units"]:
        pid = u["pkg_id"]
        # A build script's own compilation is always a host unit; its run says whose it is.
        script = "custom-build" in u["target"]["kind"]
        if not pid.startswith("registry+") or (script and u["mode"] != "run-custom-build"):
            continue
        name, version = pid.split("#")[-1].split("@")
        # Host units are built without debug information (build-override), target ones with.
        side = "host" if u["profile"]["debuginfo"] in (0, "none") else "target"
        out.setdefault((name, version, side), set()).add(frozenset(u["features"]))
    return out


def render(pins):
    sections = {"target": [], "host": []}
    keys = {}
    for (name, version, side), feats in sorted(pins.items()):
        key = name
        if (name, side) in keys and keys[(name, side)] != version:
            key = f"{name}-{version.split('.')[0]}"
        keys[(name, side)] = version
        parts = [f'package = "{name}"'] if key != name else []
        parts.append(f'version = "={version}"')
        if "default" not in feats:
            parts.append("default-features = false")
        rest = sorted(feats - {"default"})
        if rest:
            parts.append("features = [" + ", ".join(f'"{f}"' for f in rest) + "]")
        sections[side].append(f"{key} = {{ " + ", ".join(parts) + " }")
    return (HEADER + "[dependencies]\n" + "\n".join(sections["target"]) + "\n\n"
            + "# The host side (build scripts, proc macros and what they use) is resolved apart.\n"
            + "[build-dependencies]\n" + "\n".join(sections["host"]) + "\n")


def main():
    saved, saved_lock = OUT.read_text(), LOCK.read_text()
    pins = {}
    try:
        for _ in range(6):
            OUT.write_text(render(pins))
            differ = {}
            for default, rerun in PAIRS:
                a, b = units(default), units(rerun)
                for k in set(a) & set(b):
                    if a[k] != b[k]:
                        differ[k] = differ.get(k, set()) | a[k] | b[k]
            if not differ:
                break
            for k, variants in differ.items():
                pins[k] = pins.get(k, set()).union(*variants)
        else:
            print("the two builds still disagree after 6 rounds:", sorted(differ))
            return 1
    finally:
        # `cargo` re-resolved the lock file for each trial: put both back.
        OUT.write_text(saved)
        LOCK.write_text(saved_lock)
    text = render(pins)
    if "--check" in sys.argv[1:]:
        if text != saved:
            print(f"{OUT.relative_to(ROOT)} is out of date: run scripts/workspace-hack.py")
            return 1
        print(f"{OUT.relative_to(ROOT)}: up to date ({len(pins)} pinned)")
        return 0
    OUT.write_text(text)
    subprocess.run(["cargo", "metadata", "--format-version", "1"], cwd=ROOT, check=True,
                   capture_output=True)  # the lock file, with the pins
    print(f"wrote {OUT.relative_to(ROOT)}: {len(pins)} dependencies pinned")
    return 0


if __name__ == "__main__":
    sys.exit(main())
