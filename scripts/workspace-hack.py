#!/usr/bin/env python3
"""Writes workspace-hack/Cargo.toml: for every dependency that the default build and the
`rerun` build share, the union of the features the two ask of it (see workspace-hack/src/lib.rs).

    scripts/workspace-hack.py            # from the repository root, after a dependency changed
    scripts/workspace-hack.py --check    # exit 1 if the file is not what it would write

The builds compared are the ones CI runs: `cargo test --workspace` and `cargo test -p export -p
fleet --features export/rerun,fleet/rerun`. Features are read with `cargo tree`, normal, build
and dev edges together; the host side (build scripts, proc macros) is pinned for the crates
only build scripts and proc macros use (HOST below).
"""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "workspace-hack" / "Cargo.toml"
BUILDS = [
    ["--workspace"],
    ["-p", "export", "-p", "fleet", "--features", "export/rerun,fleet/rerun"],
]
# Dependencies of build scripts and proc macros, pinned in [build-dependencies] as well.
HOST = {"proc-macro2", "syn", "cc", "regex", "regex-automata", "regex-syntax"}

HEADER = """[package]
name = "workspace-hack"
description = "No code: pins the features of shared dependencies so every build in the workspace compiles them once (see src/lib.rs)."
version.workspace = true
edition.workspace = true
license.workspace = true
publish = false

# Each entry: the union of the features that the default build and the `rerun` build ask of a
# dependency both share. Regenerate with scripts/workspace-hack.py after a dependency changes.
[dependencies]
"""


def features(args):
    """{(name, version): features} of the external crates in one build."""
    cmd = ["cargo", "tree", *args, "-e", "normal,build,dev", "-f", "{p}|{f}", "--prefix", "none"]
    text = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    out = {}
    for line in text.splitlines():
        if "|" not in line:
            continue
        crate, feats = line.split("|", 1)
        crate = crate.replace(" (*)", "").strip()
        if "(" in crate:  # a path dependency: the workspace's own
            continue
        name, version = crate.split(" ")[:2]
        found = {f.replace(" (*)", "").strip() for f in feats.split(",")} - {""}
        out.setdefault((name, version.lstrip("v")), set()).update(found)
    return out


def entries(shared):
    """The dependency lines, one per crate; a second major version gets its own key."""
    lines, names = [], set()
    for (name, version), union in sorted(shared.items()):
        key = name if name not in names else f"{name}-{version.split('.')[0]}"
        names.add(name)
        parts = [f'package = "{name}"'] if key != name else []
        parts.append(f'version = "={version}"')
        if "default" not in union:
            parts.append("default-features = false")
        feats = sorted(union - {"default"})
        if feats:
            parts.append("features = [" + ", ".join(f'"{f}"' for f in feats) + "]")
        lines.append((name, f"{key} = {{ " + ", ".join(parts) + " }"))
    return lines


def main():
    # Without the hack's own pins, or a pin would hold itself in place after the need went.
    lock = ROOT / "Cargo.lock"
    saved, saved_lock = OUT.read_text(), lock.read_text()
    OUT.write_text(HEADER + "\n[build-dependencies]\n")
    try:
        builds = [features(args) for args in BUILDS]
    finally:
        # `cargo tree` re-resolved the lock file without the pins: put both back.
        OUT.write_text(saved)
        lock.write_text(saved_lock)
    shared = {}
    for crate in set(builds[0]) & set(builds[1]):
        sets = [b[crate] for b in builds]
        if sets[0] != sets[1]:
            shared[crate] = sets[0] | sets[1]
    lines = entries(shared)
    text = HEADER + "\n".join(l for _, l in lines) + "\n\n"
    text += "# The host side (build scripts and proc macros) is resolved on its own.\n"
    text += "[build-dependencies]\n" + "\n".join(l for n, l in lines if n in HOST) + "\n"
    if "--check" in sys.argv[1:]:
        if text != saved:
            print(f"{OUT.relative_to(ROOT)} is out of date: run scripts/workspace-hack.py")
            return 1
        print(f"{OUT.relative_to(ROOT)}: up to date ({len(lines)} pinned)")
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT.relative_to(ROOT)}: {len(lines)} dependencies pinned")
    return 0


if __name__ == "__main__":
    sys.exit(main())
